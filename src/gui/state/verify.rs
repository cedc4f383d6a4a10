//! A calibration under verification: the file and its tolerances, and where the result goes.
//! The page is [`crate::gui::pages::verify`].

use crate::calib::core::correction::Correction;
use crate::calib::plan::Plan;
use crate::calib::verify::{Tolerances, Verification};
use crate::gui::state::errors::{SaveError, VerifyLoadError};
use crate::io::formats::load;
use crate::io::report::verification::{self, Binding};
use std::path::{Path, PathBuf};

/// A calibration under test and, once the capture is complete, its checks.
pub struct VerifyState {
    /// The calibration's correction, applied to the new capture.
    pub correction: Correction,
    /// The file and its format, in words.
    pub source: String,
    /// The calibration file.
    pub path: PathBuf,
    /// Its SHA-256 and serial, as loaded: the verification file names them.
    pub binding: Binding,
    /// The limits each check is judged by.
    pub tolerances: Tolerances,
    /// The checks, once the capture is complete.
    pub result: Option<Verification>,
    /// Where the result was saved, or why it could not be.
    pub saved: Option<Result<PathBuf, SaveError>>,
    /// The plan the unit was calibrated on, to go back to for the next unit.
    pub calibration_plan: Option<Plan>,
    /// The capture is of the unit's own output, which applies the calibration written into
    /// it: nothing more is applied, and the result is saved apart (`NAME.on-unit.verify.json`).
    pub on_unit: bool,
    /// The memscal file itself (an imucal file has none): its magnetometer block, when it has
    /// one, is checked on the capture's field as `memscal verify` checks it.
    pub file: Option<Box<crate::io::calfile::CalibrationFile>>,
}

impl VerifyState {
    /// A calibration file (memscal or imucal) and a tolerance file (empty: the defaults).
    pub fn load(path: &str, tolerance_path: &str) -> Result<VerifyState, VerifyLoadError> {
        let (loaded, binding) = verification::load_calibration(Path::new(path)).map_err(|e| {
            VerifyLoadError::Calibration {
                path: PathBuf::from(path),
                reason: e.to_string(),
            }
        })?;
        let t = tolerance_path.trim();
        let tolerances = load::tolerances((!t.is_empty()).then(|| Path::new(t))).map_err(|e| {
            VerifyLoadError::Tolerances {
                path: PathBuf::from(t),
                reason: e.to_string(),
            }
        })?;
        Ok(VerifyState {
            correction: loaded.correction,
            source: format!("{path} ({})", loaded.format),
            path: PathBuf::from(path),
            binding,
            tolerances,
            result: None,
            saved: None,
            calibration_plan: None,
            on_unit: false,
            file: loaded.memscal.map(Box::new),
        })
    }
}

impl VerifyState {
    /// Where this verification is saved: [`result_path`], or [`on_unit_path`] for the unit's
    /// own output.
    pub fn saved_to(&self) -> PathBuf {
        match self.on_unit {
            true => on_unit_path(&self.path),
            false => result_path(&self.path),
        }
    }
}

/// Where a verification of the unit's own output after `cal` was written into it is saved:
/// beside it, `NAME.on-unit.verify.json` (the certificate reads `NAME.verify.json`, the check of
/// the file itself).
pub fn on_unit_path(cal: &Path) -> PathBuf {
    let stem = cal
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "calibration".into());
    cal.with_file_name(format!("{stem}.on-unit.verify.json"))
}

/// Where a verification of `cal` is saved: beside it, `NAME.verify.json`.
pub fn result_path(cal: &Path) -> PathBuf {
    let stem = cal
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "calibration".into());
    cal.with_file_name(format!("{stem}.verify.json"))
}
