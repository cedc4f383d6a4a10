//! What the thermal fit's segment means are worth beyond their white noise, so that
//! each coefficient's 1σ is honest on a chamber session:
//!
//! - **bias drift** (random walk, instability): the means of segments far apart in time differ
//!   by more than their white noise says, and the drift follows the plateaus in time as the
//!   temperature does. From the noise record's Allan curves ([`DriftModel`], as
//!   `calib::uncertainty` uses it for the ordinary fit) every pair of means gets the variance
//!   of its difference; the estimate's covariance takes it through the sandwich `L Σ Lᵀ`. The
//!   constant offset term is judged against the bias averaged over the samples its row used
//!   (what any calibration made then can know), the other coefficients' weights sum to zero.
//! - **tilt of a rate-table mounting**: the table spins about a slightly tilted axis, so every
//!   rate step on that mounting reads `ω θ` across it where the reference says 0 — one error per
//!   mounting (and plateau), proportional to the rate. Its variance is read from the residuals
//!   by moments, pooled over the rows.
//!
//! The white part, the cross-axis tilt of each accelerometer pose and the ramp windows' excess
//! stay in the weights (`thermal::fit_triad`); everything here only widens the covariance.

use crate::calib::estimate::uncertainty::DriftModel;
use nalgebra::{DMatrix, DVector};

/// The drift model with its zero terms dropped (the non-negative fit leaves most at zero; a
/// variogram over a few hundred windows costs per term).
pub fn sparse(model: &DriftModel) -> DriftModel {
    DriftModel {
        white: model.white,
        markov: std::array::from_fn(|j| {
            model.markov[j]
                .iter()
                .copied()
                .filter(|(_, v)| *v > 0.0)
                .collect()
        }),
    }
}

/// One row's linear estimator and what its observations' errors are made of.
pub struct RowErrors {
    /// Regressors of every observation the row used (the ramp windows' with their `T` terms).
    pub h: DMatrix<f64>,
    /// `x̂ = L r`.
    pub l: DMatrix<f64>,
    /// Each observation's white variance (noise, and the excess in the weights).
    pub white: DVector<f64>,
    /// The drift's variogram between the observations (`None`: no noise model).
    pub drift: Option<DMatrix<f64>>,
    /// Per mounting, the loading of its tilt on each observation (the rate, rad/s); one column
    /// per group.
    pub tilt: DMatrix<f64>,
    /// Each observation's share of the row's samples.
    pub share: DVector<f64>,
    /// Index of the constant offset term in the row's coefficients.
    pub c0: usize,
}

impl RowErrors {
    /// `I − H L`: the residuals `e = R ε`.
    pub fn residual_maker(&self) -> DMatrix<f64> {
        let n = self.h.nrows();
        DMatrix::identity(n, n) - &self.h * &self.l
    }

    /// The errors' covariance, up to a common term the residuals cannot see: white, then
    /// `−½ D` for the drift (`R 1 = 0`, so `R (−½ D) Rᵀ = R C Rᵀ`), then `v Z Zᵀ`.
    pub fn sigma(&self, tilt_var: f64) -> DMatrix<f64> {
        let mut s = DMatrix::from_diagonal(&self.white);
        if let Some(d) = &self.drift {
            s -= d * 0.5;
        }
        if tilt_var > 0.0 && self.tilt.ncols() > 0 {
            s += &self.tilt * self.tilt.transpose() * tilt_var;
        }
        s
    }

    /// The coefficients' covariance: `L Σ Lᵀ`, the drift's part taken with the constant
    /// term's weights less each observation's share of the samples.
    pub fn covariance(&self, tilt_var: f64) -> DMatrix<f64> {
        let l = &self.l;
        let lw = DMatrix::from_fn(l.nrows(), l.ncols(), |a, b| l[(a, b)] * self.white[b]);
        let mut cov = &lw * l.transpose();
        if tilt_var > 0.0 && self.tilt.ncols() > 0 {
            let lz = l * &self.tilt;
            cov += &lz * lz.transpose() * tilt_var;
        }
        if let Some(d) = &self.drift {
            let mut a = l.clone();
            for b in 0..a.ncols() {
                a[(self.c0, b)] -= self.share[b];
            }
            cov -= &a * d * a.transpose() * 0.5;
        }
        cov
    }

    /// `χ² = eᵀ W e` of the residuals `e` and its expectation under the error model.
    pub fn chi2(&self, e: &DVector<f64>, w: &DVector<f64>, tilt_var: f64) -> (f64, f64) {
        let chi2 = e.iter().zip(w.iter()).map(|(e, w)| w * e * e).sum();
        let r = self.residual_maker();
        let rs = &r * self.sigma(tilt_var);
        let expected = (0..r.nrows())
            .map(|k| w[k] * rs.row(k).dot(&r.row(k)))
            .sum();
        (chi2, expected)
    }
}

/// The moment equation of a variance component `v Z Zᵀ` beyond `Σ₀`: `|Zᵀe|²` has expectation
/// `tr(Zᵀ R Σ₀ Rᵀ Z) + v |Zᵀ R Z|²`. Returns `(|Zᵀe|² − tr(…), |Zᵀ R Z|²)`, to be summed over the
/// rows that share `v` and divided.
pub fn moment(
    e: &DVector<f64>,
    r: &DMatrix<f64>,
    sigma0: &DMatrix<f64>,
    z: &DMatrix<f64>,
) -> (f64, f64) {
    if z.ncols() == 0 {
        return (0.0, 0.0);
    }
    let q = (z.transpose() * e).norm_squared();
    let y = r.transpose() * z;
    let e0 = (y.transpose() * sigma0 * &y).trace();
    let e1 = (y.transpose() * z).norm_squared();
    (q - e0, e1)
}

/// A variance from summed moment equations (≥ 0).
pub fn pooled(parts: &[(f64, f64)]) -> f64 {
    let (num, den) = parts
        .iter()
        .fold((0.0, 0.0), |(n, d), (a, b)| (n + a, d + b));
    if den > 0.0 {
        (num / den).max(0.0)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_distr::StandardNormal;

    /// The mean of N draws, white σ² plus one shared group offset v: the moment estimate of v
    /// from the residuals about the mean is unbiased (averaged over many trials), and the
    /// covariance of the mean is σ²/N + v (by hand).
    #[test]
    fn a_group_variance_is_recovered_by_moments() {
        let (n, s2, v) = (40, 0.5, 2.0);
        // Half the observations share one offset, half another: two groups.
        let z = DMatrix::from_fn(n, 2, |a, g| f64::from(u8::from(a % 2 == g)));
        let h = DMatrix::from_element(n, 1, 1.0);
        let l = DMatrix::from_element(1, n, 1.0 / n as f64);
        let row = RowErrors {
            h,
            l,
            white: DVector::from_element(n, s2),
            drift: None,
            tilt: z.clone(),
            share: DVector::from_element(n, 1.0 / n as f64),
            c0: 0,
        };
        let want = s2 / n as f64 + v / 2.0;
        assert!((row.covariance(v)[(0, 0)] - want).abs() < 1e-12);
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(9);
        let r = row.residual_maker();
        let sigma0 = row.sigma(0.0);
        let parts: Vec<(f64, f64)> = (0..4000)
            .map(|_| {
                let g: [f64; 2] =
                    std::array::from_fn(|_| v.sqrt() * rng.sample::<f64, _>(StandardNormal));
                let eps = DVector::from_fn(n, |a, _| {
                    g[a % 2] + s2.sqrt() * rng.sample::<f64, _>(StandardNormal)
                });
                moment(&(&r * eps), &r, &sigma0, &z)
            })
            .collect();
        let got = pooled(&parts);
        assert!((got / v - 1.0).abs() < 0.05, "{got}");
    }
}
