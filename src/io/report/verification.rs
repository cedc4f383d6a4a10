//! The verification file (`memscal verify --out`, the wizard's `NAME.verify.json`): the checks
//! bound to the calibration file they were made with (the SHA-256 of its bytes and the unit's
//! serial), and, read back for a certificate, that binding and every verdict checked again
//! against the check's own value and limit. A file that names no calibration, names another, or
//! whose `pass` flags disagree with its numbers is refused, never shown.

use crate::calib::verify::CheckUnit;
use crate::calib::verify::{Check, CheckKind, Outcome, Tally, Verification};
use crate::io::formats::load::{self, LoadFileError, Loaded};
use crate::io::limits::{document_text, MAX_DOCUMENT_BYTES};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `format` of a verification file.
pub const FORMAT: &str = "memscal-verification";

/// Its version: 1 is the first that names its calibration.
pub const VERSION: u32 = 1;

/// The calibration file a verification checked.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Binding {
    /// The file as it was given.
    pub calibration_path: String,
    /// SHA-256 of its bytes, lower-case hex.
    pub calibration_sha256: String,
    /// The unit's serial from the calibration's metadata; empty when it names none (imucal's).
    pub serial: String,
}

/// A calibration file read once: what is applied and the binding of its very bytes.
pub fn load_calibration(path: &Path) -> Result<(Loaded, Binding), LoadFileError> {
    let io = |source| LoadFileError::Io {
        path: path.to_path_buf(),
        source,
    };
    let size = std::fs::metadata(path).map_err(io)?.len();
    if size > MAX_DOCUMENT_BYTES {
        return Err(LoadFileError::TooLarge {
            path: path.to_path_buf(),
            size,
            limit: MAX_DOCUMENT_BYTES,
        });
    }
    let bytes = std::fs::read(path).map_err(io)?;
    let sha = crate::io::sha::of_bytes(&bytes);
    let text =
        document_text(bytes, "calibration file").map_err(|source| LoadFileError::Document {
            path: path.to_path_buf(),
            source,
        })?;
    let loaded = load::from_text(&text).map_err(|source| LoadFileError::Calibration {
        path: path.to_path_buf(),
        source,
    })?;
    let serial = loaded
        .memscal
        .as_ref()
        .map(|f| f.metadata.unit_serial.clone())
        .unwrap_or_default();
    let binding = Binding {
        calibration_path: path.display().to_string(),
        calibration_sha256: sha,
        serial,
    };
    Ok((loaded, binding))
}

/// What a verification was made on, beside its calibration: the capture and the tolerances.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Sources {
    /// The plan the capture followed, as given to `verify` (a preset's name or a TOML file).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub plan: String,
    /// SHA-256 of the recording verified (or of the `--record` of a live capture); when it is
    /// the calibration's own `recording_sha256`, the verification is in-sample.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recording_sha256: Option<String>,
    /// SHA-256 of the tolerance file used; absent for memscal's defaults.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance_sha256: Option<String>,
}

#[derive(Serialize)]
struct Document<'a> {
    format: &'static str,
    version: u32,
    software: String,
    created_utc: String,
    #[serde(flatten)]
    binding: &'a Binding,
    #[serde(flatten)]
    sources: &'a Sources,
    /// The verdict in words, saying what it covers.
    verdict: String,
    /// Every measured check within tolerance.
    passed: bool,
    /// Every planned pose and step captured.
    complete: bool,
    checks: &'a [Check],
}

/// The verification file's text.
pub fn to_json(v: &Verification, binding: &Binding) -> String {
    to_json_with(v, binding, &Sources::default())
}

/// The verification file's text, naming what it was made on.
pub fn to_json_with(v: &Verification, binding: &Binding, sources: &Sources) -> String {
    let t = v.tally();
    let doc = Document {
        format: FORMAT,
        version: VERSION,
        software: format!("memscal {}", env!("CARGO_PKG_VERSION")),
        created_utc: crate::io::history::now_utc(),
        binding,
        sources,
        verdict: t.text(),
        passed: t.passed(),
        complete: t.complete(),
        checks: &v.checks,
    };
    // Plain data (NaN is written null): serialising cannot fail.
    serde_json::to_string_pretty(&doc).unwrap_or_default()
}

/// One check as read from a file.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct CheckRow {
    /// What is checked (a pose's gravity norm, a rate step's rate error, a bias left, a free
    /// session's figure; or a planned segment not captured), from the row's `kind` and its fields.
    #[serde(flatten)]
    pub kind: CheckKind,
    /// The check in words, as the verification printed it.
    pub name: String,
    /// `null`: not measured (a planned segment not captured) or, measured, not a number.
    pub value: Option<f64>,
    /// Its tolerance: the check passes when `|value| ≤ limit`, in `unit`.
    pub limit: f64,
    /// The unit of `value` and `limit` (a file with another unit is refused on reading).
    pub unit: CheckUnit,
    /// The writer's verdict, checked against `value` and `limit` on reading.
    pub pass: bool,
}

impl CheckRow {
    /// The row as the checks of `calib::verify` hold it (not measured: NaN), so that Results'
    /// card shows the certificate's own list.
    pub fn check(&self) -> crate::calib::verify::Check {
        crate::calib::verify::Check {
            kind: self.kind,
            name: self.name.clone(),
            value: self.value.unwrap_or(f64::NAN),
            limit: self.limit,
            unit: self.unit,
            pass: self.outcome() == Outcome::Pass,
            at: None,
        }
    }

    /// Pass, fail or not measured, from the value and the limit alone.
    pub fn outcome(&self) -> Outcome {
        match self.kind {
            CheckKind::Missing { .. } => Outcome::NotMeasured,
            _ => Outcome::of(Some(self.value.unwrap_or(f64::NAN)), self.limit),
        }
    }
}

/// A verification file read back, its binding and its checks.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct VerifyFile {
    /// The calibration it was made with.
    #[serde(flatten)]
    pub binding: Binding,
    /// The capture and the tolerances it was made on.
    #[serde(flatten)]
    pub sources: Sources,
    /// Every check, in the order written.
    pub checks: Vec<CheckRow>,
    /// The writer's overall flag, checked against the checks.
    #[serde(default)]
    pub passed: Option<bool>,
}

impl VerifyFile {
    /// What the checks cover and how many failed, recomputed.
    pub fn tally(&self) -> Tally {
        let mut t = Tally::default();
        for c in &self.checks {
            t.add(c.kind, c.outcome());
        }
        t
    }

    /// Every measured check within tolerance, recomputed.
    pub fn passed(&self) -> bool {
        self.tally().passed()
    }
}

/// Why a verification file is not used.
#[derive(Debug, thiserror::Error)]
pub enum BindingError {
    /// Not JSON of a verification (the parser's words).
    #[error("{path}: not a memscal verification file: {message}")]
    Syntax {
        /// The verification file, as given.
        path: String,
        /// serde_json's words, or the shape expected.
        message: String,
    },
    /// Written before verification files named their calibration.
    #[error(
        "{path} names no calibration file (no calibration_sha256: written by a memscal before \
         verification files were bound to their calibration), so nothing says it verified {cal}; \
         verify again to make one that does: memscal verify {cal} REC --out {path} (or the \
         wizard's Verify)"
    )]
    Unbound {
        /// The verification file, as given.
        path: String,
        /// The calibration file it was given with.
        cal: String,
    },
    /// Bound to another calibration file (or another unit).
    #[error("{0}")]
    OtherCalibration(Box<Mismatch>),
    /// A `pass` flag its numbers contradict (an edited or damaged file).
    #[error(
        "{path}: check '{check}' says \"pass\": {flag}, but {why}: the file was edited or is \
         damaged; verify again"
    )]
    Disagrees {
        /// The verification file, as given.
        path: String,
        /// The check's name, or `passed (the overall verdict)`.
        check: String,
        /// The `pass` flag the file gives it.
        flag: bool,
        /// What its numbers say instead.
        why: String,
    },
}

/// A verification file's binding and the calibration's, when they differ.
#[derive(Debug, thiserror::Error)]
#[error(
    "{path} is the verification of another calibration: it checked {their_path} (SHA-256 \
     {their_sha}, unit '{their_serial}'), but {cal} has SHA-256 {our_sha} (unit \
     '{our_serial}'); give the verification of this calibration file, or verify it again: \
     memscal verify {cal} REC --out FILE"
)]
pub struct Mismatch {
    /// The verification file, as given.
    pub path: String,
    /// The calibration file it names (`calibration_path`), as it was given then.
    pub their_path: String,
    /// The SHA-256 it names.
    pub their_sha: String,
    /// The unit's serial it names.
    pub their_serial: String,
    /// The calibration file given now.
    pub cal: String,
    /// Its SHA-256.
    pub our_sha: String,
    /// Its unit's serial (empty for an imucal file).
    pub our_serial: String,
}

/// Read a verification file's text and check it belongs to the calibration file `cal` (shown
/// as given, its SHA-256 and serial) and that every flag agrees with its numbers.
pub fn read_bound(
    path: &str,
    text: &str,
    cal: &str,
    cal_sha: &str,
    cal_serial: &str,
) -> Result<VerifyFile, BindingError> {
    let syntax = |message: String| BindingError::Syntax {
        path: path.to_string(),
        message,
    };
    let raw: serde_json::Value = serde_json::from_str(text).map_err(|e| syntax(e.to_string()))?;
    let named = raw
        .get("calibration_sha256")
        .and_then(|v| v.as_str())
        .is_some_and(|s| !s.trim().is_empty());
    if !named {
        if raw.get("checks").is_none() {
            return Err(syntax("expected {\"checks\": [...], ...}".into()));
        }
        return Err(BindingError::Unbound {
            path: path.to_string(),
            cal: cal.to_string(),
        });
    }
    let file: VerifyFile = serde_json::from_value(raw).map_err(|e| syntax(e.to_string()))?;
    let b = &file.binding;
    if !b.calibration_sha256.eq_ignore_ascii_case(cal_sha) || b.serial != cal_serial {
        return Err(BindingError::OtherCalibration(Box::new(Mismatch {
            path: path.to_string(),
            their_path: b.calibration_path.clone(),
            their_sha: b.calibration_sha256.clone(),
            their_serial: b.serial.clone(),
            cal: cal.to_string(),
            our_sha: cal_sha.to_string(),
            our_serial: cal_serial.to_string(),
        })));
    }
    for c in &file.checks {
        if let Some(why) = disagreement(c) {
            return Err(BindingError::Disagrees {
                path: path.to_string(),
                check: c.name.clone(),
                flag: c.pass,
                why,
            });
        }
    }
    if let Some(flag) = file.passed {
        if flag != file.passed() {
            return Err(BindingError::Disagrees {
                path: path.to_string(),
                check: "passed (the overall verdict)".into(),
                flag,
                why: format!("its checks say {}", file.tally().text()),
            });
        }
    }
    Ok(file)
}

/// How a check's `pass` flag contradicts its value and limit, if it does.
fn disagreement(c: &CheckRow) -> Option<String> {
    if !(c.limit.is_finite() && c.limit >= 0.0) {
        return Some(format!("its limit {} is not a number ≥ 0", c.limit));
    }
    let outcome = c.outcome();
    if outcome == Outcome::NotMeasured {
        return match (c.value, c.pass) {
            (Some(v), _) => Some(format!(
                "it is of a segment not captured yet has a value, {v}"
            )),
            (None, true) => Some("it was not measured".into()),
            (None, false) => None,
        };
    }
    let pass = outcome == Outcome::Pass;
    (c.pass != pass).then(|| {
        let value = c
            .value
            .map_or("not a number".to_string(), |v| format!("{v:e} {}", c.unit));
        let side = if pass { "within" } else { "outside" };
        format!(
            "its value {value} is {side} its limit ±{} {}",
            c.limit, c.unit
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_calibration_too_large_is_refused_before_it_is_read() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("big.json");
        let size = MAX_DOCUMENT_BYTES + 1;
        std::fs::File::create(&p).unwrap().set_len(size).unwrap();
        let e = load_calibration(&p).unwrap_err();
        assert!(
            matches!(e, LoadFileError::TooLarge { size: s, limit: MAX_DOCUMENT_BYTES, .. } if s == size),
            "{e}"
        );
        // The words a user reads.
        assert_eq!(
            e.to_string(),
            format!(
                "{}: 16777217 bytes, more than a calibration file (16777216 at most)",
                p.display()
            )
        );
    }

    fn doc(checks: &str) -> String {
        format!(
            r#"{{"calibration_path": "a.json", "calibration_sha256": "ab12", "serial": "SN-1",
                "checks": [{checks}]}}"#
        )
    }

    const GOOD: &str = r#"{"kind": "gravity_norm", "name": "pose +x: gravity norm error",
        "value": 0.001, "limit": 0.02, "unit": "m/s²", "pass": true}"#;

    #[test]
    fn a_file_of_another_calibration_or_unit_is_refused_naming_both() {
        let text = doc(GOOD);
        assert!(read_bound("v.json", &text, "a.json", "AB12", "SN-1").is_ok());
        let e = read_bound("v.json", &text, "b.json", "cd34", "SN-2").unwrap_err();
        let m = e.to_string();
        for part in ["v.json", "a.json", "ab12", "SN-1", "b.json", "cd34", "SN-2"] {
            assert!(m.contains(part), "{part} in {m}");
        }
        // The same file, its serial edited.
        let e = read_bound("v.json", &text, "a.json", "ab12", "SN-9").unwrap_err();
        assert!(matches!(e, BindingError::OtherCalibration(_)), "{e}");
    }

    #[test]
    fn an_unbound_file_is_refused_saying_how_to_verify_again() {
        let e = read_bound(
            "old.json",
            &format!("{{\"checks\": [{GOOD}]}}"),
            "c.json",
            "ab",
            "",
        )
        .unwrap_err();
        assert!(matches!(e, BindingError::Unbound { .. }));
        assert!(
            e.to_string()
                .contains("memscal verify c.json REC --out old.json"),
            "{e}"
        );
    }

    #[test]
    fn a_flag_its_numbers_contradict_is_refused_naming_the_check() {
        let lie = GOOD.replace("0.001", "1000");
        let e = read_bound("v.json", &doc(&lie), "a.json", "ab12", "SN-1").unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("pose +x: gravity norm error") && m.contains("outside"),
            "{m}"
        );
        let modest = GOOD.replace("true", "false");
        let e = read_bound("v.json", &doc(&modest), "a.json", "ab12", "SN-1").unwrap_err();
        assert!(e.to_string().contains("within"), "{e}");
        let missing = r#"{"kind": "missing", "of": "rate_step",
            "name": "rate +x 100 °/s: not in the capture",
            "value": null, "limit": 0.0, "unit": "", "pass": true}"#;
        let e = read_bound("v.json", &doc(missing), "a.json", "ab12", "SN-1").unwrap_err();
        assert!(e.to_string().contains("not measured"), "{e}");
        let ok = read_bound(
            "v.json",
            &doc(&format!("{GOOD}, {}", missing.replace("true", "false"))),
            "a.json",
            "ab12",
            "SN-1",
        )
        .unwrap();
        assert_eq!(
            ok.tally().text(),
            "PASS on 1 of 1 measured checks; rate steps not measured"
        );
    }
}
