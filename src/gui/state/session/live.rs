//! What a unit shows now, for the live pages and the unit cards: its gravity over the last
//! samples and how still it lies against the detector's own limits.

use super::{Session, Stillness};
use crate::calib::core::axis::SignedAxis;
use crate::calib::core::samples::Sample;

impl Session {
    /// Mean specific force of the last `n` samples (at most), or `None` with too few.
    pub fn recent_mean(&self, n: usize) -> Option<nalgebra::Vector3<f64>> {
        let tail = self.samples.tail(n);
        let n = tail.len();
        (n >= 10).then(|| tail.iter().map(|s| s.accel).sum::<nalgebra::Vector3<f64>>() / n as f64)
    }

    /// Motion over the detector's window against the detector's own limits. On a rate step
    /// the gyroscope is judged about its steady rate (its variance, not its mean), and the
    /// rate is given.
    pub fn stillness(&self) -> Option<Stillness> {
        let (thr_a, thr_g) = self.tracker.thresholds?;
        // Limits at the detector's tiny floors mean it has seen no noise yet: nothing to judge.
        if thr_a <= 2e-12 || thr_g <= 2e-14 {
            return None;
        }
        let n = ((self.plan.detection.window_s * self.rate_hz()) as usize).max(8);
        let tail = self.samples.tail(n);
        if tail.len() < 8.min(n) || tail.is_empty() {
            return None;
        }
        let (a, mean_a) = variance(tail, |s| s.accel);
        let (g, mean_g) = variance(tail, |s| s.gyro);
        let (ra, rg) = (a / thr_a, g / thr_g);
        let ratio = ra.max(rg);
        let ratio = if ratio.is_finite() {
            ratio.min(Stillness::MAX)
        } else {
            Stillness::MAX
        };
        let turning = SignedAxis::nearest(&mean_a)
            .map(|(up, _)| mean_g.dot(&up.unit()).to_degrees())
            .filter(|w| w.abs() > 0.4 * self.slowest_rate());
        Some(Stillness {
            ratio,
            accelerometer: ra >= rg,
            turning_dps: turning,
        })
    }
}

/// Variance summed over the axes and the mean of one triad over `tail`.
fn variance(
    tail: &[Sample],
    f: impl Fn(&Sample) -> nalgebra::Vector3<f64>,
) -> (f64, nalgebra::Vector3<f64>) {
    let n = tail.len().max(1) as f64;
    let mean = tail.iter().map(&f).sum::<nalgebra::Vector3<f64>>() / n;
    let var = tail
        .iter()
        .map(|s| (f(s) - mean).norm_squared())
        .sum::<f64>()
        / n;
    (var, mean)
}
