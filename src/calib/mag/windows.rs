//! The still windows of a free session as the magnetometer's alignment sees them: gravity's
//! direction in each, through the session's own accelerometer calibration.

use super::MagWindow;
use crate::calib::core::model::TriadCalibration;
use crate::calib::free::still::StillWindow;

/// Each window's calibrated gravity direction (up) and the variance of each of its components
/// (the corrected accelerometer's per-sample scatter over `n`, over `|a|²`, a third of it each).
pub fn from_still(windows: &[StillWindow], accel: &TriadCalibration) -> Vec<MagWindow> {
    let t = accel.corrected_from_raw;
    windows
        .iter()
        .map(|w| {
            let a = accel.apply(&w.accel.mean);
            let n = w.accel.n.max(2) as f64;
            let per_sample = (t * w.accel.scatter * t.transpose()).trace() / (n - 1.0);
            MagWindow {
                start: w.start,
                end: w.end,
                up: a.normalize(),
                up_var: per_sample / n / 3.0 / a.norm_squared(),
            }
        })
        .collect()
}
