//! The certificate's inputs read from files: the calibration (and the SHA-256 of its bytes),
//! a verification result, tolerances.

use super::{Certificate, VerifyFile};
use crate::io::calfile::CalibrationFile;
use crate::io::limits::DocumentError;
use std::path::Path;

/// Why a certificate could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The calibration file could not be read.
    #[error("{path}: {source}")]
    Read {
        /// The calibration file, as given.
        path: String,
        /// The system's error.
        source: std::io::Error,
    },
    /// It is not a memscal calibration this version reads.
    #[error("{path}: {source}")]
    Calibration {
        /// The calibration file, as given.
        path: String,
        /// What the reader refused.
        source: crate::io::calfile::CalfileError,
    },
    /// The verification file could not be read.
    #[error("{path}: {source}")]
    Document {
        /// The verification file, as given.
        path: String,
        /// Why: missing, too large, empty, not UTF-8.
        source: DocumentError,
    },
    /// It is not a verification of this calibration, or its flags disagree with its numbers.
    #[error(transparent)]
    Binding(#[from] super::verification::BindingError),
    /// The tolerance file could not be used.
    #[error("{0}")]
    Tolerance(#[source] crate::io::formats::load::LoadFileError),
}

/// A verification result file (`memscal verify --out`, the wizard's `.verify.json`), bound to
/// the calibration file `cal` (shown as given) of SHA-256 `cal_sha` and serial `cal_serial`.
pub fn read_verify(
    path: &Path,
    cal: &str,
    cal_sha: &str,
    cal_serial: &str,
) -> Result<VerifyFile, ReportError> {
    let shown = path.display().to_string();
    let text = crate::io::limits::read_document(path, "verification file").map_err(|source| {
        ReportError::Document {
            path: shown.clone(),
            source,
        }
    })?;
    let text = crate::io::limits::strip_bom(&text);
    Ok(super::verification::read_bound(
        &shown, text, cal, cal_sha, cal_serial,
    )?)
}

/// The certificate page of a calibration file, with a verification file and tolerances.
pub fn page(
    cal_path: &Path,
    verify: Option<&Path>,
    tolerance: Option<&Path>,
) -> Result<String, ReportError> {
    page_with(cal_path, verify, tolerance, Vec::new())
}

/// [`page`], with the history's writes of this calibration into a unit: those whose SHA-256
/// is the file's are shown, the others left out.
pub fn page_with(
    cal_path: &Path,
    verify: Option<&Path>,
    tolerance: Option<&Path>,
    writes: Vec<crate::io::history::devices::DeviceWriteRecord>,
) -> Result<String, ReportError> {
    let shown = cal_path.display().to_string();
    let bytes = std::fs::read(cal_path).map_err(|source| ReportError::Read {
        path: shown.clone(),
        source,
    })?;
    let text = String::from_utf8_lossy(&bytes);
    let cal = CalibrationFile::from_json(&text).map_err(|source| ReportError::Calibration {
        path: shown.clone(),
        source,
    })?;
    let raw: serde_json::Value =
        serde_json::from_str(crate::io::limits::strip_bom(&text)).unwrap_or_default();
    let tolerances =
        crate::io::formats::load::tolerances(tolerance).map_err(ReportError::Tolerance)?;
    let sha = crate::io::sha::of_bytes(&bytes);
    let verification = match verify {
        Some(p) => Some((
            p.display().to_string(),
            read_verify(p, &shown, &sha, &cal.metadata.unit_serial)?,
        )),
        None => None,
    };
    let c = Certificate {
        cal: &cal,
        calibration_path: shown,
        calibration_sha256: sha.clone(),
        verification,
        tolerances,
        noise: super::noise_of(&raw),
        renderer: format!("memscal {}", env!("CARGO_PKG_VERSION")),
        device_writes: writes
            .into_iter()
            .filter(|w| w.entry.calibration_sha256 == sha)
            .collect(),
    };
    Ok(super::render(&c))
}
