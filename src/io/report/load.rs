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
    /// `--db` given, and the history holds no verification of this calibration whose file has
    /// this SHA-256: the file was edited, or was never written by `verify` with this history.
    #[error("{path} (SHA-256 {sha}) is not a verification the history {target} holds for {cal}: the file was edited after memscal verify wrote it, or was verified without this history; verify again with --db {target}: memscal verify {cal} REC --out {path} --db {target}")]
    NotRecorded {
        /// The verification file, as given.
        path: String,
        /// Its SHA-256.
        sha: String,
        /// The calibration file, as given.
        cal: String,
        /// The history, in words.
        target: String,
    },
    /// The verification holds fewer checks than its plan has poses or rate steps.
    #[error(transparent)]
    Count(#[from] super::trust::Deleted),
}

/// What the history holds for a certificate (`report --db`): the writes into a unit and the
/// verifications of the calibration's unit, with the history's name.
pub struct Recorded {
    /// The history, in words.
    pub target: String,
    /// Every write into a unit of the calibration's serial.
    pub writes: Vec<crate::io::history::devices::DeviceWriteRecord>,
    /// Every verification of the calibration's serial.
    pub verifications: Vec<crate::io::history::VerificationRecord>,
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
    page_with(cal_path, verify, tolerance, None)
}

/// [`page`], with the history's writes of this calibration into a unit (those whose SHA-256 is
/// the file's are shown, the others left out) and its verifications: a verification file the
/// history does not hold for this calibration is refused.
pub fn page_with(
    cal_path: &Path,
    verify: Option<&Path>,
    tolerance: Option<&Path>,
    recorded: Option<Recorded>,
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
        Some(p) => {
            let mut v = read_verify(p, &shown, &sha, &cal.metadata.unit_serial)?;
            let vpath = p.display().to_string();
            let confirmed = match &recorded {
                Some(r) => {
                    confirm(p, &vpath, &shown, &sha, r)?;
                    Some(r.target.clone())
                }
                None => None,
            };
            super::trust::check_count(&v, &cal, &vpath)?;
            let tol_note = tolerance.map(|t| super::trust::rejudge(&mut v, &tolerances, t));
            let in_sample = v.sources.recording_sha256.is_some()
                && v.sources.recording_sha256 == cal.metadata.recording_sha256;
            let notes = super::trust::Notes {
                in_sample,
                confirmed,
                tolerance: tol_note,
            };
            Some((vpath, v, notes))
        }
        None => None,
    };
    let writes = recorded.map(|r| r.writes).unwrap_or_default();
    let c = Certificate {
        cal: &cal,
        calibration_path: shown,
        calibration_sha256: sha.clone(),
        verification: verification
            .as_ref()
            .map(|(p, v, _)| (p.clone(), v.clone())),
        verification_notes: verification.map(|(_, _, n)| n).unwrap_or_default(),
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

/// The verification file `p` is one the history holds for the calibration of SHA-256
/// `cal_sha`: by the SHA-256 `verify` recorded, or (a row from before it recorded one) by its
/// checks being the row's.
fn confirm(
    p: &Path,
    vpath: &str,
    cal: &str,
    cal_sha: &str,
    r: &Recorded,
) -> Result<(), ReportError> {
    let bytes = std::fs::read(p).map_err(|source| ReportError::Read {
        path: vpath.to_string(),
        source,
    })?;
    let vsha = crate::io::sha::of_bytes(&bytes);
    let checks = serde_json::from_slice::<serde_json::Value>(&bytes)
        .ok()
        .and_then(|j| j.get("checks").cloned());
    let held = r.verifications.iter().any(|row| {
        let e = &row.entry;
        if !e.calibration_sha256.eq_ignore_ascii_case(cal_sha) {
            return false;
        }
        if !e.verification_sha256.is_empty() {
            return e.verification_sha256.eq_ignore_ascii_case(&vsha);
        }
        let theirs = serde_json::from_str::<serde_json::Value>(&e.result_json)
            .ok()
            .and_then(|j| j.get("checks").cloned());
        theirs.is_some() && theirs == checks
    });
    if held {
        return Ok(());
    }
    Err(ReportError::NotRecorded {
        path: vpath.to_string(),
        sha: vsha,
        cal: cal.to_string(),
        target: r.target.clone(),
    })
}
