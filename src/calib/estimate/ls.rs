//! Batch least squares (method.md §4.1), solved row by row.
//!
//! Row `i` of `r = T u + c` reads `r_i = [T_i0 T_i1 T_i2 c_i] · [u; 1]`: every row has the same
//! regressor `h = [u; 1]`, so the three rows share one 4×4 normal matrix `G = Σ h hᵀ` and the
//! 12-parameter problem is exactly three 4-parameter ones (§2). `G` and `Σ h rᵀ` follow from each
//! segment's count, mean and scatter, so the fit costs nothing per sample beyond those statistics.

use crate::calib::core::model::{offset_index, param_index, Params, TriadCalibration};
use crate::calib::plan::segments::SegmentStats;
use nalgebra::{DMatrix, DVector, Matrix3, Matrix4, Matrix4x3, Vector3, Vector4};

/// One segment's statistics with its reference value.
#[derive(Clone, Copy, Debug)]
pub struct Observation {
    /// The segment's readings: count, mean and scatter on the raw axes.
    pub stats: SegmentStats,
    /// What a perfect triad reads there, on the corrected axes (m/s² or rad/s).
    pub reference: Vector3<f64>,
}

/// What the normal equations regress on.
///
/// `r = T u + c` puts the noise in the regressor `u`, not in the reference `r`: summed over
/// samples, `Σ h hᵀ` counts the reading noise as signal (`E[Σ u uᵀ] = Σ ū ūᵀ + n Σ_noise`) and
/// every scale factor comes out low by about `σ²/|u|²` — 1.1e-5 for a 150 µg/√Hz accelerometer at
/// 1 kHz, about ten times its 1σ on the `seed` plan. Within a segment the reference is constant, so
/// regressing on the segment means (weighted by their counts) removes that scatter from `G`
/// and the bias with it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Regressor {
    /// Segment means: unbiased (the default).
    #[default]
    SegmentMeans,
    /// Every sample, as method.md §4.1 writes it (and as RLS does, epoch by epoch).
    Samples,
}

/// How the noise level behind the covariance is estimated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum NoiseModel {
    /// One variance per corrected axis: axes of one triad often differ.
    #[default]
    PerAxis,
    /// One variance for the triad, `σ̂² = RSS / (3n − 12)`, as method.md §4.1 writes it.
    Pooled,
}

/// Settings of the batch least squares.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct LsSettings {
    /// What the normal equations regress on (segment means by default: no bias from the noise).
    pub regressor: Regressor,
    /// How the noise behind the 1σ is estimated (per corrected axis by default).
    pub noise: NoiseModel,
}

/// Which parameters are estimated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ModelScope {
    /// All 12.
    #[default]
    Full,
    /// Only the offset, with `T = I` (a gyroscope without rate steps).
    OffsetOnly,
}

/// A fitted triad with its uncertainty.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// The fitted correction, `r = T u + c`.
    pub cal: TriadCalibration,
    /// 1σ of each parameter; zero for a parameter that was held fixed.
    pub std: Params,
    /// Which parameters were estimated (with [`ModelScope::OffsetOnly`], `T = I` is held).
    pub scope: ModelScope,
    /// Per-sample noise variance of each corrected axis.
    pub noise_var: Vector3<f64>,
    /// Per corrected axis, the scatter of the segment means about the fit over what the noise
    /// explains (χ²/dof; about 1 when the model and the references hold). `std` is widened by
    /// its square root where it is significantly above 1. Zero when not assessed.
    pub misfit: Vector3<f64>,
    /// Samples used.
    pub n: usize,
}

/// Why an estimator gives no solution.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LsError {
    /// No sample to fit.
    #[error("no samples to fit")]
    NoData,
    /// The data do not determine every parameter of a row.
    #[error("the normal equations are singular (rank {rank} of 4): {detail}")]
    RankDeficient {
        /// How many of a row's 4 parameters the data determine (the rank found, or what bounds
        /// it: the sample count, the frequency bins with power).
        rank: usize,
        /// What falls short, for the operator: the sample count, the singular values.
        detail: String,
    },
}

/// Normal matrix and right-hand sides accumulated from segment statistics.
pub struct Normal {
    /// `G = Σ n h̄ h̄ᵀ` over the observations, `h̄ = [ū; 1]` (plus each segment's scatter with
    /// [`Regressor::Samples`]): one 4×4 matrix shared by the three rows.
    pub gram: Matrix4<f64>,
    /// `Σ n h̄ rᵀ`: column `i` is row `i`'s right-hand side.
    pub cross: Matrix4x3<f64>,
    /// Samples summed.
    pub n: usize,
}

impl Normal {
    /// Accumulate the normal equations of `obs`, regressing as `regressor` says.
    pub fn from_observations(obs: &[Observation], regressor: Regressor) -> Normal {
        let mut gram = Matrix4::zeros();
        let mut cross = Matrix4x3::zeros();
        let mut n = 0;
        for o in obs {
            let w = o.stats.n as f64;
            let h = o.stats.mean.push(1.0);
            gram += h * h.transpose() * w;
            if regressor == Regressor::Samples {
                let mut uu = gram.fixed_view_mut::<3, 3>(0, 0);
                uu += o.stats.scatter;
            }
            cross += h * o.reference.transpose() * w;
            n += o.stats.n;
        }
        Normal { gram, cross, n }
    }
}

/// Residual of row `i` with row parameters `x` (`[T_i·, c_i]`) at each segment's mean.
fn mean_residuals<'a>(
    obs: &'a [Observation],
    i: usize,
    x: &Vector4<f64>,
) -> impl Iterator<Item = (f64, f64)> + 'a {
    let x = *x;
    obs.iter().map(move |o| {
        (
            o.stats.n as f64,
            o.reference[i] - x.dot(&o.stats.mean.push(1.0)),
        )
    })
}

/// Per-sample residual sum of squares of row `i`: `Σ n (r_i − xᵀh̄)² + x_uᵀ S x_u` per segment.
fn row_rss(obs: &[Observation], i: usize, x: &Vector4<f64>) -> f64 {
    let xu = Vector3::new(x[0], x[1], x[2]);
    let within: f64 = obs
        .iter()
        .map(|o| (xu.transpose() * o.stats.scatter * xu)[0])
        .sum();
    within
        + mean_residuals(obs, i, x)
            .map(|(n, e)| n * e * e)
            .sum::<f64>()
}

/// Within-segment noise mapped through a row: `x_uᵀ (Σ S) x_u`, and its dof.
fn row_within(obs: &[Observation], x: &Vector4<f64>) -> (f64, usize) {
    let xu = Vector3::new(x[0], x[1], x[2]);
    obs.iter().fold((0.0, 0), |(s, d), o| {
        (
            s + (xu.transpose() * o.stats.scatter * xu)[0],
            d + o.stats.n.saturating_sub(1),
        )
    })
}

/// 99th percentile of χ² with `dof` degrees of freedom (Wilson–Hilferty).
pub fn chi2_q99(dof: usize) -> f64 {
    let k = dof as f64;
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + 2.326_348 * a.sqrt()).powi(3)
}

/// Fit all 12 parameters (or the offset alone) to the observations.
pub fn fit(
    obs: &[Observation],
    scope: ModelScope,
    settings: LsSettings,
) -> Result<Estimate, LsError> {
    let normal = Normal::from_observations(obs, settings.regressor);
    if normal.n == 0 {
        return Err(LsError::NoData);
    }
    let rows: Vec<Vector4<f64>> = match scope {
        ModelScope::Full => {
            if normal.n < 4 {
                return Err(LsError::RankDeficient {
                    rank: normal.n,
                    detail: format!("only {} samples", normal.n),
                });
            }
            let (solution, _) = solve_normal(&normal.gram, &normal.cross)?;
            (0..3).map(|i| solution.column(i).into_owned()).collect()
        }
        ModelScope::OffsetOnly => {
            // With T = I the offset is the count-weighted mean of r − ū.
            let c: Vector3<f64> = obs
                .iter()
                .map(|o| (o.reference - o.stats.mean) * o.stats.n as f64)
                .sum::<Vector3<f64>>()
                / normal.n as f64;
            (0..3)
                .map(|i| {
                    let mut x = Vector4::zeros();
                    x[i] = 1.0;
                    x[3] = c[i];
                    x
                })
                .collect()
        }
    };
    let per_row = match scope {
        ModelScope::Full => 4,
        ModelScope::OffsetOnly => 1,
    };
    // `G⁻¹` of the estimated parameters (the offset alone: 1/n).
    let gram_inv = match scope {
        ModelScope::Full => solve_normal(&normal.gram, &normal.cross)?.1,
        ModelScope::OffsetOnly => {
            let mut m = Matrix4::zeros();
            m[(3, 3)] = 1.0 / normal.n as f64;
            m
        }
    };
    let (noise_var, misfit) = noise_and_misfit(obs, &rows, per_row, settings);
    let mut std = Params::zeros();
    let mut t = Matrix3::zeros();
    let mut c = Vector3::zeros();
    for (i, x) in rows.iter().enumerate() {
        let widen = misfit_widening(misfit[i], obs.len().saturating_sub(per_row));
        let var = noise_var[i] * widen;
        for j in 0..3 {
            t[(i, j)] = x[j];
            if scope == ModelScope::Full {
                std[param_index(i, j)] = (var * gram_inv[(j, j)]).sqrt();
            }
        }
        c[i] = x[3];
        std[offset_index(i)] = (var * gram_inv[(3, 3)]).sqrt();
    }
    Ok(Estimate {
        cal: TriadCalibration {
            corrected_from_raw: t,
            offset: c,
        },
        std,
        scope,
        noise_var,
        misfit,
        n: normal.n,
    })
}

/// The factor on the variance: `χ²/dof` where it is above its 99th percentile, else 1.
fn misfit_widening(misfit: f64, dof: usize) -> f64 {
    if dof > 0 && misfit * dof as f64 > chi2_q99(dof) {
        misfit
    } else {
        1.0
    }
}

fn noise_and_misfit(
    obs: &[Observation],
    rows: &[Vector4<f64>],
    per_row: usize,
    settings: LsSettings,
) -> (Vector3<f64>, Vector3<f64>) {
    let n: usize = obs.iter().map(|o| o.stats.n).sum();
    let mut var = Vector3::zeros();
    let mut between = Vector3::zeros();
    for (i, x) in rows.iter().enumerate() {
        between[i] = mean_residuals(obs, i, x)
            .map(|(n, e)| n * e * e)
            .sum::<f64>();
        match settings.regressor {
            Regressor::Samples => {
                let dof = n.saturating_sub(per_row).max(1);
                var[i] = row_rss(obs, i, x).max(0.0) / dof as f64;
            }
            Regressor::SegmentMeans => {
                let (w, dof) = row_within(obs, x);
                var[i] = w / dof.max(1) as f64;
            }
        }
    }
    if settings.noise == NoiseModel::Pooled {
        var = Vector3::repeat(var.sum() / 3.0);
    }
    // Only the segment-mean fit separates the two: per sample, the misfit is in the RSS.
    let seg_dof = obs.len().saturating_sub(per_row);
    let misfit = if settings.regressor == Regressor::SegmentMeans && seg_dof > 0 {
        Vector3::from_fn(|i, _| {
            if var[i] > 0.0 {
                between[i] / var[i] / seg_dof as f64
            } else {
                0.0
            }
        })
    } else {
        Vector3::zeros()
    };
    (var, misfit)
}

/// What one segment mean is worth: the variance of its reading on each raw axis (from the noise
/// model and the quantisation step, `calib::uncertainty`) and of its reference on each corrected
/// axis (a hand-held pose's tilt; zero on a fixture).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct MeanError {
    /// Variance of the segment mean of each raw axis.
    pub reading_var: Vector3<f64>,
    /// Variance of the reference of each corrected axis.
    pub reference_var: Vector3<f64>,
}

/// How [`fit_with_errors`] weighs the segment means.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Weighting {
    /// By sample count, as [`fit`]: the estimate is the plain LS one and the errors set only its
    /// 1σ (a sandwich covariance, right whatever the weights).
    #[default]
    Counts,
    /// By the inverse of each mean's variance on each row (generalised LS): the references'
    /// errors then decide which poses a parameter comes from.
    InverseVariance,
}

/// The count-weighted fit (or the generalised one) with the 1σ of each parameter from the
/// segment means' own errors: row `i`'s residual at segment `k` has variance
/// `V_ki = Σ_j T_ij² reading_var_kj + reference_var_ki`, and the covariance of the row is
/// `G⁻¹ (Σ w² V h hᵀ) G⁻¹` with `G = Σ w h hᵀ`. Where the means scatter about the fit
/// significantly more than the `V` explain (χ² above its 99th percentile), the 1σ are widened
/// by `√(χ²/dof)`, as in [`fit`].
pub fn fit_with_errors(
    obs: &[Observation],
    errors: &[MeanError],
    scope: ModelScope,
    weighting: Weighting,
) -> Result<Estimate, LsError> {
    fit_with_drift(obs, errors, None, scope, weighting)
}

/// Per raw axis, the variogram `D_kl = E[(ε_k − ε_l)²]` of the segment means' correlated
/// error (a drifting bias): `K × K`, zero on the diagonal.
pub type Variogram = [DMatrix<f64>; 3];

/// [`fit_with_errors`] with a correlated part besides the independent [`MeanError`]s. Every
/// scale and misalignment is a contrast of the segment means (its coefficients sum to zero), so
/// its variance is `−½ Σ a_k a_l D_kl`; an offset is the contrast with the drift averaged over
/// the used samples (coefficients `a_k − n_k/n`), the only offset a drifting bias has.
pub fn fit_with_drift(
    obs: &[Observation],
    errors: &[MeanError],
    drift: Option<&Variogram>,
    scope: ModelScope,
    weighting: Weighting,
) -> Result<Estimate, LsError> {
    fit_with_shared(obs, errors, drift, None, scope, weighting)
}

/// Errors that several references share: each source, of unit variance, moves observation
/// `k`'s reference by `sources[s][k]` (a rate-table mounting's axis read from the
/// accelerometer moves every rate step of that mounting together).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SharedErrors {
    /// Per source, the reference error of each observation per unit of the source.
    pub sources: Vec<Vec<Vector3<f64>>>,
}

impl SharedErrors {
    /// Row `i`'s reference errors: per source, its component `i` over the observations.
    fn loadings(&self, obs: &[Observation], i: usize) -> Vec<DVector<f64>> {
        self.sources
            .iter()
            .map(|s| DVector::from_fn(obs.len(), |k, _| s.get(k).map_or(0.0, |v| v[i])))
            .collect()
    }
}

/// [`fit_with_drift`] with reference errors that several observations share ([`SharedErrors`]):
/// each source moves the estimate by `coef · u` for its loading `u`, whether or not the
/// residuals show it (one mounting per axis: an error in its axis goes whole into that axis's
/// misalignments, and only what measured the axis can say how large it is).
pub fn fit_with_shared(
    obs: &[Observation],
    errors: &[MeanError],
    drift: Option<&Variogram>,
    shared: Option<&SharedErrors>,
    scope: ModelScope,
    weighting: Weighting,
) -> Result<Estimate, LsError> {
    let plain = fit(obs, scope, LsSettings::default())?;
    let t = plain.cal.corrected_from_raw;
    let per_row = match scope {
        ModelScope::Full => 4,
        ModelScope::OffsetOnly => 1,
    };
    let dof = obs.len().saturating_sub(per_row);
    let mut out = plain.clone();
    for i in 0..3 {
        let ti = t.row(i).transpose().map(|v| v * v);
        let var: Vec<f64> = errors
            .iter()
            .map(|e| e.reading_var.dot(&ti) + e.reference_var[i])
            .collect();
        let weights: Vec<f64> = match weighting {
            Weighting::Counts => obs.iter().map(|o| o.stats.n as f64).collect(),
            Weighting::InverseVariance => var.iter().map(|v| 1.0 / v.max(1e-300)).collect(),
        };
        let row_drift = drift.map(|d| {
            (0..3).fold(DMatrix::zeros(obs.len(), obs.len()), |acc, j| {
                acc + &d[j] * ti[j]
            })
        });
        let (x, mut cov, coef) = weighted_row(obs, &weights, &var, i, scope)?;
        let loadings = shared.map_or_else(Vec::new, |t| t.loadings(obs, i));
        for u in &loadings {
            let moved = Vector4::from_iterator((&coef * u).iter().copied());
            cov += moved * moved.transpose();
        }
        let var_chi = residual_variances(obs, &coef, &var, row_drift.as_ref(), &loadings, scope);
        if let Some(d) = &row_drift {
            let total: f64 = obs.iter().map(|o| o.stats.n as f64).sum();
            let mut c = coef;
            for (k, o) in obs.iter().enumerate() {
                c[(3, k)] -= o.stats.n as f64 / total.max(1.0);
            }
            cov -= &c * d * c.transpose() * 0.5;
        }
        let scaled: Vec<f64> = obs
            .iter()
            .zip(&var_chi)
            .filter(|(_, v)| **v > 0.0)
            .map(|(o, v)| (o.reference[i] - x.dot(&o.stats.mean.push(1.0))).powi(2) / v)
            .collect();
        out.misfit[i] = if dof > 0 && !scaled.is_empty() {
            scaled.iter().sum::<f64>() / scaled.len() as f64
        } else {
            0.0
        };
        let widen = misfit_widening(out.misfit[i], dof);
        for j in 0..3 {
            out.cal.corrected_from_raw[(i, j)] = x[j];
            if scope == ModelScope::Full {
                out.std[param_index(i, j)] = (cov[(j, j)] * widen).max(0.0).sqrt();
            }
        }
        out.cal.offset[i] = x[3];
        out.std[offset_index(i)] = (cov[(3, 3)] * widen).max(0.0).sqrt();
    }
    Ok(out)
}

/// Each residual's variance under the error model, for the misfit: the residuals are
/// `R y` with `R = I − X·coef` (the fit's hat matrix taken away), so their covariance is
/// `R V Rᵀ − ½ R D Rᵀ` (`R` removes a constant, so the variogram `D` stands in for a covariance).
/// A mean the fit leans on hard (one long hold among short ones) has a small residual, and the
/// others carry the drift from it; dividing each squared residual by its own variance, not by
/// its mean's, keeps that from reading as a misfit. A residual the fit pins (no variance left)
/// is left out (`0.0`).
fn residual_variances(
    obs: &[Observation],
    coef: &DMatrix<f64>,
    var: &[f64],
    drift: Option<&DMatrix<f64>>,
    loadings: &[DVector<f64>],
    scope: ModelScope,
) -> Vec<f64> {
    let m = obs.len();
    let x = DMatrix::from_fn(m, 4, |k, p| match scope {
        ModelScope::Full => obs[k].stats.mean.push(1.0)[p],
        ModelScope::OffsetOnly => f64::from(u8::from(p == 3)),
    });
    let r = DMatrix::identity(m, m) - x * coef;
    let rd = drift.map(|d| &r * d);
    let shared: Vec<DVector<f64>> = loadings.iter().map(|u| &r * u).collect();
    let top = var.iter().copied().fold(0.0, f64::max);
    (0..m)
        .map(|k| {
            let white: f64 = (0..m).map(|l| r[(k, l)].powi(2) * var[l]).sum();
            let drifting = rd
                .as_ref()
                .map_or(0.0, |rd| -0.5 * rd.row(k).dot(&r.row(k)));
            let tilting: f64 = shared.iter().map(|ru| ru[k].powi(2)).sum();
            let v = white + drifting + tilting;
            if v > 1e-9 * top {
                v
            } else {
                0.0
            }
        })
        .collect()
}

/// One row's solution `[T_i·, c_i]`, its sandwich covariance, and each parameter's coefficient
/// on each segment's residual (4 × segments).
type WeightedRow = (Vector4<f64>, Matrix4<f64>, DMatrix<f64>);

/// One row's weighted solution `[T_i·, c_i]` and its sandwich covariance.
fn weighted_row(
    obs: &[Observation],
    weights: &[f64],
    var: &[f64],
    i: usize,
    scope: ModelScope,
) -> Result<WeightedRow, LsError> {
    let regressor = |o: &Observation| match scope {
        ModelScope::Full => o.stats.mean.push(1.0),
        ModelScope::OffsetOnly => Vector4::new(0.0, 0.0, 0.0, 1.0),
    };
    let mut gram = Matrix4::zeros();
    let mut meat = Matrix4::zeros();
    let mut rhs = Matrix4x3::zeros();
    for ((o, &w), &v) in obs.iter().zip(weights).zip(var) {
        // With T = I only the offset is free: regress r_i − ū_i on the constant.
        let h = regressor(o);
        let r = match scope {
            ModelScope::Full => o.reference[i],
            ModelScope::OffsetOnly => o.reference[i] - o.stats.mean[i],
        };
        gram += h * h.transpose() * w;
        meat += h * h.transpose() * (w * w * v);
        rhs.column_mut(0).axpy(w * r, &h, 1.0);
    }
    match scope {
        ModelScope::Full => {
            let (x, inv) = solve_normal(&gram, &rhs)?;
            // Each parameter's coefficient on each segment's residual: G⁻¹ w_k h_k.
            let coef = DMatrix::from_fn(4, obs.len(), |p, k| {
                (inv * regressor(&obs[k]) * weights[k])[p]
            });
            Ok((x.column(0).into_owned(), inv * meat * inv, coef))
        }
        ModelScope::OffsetOnly => {
            let s = gram[(3, 3)];
            if s <= 0.0 {
                return Err(LsError::NoData);
            }
            let mut x = Vector4::zeros();
            x[i] = 1.0;
            x[3] = rhs[(3, 0)] / s;
            let mut cov = Matrix4::zeros();
            cov[(3, 3)] = meat[(3, 3)] / (s * s);
            let coef = DMatrix::from_fn(
                4,
                obs.len(),
                |p, k| {
                    if p == 3 {
                        weights[k] / s
                    } else {
                        0.0
                    }
                },
            );
            Ok((x, cov, coef))
        }
    }
}

/// Solve `G X = Y` by Cholesky; fall back to SVD only to report the rank.
/// Returns `X` and `G⁻¹`.
pub fn solve_normal(
    gram: &Matrix4<f64>,
    rhs: &Matrix4x3<f64>,
) -> Result<(Matrix4x3<f64>, Matrix4<f64>), LsError> {
    // Equilibrate: the constant column is ~1 while readings may be ~10 or ~1e-3.
    let d = gram
        .diagonal()
        .map(|v| if v > 0.0 { 1.0 / v.sqrt() } else { 1.0 });
    let dm = Matrix4::from_diagonal(&d);
    let scaled = dm * gram * dm;
    let rank_tol = 1e-12;
    if let Some(chol) = scaled.cholesky() {
        let inv_scaled = chol.inverse();
        // Cholesky succeeds on nearly singular matrices; check the conditioning too.
        let min_eig = scaled.symmetric_eigenvalues().min();
        if min_eig > rank_tol {
            let inv = dm * inv_scaled * dm;
            return Ok((inv * rhs, inv));
        }
    }
    let svd = scaled.svd(false, false);
    let rank = svd
        .singular_values
        .iter()
        .filter(|s| **s > rank_tol)
        .count();
    Err(LsError::RankDeficient {
        rank,
        detail: format!(
            "singular values of the equilibrated normal matrix {:.3e}",
            svd.singular_values
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::core::axis::SignedAxis;

    fn obs_from(truth: &TriadCalibration, refs: &[Vector3<f64>]) -> Vec<Observation> {
        refs.iter()
            .map(|r| Observation {
                stats: SegmentStats {
                    n: 10,
                    mean: truth.invert(r).unwrap(),
                    scatter: Matrix3::zeros(),
                },
                reference: *r,
            })
            .collect()
    }

    #[test]
    fn exact_on_six_poses() {
        let truth = TriadCalibration::from_params(&Params::from_column_slice(&[
            1.02, 0.97, 1.01, 0.004, -0.003, 0.002, 0.005, -0.001, 0.003, 0.2, -0.1, 0.3,
        ]));
        let refs: Vec<_> = SignedAxis::ALL.iter().map(|a| a.unit() * 9.81).collect();
        let est = fit(
            &obs_from(&truth, &refs),
            ModelScope::Full,
            LsSettings::default(),
        )
        .unwrap();
        assert!((est.cal.params() - truth.params()).amax() < 1e-12);
        assert!(est.noise_var.amax() < 1e-20);
    }

    #[test]
    fn three_poses_are_rank_deficient() {
        let truth = TriadCalibration::identity();
        let refs: Vec<_> = SignedAxis::ALL
            .iter()
            .step_by(2)
            .map(|a| a.unit())
            .collect();
        let err = fit(
            &obs_from(&truth, &refs),
            ModelScope::Full,
            LsSettings::default(),
        )
        .unwrap_err();
        assert!(
            matches!(err, LsError::RankDeficient { rank: 3, .. }),
            "{err:?}"
        );
    }

    #[test]
    fn covariance_matches_hand_derivation() {
        // Two poses on one axis: r = k u + c with u = ±1 and n samples each, noise variance s²
        // put in the scatter. By hand: var(k) = s²/(2n), var(c) = s²/(2n) for this design
        // (the other columns are fixed by the other poses, orthogonal here).
        let mut obs = Vec::new();
        let n = 100usize;
        let s2 = 0.04;
        for a in SignedAxis::ALL {
            let mut scatter = Matrix3::zeros();
            for k in 0..3 {
                scatter[(k, k)] = s2 * (n - 1) as f64;
            }
            obs.push(Observation {
                stats: SegmentStats {
                    n,
                    mean: a.unit(),
                    scatter,
                },
                reference: a.unit(),
            });
        }
        let est = fit(
            &obs,
            ModelScope::Full,
            LsSettings {
                regressor: Regressor::Samples,
                ..Default::default()
            },
        )
        .unwrap();
        // G = diag(2n, 2n, 2n, 6n) in the [u;1] basis, G_uu includes the scatter 3·s²(n−1).
        let g_kk = 2.0 * n as f64 + 6.0 * s2 * (n - 1) as f64;
        let t00 = 2.0 * n as f64 / g_kk;
        assert!((est.cal.corrected_from_raw[(0, 0)] - t00).abs() < 1e-12);
        let rss_x = 2.0 * n as f64 * (1.0 - t00).powi(2) + 6.0 * s2 * (n - 1) as f64 * t00 * t00;
        let var = rss_x / (6 * n - 4) as f64;
        assert!((est.std[0] - (var / g_kk).sqrt()).abs() < 1e-12);
        assert!((est.std[9] - (var / (6 * n) as f64).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn segment_means_are_unbiased_and_sigma_is_hand_derived() {
        // Same six poses, noise s² in every reading. Regressing on means: T = I exactly,
        // σ² = s², var(k) = s²/(2n), var(c) = s²/(6n), and no misfit.
        let n = 100usize;
        let s2 = 0.04;
        let obs: Vec<Observation> = SignedAxis::ALL
            .iter()
            .map(|a| Observation {
                stats: SegmentStats {
                    n,
                    mean: a.unit(),
                    scatter: Matrix3::identity() * s2 * (n - 1) as f64,
                },
                reference: a.unit(),
            })
            .collect();
        let est = fit(&obs, ModelScope::Full, LsSettings::default()).unwrap();
        assert!((est.cal.params() - TriadCalibration::identity().params()).amax() < 1e-14);
        assert!((est.noise_var[0] - s2).abs() < 1e-14);
        assert!((est.std[0] - (s2 / (2 * n) as f64).sqrt()).abs() < 1e-14);
        assert!((est.std[9] - (s2 / (6 * n) as f64).sqrt()).abs() < 1e-14);
        assert!(est.misfit.amax() < 1e-20);
    }

    #[test]
    fn chi2_quantile_is_close_to_tables() {
        // Tabulated 99th percentiles: dof 2 → 9.210, 10 → 23.209, 30 → 50.892.
        for (dof, q) in [(2, 9.210), (10, 23.209), (30, 50.892)] {
            assert!(
                (chi2_q99(dof) - q).abs() / q < 0.01,
                "dof {dof}: {}",
                chi2_q99(dof)
            );
        }
    }
}
