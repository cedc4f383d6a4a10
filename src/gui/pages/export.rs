//! Step 6: the calibration file and the raw recording, named from the serial number and date,
//! written atomically into a folder that is created if need be.

use crate::calib::core::samples::Samples;
use crate::calib::estimate::fit::Method;
use crate::gui::state::session::{FitState, Mode, Session};
use crate::gui::state::settings::Settings;
use crate::gui::state::wizard::Action;
use crate::gui::widgets::form::labelled;
use crate::io::calfile::{CalibrationFile, Metadata};
use crate::io::recording::CsvWriter;
use crossbeam_channel::Receiver;
use std::borrow::Cow;
use std::path::{Path, PathBuf};

/// The Export page's own state.
#[derive(Default)]
pub struct Form {
    /// The folder dialog's answer, while it is open.
    pub folder_dialog: Option<Receiver<Option<PathBuf>>>,
    /// What the dialog said when it had nothing to give.
    pub note: Option<String>,
}

impl Form {
    /// Whether the folder dialog is open.
    pub fn dialog_open(&self) -> bool {
        self.folder_dialog.is_some()
    }
}

/// The files of one export, named from the serial number and the date.
pub struct Paths {
    /// The calibration JSON.
    pub cal: PathBuf,
    /// The recording CSV the calibration was fitted on (its SHA-256 is in the calibration).
    pub rec: PathBuf,
    /// The C header with the correction's constants.
    pub header: PathBuf,
    /// The calibration in imucal's format, for its users.
    pub imucal: PathBuf,
}

/// Where the files of an export with these settings go: the name typed on the page, else the
/// serial and the date, with the time (then a counter) when an earlier calibration of the day
/// holds that name, so that no export ever lands on another's files.
pub fn paths(st: &Settings) -> Paths {
    let dir = PathBuf::from(&st.export_dir);
    let typed = st.export_name.trim();
    if !typed.is_empty() {
        return Paths::of(&dir, &sanitize(typed.trim_end_matches(".json")));
    }
    let now = chrono::Utc::now();
    let day = format!("{}_{}", sanitize(&st.unit_serial), now.format("%Y%m%d"));
    let time = format!("{day}_{}", now.format("%H%M%S"));
    let stems = [day.clone(), time.clone()]
        .into_iter()
        .chain((2..1000).map(|k| format!("{time}_{k}")));
    for stem in stems {
        let p = Paths::of(&dir, &stem);
        if p.taken().is_none() {
            return p;
        }
    }
    Paths::of(&dir, &format!("{time}_{}", std::process::id()))
}

impl Paths {
    fn of(dir: &Path, stem: &str) -> Paths {
        Paths {
            cal: dir.join(format!("{stem}.json")),
            rec: dir.join(format!("{stem}_raw.csv")),
            header: dir.join(format!("{stem}.h")),
            imucal: dir.join(format!("{stem}.imucal.json")),
        }
    }

    /// The first of the files (or the certificate, the verification, the noise beside them)
    /// that is there already: an earlier calibration's.
    pub fn taken(&self) -> Option<PathBuf> {
        let stem = self.cal.with_extension("").display().to_string();
        let beside = [".certificate.html", ".verify.json", "_noise.json"]
            .map(|end| PathBuf::from(format!("{stem}{end}")));
        let found = [&self.cal, &self.rec, &self.header, &self.imucal]
            .into_iter()
            .chain(beside.iter())
            .find(|p| std::fs::symlink_metadata(p).is_ok())
            .cloned();
        found
    }
}

/// The notes written into the file: the technician's, that the unit was simulated, and that it
/// was calibrated on top of a correction it held.
fn notes(s: &Session, st: &Settings) -> String {
    let base = base_notes(s, st);
    if s.on_top().is_none() {
        return base;
    }
    let on_top = "Calibrated on top of the correction the unit held (its output was corrected \
                  already): written into the unit, the two are combined.";
    if base.is_empty() {
        on_top.into()
    } else {
        format!("{base} {on_top}")
    }
}

fn base_notes(s: &Session, st: &Settings) -> String {
    match (s.data_simulated(), st.notes.trim().is_empty()) {
        (true, true) => "Simulated unit (memscal's built-in simulator)".into(),
        (true, false) => format!(
            "Simulated unit (memscal's built-in simulator). {}",
            st.notes
        ),
        (false, _) => st.notes.clone(),
    }
}

/// Why the export wrote nothing, or not every file.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// There is no accepted fit to export.
    #[error("nothing to export: no accepted fit")]
    NoFit,
    /// The serial number is empty: every file and record must name the unit.
    #[error(
        "nothing written: the unit serial number is empty (type the serial printed on this unit)"
    )]
    NoSerial,
    /// The export folder could not be made, or takes no new file.
    #[error(
        "nothing written: {source}; choose another folder (Choose…) or make this one writable"
    )]
    Folder {
        /// The folder, as typed.
        dir: String,
        /// Why.
        source: std::io::Error,
    },
    /// A file could not be written (those before it were).
    #[error("{}: {reason}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// A file's content could not be made (the calibration's JSON, the imucal file).
    #[error("{0}")]
    Content(String),
    /// The name typed is an earlier calibration's: its files are never replaced.
    #[error(
        "nothing written: {} exists already (an earlier calibration, which its certificate, \
         verification and backups point at); empty the file name for a new one, or type another",
        .0.display()
    )]
    Taken(PathBuf),
}

/// Write the calibration (JSON, C header, imucal) and the raw recording, creating the folder.
/// Returns the paths written.
pub fn write_files(s: &Session, st: &Settings) -> Result<Vec<String>, ExportError> {
    if !s.fit_accepted() {
        return Err(ExportError::NoFit);
    }
    if st.unit_serial.trim().is_empty() {
        return Err(ExportError::NoSerial);
    }
    let p = paths(st);
    if let Some(there) = p.taken() {
        return Err(ExportError::Taken(there));
    }
    std::fs::create_dir_all(&st.export_dir).map_err(|source| ExportError::Folder {
        dir: st.export_dir.clone(),
        source,
    })?;
    // A folder that takes no file (read-only, no permission) is said before anything starts.
    crate::io::files::check_destination(&p.cal).map_err(|e| ExportError::Folder {
        dir: st.export_dir.clone(),
        source: e,
    })?;
    // The recording first: the calibration names its hash.
    let samples = fitted_samples(s)?;
    let table = s.table_column().map(|t| &t[..samples.len().min(t.len())]);
    write_recording(&p.rec, &samples, table).map_err(|e| ExportError::Write {
        path: p.rec.clone(),
        reason: e.to_string(),
    })?;
    let file = calibration_file(
        s,
        st,
        &samples,
        &p.rec,
        crate::io::sha::of_file(&p.rec).ok(),
    )?;
    let json = file
        .to_json()
        .map_err(|e| ExportError::Content(e.to_string()))?;
    write(&p.cal, json.as_bytes())?;
    write(
        &p.imucal,
        crate::io::formats::imucal::write(&file)
            .map_err(|e| ExportError::Content(e.to_string()))?
            .as_bytes(),
    )?;
    write(
        &p.header,
        crate::io::formats::cheader::write(&file).as_bytes(),
    )?;
    Ok([&p.cal, &p.rec, &p.header, &p.imucal]
        .iter()
        .map(|x| x.display().to_string())
        .collect())
}

/// The samples the fit rests on: a free fit's recording is what it was fitted on (the stream
/// went on after). When the fit's own copy is not at hand (a capture longer than memory whose
/// read-back was not kept) the whole capture is read back from its recording; a capture whose
/// samples cannot be had is said, never written short.
fn fitted_samples(s: &Session) -> Result<Cow<'_, Samples>, ExportError> {
    let shown = s.fitted_samples();
    let all = if shown.is_empty() && !s.samples.is_empty() {
        s.samples.all().map_err(|e| {
            ExportError::Content(format!("nothing written: the capture's samples: {e}"))
        })?
    } else {
        Cow::Borrowed(shown)
    };
    let all = match (s.fit.free().and_then(|f| f.fitted_samples()), all) {
        (Some(n), a) if n < a.len() => {
            let mut v = a.into_owned();
            v.truncate(n);
            Cow::Owned(v)
        }
        (_, a) => a,
    };
    let needed = s.tracker.captured.iter().map(|g| g.end).max().unwrap_or(0);
    if s.mode() != Mode::Free && all.len() < needed {
        return Err(ExportError::Content(format!(
            "nothing written: the capture's samples end at {} of the {needed} its captures \
             span; capture again",
            all.len()
        )));
    }
    Ok(all)
}

/// The calibration file of the accepted fit, naming its recording `rec` (and its hash when
/// written).
fn calibration_file(
    s: &Session,
    st: &Settings,
    samples: &Samples,
    rec: &Path,
    recording_sha256: Option<String>,
) -> Result<CalibrationFile, ExportError> {
    let metadata = Metadata {
        unit_serial: st.unit_serial.clone(),
        operator: st.operator.clone(),
        notes: notes(s, st),
        recording: rec.display().to_string(),
        temperature_c: None,
        site: st.site.clone(),
        bench: st.bench.clone(),
        recording_sha256,
        simulated: s.data_simulated(),
    };
    let mut file = match &s.fit {
        FitState::Done(report) => CalibrationFile::new(
            report,
            &s.plan,
            st.method,
            s.rate_hz(),
            s.fitted_samples(),
            metadata,
        ),
        // As `memscal fit --plan free` writes it (frame: accelerometer).
        fit => fit
            .free()
            .and_then(|f| f.file(&s.plan, samples, metadata))
            .ok_or(ExportError::NoFit)?,
    };
    // A chamber session's temperature model goes into the file, as `fit` writes it.
    if let Some((model, _)) = &s.thermal.model {
        file.thermal = Some(crate::io::thermalblock::ThermalBlock::new(model));
    }
    // The Noise step's curves the fit read its 1σ from, as `fit --noise` writes them.
    if let Some(n) = &s.noise {
        file.noise = Some(crate::io::calfile::NoiseBlock::of_file(n));
    }
    // The oscillating table's response, as `fit` writes it.
    if let Some(d) = &s.dynamic {
        file.attach_dynamic(d);
    }
    Ok(file)
}

/// The calibration's JSON alone, for a look at its certificate before anything is exported:
/// written into `dir` (a temporary folder), never into the export folder or the history.
pub fn preview_file(s: &Session, st: &Settings, dir: &Path) -> Result<PathBuf, ExportError> {
    if !s.fit_accepted() {
        return Err(ExportError::NoFit);
    }
    std::fs::create_dir_all(dir).map_err(|source| ExportError::Folder {
        dir: dir.display().to_string(),
        source,
    })?;
    let mut at = st.clone();
    at.export_dir = dir.display().to_string();
    at.export_name.clear();
    let p = paths(&at);
    let rec = PathBuf::from("(not exported yet)");
    let json = calibration_file(s, st, fitted_samples(s)?.as_ref(), &rec, None)?
        .to_json()
        .map_err(|e| ExportError::Content(e.to_string()))?;
    write(&p.cal, json.as_bytes())?;
    Ok(p.cal)
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), ExportError> {
    crate::io::files::write_new_bytes(path, bytes).map_err(|e| ExportError::Write {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}

/// The desktop's folder dialog, on its own thread (it blocks); where there is no desktop portal
/// it answers `None` and the typed path stays.
fn pick_folder(form: &mut Form, start: String) {
    let (tx, rx) = crossbeam_channel::bounded(1);
    let spawned = std::thread::Builder::new()
        .name("folder dialog".into())
        .spawn(move || {
            let picked = rfd::FileDialog::new().set_directory(start).pick_folder();
            let _ = tx.send(picked);
        });
    match spawned {
        Ok(_) => form.folder_dialog = Some(rx),
        Err(e) => form.note = Some(format!("no folder dialog: {e}")),
    }
}

fn poll_folder(form: &mut Form, st: &mut Settings) {
    let Some(rx) = &form.folder_dialog else {
        return;
    };
    match rx.try_recv() {
        Ok(Some(dir)) => {
            st.export_dir = dir.display().to_string();
            form.folder_dialog = None;
        }
        Ok(None) | Err(crossbeam_channel::TryRecvError::Disconnected) => {
            form.note =
                Some("no folder chosen (or no desktop file dialog here): type the folder".into());
            form.folder_dialog = None;
        }
        Err(crossbeam_channel::TryRecvError::Empty) => {}
    }
}

/// The Export page; `all` every unit (the selected one, `s`, among them).
pub fn ui(
    ui: &mut egui::Ui,
    s: &Session,
    all: &[&Session],
    st: &mut Settings,
    form: &mut Form,
) -> Option<Action> {
    ui.heading("Export");
    poll_folder(form, st);
    if all.len() > 1 {
        return units_page(ui, s, all, st, form);
    }
    if !s.fit_accepted() {
        ui.label("Nothing to export yet.");
        return None;
    }
    simulated(ui, s, "Simulated unit: the files say so in their notes.");
    fields(ui, st, form, s.mode() == Mode::Free);
    let p = paths(st);
    let verb = if s.exported.is_empty() {
        "files"
    } else {
        "next write"
    };
    ui.label(format!(
        "{verb}: {}  and  {}",
        p.cal.display(),
        p.rec.display()
    ));
    ui.label(format!(
        "also: {} (C header for firmware), {} (imucal)",
        p.header.display(),
        p.imucal.display()
    ));
    taken_warning(ui, st, &p);
    let mut out = None;
    let named = !st.unit_serial.trim().is_empty();
    if ui
        .add_enabled(named, egui::Button::new("Write the files"))
        .on_disabled_hover_text(
            "type the unit's serial number first: the files, the certificate and the history are filed under it",
        )
        .clicked()
    {
        out = Some(Action::Write);
    }
    if !named {
        ui.colored_label(
            crate::gui::widgets::palette::REJECTED,
            "Unit serial number is empty: type the serial printed on this unit.",
        );
    }
    if let Some(e) = &s.export_error {
        ui.colored_label(crate::gui::widgets::palette::REJECTED, crate::gui::plain(e));
    }
    let done = if s.export_error.is_some() {
        "written before"
    } else {
        "written"
    };
    for f in &s.exported {
        ui.label(format!("{done}: {f}"));
    }
    ui.horizontal(|ui| {
        if let Some(cal) = s.exported.first() {
            // A free calibration is judged by its own figures on Results, not by the poses.
            // Once written into the unit its output is corrected: the file applied to it again
            // would correct it twice (the unit's own check is under "The unit").
            let written = matches!(
                s.device,
                Some(crate::gui::state::device::DeviceStage::Written(_))
            );
            if s.mode() == Mode::Fixture && !written && ui.button("Verify this unit").clicked() {
                out = Some(Action::StartVerify {
                    calibration: cal.clone(),
                    tolerance: st.tolerance_path.clone(),
                    poses_only: false,
                });
            }
            if ui
                .button("Certificate")
                .on_hover_text("the unit's certificate (HTML, print to A4) beside the calibration")
                .clicked()
            {
                out = Some(Action::Certificate(Some(cal.clone())));
            }
        }
        if ui.button("Calibrate the next unit").clicked() {
            out = Some(Action::NextUnit);
        }
    });
    if let Some(a) = crate::gui::pages::device_write::ui(ui, s) {
        out = Some(a);
    }
    out
}

/// A simulated unit's note, in its colour.
fn simulated(ui: &mut egui::Ui, s: &Session, words: &str) {
    if s.data_simulated() {
        ui.colored_label(crate::gui::pages::results::SIMULATED, words);
    }
}

/// Export with several units: the fields, each unit's files (named from its own serial, or why it
/// has none), one write for all, then "Write to the units".
fn units_page(
    ui: &mut egui::Ui,
    s: &Session,
    all: &[&Session],
    st: &mut Settings,
    form: &mut Form,
) -> Option<Action> {
    simulated(ui, s, "Simulated units: the files say so in their notes.");
    fields(ui, st, form, false);
    let first = st.unit_serial.clone();
    let mut out = None;
    ui.label(format!(
        "{} units, each filed under its own serial in {} (a name typed above is not used: each unit is named by its serial), then the batch's summary batch.csv and batch.html beside them:",
        all.len(),
        st.export_dir
    ));
    egui::Grid::new("units files").striped(true).show(ui, |ui| {
        for u in all {
            let name = crate::gui::state::units::name(u, &first);
            ui.strong(&name);
            ui.label(unit_files(u, st, &name));
            ui.end_row();
        }
    });
    let any = all.iter().any(|u| u.fit_accepted());
    if ui
        .add_enabled(any, egui::Button::new("Write the files"))
        .on_disabled_hover_text("no unit's fit is accepted: nothing to export")
        .clicked()
    {
        out = Some(Action::Write);
    }
    if let Some(e) = &s.export_error {
        ui.colored_label(crate::gui::widgets::palette::REJECTED, crate::gui::plain(e));
    }
    // Each unit checked against its own file; once written into a unit, its own output is
    // checked instead (below), not the file applied a second time.
    let exported = all.iter().any(|u| !u.exported.is_empty());
    let written = all.iter().any(|u| {
        matches!(
            u.device,
            Some(crate::gui::state::device::DeviceStage::Written(_))
        )
    });
    if exported
        && !written
        && ui
            .button("Verify the units")
            .on_hover_text(
                "captures the plan again on every unit exported, each checked against its own calibration file",
            )
            .clicked()
    {
        out = Some(Action::StartVerify {
            calibration: s.exported.first().cloned().unwrap_or_default(),
            tolerance: st.tolerance_path.clone(),
            poses_only: false,
        });
    }
    if let Some(a) = crate::gui::pages::device_write::units_ui(ui, all, &first) {
        out = Some(a);
    }
    out
}

/// One unit's files in words: written, to be written (its names), or why none.
fn unit_files(u: &Session, st: &Settings, name: &str) -> String {
    if let Some(e) = &u.export_error {
        return format!("not written: {}", crate::gui::plain(e));
    }
    if !u.exported.is_empty() {
        let names: Vec<String> = u
            .exported
            .iter()
            .map(|f| {
                Path::new(f)
                    .file_name()
                    .map_or(f.clone(), |n| n.to_string_lossy().into_owned())
            })
            .collect();
        return format!("written: {}", names.join(", "));
    }
    if !u.fit_accepted() {
        return "no file: its fit is not accepted (see Results)".into();
    }
    let mut at = st.clone();
    at.unit_serial = name.to_string();
    at.export_name.clear();
    let p = paths(&at);
    let file = |p: &Path| {
        p.file_name()
            .map_or(String::new(), |n| n.to_string_lossy().into_owned())
    };
    format!(
        "files: {}, {}, {}, {}",
        file(&p.cal),
        file(&p.rec),
        file(&p.header),
        file(&p.imucal)
    )
}

/// A name typed by hand that an earlier calibration holds: said before the write refuses it.
fn taken_warning(ui: &mut egui::Ui, st: &Settings, p: &Paths) {
    if st.export_name.trim().is_empty() {
        return;
    }
    if let Some(there) = p.taken() {
        ui.colored_label(
            crate::gui::widgets::palette::REJECTED,
            format!(
                "{} exists already: an earlier calibration's files are never replaced (empty the \
                 file name, or type another)",
                there.display()
            ),
        );
    }
}

/// Method, folder, serial number, operator and notes.
fn fields(ui: &mut egui::Ui, st: &mut Settings, form: &mut Form, free: bool) {
    // A free fit has one method: nothing to choose.
    if !free {
        labelled(ui, "Method for the top-level blocks", |ui| {
            egui::ComboBox::from_id_salt("method")
            .selected_text(crate::gui::pages::results::method_words(st.method))
            .show_ui(ui, |ui| {
                for m in Method::ALL {
                    ui.selectable_value(&mut st.method, m, crate::gui::pages::results::method_words(m));
                }
            })
            .response
            .on_hover_text(
                "the file keeps all three; this one goes into the top-level blocks firmware reads",
            )
        });
    }
    let mut choose = false;
    ui.horizontal(|ui| {
        labelled(ui, "Folder", |ui| {
            ui.text_edit_singleline(&mut st.export_dir)
        });
        choose = ui.button("Choose…").clicked();
    });
    if choose && form.folder_dialog.is_none() {
        pick_folder(form, st.export_dir.clone());
    }
    if let Some(n) = &form.note {
        ui.label(n);
    }
    labelled(ui, "Unit serial number", |ui| {
        ui.text_edit_singleline(&mut st.unit_serial)
    });
    labelled(ui, "File name (empty: serial and date)", |ui| {
        ui.add(
            egui::TextEdit::singleline(&mut st.export_name)
                .hint_text("automatic: never an earlier calibration's name"),
        )
    });
    labelled(ui, "Operator", |ui| {
        ui.text_edit_singleline(&mut st.operator)
    });
    labelled(ui, "Notes", |ui| ui.text_edit_singleline(&mut st.notes));
    crate::gui::pages::records::fields(ui, st);
}

/// A serial number as it can stand in a file name.
pub fn sanitize(s: &str) -> String {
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

/// The recording, with the table's column (`table_dps`) when the stream carried one.
fn write_recording(
    path: &Path,
    samples: &crate::calib::core::samples::Samples,
    table: Option<&[f64]>,
) -> std::io::Result<()> {
    crate::io::files::write_new_with(path, |w| {
        let temperature = samples.has_temp();
        let Some(table) = table else {
            // With `mx,my,mz` when the unit has a magnetometer, as `simulate --mag`.
            let mut csv = if crate::gui::state::free_mag::has_mag(samples) {
                CsvWriter::with_mag(w, temperature)?
            } else {
                CsvWriter::new(w, temperature)?
            };
            for s in samples.readings() {
                csv.write(&s)?;
            }
            return csv.flush();
        };
        let mut csv = CsvWriter::with_table(w, temperature)?;
        for (s, t) in samples.readings().zip(table) {
            csv.write_with_table(&s, *t)?;
        }
        csv.flush()
    })
}
