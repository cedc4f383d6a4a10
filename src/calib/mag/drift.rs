//! A hard iron that drifts during the session (the chip warming in the hand, its own supply).
//!
//! One hard iron for the whole session leaves a drifting one's error in `b`: the drift weighted
//! by when each axis was seen, shared by the whole session, which neither the blocks in time nor
//! a count of independent samples hold. The ellipsoid's fit therefore always carries the hard
//! iron's linear drift in time, `b(t) = b + d (t − t̄)` (`t̄` the used samples' mean time, so `b`
//! stays the session's mean hard iron, the one the file holds), fitted jointly with the rest
//! (Levenberg–Marquardt from the fit without it, then the adjusted least squares, the same
//! weights and windows; the norm residuals' correlation `τ` read from the drift model's own
//! residuals), and `b`'s 1σ is the joint fit's: it holds the drift's uncertainty. Modelled
//! always rather than kept on a test: a drift kept only when significant leaves the drifts just
//! short of the test in `b` unmodelled and uncounted, and the 1σ of a pre-tested estimate does
//! not cover there; modelled, it costs a drift-free session a little of `b`'s precision. The
//! drift is *said* (found) only when its three terms are significant: the F statistic
//! `dᵀ Σ_d⁻¹ d / 3` under the covariance the 1σ are reported with (the residuals' correlation
//! counted, the blocks' sandwich where larger) above [`F_KEEP`].
//!
//! A warming chip's drift is not a line (`b + D (1 − e^(−t/τ))`): over a session shorter than
//! `τ` the line takes most of it, and what it leaves (the curve's curvature) is a misfit that
//! moves slowly over the session, which the blocks in time count.

use super::lm::DriftTimes;
use nalgebra::{DMatrix, DVector, Vector3};

/// The F statistic above which the drift is found (said). Under the blocks' sandwich (16 blocks, 15
/// degrees of freedom) `dᵀ Σ_d⁻¹ d` is Hotelling's `T²`, `T²/3 ~ (15/13) F(3, 13)`, whose
/// 99.9th percentile is 11.8 (under the count of independent samples alone, `χ²₃/3`: 5.4), so a
/// session with no drift keeps it about once in a thousand at most.
pub const F_KEEP: f64 = 12.6;

/// The fewest seconds the used samples must span for the drift to be tried.
pub const MIN_SPAN_S: f64 = 30.0;

/// The hard iron's drift found in a session.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IronDrift {
    /// `d`: the hard iron's change per second, µT/s.
    pub rate: Vector3<f64>,
    /// Its 1σ.
    pub rate_std: Vector3<f64>,
    /// `t̄`, the time the reported hard iron holds at (the used samples' mean), s.
    pub t_mid_s: f64,
    /// The first and last used sample's time, s.
    pub span_s: (f64, f64),
    /// The F statistic of the three drift terms.
    pub f_stat: f64,
}

impl IronDrift {
    /// Whether the data show it: its F statistic above [`F_KEEP`].
    pub fn found(&self) -> bool {
        self.f_stat > F_KEEP
    }

    /// The hard iron's change over the session, µT.
    pub fn change(&self) -> Vector3<f64> {
        self.rate * (self.span_s.1 - self.span_s.0)
    }

    /// Its 1σ, µT.
    pub fn change_std(&self) -> Vector3<f64> {
        self.rate_std * (self.span_s.1 - self.span_s.0)
    }

    /// The hard iron at `t_s`, given the session's mean `b`.
    pub fn iron_at(&self, b: &Vector3<f64>, t_s: f64) -> Vector3<f64> {
        b + self.rate * (t_s - self.t_mid_s)
    }

    /// Said to the operator.
    pub fn said(&self) -> String {
        let (c, s) = (self.change(), self.change_std());
        format!(
            "magnetometer: the hard iron drifted by ({:+.3} {:+.3} {:+.3}) µT ±({:.3} {:.3} {:.3}) over the session's {:.0} s (F = {:.1}, over the {F_KEEP} it is said at): the chip warming, or iron near it that moved; b is the session's mean (at {:.1} s), and off it by up to half the drift at the session's ends. For a hard iron that holds, let the unit warm up before calibrating",
            c.x,
            c.y,
            c.z,
            s.x,
            s.y,
            s.z,
            self.span_s.1 - self.span_s.0,
            self.f_stat,
            self.t_mid_s
        )
    }
}

/// Each row's time from the session's mean, s, and where that mean and the span are.
#[derive(Clone, Debug, PartialEq)]
pub struct Times {
    /// Each used sample's.
    pub points: Vec<f64>,
    /// Each still window's (its mid time).
    pub dips: Vec<f64>,
    /// `t̄`, s.
    pub t_mid_s: f64,
    /// The first and last used sample's time, s.
    pub span_s: (f64, f64),
}

impl Times {
    /// The times of the used samples `t_s` and of the windows `dip_t_s` (absolute, s) about the
    /// samples' mean; `None` when they span less than [`MIN_SPAN_S`].
    pub fn of(t_s: &[f64], dip_t_s: &[f64]) -> Option<Times> {
        let n = t_s.len();
        let (lo, hi) = t_s
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| {
                (a.min(t), b.max(t))
            });
        if n == 0 || (hi - lo).is_nan() || hi - lo < MIN_SPAN_S {
            return None;
        }
        let t_mid = t_s.iter().sum::<f64>() / n as f64;
        Some(Times {
            points: t_s.iter().map(|t| t - t_mid).collect(),
            dips: dip_t_s.iter().map(|t| t - t_mid).collect(),
            t_mid_s: t_mid,
            span_s: (lo, hi),
        })
    }

    /// As the problem sees them.
    pub fn view(&self) -> DriftTimes<'_> {
        DriftTimes {
            points: &self.points,
            dips: &self.dips,
        }
    }
}

/// The F statistic of the drift, the last three of the parameters `p` under their covariance
/// `cov`: `dᵀ Σ_d⁻¹ d / 3`. NaN when `Σ_d` is singular.
pub fn f_stat(p: &DVector<f64>, cov: &DMatrix<f64>) -> f64 {
    let n = p.len();
    if n < 3 || cov.nrows() != n {
        return f64::NAN;
    }
    let d = p.rows(n - 3, 3).into_owned();
    let s = cov.view((n - 3, n - 3), (3, 3)).into_owned();
    match s.cholesky() {
        Some(c) => d.dot(&c.solve(&d)) / 3.0,
        None => f64::NAN,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The statistic of a drift of known size under a diagonal covariance is its squared
    /// z-scores' mean.
    #[test]
    fn the_f_statistic_is_the_drifts_squared_z_mean() {
        let p = DVector::from_vec(vec![7.0, 0.3, -0.2, 0.1]);
        let cov = DMatrix::from_diagonal(&DVector::from_vec(vec![1.0, 0.01, 0.04, 0.01]));
        let want = (9.0 + 1.0 + 1.0) / 3.0;
        assert!((f_stat(&p, &cov) - want).abs() < 1e-12);
        assert!(Times::of(&[0.0, 10.0], &[]).is_none());
        let t = Times::of(&[0.0, 20.0, 40.0], &[5.0]).unwrap();
        assert_eq!((t.t_mid_s, t.points[0], t.dips[0]), (20.0, -20.0, -15.0));
    }
}
