//! Numbers as the pages show them: in the technician's units, to the digits their 1σ supports.

use crate::calib::core::model::Triad;

/// One parameter in technician units: its value and 1σ, and the unit's name.
pub fn technician(triad: Triad, k: usize, value: f64, sigma: f64) -> (f64, f64, &'static str) {
    let g = crate::calib::plan::STANDARD_GRAVITY;
    match (k, triad) {
        (0..=2, _) => ((value - 1.0) * 1e6, sigma * 1e6, "ppm"),
        (3..=8, _) => (value * 1e3, sigma * 1e3, "mrad"),
        (_, Triad::Accelerometer) => (value / g * 1e3, sigma / g * 1e3, "mg"),
        (_, Triad::Gyroscope) => (value.to_degrees(), sigma.to_degrees(), "°/s"),
    }
}

// One rounding for the card and the certificate: the certificate's (`io::report`).
pub use crate::io::report::figures::{against, digits, signed_against, to_two};

/// Decimals for a figure whose 95 % interval is `lo..hi`: the last digit shown is the first
/// digit of the interval's half-width (108.0 [107.0, 109.0], not 108.00 [107.05, 108.98]; 107
/// [64, 150]). The one rounding of a noise figure, live or final.
pub fn interval_digits(lo: f64, hi: f64) -> usize {
    let half = (hi - lo).abs() / 2.0;
    if !(half.is_finite() && half > 0.0) {
        return 1;
    }
    (-half.log10().floor()).clamp(0.0, 6.0) as usize
}

/// A figure with its 95 % interval, both to [`interval_digits`]: "108.0 [107.0, 109.0]".
pub fn within(v: f64, lo: f64, hi: f64) -> String {
    let d = interval_digits(lo, hi);
    format!("{v:.d$} [{lo:.d$}, {hi:.d$}]")
}

/// A check's value and limit in screen units: mg for the accelerometer, °/s for the gyroscope.
pub fn display_units(c: &crate::calib::verify::Check) -> (f64, f64, &'static str) {
    let (value, unit) = c.unit.shown(c.value);
    (value, c.unit.shown(c.limit).0, unit)
}
