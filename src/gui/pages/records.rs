//! The wizard's calibration records: every calibration it exports and every verification it
//! saves also goes into the history (unless switched off), and a unit's certificate is written
//! beside its calibration file (`NAME.certificate.html`, with `NAME.verify.json` when there).

use crate::gui::state::session::Session;
use crate::gui::state::settings::Settings;
use crate::gui::widgets::form::labelled;
use crate::io::calfile::CalibrationFile;
use crate::io::history::{CalibrationEntry, HistoryError, Store, Target, VerificationEntry};
use crate::io::report::{load::ReportError, verification::BindingError};
use std::path::{Path, PathBuf};

/// Why a record was not made in the history, or a certificate not written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The history could not be chosen, opened or written.
    #[error("{0}")]
    History(#[from] HistoryError),
    /// The calibration file just written could not be read back.
    #[error("{path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// What was read back is not a calibration file.
    #[error("{path}: {reason}")]
    NotCalibration {
        /// The file.
        path: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A calibration in the history does not read (the database was written by something else).
    #[error("history #{id}: its calibration does not read: {reason}")]
    Unreadable {
        /// The record's id.
        id: i64,
        /// What the JSON reader said.
        reason: String,
    },
    /// The certificate's page could not be made (its calibration, verification or tolerances).
    #[error("{0}")]
    Page(#[from] ReportError),
    /// The certificate could not be written.
    #[error("{}: {source}", path.display())]
    Write {
        /// The certificate's file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// The history the settings name, or `None` when recording is off.
pub fn target(st: &Settings) -> Option<Result<Target, RecordError>> {
    if !st.record_history {
        return None;
    }
    let spec = st.history_db.trim();
    Some(Target::choose((!spec.is_empty()).then_some(spec)).map_err(RecordError::from))
}

/// Open the history the settings name.
pub fn open(st: &Settings) -> Option<Result<Store, RecordError>> {
    target(st).map(|t| t.and_then(|t| Ok(Store::open(&t)?)))
}

/// After an export: record the calibration file just written (read back, so the history holds
/// the bytes on disk). Says what happened; a failure is shown at the top.
pub fn record_export(s: &mut Session, st: &Settings) {
    let Some(path) = s.exported.first().cloned() else {
        return;
    };
    let Some(store) = open(st) else { return };
    let done = store.and_then(|mut store| {
        let json = std::fs::read_to_string(&path).map_err(|source| RecordError::Read {
            path: path.clone(),
            source,
        })?;
        let file = CalibrationFile::from_json(&json).map_err(|e| RecordError::NotCalibration {
            path: path.clone(),
            reason: e.to_string(),
        })?;
        let entry = CalibrationEntry::of(&file, &json, Path::new(&path));
        let id = store.add_calibration(&entry)?;
        Ok(format!(
            "recorded in the history {} (#{id})",
            store.target()
        ))
    });
    match done {
        Ok(line) => s.say(line),
        Err(e) => {
            s.error = Some(format!(
                "{path} written, but not recorded in the history: {e}"
            ))
        }
    }
}

/// The last write into the unit `serial` the history holds that went through: when, and the
/// SHA-256 of the calibration file written (none when the history is off or holds none).
pub fn last_device_write(st: &Settings, serial: &str) -> Option<(String, String)> {
    let serial = serial.trim();
    if serial.is_empty() {
        return None;
    }
    let mut store = open(st)?.ok()?;
    let writes = store.device_writes(serial).ok()?;
    let last = writes.last()?;
    (last.entry.outcome == "written").then(|| {
        (
            last.recorded_utc.clone(),
            last.entry.calibration_sha256.clone(),
        )
    })
}

/// After a write into the unit: the history holds what was written into this serial, so that a
/// later calibration or verification of the unit knows its output is corrected.
pub fn record_device_write(s: &mut Session, st: &Settings) {
    let Some(crate::gui::state::device::DeviceStage::Written(w)) = &s.device else {
        return;
    };
    let Some(cal) = s.exported.first().cloned() else {
        return;
    };
    let values: Vec<serde_json::Value> = w
        .rows
        .iter()
        .map(|r| {
            serde_json::json!({"name": r.name, "before": r.before, "asked": r.asked,
                "state": format!("{:?}", r.state).to_lowercase()})
        })
        .collect();
    let entry = crate::io::history::devices::DeviceWriteEntry {
        serial: st.unit_serial.trim().to_string(),
        firmware: "memscal".into(),
        instance: 0,
        slots: "both triads, 12 parameters each".into(),
        device: s.connection.clone(),
        ids_json: "{}".into(),
        values_json: serde_json::Value::Array(values).to_string(),
        outcome: "written".into(),
        calibration_sha256: crate::io::sha::of_file(Path::new(&cal)).unwrap_or_default(),
        backup_path: w.backup.display().to_string(),
    };
    let Some(store) = open(st) else { return };
    match store.and_then(|mut store| Ok(store.add_device_write(&entry)?)) {
        Ok(id) => s.say(format!(
            "the write into the unit is recorded in the history (#{id})"
        )),
        Err(e) => {
            s.error = Some(format!(
                "written into the unit, but not recorded in the history: {e}"
            ))
        }
    }
}

/// After a verification: record its checks with the calibration they tested.
pub fn record_verification(s: &mut Session, st: &Settings) {
    let Some((result, path)) = s
        .verify
        .as_ref()
        .and_then(|v| Some((v.result.clone()?, v.path.clone())))
    else {
        return;
    };
    let Some(store) = open(st) else { return };
    let done = store.and_then(|mut store| {
        let entry = VerificationEntry::of(&result, &path);
        let id = store.add_verification(&entry)?;
        Ok(format!(
            "verification recorded in the history {} (#{id})",
            store.target()
        ))
    });
    match done {
        Ok(line) => s.say(line),
        Err(e) => s.error = Some(format!("verification not recorded in the history: {e}")),
    }
}

/// Where the certificate of `cal` goes: beside it, `NAME.certificate.html`.
pub fn certificate_path(cal: &Path) -> PathBuf {
    let stem = cal
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "calibration".into());
    cal.with_file_name(format!("{stem}.certificate.html"))
}

/// Write the certificate of the calibration file `cal`, with its verification when one was
/// saved beside it. A `.verify.json` there of another calibration file (the unit exported again
/// since) is left out, and the second value says why.
pub fn write_certificate(
    cal: &str,
    tolerance: &str,
) -> Result<(PathBuf, Option<BindingError>), RecordError> {
    let cal = Path::new(cal);
    let verify = crate::gui::state::verify::result_path(cal);
    let t = tolerance.trim();
    let tolerance = (!t.is_empty()).then(|| Path::new(t));
    let page = |v: Option<&Path>| crate::io::report::load::page(cal, v, tolerance);
    let (page, left_out) = match page(verify.exists().then_some(verify.as_path())) {
        Err(ReportError::Binding(
            e @ (BindingError::OtherCalibration(_) | BindingError::Unbound { .. }),
        )) => (page(None), Some(e)),
        other => (other, None),
    };
    let page = page?;
    let out = certificate_path(cal);
    crate::io::files::write_bytes(&out, page.as_bytes()).map_err(|source| RecordError::Write {
        path: out.clone(),
        source,
    })?;
    Ok((out, left_out))
}

/// The `Certificate` action: write it and say where.
pub fn certificate(s: &mut Session, st: &Settings, cal: &str) {
    match write_certificate(cal, &st.tolerance_path) {
        Ok((p, None)) => {
            s.say(format!("certificate written: {}", p.display()));
            s.error = None;
        }
        Ok((p, Some(why))) => {
            s.say(format!(
                "certificate written without the verification beside it: {}",
                p.display()
            ));
            s.error = Some(format!(
                "the certificate has no verification: {why}; verify this unit again"
            ));
        }
        Err(e) => s.error = Some(format!("certificate not written: {e}")),
    }
}

/// Site, bench and the history, on the Export page.
pub fn fields(ui: &mut egui::Ui, st: &mut Settings) {
    labelled(ui, "Site", |ui| ui.text_edit_singleline(&mut st.site));
    labelled(ui, "Bench (fixture, rate table)", |ui| {
        ui.text_edit_singleline(&mut st.bench)
    });
    ui.horizontal(|ui| {
        ui.checkbox(&mut st.record_history, "Record in the history")
            .on_hover_text("every calibration and verification also goes into a database");
        if st.record_history {
            ui.add(
                egui::TextEdit::singleline(&mut st.history_db)
                    .hint_text("default database, or a file, or postgres://user@host:port/db")
                    .desired_width(420.0),
            );
        }
    });
}
