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

/// Digits that show the 1σ to two significant figures, at most six.
pub fn digits(sigma: f64) -> usize {
    if !(sigma.is_finite() && sigma > 0.0) {
        return 3;
    }
    (1.0 - sigma.abs().log10().floor()).clamp(0.0, 6.0) as usize
}

/// A figure to two significant digits: what a limit set as "0.02 m/s²" or "1°" supports once
/// in mg or mrad ("2.0", "17"), not "2.0394".
pub fn to_two(x: f64) -> String {
    let d = digits(x.abs());
    format!("{x:.d$}")
}

/// A measured figure beside its limit: two significant digits of its own, and at least the
/// limit's, so that a value well within it does not read "0.0".
pub fn against(value: f64, limit: f64, unit: &str) -> String {
    let d = digits(value.abs()).max(digits(limit.abs()));
    format!("{value:.d$} {unit}")
}

/// A signed measured figure beside its limit, as [`against`] counts its digits, and never
/// "-0.000" (a value a rounding below zero): "+0.000".
pub fn signed_against(value: f64, limit: f64) -> String {
    let d = digits(value.abs()).max(digits(limit.abs()));
    let t = format!("{value:+.d$}");
    match t.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => format!("+{rest}"),
        _ => t,
    }
}

/// A check's value and limit in screen units: mg for the accelerometer, °/s for the gyroscope.
pub fn display_units(c: &crate::calib::verify::Check) -> (f64, f64, &'static str) {
    let (value, unit) = c.unit.shown(c.value);
    (value, c.unit.shown(c.limit).0, unit)
}
