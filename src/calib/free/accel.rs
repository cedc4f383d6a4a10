//! The accelerometer's 9 parameters from still windows in any attitude (Tedaldi et al. 2014).
//!
//! `r = T u + c` with `T` upper triangular: the accelerometer's own frame (x along the raw x
//! axis's image `T e_x`, y in the plane of the raw x and y images). At rest `|r| = g` whatever
//! the attitude, so the fit minimises `Σ_w (|T ū_w + c| − g)² / (σ_w² + s²)` over the windows'
//! means `ū_w`: `σ_w` is the window's own noise (its scatter over √n, along the gravity
//! direction) and `s` the model's misfit, one variance component shared by every window
//! (non-linearity, a drifting offset, a hand not quite still), estimated with the fit by the
//! method of moments (Paule–Mandel: `s²` such that the weighted residuals' χ² is its degrees of
//! freedom, or 0 when the noise already explains them). Where the misfit dominates, the windows
//! weigh alike (a quiet window is no better a point on the ellipsoid than a noisy one); where the
//! noise dominates, they weigh by their noise. Levenberg–Marquardt (the `levenberg-marquardt`
//! crate, MINPACK's algorithm) is started from a linear ellipsoid fit. The 1σ figures are
//! `(JᵀJ)⁻¹` of the Jacobian weighted by `1/√(σ_w² + s²)`.

use super::still::StillWindow;
use crate::calib::core::model::TriadCalibration;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::storage::Owned;
use nalgebra::{DMatrix, DVector, Dyn, Matrix3, OMatrix, SMatrix, SVector, Vector3, U9};

/// The nine parameters, in order: the upper triangle of `T` row by row, then `c`.
pub const ACCEL_PARAM_NAMES: [&str; 9] = [
    "k_x", "m_xy", "m_xz", "k_y", "m_yz", "k_z", "c_x", "c_y", "c_z",
];
/// `(row, column)` of `T` of the first six parameters.
const CELLS: [(usize, usize); 6] = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];

/// The parameter vector.
pub type Params9 = SVector<f64, 9>;

/// The fewest windows the fit accepts: 9 parameters and a residual to check them.
pub const MIN_WINDOWS: usize = 12;

/// Why the accelerometer cannot be fitted.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AccelError {
    /// Too few still windows.
    #[error("only {found} still window(s) found, at least {needed} are needed: hold the unit still in more orientations")]
    TooFew {
        /// Still windows found.
        found: usize,
        /// The fewest the fit accepts, [`MIN_WINDOWS`].
        needed: usize,
    },
    /// The window means do not lie on an ellipsoid (all in a plane or along a line).
    #[error("the still orientations do not span all three axes (the linear ellipsoid fit has no solution): turn the unit onto more faces")]
    NoEllipsoid,
    /// A parameter is too poorly determined by the orientations held.
    #[error("the still orientations do not determine {param} (1σ {sigma:.2e}): hold the unit with that axis nearer up and down")]
    Undetermined {
        /// The worst-determined parameter's name ([`ACCEL_PARAM_NAMES`]), or `all parameters`
        /// when the fit's matrix is singular.
        param: &'static str,
        /// Its 1σ, over [`UNDETERMINED`]: dimensionless for a scale or a non-orthogonality, in
        /// g for an offset; infinite when the matrix is singular.
        sigma: f64,
    },
    /// Levenberg–Marquardt did not converge.
    #[error("the accelerometer fit did not converge ({0})")]
    NotConverged(String),
}

/// The accelerometer's result.
#[derive(Clone, Debug, PartialEq)]
pub struct AccelFit {
    /// `T` (upper triangular) and `c`.
    pub cal: TriadCalibration,
    /// 1σ of each parameter of [`ACCEL_PARAM_NAMES`].
    pub std: [f64; 9],
    /// Their covariance.
    pub covariance: SMatrix<f64, 9, 9>,
    /// χ² per degree of freedom of the windows' norm residuals against their noise alone.
    pub chi2_dof: f64,
    /// The misfit's 1σ `s` per window beside its noise, m/s² (0 when the noise explains the
    /// scatter).
    pub misfit_mps2: f64,
    /// How much the misfit widens the 1σ figures over the noise's alone (the largest ratio over
    /// the nine; 1 when the noise explains the scatter).
    pub widened: f64,
    /// `|T ū_w + c| − g` per window, m/s².
    pub norm_errors: Vec<f64>,
}

/// Pack `T` (upper triangle) and `c`.
pub fn pack(cal: &TriadCalibration) -> Params9 {
    let mut p = Params9::zeros();
    for (k, &(i, j)) in CELLS.iter().enumerate() {
        p[k] = cal.corrected_from_raw[(i, j)];
    }
    p.fixed_rows_mut::<3>(6).copy_from(&cal.offset);
    p
}

/// Unpack into a calibration whose `T` is upper triangular.
pub fn unpack(p: &Params9) -> TriadCalibration {
    let mut t = Matrix3::zeros();
    for (k, &(i, j)) in CELLS.iter().enumerate() {
        t[(i, j)] = p[k];
    }
    TriadCalibration {
        corrected_from_raw: t,
        offset: Vector3::new(p[6], p[7], p[8]),
    }
}

/// A window's mean and the covariance of that mean (white noise: the scatter over `n (n − 1)`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeanReading {
    /// Mean raw reading.
    pub mean: Vector3<f64>,
    /// Covariance of the mean.
    pub cov: Matrix3<f64>,
}

impl MeanReading {
    /// The accelerometer mean of a still window.
    pub fn of(w: &StillWindow) -> MeanReading {
        let n = w.accel.n.max(2) as f64;
        MeanReading {
            mean: w.accel.mean,
            cov: w.accel.scatter / (n * (n - 1.0)),
        }
    }
}

/// The linear ellipsoid fit: `(u − u₀)ᵀ A (u − u₀) = g²`, solved as the general quadric
/// `xᵀ M x + 2 vᵀ x = 1` in `x = u / g` by least squares; `T₀` is the upper Cholesky factor of
/// `A = T₀ᵀ T₀` and `c₀ = −T₀ u₀`.
pub fn ellipsoid_start(means: &[Vector3<f64>], g: f64) -> Option<TriadCalibration> {
    if means.len() < 9 {
        return None;
    }
    let a = DMatrix::from_fn(means.len(), 9, |r, c| {
        let x = means[r] / g;
        match c {
            0..=2 => x[c] * x[c],
            3 => 2.0 * x[0] * x[1],
            4 => 2.0 * x[0] * x[2],
            5 => 2.0 * x[1] * x[2],
            _ => 2.0 * x[c - 6],
        }
    });
    let theta = a
        .svd(true, true)
        .solve(&DVector::repeat(means.len(), 1.0), 1e-12)
        .ok()?;
    let m = Matrix3::new(
        theta[0], theta[3], theta[4], theta[3], theta[1], theta[5], theta[4], theta[5], theta[2],
    );
    let v = Vector3::new(theta[6], theta[7], theta[8]);
    let m_inv = m.try_inverse()?;
    let x0 = -(m_inv * v);
    let k = 1.0 + v.dot(&(m_inv * v));
    if !(k.is_finite() && k > 0.0) {
        return None;
    }
    let chol = (m / k).cholesky()?;
    let t = chol.l().transpose();
    let u0 = x0 * g;
    Some(TriadCalibration {
        corrected_from_raw: t,
        offset: -(t * u0),
    })
}

/// The weighted norm residuals as a least-squares problem for the LM crate.
struct NormProblem<'a> {
    means: &'a [MeanReading],
    weights: Vec<f64>,
    g: f64,
    p: Params9,
}

impl NormProblem<'_> {
    fn jacobian_at(&self, p: &Params9) -> OMatrix<f64, Dyn, U9> {
        let cal = unpack(p);
        let mut j = OMatrix::<f64, Dyn, U9>::zeros(self.means.len());
        for (r, (m, w)) in self.means.iter().zip(&self.weights).enumerate() {
            let n = cal.apply(&m.mean).normalize();
            for (k, &(i, c)) in CELLS.iter().enumerate() {
                j[(r, k)] = w * n[i] * m.mean[c];
            }
            for i in 0..3 {
                j[(r, 6 + i)] = w * n[i];
            }
        }
        j
    }
}

impl LeastSquaresProblem<f64, Dyn, U9> for NormProblem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U9>;
    type ParameterStorage = Owned<f64, U9>;

    fn set_params(&mut self, x: &Params9) {
        self.p = *x;
    }

    fn params(&self) -> Params9 {
        self.p
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let cal = unpack(&self.p);
        Some(DVector::from_iterator(
            self.means.len(),
            self.means
                .iter()
                .zip(&self.weights)
                .map(|(m, w)| w * (cal.apply(&m.mean).norm() - self.g)),
        ))
    }

    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U9>> {
        Some(self.jacobian_at(&self.p))
    }
}

/// The noise of each window's norm residual, `σ_w² = nᵀ T Σ_w Tᵀ n` (n the gravity direction),
/// with a floor of 10⁻⁹ g for noise-free data.
fn window_sigmas(means: &[MeanReading], cal: &TriadCalibration, g: f64) -> Vec<f64> {
    means
        .iter()
        .map(|m| {
            let t = cal.corrected_from_raw;
            let n = cal.apply(&m.mean).normalize();
            let var = (n.transpose() * t * m.cov * t.transpose() * n)[0];
            (var.max(0.0) + (1e-9 * g).powi(2)).sqrt()
        })
        .collect()
}

/// Covariance `(JᵀJ)⁻¹` of a weighted Jacobian, and each parameter's 1σ; `None` when singular.
pub fn covariance_of(j: &OMatrix<f64, Dyn, U9>) -> Option<(SMatrix<f64, 9, 9>, [f64; 9])> {
    let n: SMatrix<f64, 9, 9> = j.transpose() * j;
    let cov = n.cholesky()?.inverse();
    let std = std::array::from_fn(|k| cov[(k, k)].max(0.0).sqrt());
    Some((cov, std))
}

/// Rounds of the misfit's variance component: weights, fit, `s²` again. It settles in a few.
const MISFIT_ROUNDS: usize = 30;

/// The method-of-moments (Paule–Mandel) misfit variance: the `s² ≥ 0` at which
/// `Σ r_w² / (σ_w² + s²) = dof`; 0 when the noise alone explains the residuals. The sum falls
/// monotonically in `s²`, so bisection on a bracket finds it.
pub fn misfit_variance(residuals: &[f64], noise_var: &[f64], dof: usize) -> f64 {
    let dof = dof as f64;
    let chi2 = |s2: f64| -> f64 {
        residuals
            .iter()
            .zip(noise_var)
            .map(|(r, v)| r * r / (v + s2))
            .sum()
    };
    if dof <= 0.0 || chi2(0.0) <= dof {
        return 0.0;
    }
    // At s² = Σr²/dof every term is below r²/s², so the sum is below dof: a bracket.
    let (mut lo, mut hi) = (0.0, residuals.iter().map(|r| r * r).sum::<f64>() / dof);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if chi2(mid) > dof {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-12 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// One weighted Levenberg–Marquardt fit from `p`.
fn minimise(
    means: &[MeanReading],
    weights: Vec<f64>,
    g: f64,
    p: Params9,
) -> Result<NormProblem<'_>, AccelError> {
    let problem = NormProblem {
        means,
        weights,
        g,
        p,
    };
    let (problem, report) = LevenbergMarquardt::new().minimize(problem);
    if !report.termination.was_successful() {
        return Err(AccelError::NotConverged(format!(
            "{:?}",
            report.termination
        )));
    }
    Ok(problem)
}

/// Fit the nine parameters to still windows' means.
pub fn fit(means: &[MeanReading], g: f64) -> Result<AccelFit, AccelError> {
    if means.len() < MIN_WINDOWS {
        return Err(AccelError::TooFew {
            found: means.len(),
            needed: MIN_WINDOWS,
        });
    }
    let raw: Vec<Vector3<f64>> = means.iter().map(|m| m.mean).collect();
    let start = ellipsoid_start(&raw, g).ok_or(AccelError::NoEllipsoid)?;
    let dof = means.len() - 9;
    let mut p = pack(&start);
    let mut s2 = 0.0;
    let mut noise_var: Vec<f64> = Vec::new();
    for _ in 0..MISFIT_ROUNDS {
        noise_var = window_sigmas(means, &unpack(&p), g)
            .iter()
            .map(|s| s * s)
            .collect();
        let weights = noise_var.iter().map(|v| 1.0 / (v + s2).sqrt()).collect();
        p = minimise(means, weights, g, p)?.params();
        let cal = unpack(&p);
        let residuals: Vec<f64> = raw.iter().map(|u| cal.apply(u).norm() - g).collect();
        let next = misfit_variance(&residuals, &noise_var, dof);
        let settled =
            (next - s2).abs() <= 1e-6 * (next + noise_var.iter().copied().fold(f64::MAX, f64::min));
        s2 = next;
        if settled {
            break;
        }
    }
    let at = |extra: f64| NormProblem {
        means,
        weights: noise_var.iter().map(|v| 1.0 / (v + extra).sqrt()).collect(),
        g,
        p,
    };
    let undetermined = AccelError::Undetermined {
        param: "all parameters",
        sigma: f64::INFINITY,
    };
    let (covariance, std) =
        covariance_of(&at(s2).jacobian_at(&p)).ok_or_else(|| undetermined.clone())?;
    let (_, noise_std) = covariance_of(&at(0.0).jacobian_at(&p)).ok_or(undetermined)?;
    let cal = unpack(&p);
    let norm_errors: Vec<f64> = raw.iter().map(|u| cal.apply(u).norm() - g).collect();
    let chi2: f64 = norm_errors
        .iter()
        .zip(&noise_var)
        .map(|(r, v)| r * r / v)
        .sum();
    let widened = std
        .iter()
        .zip(&noise_std)
        .map(|(a, b)| a / b)
        .fold(1.0, f64::max);
    if let Some((param, sigma)) = worst(&std, g).filter(|&(_, s)| s > UNDETERMINED) {
        return Err(AccelError::Undetermined { param, sigma });
    }
    Ok(AccelFit {
        cal,
        std,
        covariance,
        chi2_dof: chi2 / dof.max(1) as f64,
        misfit_mps2: s2.sqrt(),
        widened,
        norm_errors,
    })
}

/// A parameter whose relative 1σ (offsets over g) is above this is not determined: a few per
/// cent on a scale factor is what a unit's own tolerance already is.
pub const UNDETERMINED: f64 = 0.02;

/// The worst-determined parameter and its relative 1σ (scales and misalignments as they are,
/// offsets over g).
pub fn worst(std: &[f64; 9], g: f64) -> Option<(&'static str, f64)> {
    (0..9)
        .map(|k| {
            (
                ACCEL_PARAM_NAMES[k],
                if k < 6 { std[k] } else { std[k] / g },
            )
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::sim::Truth;
    use rand::{Rng, SeedableRng};
    use rand_distr::StandardNormal;
    use rand_pcg::Pcg64Mcg;

    /// Window means of a unit `truth` held in `n` random directions, each with white noise
    /// of `sigma` per sample over `samples` samples.
    fn means(truth: &TriadCalibration, n: usize, sigma: f64, seed: u64) -> Vec<MeanReading> {
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let samples: f64 = 200.0;
        (0..n)
            .map(|_| {
                let d = Vector3::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal)).normalize();
                let ideal = truth.invert(&(d * 9.80665)).unwrap();
                let noise = Vector3::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal));
                MeanReading {
                    mean: ideal + noise * sigma / samples.sqrt(),
                    cov: Matrix3::identity() * sigma * sigma / samples,
                }
            })
            .collect()
    }

    /// The truth's frame-free figures: metric `TᵀT` and sensor-form bias `T⁻¹c`.
    fn frame_free(c: &TriadCalibration) -> (Matrix3<f64>, Vector3<f64>) {
        let t = c.corrected_from_raw;
        (t.transpose() * t, t.try_inverse().unwrap() * c.offset)
    }

    #[test]
    fn noise_free_windows_give_the_truth_exactly() {
        let truth = Truth::random(4).accel;
        let fit = fit(&means(&truth, 20, 0.0, 1), 9.80665).unwrap();
        let (m0, b0) = frame_free(&truth);
        let (m1, b1) = frame_free(&fit.cal);
        assert!((m1 - m0).norm() < 1e-9, "{m1} vs {m0}");
        assert!((b1 - b0).norm() < 1e-8, "{b1} vs {b0}");
        assert_eq!(fit.cal.corrected_from_raw[(1, 0)], 0.0);
        assert!(fit.cal.corrected_from_raw.determinant() > 0.0);
    }

    #[test]
    fn the_ellipsoid_start_is_close_and_lm_only_polishes() {
        let truth = Truth::random(9).accel;
        let m = means(&truth, 30, 0.01, 2);
        let raw: Vec<Vector3<f64>> = m.iter().map(|m| m.mean).collect();
        let start = ellipsoid_start(&raw, 9.80665).unwrap();
        let (m0, _) = frame_free(&truth);
        assert!((frame_free(&start).0 - m0).norm() < 1e-3);
    }

    /// The 1σ is a promise: over many units and noise draws, each parameter's error is within
    /// its 1σ about 68 % of the time and within 2σ about 95 %.
    #[test]
    fn one_sigma_covers_the_truth() {
        let (mut in1, mut in2, mut all) = (0usize, 0usize, 0usize);
        for seed in 0..300u64 {
            let truth = Truth::random(seed).accel;
            // The truth in the fit's frame: T's upper Cholesky-like factor, QR of T.
            let t = truth.corrected_from_raw;
            let qr = t.qr();
            let (q, r) = (qr.q(), qr.r());
            let signs = Matrix3::from_diagonal(&r.diagonal().map(f64::signum));
            let t_up = signs * r;
            let c_up = signs * q.transpose() * truth.offset;
            let want = pack(&TriadCalibration {
                corrected_from_raw: t_up,
                offset: c_up,
            });
            let fit = fit(&means(&truth, 24, 0.03, seed + 1000), 9.80665).unwrap();
            let got = pack(&fit.cal);
            for k in 0..9 {
                let z = (got[k] - want[k]).abs() / fit.std[k];
                in1 += usize::from(z <= 1.0);
                in2 += usize::from(z <= 2.0);
                all += 1;
            }
        }
        let (f1, f2) = (in1 as f64 / all as f64, in2 as f64 / all as f64);
        // A misfit read where there is none (the residuals' χ² above its dof by chance, about
        // half the units) makes white-noise figures a little conservative, never optimistic.
        assert!((0.65..=0.78).contains(&f1), "within 1σ: {f1:.3}");
        assert!((0.94..=0.985).contains(&f2), "within 2σ: {f2:.3}");
    }

    /// The truth's parameters in the fit's frame: `T = Q R`, the upper-triangular `R` (signs
    /// made positive) and `c` turned by `Qᵀ`.
    fn in_fit_frame(truth: &TriadCalibration) -> Params9 {
        let qr = truth.corrected_from_raw.qr();
        let signs = Matrix3::from_diagonal(&qr.r().diagonal().map(f64::signum));
        pack(&TriadCalibration {
            corrected_from_raw: signs * qr.r(),
            offset: signs * qr.q().transpose() * truth.offset,
        })
    }

    /// Windows of very different noise (0.01 to 0.3 mg per mean, a short shaky hold beside a
    /// long quiet one) whose norms are off besides by a misfit of `misfit` m/s² (1σ, along
    /// gravity: what a non-linearity or a drifting offset does to a random attitude).
    fn mixed_means(truth: &TriadCalibration, misfit: f64, seed: u64) -> Vec<MeanReading> {
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        (0..30)
            .map(|_| {
                let d = Vector3::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal)).normalize();
                let sigma = 1e-4 * 30f64.powf(rng.random_range(0.0..1.0));
                let off = misfit * rng.sample::<f64, _>(StandardNormal);
                let ideal = truth.invert(&(d * (9.80665 + off))).unwrap();
                let noise = Vector3::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal));
                MeanReading {
                    mean: ideal + noise * sigma,
                    cov: Matrix3::identity() * sigma * sigma,
                }
            })
            .collect()
    }

    #[test]
    fn the_misfit_variance_is_hand_derived() {
        // Equal noise v: Σ r² / (v + s²) = dof gives s² = Σ r²/dof − v.
        let r = [0.3, -0.2, 0.5, 0.1, -0.4];
        let v = vec![0.01; 5];
        let want = r.iter().map(|x| x * x).sum::<f64>() / 3.0 - 0.01;
        assert!((misfit_variance(&r, &v, 3) - want).abs() < 1e-12);
        // Residuals the noise explains: no misfit.
        assert_eq!(
            misfit_variance(&[0.01, -0.02, 0.0, 0.01], &[0.01; 4], 2),
            0.0
        );
    }

    /// Where the misfit dominates, the windows weigh alike: the result is the unweighted fit's
    /// (the same windows given equal noise); where there is none, it is the noise-weighted one.
    #[test]
    fn the_weights_follow_the_misfit() {
        let truth = Truth::random(5).accel;
        let equal = |m: &[MeanReading]| -> Vec<MeanReading> {
            m.iter()
                .map(|x| MeanReading {
                    cov: Matrix3::identity() * 1e-4,
                    ..*x
                })
                .collect()
        };
        let m = mixed_means(&truth, 0.05, 8);
        let (ours, flat) = (fit(&m, 9.80665).unwrap(), fit(&equal(&m), 9.80665).unwrap());
        let d = pack(&ours.cal) - pack(&flat.cal);
        let sigma = Params9::from_column_slice(&ours.std);
        assert!(d.component_div(&sigma).amax() < 0.05, "{d}");
        assert!(
            (ours.misfit_mps2 / 0.05 - 1.0).abs() < 0.5,
            "{}",
            ours.misfit_mps2
        );
        let m = mixed_means(&truth, 0.0, 9);
        let ours = fit(&m, 9.80665).unwrap();
        let flat = fit(&equal(&m), 9.80665).unwrap();
        let noise_weighted = pack(&ours.cal) - in_fit_frame(&truth);
        let unweighted = pack(&flat.cal) - in_fit_frame(&truth);
        assert!(ours.misfit_mps2 < 1e-3, "{}", ours.misfit_mps2);
        assert!(
            noise_weighted.norm() < 0.7 * unweighted.norm(),
            "{noise_weighted} vs {unweighted}"
        );
    }

    /// The 1σ is a promise with a misfit too: windows of 0.01–0.3 mg noise with a misfit from none
    /// to thirty times the quietest window's noise, over 300 units.
    #[test]
    fn one_sigma_covers_the_truth_with_a_misfit() {
        let (mut in1, mut in2, mut all, mut worst) = (0usize, 0usize, 0usize, 0.0f64);
        for seed in 0..300u64 {
            let truth = Truth::random(seed).accel;
            let misfit = [0.0, 3e-4, 1e-3, 3e-3][seed as usize % 4];
            let fit = fit(&mixed_means(&truth, misfit, seed + 5000), 9.80665).unwrap();
            let (got, want) = (pack(&fit.cal), in_fit_frame(&truth));
            for k in 0..9 {
                let z = (got[k] - want[k]).abs() / fit.std[k];
                in1 += usize::from(z <= 1.0);
                in2 += usize::from(z <= 2.0);
                worst = worst.max(z);
                all += 1;
            }
        }
        let (f1, f2) = (in1 as f64 / all as f64, in2 as f64 / all as f64);
        assert!((0.62..=0.76).contains(&f1), "within 1σ: {f1:.3}");
        assert!((0.93..=0.975).contains(&f2), "within 2σ: {f2:.3}");
        assert!(worst < 5.0, "worst {worst:.1}σ");
    }

    #[test]
    fn too_few_or_flat_orientations_are_refused() {
        let truth = Truth::random(2).accel;
        assert!(matches!(
            fit(&means(&truth, 8, 0.01, 3), 9.80665),
            Err(AccelError::TooFew { found: 8, .. })
        ));
        // Every direction in the x–y plane: z is not determined.
        let mut flat = means(&truth, 20, 0.0, 4);
        for m in &mut flat {
            let r = truth.apply(&m.mean);
            let d = Vector3::new(r.x, r.y, 0.0).normalize() * 9.80665;
            m.mean = truth.invert(&d).unwrap();
        }
        assert!(fit(&flat, 9.80665).is_err());
    }
}
