//! Any calibration file we read, as a [`Correction`]: memscal JSON (strict) or imucal JSON.

use crate::calib::core::correction::Correction;
use crate::calib::core::text::clip;
use crate::calib::verify::Tolerances;
use crate::io::calfile::CalibrationFile;
use crate::io::limits::{read_document, strip_bom, DocumentError};
use std::path::Path;

/// A loaded calibration and what was assumed in loading it.
pub struct Loaded {
    pub correction: Correction,
    /// "memscal" or "imucal".
    pub format: &'static str,
    /// The memscal file itself, when it is one.
    pub memscal: Option<CalibrationFile>,
    pub warnings: Vec<String>,
}

/// A calibration from its JSON text (a leading byte-order mark is dropped), checked.
pub fn from_text(text: &str) -> Result<Loaded, String> {
    let text = crate::io::limits::strip_bom(text);
    let v: serde_json::Value = serde_json::from_str(text)
        .map_err(|e| format!("not a calibration file: {}", clip(&e.to_string())))?;
    if v.get("format").is_some() {
        let file = CalibrationFile::from_json(text).map_err(|e| e.to_string())?;
        let correction = Correction::new(
            file.accelerometer.calibration(),
            file.gyroscope.calibration(),
        );
        let mut warnings = Vec::new();
        if !file.accelerometer.is_calibrated() {
            warnings.push(format!(
                "the accelerometer is not calibrated by this file (plan {} has no poses): its readings are passed through as read",
                crate::calib::core::text::quote_str(&file.plan.name)
            ));
        }
        return Ok(Loaded {
            correction,
            format: "memscal",
            memscal: Some(file),
            warnings,
        });
    }
    if v.get("cal_type").is_some() {
        let (correction, warnings) = super::imucal::read(text).map_err(|e| e.to_string())?;
        return Ok(Loaded {
            correction,
            format: "imucal",
            memscal: None,
            warnings,
        });
    }
    Err("not a calibration file: no 'format' key (memscal) and no 'cal_type' key (imucal)".into())
}

/// A calibration file, at most [`MAX_DOCUMENT_BYTES`](crate::io::limits::MAX_DOCUMENT_BYTES).
pub fn from_file(path: &Path) -> Result<Loaded, String> {
    let text =
        read_document(path, "calibration file").map_err(|e| format!("{}: {e}", path.display()))?;
    from_text(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Verification tolerances from a TOML file; `None` gives the defaults.
pub fn tolerances(path: Option<&Path>) -> Result<Tolerances, String> {
    let Some(p) = path else {
        return Ok(Tolerances::default());
    };
    let text = match read_document(p, "tolerance file") {
        Ok(t) => t,
        // An empty tolerance file sets nothing: the defaults.
        Err(DocumentError::Empty { .. }) => String::new(),
        Err(e) => return Err(format!("{}: {e}", p.display())),
    };
    Tolerances::from_toml(strip_bom(&text))
        .map_err(|e| format!("{}: {}", p.display(), clip(&e.to_string())))
}
