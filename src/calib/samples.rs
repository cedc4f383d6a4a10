//! Samples as the engine sees them: SI units, one timestamp, both triads.

use super::model::Triad;
use nalgebra::Vector3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Seconds since the start of the recording (device time when it has one).
    pub t_s: f64,
    /// Specific force, m/s².
    pub accel: Vector3<f64>,
    /// Angular rate, rad/s.
    pub gyro: Vector3<f64>,
    /// Temperature in °C, NaN when the device sends none.
    pub temp_c: f64,
}

impl Sample {
    pub fn reading(&self, triad: Triad) -> Vector3<f64> {
        match triad {
            Triad::Accelerometer => self.accel,
            Triad::Gyroscope => self.gyro,
        }
    }
}

/// Duration of `samples[start..end]`, from the time column: the span of the timestamps plus one
/// sample period, so that `n` samples at rate `f` last `n / f`.
pub fn duration_s(samples: &[Sample], start: usize, end: usize, rate_hz: f64) -> f64 {
    if end <= start {
        return 0.0;
    }
    let span = samples[end - 1].t_s - samples[start].t_s;
    span + 1.0 / rate_hz
}

/// Sample rate from the time column: the median interval, robust to gaps and jitter.
/// `None` for fewer than two samples or a column that does not increase.
pub fn rate_from_time(samples: &[Sample]) -> Option<f64> {
    if samples.len() < 2 {
        return None;
    }
    // A strided subset keeps this cheap on millions of samples.
    let stride = (samples.len() / 20_000).max(1);
    let mut dts: Vec<f64> = samples
        .windows(2)
        .step_by(stride)
        .map(|w| w[1].t_s - w[0].t_s)
        .filter(|dt| dt.is_finite())
        .collect();
    if dts.is_empty() {
        return None;
    }
    dts.sort_by(f64::total_cmp);
    let median = dts[dts.len() / 2];
    (median > 0.0).then(|| 1.0 / median)
}
