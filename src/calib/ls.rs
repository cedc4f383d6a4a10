//! Batch least squares (method.md §4.1), solved row by row.
//!
//! Row `i` of `r = T u + c` reads `r_i = [T_i0 T_i1 T_i2 c_i] · [u; 1]`: every row has the same
//! regressor `h = [u; 1]`, so the three rows share one 4×4 normal matrix `G = Σ h hᵀ` and the
//! 12-parameter problem is exactly three 4-parameter ones (§2). `G` and `Σ h rᵀ` follow from each
//! segment's count, mean and scatter, so the fit costs nothing per sample beyond those statistics.

use super::model::{offset_index, param_index, Params, TriadCalibration};
use super::segments::SegmentStats;
use nalgebra::{Matrix3, Matrix4, Matrix4x3, Vector3, Vector4};

/// One segment's statistics with its reference value.
#[derive(Clone, Copy, Debug)]
pub struct Observation {
    pub stats: SegmentStats,
    pub reference: Vector3<f64>,
}

/// How the noise level behind the covariance is estimated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum NoiseModel {
    /// One variance per corrected axis, `σ̂_i² = RSS_i / (n − 4)`: axes of one triad often differ.
    #[default]
    PerAxis,
    /// One variance for the triad, `σ̂² = RSS / (3n − 12)`, as method.md §4.1 writes it.
    Pooled,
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
    pub cal: TriadCalibration,
    /// 1σ of each parameter; zero for a parameter that was held fixed.
    pub std: Params,
    pub scope: ModelScope,
    /// Residual variance per corrected axis.
    pub noise_var: Vector3<f64>,
    /// Samples used.
    pub n: usize,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LsError {
    #[error("no samples to fit")]
    NoData,
    #[error("the normal equations are singular (rank {rank} of 4): {detail}")]
    RankDeficient { rank: usize, detail: String },
}

/// Normal matrix and right-hand sides accumulated from segment statistics.
pub struct Normal {
    pub gram: Matrix4<f64>,
    pub cross: Matrix4x3<f64>,
    /// `Σ r rᵀ` diagonal, for the residual sum of squares.
    pub rr: Vector3<f64>,
    pub n: usize,
}

impl Normal {
    pub fn from_observations(obs: &[Observation]) -> Normal {
        let mut gram = Matrix4::zeros();
        let mut cross = Matrix4x3::zeros();
        let mut rr = Vector3::zeros();
        let mut n = 0;
        for o in obs {
            let w = o.stats.n as f64;
            let h = o.stats.mean.push(1.0);
            gram += h * h.transpose() * w;
            let mut uu = gram.fixed_view_mut::<3, 3>(0, 0);
            uu += o.stats.scatter;
            cross += h * o.reference.transpose() * w;
            rr += o.reference.component_mul(&o.reference) * w;
            n += o.stats.n;
        }
        Normal { gram, cross, rr, n }
    }
}

/// Residual sum of squares of row `i` with row parameters `x` (`[T_i·, c_i]`), from the
/// statistics: `Σ n (r_i − xᵀh̄)² + x_uᵀ S x_u` per segment.
fn row_rss(obs: &[Observation], i: usize, x: &Vector4<f64>) -> f64 {
    let xu = Vector3::new(x[0], x[1], x[2]);
    obs.iter()
        .map(|o| {
            let h = o.stats.mean.push(1.0);
            let e = o.reference[i] - x.dot(&h);
            o.stats.n as f64 * e * e + (xu.transpose() * o.stats.scatter * xu)[0]
        })
        .sum()
}

/// Fit all 12 parameters (or the offset alone) to the observations.
pub fn fit(obs: &[Observation], scope: ModelScope, noise: NoiseModel) -> Result<Estimate, LsError> {
    let normal = Normal::from_observations(obs);
    if normal.n == 0 {
        return Err(LsError::NoData);
    }
    match scope {
        ModelScope::Full => fit_full(obs, &normal, noise),
        ModelScope::OffsetOnly => Ok(fit_offset(obs, &normal, noise)),
    }
}

fn fit_full(obs: &[Observation], normal: &Normal, noise: NoiseModel) -> Result<Estimate, LsError> {
    if normal.n < 4 {
        return Err(LsError::RankDeficient {
            rank: normal.n,
            detail: format!("only {} samples", normal.n),
        });
    }
    let (solution, gram_inv) = solve_normal(&normal.gram, &normal.cross)?;
    let rows: Vec<Vector4<f64>> = (0..3).map(|i| solution.column(i).into_owned()).collect();
    let rss = Vector3::from_fn(|i, _| row_rss(obs, i, &rows[i]).max(0.0));
    let noise_var = noise_variance(&rss, normal.n, 4, noise);
    let mut t = Matrix3::zeros();
    let mut c = Vector3::zeros();
    let mut std = Params::zeros();
    for (i, x) in rows.iter().enumerate() {
        for j in 0..3 {
            t[(i, j)] = x[j];
            std[param_index(i, j)] = (noise_var[i] * gram_inv[(j, j)]).sqrt();
        }
        c[i] = x[3];
        std[offset_index(i)] = (noise_var[i] * gram_inv[(3, 3)]).sqrt();
    }
    Ok(Estimate {
        cal: TriadCalibration {
            corrected_from_raw: t,
            offset: c,
        },
        std,
        scope: ModelScope::Full,
        noise_var,
        n: normal.n,
    })
}

fn fit_offset(obs: &[Observation], normal: &Normal, noise: NoiseModel) -> Estimate {
    let n = normal.n as f64;
    // With T = I the offset is the mean of r − u.
    let c: Vector3<f64> = obs
        .iter()
        .map(|o| (o.reference - o.stats.mean) * o.stats.n as f64)
        .sum::<Vector3<f64>>()
        / n;
    let rss = Vector3::from_fn(|i, _| {
        obs.iter()
            .map(|o| {
                let e = o.reference[i] - o.stats.mean[i] - c[i];
                o.stats.n as f64 * e * e + o.stats.scatter[(i, i)]
            })
            .sum::<f64>()
    });
    let noise_var = noise_variance(&rss, normal.n, 1, noise);
    let mut std = Params::zeros();
    for i in 0..3 {
        std[offset_index(i)] = (noise_var[i] / n).sqrt();
    }
    Estimate {
        cal: TriadCalibration {
            corrected_from_raw: Matrix3::identity(),
            offset: c,
        },
        std,
        scope: ModelScope::OffsetOnly,
        noise_var,
        n: normal.n,
    }
}

fn noise_variance(rss: &Vector3<f64>, n: usize, per_row: usize, model: NoiseModel) -> Vector3<f64> {
    let dof = n.saturating_sub(per_row).max(1) as f64;
    match model {
        NoiseModel::PerAxis => rss / dof,
        NoiseModel::Pooled => Vector3::repeat(rss.sum() / (3.0 * dof)),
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
    use crate::calib::axis::SignedAxis;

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
            NoiseModel::PerAxis,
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
            NoiseModel::PerAxis,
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
        let est = fit(&obs, ModelScope::Full, NoiseModel::PerAxis).unwrap();
        // G = diag(2n, 2n, 2n, 6n) in the [u;1] basis, G_uu includes the scatter 3·s²(n−1).
        let g_kk = 2.0 * n as f64 + 6.0 * s2 * (n - 1) as f64;
        let t00 = 2.0 * n as f64 / g_kk;
        assert!((est.cal.corrected_from_raw[(0, 0)] - t00).abs() < 1e-12);
        let rss_x = 2.0 * n as f64 * (1.0 - t00).powi(2) + 6.0 * s2 * (n - 1) as f64 * t00 * t00;
        let var = rss_x / (6 * n - 4) as f64;
        assert!((est.std[0] - (var / g_kk).sqrt()).abs() < 1e-12);
        assert!((est.std[9] - (var / (6 * n) as f64).sqrt()).abs() < 1e-12);
    }
}
