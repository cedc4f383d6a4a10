//! An accelerometer offset that drifts during a free session (a unit warming up).
//!
//! The nine-parameter fit takes one offset for the whole session. A unit that warms while it is
//! turned (a radio streaming, the sensor's own supply) reads a window held twice, minutes apart,
//! at two norms, and the misfit takes the difference as if it were non-linearity. Where the
//! windows are many, the offset's linear drift in time, `c(t) = c + d (t − t̄)` (`t̄` the windows'
//! sample-weighted mean time, so `c` stays the session's mean offset), is fitted beside the
//! other nine (Levenberg–Marquardt from the nine-parameter result, the same weights
//! `1/√(σ_w² + s²)` with `s²` again by the method of moments) and kept only when it explains the
//! scatter: the F statistic of the three added terms, `((χ²₉ − χ²₁₂)/3) / (χ²₁₂/(N − 12))` under
//! the drift fit's weights, above [`F_KEEP`].

use super::accel::{self, AccelFit, MeanReading, Params9};
use crate::calib::core::model::TriadCalibration;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::storage::Owned;
use nalgebra::{DVector, Dyn, OMatrix, SMatrix, SVector, Vector3, U12};

/// The F statistic above which the drift is kept: the 99.9th percentile of F(3, ν) is at most
/// 12.6 for every ν ≥ 10 (12.55 at 10, 7.05 at 30), so a session with no drift keeps it about
/// once in a thousand.
pub const F_KEEP: f64 = 12.6;

/// Windows beyond the twelve parameters the drift needs before it is tried.
pub const MIN_EXTRA: usize = 10;

/// The drift found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OffsetDrift {
    /// `d`: the corrected offset's change per second, m/s² per s.
    pub rate: Vector3<f64>,
    /// Its 1σ.
    pub rate_std: Vector3<f64>,
    /// `t̄`, the time the offset `c` holds at, s.
    pub t_mid_s: f64,
    /// The first and last window's mean time, s.
    pub span_s: (f64, f64),
    /// The F statistic of the three drift terms.
    pub f_stat: f64,
    /// RMS of the norm residuals of the nine-parameter fit (one offset for the session, `T`
    /// fitted with it), m/s².
    pub norm_rms_constant: f64,
    /// RMS of the norm residuals of what the file holds, applied to this session's windows as
    /// any reader of the file applies it: the drift fit's `T` and the mean offset `c`, one
    /// offset for every window, m/s². Above [`norm_rms_constant`](Self::norm_rms_constant): the
    /// session drifted and the file cannot say so; at use the unit is as warm as it is then.
    pub norm_rms_as_written: f64,
}

impl OffsetDrift {
    /// The offset change over the windows' span, m/s².
    pub fn change(&self) -> Vector3<f64> {
        self.rate * (self.span_s.1 - self.span_s.0)
    }

    /// The corrected offset at time `t_s`, given the session's mean `c`.
    pub fn offset_at(&self, c: &Vector3<f64>, t_s: f64) -> Vector3<f64> {
        c + self.rate * (t_s - self.t_mid_s)
    }
}

type Params12 = SVector<f64, 12>;

struct DriftProblem<'a> {
    means: &'a [MeanReading],
    dt: &'a [f64],
    weights: Vec<f64>,
    g: f64,
    p: Params12,
}

fn split(p: &Params12) -> (TriadCalibration, Vector3<f64>) {
    let nine = Params9::from_fn(|k, _| p[k]);
    (accel::unpack(&nine), Vector3::new(p[9], p[10], p[11]))
}

fn residuals_of(means: &[MeanReading], dt: &[f64], p: &Params12, g: f64) -> Vec<f64> {
    let (cal, d) = split(p);
    means
        .iter()
        .zip(dt)
        .map(|(m, t)| (cal.apply(&m.mean) + d * *t).norm() - g)
        .collect()
}

impl DriftProblem<'_> {
    fn jacobian_at(&self, p: &Params12) -> OMatrix<f64, Dyn, U12> {
        let (cal, d) = split(p);
        let cells = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];
        let mut j = OMatrix::<f64, Dyn, U12>::zeros(self.means.len());
        for (r, ((m, w), t)) in self
            .means
            .iter()
            .zip(&self.weights)
            .zip(self.dt)
            .enumerate()
        {
            let n = (cal.apply(&m.mean) + d * *t).normalize();
            for (k, &(i, c)) in cells.iter().enumerate() {
                j[(r, k)] = w * n[i] * m.mean[c];
            }
            for i in 0..3 {
                j[(r, 6 + i)] = w * n[i];
                j[(r, 9 + i)] = w * n[i] * t;
            }
        }
        j
    }
}

impl LeastSquaresProblem<f64, Dyn, U12> for DriftProblem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U12>;
    type ParameterStorage = Owned<f64, U12>;

    fn set_params(&mut self, x: &Params12) {
        self.p = *x;
    }

    fn params(&self) -> Params12 {
        self.p
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let r = residuals_of(self.means, self.dt, &self.p, self.g);
        Some(DVector::from_iterator(
            r.len(),
            r.iter().zip(&self.weights).map(|(r, w)| r * w),
        ))
    }

    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U12>> {
        Some(self.jacobian_at(&self.p))
    }
}

/// Each window's noise variance along gravity under `cal` (as the nine-parameter fit weighs it).
fn noise_vars(means: &[MeanReading], cal: &TriadCalibration, g: f64) -> Vec<f64> {
    means
        .iter()
        .map(|m| {
            let t = cal.corrected_from_raw;
            let n = cal.apply(&m.mean).normalize();
            (n.transpose() * t * m.cov * t.transpose() * n)[0].max(0.0) + (1e-9 * g).powi(2)
        })
        .collect()
}

fn chi2(r: &[f64], v: &[f64], s2: f64) -> f64 {
    r.iter().zip(v).map(|(r, v)| r * r / (v + s2)).sum()
}

/// Fit the drift beside the nine parameters of `base` on windows at `times` (each window's mean
/// sample time, with its sample count in `counts`); `Some` only when it is kept, with `base`
/// updated: `T`, `c` (at `t̄`), their 1σ and covariance, the misfit and each window's residual
/// under the drift.
pub fn fit(
    base: &AccelFit,
    means: &[MeanReading],
    times: &[f64],
    counts: &[usize],
    g: f64,
) -> Option<(AccelFit, OffsetDrift)> {
    let n = means.len();
    if n < 12 + MIN_EXTRA || times.len() != n || counts.len() != n {
        return None;
    }
    let total: f64 = counts.iter().map(|&c| c as f64).sum();
    let t_mid = times
        .iter()
        .zip(counts)
        .map(|(t, &c)| t * c as f64)
        .sum::<f64>()
        / total;
    let dt: Vec<f64> = times.iter().map(|t| t - t_mid).collect();
    let mut p = Params12::zeros();
    p.fixed_rows_mut::<9>(0).copy_from(&accel::pack(&base.cal));
    let dof = n - 12;
    let mut s2 = base.misfit_mps2.powi(2);
    let mut v = noise_vars(means, &base.cal, g);
    for _ in 0..20 {
        let problem = DriftProblem {
            means,
            dt: &dt,
            weights: v.iter().map(|v| 1.0 / (v + s2).sqrt()).collect(),
            g,
            p,
        };
        let (problem, report) = LevenbergMarquardt::new().minimize(problem);
        if !report.termination.was_successful() {
            return None;
        }
        p = problem.p;
        v = noise_vars(means, &split(&p).0, g);
        let next = accel::misfit_variance(&residuals_of(means, &dt, &p, g), &v, dof);
        let settled =
            (next - s2).abs() <= 1e-6 * (next + v.iter().copied().fold(f64::MAX, f64::min));
        s2 = next;
        if settled {
            break;
        }
    }
    let r12 = residuals_of(means, &dt, &p, g);
    let (chi12, chi9) = (chi2(&r12, &v, s2), chi2(&base.norm_errors, &v, s2));
    let f_stat = ((chi9 - chi12) / 3.0) / (chi12 / dof as f64).max(f64::MIN_POSITIVE);
    if f_stat.is_nan() || f_stat <= F_KEEP {
        return None;
    }
    let problem = DriftProblem {
        means,
        dt: &dt,
        weights: v.iter().map(|v| 1.0 / (v + s2).sqrt()).collect(),
        g,
        p,
    };
    let j = problem.jacobian_at(&p);
    let cov: SMatrix<f64, 12, 12> = (j.transpose() * &j).cholesky()?.inverse();
    let std = |k: usize| cov[(k, k)].max(0.0).sqrt();
    let (cal, rate) = split(&p);
    let rms = |r: &[f64]| (r.iter().map(|x| x * x).sum::<f64>() / r.len().max(1) as f64).sqrt();
    let drift = OffsetDrift {
        rate,
        rate_std: Vector3::new(std(9), std(10), std(11)),
        t_mid_s: t_mid,
        span_s: (times[0], times[n - 1]),
        f_stat,
        norm_rms_constant: rms(&base.norm_errors),
        norm_rms_as_written: rms(&means
            .iter()
            .map(|m| cal.apply(&m.mean).norm() - g)
            .collect::<Vec<_>>()),
    };
    let covariance = SMatrix::<f64, 9, 9>::from_fn(|a, b| cov[(a, b)]);
    let fit = AccelFit {
        cal,
        std: std::array::from_fn(std),
        covariance,
        misfit_mps2: s2.sqrt(),
        norm_errors: r12,
        ..base.clone()
    };
    Some((fit, drift))
}

/// The corrected accelerometer direction of each window under `cal` and, when found, the drift.
pub fn directions(
    cal: &TriadCalibration,
    drift: Option<&OffsetDrift>,
    means: &[Vector3<f64>],
    times: &[f64],
) -> Vec<Vector3<f64>> {
    means
        .iter()
        .zip(times)
        .map(|(m, t)| {
            let c = drift.map_or(cal.offset, |d| d.offset_at(&cal.offset, *t));
            (cal.corrected_from_raw * m + c).normalize()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::sim::Truth;
    use nalgebra::Matrix3;
    use rand::{Rng, SeedableRng};
    use rand_distr::StandardNormal;
    use rand_pcg::Pcg64Mcg;

    const G: f64 = 9.80665;

    /// `n` windows of 300 samples (σ per sample 0.01 m/s²) in random attitudes, one every 6 s,
    /// of a unit whose corrected offset moves by `rate` per second from its value at 0 s.
    fn session(
        truth: &Truth,
        n: usize,
        rate: Vector3<f64>,
        seed: u64,
    ) -> (Vec<MeanReading>, Vec<f64>) {
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let (sigma, samples) = (0.01, 300.0f64);
        let times: Vec<f64> = (0..n).map(|k| 6.0 * k as f64).collect();
        let means = times
            .iter()
            .map(|t| {
                let d = Vector3::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal)).normalize();
                let ideal = truth.accel.invert(&(d * G - rate * *t)).unwrap();
                let noise = Vector3::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal));
                MeanReading {
                    mean: ideal + noise * sigma / samples.sqrt(),
                    cov: Matrix3::identity() * sigma * sigma / samples,
                }
            })
            .collect();
        (means, times)
    }

    fn fit_session(means: &[MeanReading], times: &[f64]) -> Option<(AccelFit, OffsetDrift)> {
        let base = accel::fit(means, G).unwrap();
        fit(&base, means, times, &vec![300; means.len()], G)
    }

    /// A unit warming by 0.04 m/s² over four minutes: the drift is kept, its rate within 3σ
    /// of the truth, and the norm residual falls to the noise (0.01/√300 m/s² per window).
    #[test]
    fn a_drifting_offset_is_found_and_its_rate_is_the_truth() {
        for seed in 1..=5u64 {
            let truth = Truth::random(seed);
            let rate = Vector3::new(1.0e-4, -1.5e-4, 0.8e-4);
            let (means, times) = session(&truth, 40, rate, seed);
            let (fit, d) = fit_session(&means, &times).expect("the drift is kept");
            // The truth's drift in the fit's frame: the corrected offset turns with `T`'s frame,
            // so compare what the drift does to each window's norm instead, through the fit's
            // residuals, and the rate's size (frame-free).
            let z = (d.rate.norm() - rate.norm()).abs() / d.rate_std.norm();
            assert!(
                z < 3.0,
                "seed {seed}: |rate| {:.3e} vs {:.3e} ({z:.1}σ)",
                d.rate.norm(),
                rate.norm()
            );
            let rms = (fit.norm_errors.iter().map(|e| e * e).sum::<f64>() / 40.0).sqrt();
            assert!(
                rms < 2.0 * 0.01 / 300f64.sqrt(),
                "seed {seed}: rms {rms:.2e}"
            );
            assert!(d.norm_rms_constant > 5.0 * rms, "seed {seed}: {d:?}");
        }
    }

    /// Without a drift it is kept about once in a thousand sessions at most: over 200, at most
    /// two.
    #[test]
    fn no_drift_is_no_drift() {
        let kept = (1..=200u64)
            .filter(|&seed| {
                let (means, times) = session(&Truth::random(seed), 30, Vector3::zeros(), seed);
                fit_session(&means, &times).is_some()
            })
            .count();
        assert!(kept <= 2, "kept in {kept} of 200 sessions without a drift");
    }
}
