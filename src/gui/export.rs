//! Step 6: the calibration file and the raw recording, named from the serial number and date.

use super::app::{App, FitState, Step};
use super::connect::labelled;
use crate::calib::fit::Method;
use crate::io::calfile::{CalibrationFile, Metadata};
use crate::io::recording::CsvWriter;
use std::path::PathBuf;

/// The files of one export, named from the serial number and the date.
pub struct Paths {
    pub cal: PathBuf,
    pub rec: PathBuf,
    pub header: PathBuf,
    pub imucal: PathBuf,
}

pub fn paths(app: &App) -> Paths {
    let s = &app.settings;
    let stem = format!(
        "{}_{}",
        sanitize(&s.unit_serial),
        chrono::Utc::now().format("%Y%m%d")
    );
    let dir = PathBuf::from(&s.export_dir);
    Paths {
        cal: dir.join(format!("{stem}.json")),
        rec: dir.join(format!("{stem}_raw.csv")),
        header: dir.join(format!("{stem}.h")),
        imucal: dir.join(format!("{stem}.imucal.json")),
    }
}

/// Write the calibration (JSON, C header, imucal) and the raw recording; the outcome goes to
/// `app.exported` or `app.error`, once.
pub fn write_files(app: &mut App) {
    let FitState::Done(report) = &app.fit else {
        return;
    };
    let p = paths(app);
    let s = &app.settings;
    let method: Method = s.method.parse().unwrap_or_default();
    let metadata = Metadata {
        unit_serial: s.unit_serial.clone(),
        operator: s.operator.clone(),
        notes: s.notes.clone(),
        recording: p.rec.display().to_string(),
        temperature_c: None,
    };
    let file = CalibrationFile::new(
        report,
        &app.plan,
        method,
        app.rate_hz(),
        &app.samples,
        metadata,
    );
    let write = |path: &PathBuf, text: String| {
        std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
    };
    let result = file
        .to_json()
        .map_err(|e| e.to_string())
        .and_then(|t| write(&p.cal, t))
        .and_then(|_| {
            write_recording(&p.rec, &app.samples).map_err(|e| format!("{}: {e}", p.rec.display()))
        })
        .and_then(|_| write(&p.imucal, crate::io::formats::imucal::write(&file)?))
        .and_then(|_| write(&p.header, crate::io::formats::cheader::write(&file)));
    match result {
        Ok(()) => {
            app.exported = [&p.cal, &p.rec, &p.header, &p.imucal]
                .iter()
                .map(|x| x.display().to_string())
                .collect();
            app.error = None;
        }
        Err(e) => app.error = Some(e),
    }
}

/// The desktop's folder dialog, on its own thread (it blocks); where there is no desktop portal
/// it answers `None` and the typed path stays.
fn pick_folder(app: &mut App) {
    let (tx, rx) = crossbeam_channel::bounded(1);
    let start = app.settings.export_dir.clone();
    let spawned = std::thread::Builder::new()
        .name("folder dialog".into())
        .spawn(move || {
            let picked = rfd::FileDialog::new().set_directory(start).pick_folder();
            let _ = tx.send(picked);
        });
    match spawned {
        Ok(_) => app.folder_dialog = Some(rx),
        Err(e) => app.error = Some(format!("no folder dialog: {e}")),
    }
}

fn poll_folder(app: &mut App) {
    let Some(rx) = &app.folder_dialog else { return };
    match rx.try_recv() {
        Ok(Some(dir)) => {
            app.settings.export_dir = dir.display().to_string();
            app.folder_dialog = None;
        }
        Ok(None) | Err(crossbeam_channel::TryRecvError::Disconnected) => {
            app.say("no folder chosen (or no desktop file dialog here): type the folder".into());
            app.folder_dialog = None;
        }
        Err(crossbeam_channel::TryRecvError::Empty) => {}
    }
}

pub fn show(app: &mut App, ui: &mut egui::Ui) {
    ui.heading("Export");
    poll_folder(app);
    if !matches!(app.fit, FitState::Done(_)) {
        ui.label("Nothing to export yet.");
        return;
    }
    let s = &mut app.settings;
    egui::ComboBox::from_label("Method for the top-level blocks")
        .selected_text(s.method.clone())
        .show_ui(ui, |ui| {
            for m in Method::ALL {
                ui.selectable_value(&mut s.method, m.name().to_string(), m.name());
            }
        });
    let mut choose = false;
    ui.horizontal(|ui| {
        labelled(ui, "Folder", |ui| {
            ui.text_edit_singleline(&mut s.export_dir)
        });
        choose = ui.button("Choose…").clicked();
    });
    labelled(ui, "Notes", |ui| ui.text_edit_singleline(&mut s.notes));
    if choose && app.folder_dialog.is_none() {
        pick_folder(app);
    }
    let p = paths(app);
    ui.label(format!(
        "files: {}  and  {}",
        p.cal.display(),
        p.rec.display()
    ));
    ui.label(format!(
        "also: {} (C header for firmware), {} (imucal)",
        p.header.display(),
        p.imucal.display()
    ));
    if ui.button("Write the files").clicked() {
        write_files(app);
    }
    for f in &app.exported {
        ui.label(format!("written: {f}"));
    }
    if let Some(cal) = app.exported.first().cloned() {
        if ui.button("Verify this unit").clicked() {
            app.verify_path = cal.clone();
            match super::verify::VerifyState::load(&cal, &app.tolerance_path) {
                Ok(state) => super::verify::begin(app, state),
                Err(e) => app.error = Some(e),
            }
            return;
        }
    }
    if ui.button("Calibrate the next unit").clicked() {
        app.verify = None;
        app.restart_capture(app.plan.clone());
        app.fit = FitState::Idle;
        app.exported.clear();
        app.step = Step::Poses;
    }
}

fn sanitize(s: &str) -> String {
    let t: String = s
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if t.is_empty() {
        "unit".into()
    } else {
        t
    }
}

fn write_recording(
    path: &std::path::Path,
    samples: &[crate::calib::samples::Sample],
) -> std::io::Result<()> {
    let f = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut w = CsvWriter::new(f, samples.iter().any(|s| s.temp_c.is_finite()))?;
    for s in samples {
        w.write(s)?;
    }
    w.flush()
}
