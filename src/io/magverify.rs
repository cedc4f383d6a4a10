//! The magnetometer's checks of a verification capture, for `memscal verify` and the wizard's
//! Verify step alike: the corrected field's norm, and the still windows' dip for a file aligned
//! to the accelerometer.

use crate::calib::core::samples::Samples;
use crate::calib::mag;
use crate::calib::plan::Plan;
use crate::calib::verify::{Check, Tolerances};
use crate::io::calfile::CalibrationFile;

/// The checks of `samples` under `file`'s magnetometer block (none when the file has no block
/// or the capture no field), and the spans left out, as sentences. The dip's windows are found
/// as a free plan finds them, gravity through the file's accelerometer.
pub fn checks(
    samples: &Samples,
    file: &CalibrationFile,
    plan: &Plan,
    tol: &Tolerances,
) -> (Vec<Check>, Vec<String>) {
    let Some(block) = file.magnetometer.as_ref() else {
        return (Vec::new(), Vec::new());
    };
    let c = mag::verify::MagCorrection {
        soft_iron: block.soft_iron(),
        hard_iron: block.hard_iron(),
        field_ut: block.field_ut,
        inclination_deg: block.inclination_deg,
    };
    let aligned = block.frame == mag::MagFrame::Accelerometer;
    let rate = crate::calib::core::samples::rate_from_time(samples);
    let windows = match (aligned, rate) {
        (true, Some(rate)) => {
            let free = plan.free.as_deref().cloned().unwrap_or_default();
            let ws =
                crate::calib::free::still::still_windows(samples, rate, &free, &plan.detection);
            mag::windows::from_still(&ws, &file.accelerometer.calibration())
        }
        _ => Vec::new(),
    };
    mag::verify::checks(samples, &c, &windows, tol)
}
