//! Any calibration file we read, as a [`Correction`]: memscal JSON (strict) or imucal JSON.

use crate::calib::core::correction::Correction;
use crate::calib::core::text::clip;
use crate::calib::verify::Tolerances;
use crate::io::calfile::CalibrationFile;
use crate::io::limits::{read_document, strip_bom, DocumentError};
use std::path::{Path, PathBuf};

/// Why a calibration's text is none memscal reads.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// Not JSON at all (serde_json's words, clipped).
    #[error("not a calibration file: {}", clip(&.0.to_string()))]
    NotJson(#[source] serde_json::Error),
    /// A memscal file (it has a `format` key) that its reader refuses.
    #[error(transparent)]
    Memscal(#[from] crate::io::calfile::CalfileError),
    /// An imucal file (it has a `cal_type` key) that its reader refuses.
    #[error(transparent)]
    Imucal(#[from] super::imucal::ImucalError),
    /// JSON with neither key.
    #[error("not a calibration file: no 'format' key (memscal) and no 'cal_type' key (imucal)")]
    Unknown,
}

/// Why a calibration or tolerance file could not be used, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum LoadFileError {
    /// Its size could not be read, or its bytes.
    #[error("{}: {source}", .path.display())]
    Io {
        /// The file, as given.
        path: PathBuf,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// Larger than any calibration file (`limit`, [`MAX_DOCUMENT_BYTES`](crate::io::limits::MAX_DOCUMENT_BYTES)).
    #[error("{}: {size} bytes, more than a calibration file ({limit} at most)", .path.display())]
    TooLarge {
        /// The file, as given.
        path: PathBuf,
        /// Its size, bytes.
        size: u64,
        /// The largest accepted, bytes.
        limit: u64,
    },
    /// Not read as a document: missing, too large, empty, not UTF-8.
    #[error("{}: {source}", .path.display())]
    Document {
        /// The file, as given.
        path: PathBuf,
        /// Why.
        #[source]
        source: DocumentError,
    },
    /// Read, but not a calibration memscal reads.
    #[error("{}: {source}", .path.display())]
    Calibration {
        /// The file, as given.
        path: PathBuf,
        /// Why.
        #[source]
        source: LoadError,
    },
    /// Read, but not tolerances (the parser's words, clipped).
    #[error("{}: {}", .path.display(), clip(&.source.to_string()))]
    Tolerances {
        /// The file, as given.
        path: PathBuf,
        /// Why.
        #[source]
        source: crate::calib::verify::ToleranceError,
    },
}

/// A loaded calibration and what was assumed in loading it.
#[derive(Debug)]
pub struct Loaded {
    /// The correction applied to SI readings (imucal's converted from its units).
    pub correction: Correction,
    /// "memscal" or "imucal".
    pub format: &'static str,
    /// The memscal file itself, when it is one.
    pub memscal: Option<CalibrationFile>,
    /// What was assumed in loading it (an imucal unit taken as its output unit, an accelerometer
    /// passed through), for the operator.
    pub warnings: Vec<String>,
}

/// A calibration from its JSON text (a leading byte-order mark is dropped), checked.
pub fn from_text(text: &str) -> Result<Loaded, LoadError> {
    let text = crate::io::limits::strip_bom(text);
    let v: serde_json::Value = serde_json::from_str(text).map_err(LoadError::NotJson)?;
    if v.get("format").is_some() {
        let file = CalibrationFile::from_json(text)?;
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
        let (correction, warnings) = super::imucal::read(text)?;
        return Ok(Loaded {
            correction,
            format: "imucal",
            memscal: None,
            warnings,
        });
    }
    Err(LoadError::Unknown)
}

/// A calibration file, at most [`MAX_DOCUMENT_BYTES`](crate::io::limits::MAX_DOCUMENT_BYTES).
pub fn from_file(path: &Path) -> Result<Loaded, LoadFileError> {
    let text =
        read_document(path, "calibration file").map_err(|source| LoadFileError::Document {
            path: path.to_path_buf(),
            source,
        })?;
    from_text(&text).map_err(|source| LoadFileError::Calibration {
        path: path.to_path_buf(),
        source,
    })
}

/// Verification tolerances from a TOML file; `None` gives the defaults.
pub fn tolerances(path: Option<&Path>) -> Result<Tolerances, LoadFileError> {
    let Some(p) = path else {
        return Ok(Tolerances::default());
    };
    let text = match read_document(p, "tolerance file") {
        Ok(t) => t,
        // An empty tolerance file sets nothing: the defaults.
        Err(DocumentError::Empty { .. }) => String::new(),
        Err(source) => {
            return Err(LoadFileError::Document {
                path: p.to_path_buf(),
                source,
            })
        }
    };
    Tolerances::from_toml(strip_bom(&text)).map_err(|source| LoadFileError::Tolerances {
        path: p.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refusals_say_which_kind_of_file_it_is_not() {
        assert!(matches!(from_text("{}"), Err(LoadError::Unknown)));
        let e = from_text("[").unwrap_err();
        assert!(matches!(e, LoadError::NotJson(_)), "{e}");
        let e = from_text(r#"{"cal_type": "Ferraris", "_format_version": "1"}"#).unwrap_err();
        assert!(matches!(e, LoadError::Imucal(_)), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cal.json");
        std::fs::write(&p, "{\"a\": 1}").unwrap();
        let e = from_file(&p).unwrap_err();
        assert!(
            matches!(&e, LoadFileError::Calibration { path, source: LoadError::Unknown } if *path == p),
            "{e}"
        );
        // The words a user reads.
        assert_eq!(
            e.to_string(),
            format!(
                "{}: not a calibration file: no 'format' key (memscal) and no 'cal_type' key (imucal)",
                p.display()
            )
        );
        let e = tolerances(Some(&dir.path().join("none.toml"))).unwrap_err();
        assert!(matches!(e, LoadFileError::Document { .. }), "{e}");
    }
}
