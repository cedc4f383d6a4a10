//! Step 6: the calibration file and the raw recording, named from the serial number and date.

use super::app::{App, FitState, Step};
use super::connect::labelled;
use crate::calib::fit::Method;
use crate::io::calfile::{CalibrationFile, Metadata};
use crate::io::recording::CsvWriter;
use std::path::PathBuf;

pub fn show(app: &mut App, ui: &mut egui::Ui) {
    ui.heading("Export");
    let FitState::Done(report) = &app.fit else {
        ui.label("Nothing to export yet.");
        return;
    };
    let s = &mut app.settings;
    egui::ComboBox::from_label("Method for the top-level blocks")
        .selected_text(s.method.clone())
        .show_ui(ui, |ui| {
            for m in Method::ALL {
                ui.selectable_value(&mut s.method, m.name().to_string(), m.name());
            }
        });
    labelled(ui, "Folder", |ui| {
        ui.text_edit_singleline(&mut s.export_dir)
    });
    labelled(ui, "Notes", |ui| ui.text_edit_singleline(&mut s.notes));
    let stem = format!(
        "{}_{}",
        sanitize(&s.unit_serial),
        chrono::Utc::now().format("%Y%m%d")
    );
    let dir = PathBuf::from(&s.export_dir);
    let (cal, rec) = (
        dir.join(format!("{stem}.json")),
        dir.join(format!("{stem}_raw.csv")),
    );
    let (header, imucal) = (
        dir.join(format!("{stem}.h")),
        dir.join(format!("{stem}.imucal.json")),
    );
    ui.label(format!("files: {}  and  {}", cal.display(), rec.display()));
    ui.label(format!(
        "also: {} (C header for firmware), {} (imucal)",
        header.display(),
        imucal.display()
    ));
    if ui.button("Write the files").clicked() {
        let method: Method = s.method.parse().unwrap_or_default();
        let metadata = Metadata {
            unit_serial: s.unit_serial.clone(),
            operator: s.operator.clone(),
            notes: s.notes.clone(),
            recording: rec.display().to_string(),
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
        let result = file
            .to_json()
            .map_err(|e| e.to_string())
            .and_then(|t| std::fs::write(&cal, t).map_err(|e| format!("{}: {e}", cal.display())))
            .and_then(|_| {
                write_recording(&rec, &app.samples).map_err(|e| format!("{}: {e}", rec.display()))
            })
            .and_then(|_| {
                let text = crate::io::formats::imucal::write(&file)?;
                std::fs::write(&imucal, text).map_err(|e| format!("{}: {e}", imucal.display()))?;
                let text = crate::io::formats::cheader::write(&file);
                std::fs::write(&header, text).map_err(|e| format!("{}: {e}", header.display()))
            });
        match result {
            Ok(()) => {
                app.exported = [&cal, &rec, &header, &imucal]
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect();
                app.error = None;
            }
            Err(e) => app.error = Some(e),
        }
    }
    for f in &app.exported {
        ui.label(format!("written: {f}"));
    }
    if let Some(cal) = app.exported.first().cloned() {
        if ui.button("Verify this unit").clicked() {
            app.verify_path = cal.clone();
            match super::verify::VerifyState::load(&cal) {
                Ok(state) => super::verify::begin(app, state),
                Err(e) => app.error = Some(e),
            }
            return;
        }
    }
    if ui.button("Calibrate the next unit").clicked() {
        app.verify = None;
        app.samples.clear();
        app.tracker = crate::calib::progress::Tracker::new(&app.plan);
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
