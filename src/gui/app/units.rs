//! Several units on the one fixture (docs/units.md, "The wizard"): adding a unit on Connect,
//! the card clicked that selects which unit is shown, and the actions that are the fixture's
//! (a pose placed, the simulated table, the capture started or cancelled, the fit) carried out
//! on every unit's session, each on its own samples and tracker.

use super::App;
use crate::calib::sim::Command;
use crate::gui::state::device::DeviceStage;
use crate::gui::state::samples::{BESIDE, HELD};
use crate::gui::state::session::Session;
use crate::gui::state::units::{self, UnitTag};
use crate::gui::state::wizard::{Action, Step};

impl App {
    /// Every unit, the selected one among them, in the order they were added.
    pub fn all_units(&self) -> Vec<&Session> {
        self.units.all(&self.session)
    }

    /// The units beside the selected one.
    pub(super) fn others(&self) -> Vec<&Session> {
        self.units.others.iter().collect()
    }

    /// Every unit's session, the selected one first.
    pub(super) fn each_unit(&mut self) -> impl Iterator<Item = &mut Session> {
        std::iter::once(&mut self.session).chain(self.units.others.iter_mut())
    }

    /// Open one more unit beside those connected: the serial port `port`, or one more
    /// simulated unit (the next seed: its own error model and noise, the same fixture).
    pub(super) fn add_unit(&mut self, port: Option<String>) {
        if self.session.source.is_none() {
            self.session.error = Some("connect the first unit first, then add the others".into());
            return;
        }
        if self.session.rate_table.connected() {
            self.session.error = Some(
                "a rate table is connected: several units are calibrated on the simulated \
                 table or on the poses alone; close the table (1 Connect) to add a unit"
                    .into(),
            );
            return;
        }
        let seed = self.units.next_seed(&self.session);
        let index = self.units.count();
        let sim = port.is_none();
        let mut settings = self.settings.clone();
        settings.use_sim = sim;
        let port = port.map(|p| p.trim().to_string());
        if let Some(p) = &port {
            if let Some(u) = self
                .all_units()
                .iter()
                .find(|u| u.link.as_ref().is_some_and(|l| l.name == *p))
            {
                self.session.error = Some(format!(
                    "{p} is open already (unit {}): give each unit its own port",
                    units::name(u, &self.settings.unit_serial)
                ));
                return;
            }
            settings.port = p.clone();
        }
        let serial = match &port {
            None => units::sim_serial(seed),
            Some(p) => std::path::Path::new(p)
                .file_name()
                .map_or(p.clone(), |n| n.to_string_lossy().into_owned()),
        };
        let mut s = Session::new(self.session.speed);
        // A unit beside the shown one keeps half a minute in memory, the shown one two.
        s.samples.set_bound(BESIDE);
        s.pacing = self.session.pacing;
        s.silence = self.session.silence;
        s.unit = UnitTag {
            index,
            serial: serial.clone(),
            seed,
            port: port.clone(),
        };
        // The first unit is named too, so that every card and file says which unit it is.
        if self.session.unit.serial.is_empty() {
            self.session.unit.serial = if self.session.is_sim() {
                units::sim_serial(self.session.unit.seed)
            } else {
                match self.settings.unit_serial.trim() {
                    "" => "unit 1".into(),
                    t => t.to_string(),
                }
            };
        }
        // One name for a unit everywhere: the serial field (Connect, Export) is the shown unit's.
        self.settings.unit_serial = self.session.unit.serial.clone();
        match s.open(&settings) {
            Ok(()) => {
                name_firmware(&s, &serial);
                name_firmware(&self.session, &self.session.unit.serial.clone());
                if self.session.capture_started {
                    s.restart_capture(self.session.plan.clone());
                }
                self.session.say(format!(
                    "unit {serial} added: {} units on the fixture",
                    index + 1
                ));
                self.session.error = None;
                self.units.others.push(s);
            }
            Err(e) => self.session.error = Some(format!("unit {serial} not added: {e}")),
        }
    }

    /// Show the unit of `index`: its session becomes the selected one.
    pub(super) fn select_unit(&mut self, index: usize) {
        if self.session.unit.index == index {
            return;
        }
        if let Some(k) = self.units.others.iter().position(|s| s.unit.index == index) {
            self.sync_serial();
            std::mem::swap(&mut self.session, &mut self.units.others[k]);
            self.units.others[k].samples.set_bound(BESIDE);
            self.session.samples.set_bound(HELD);
            // The serial field is the shown unit's, and so is Verify's calibration file.
            self.settings.unit_serial = self.session.unit.serial.clone();
            if let Some(cal) = self.session.exported.first() {
                self.settings.verify_path = cal.clone();
            }
            // The plots start again from the selected unit's stream.
            self.forms.capture = Default::default();
            self.forms.results = Default::default();
        }
    }

    /// With several units, the serial field (Connect, Export) names the shown unit: what is
    /// typed there is its serial, on its card, its files and its records.
    pub(super) fn sync_serial(&mut self) {
        if self.units.several() {
            self.session.unit.serial = self.settings.unit_serial.trim().to_string();
        }
    }

    /// The fixture's actions, carried out on the units beside the selected one (the selected
    /// one's effect is [`App::effect`]'s).
    pub(super) fn others_effect(&mut self, action: &Action, step: Step) {
        if !self.units.several() {
            return;
        }
        let settings = self.settings.clone();
        match action {
            Action::Open => {
                for o in &mut self.units.others {
                    if o.source.is_none() {
                        let mut st = settings.clone();
                        st.use_sim = o.unit.port.is_none();
                        if let Some(p) = &o.unit.port {
                            st.port = p.clone();
                        }
                        o.error = o.open(&st).err().map(|e| e.to_string());
                    }
                }
            }
            Action::Disconnect { keep } => {
                for o in &mut self.units.others {
                    o.close(*keep);
                }
                if !keep {
                    self.units.others.clear();
                    self.session.unit = UnitTag::default();
                }
            }
            Action::Cancel if step == Step::Connect => {
                for o in &mut self.units.others {
                    o.close(false);
                }
                self.units.others.clear();
                self.session.unit = UnitTag::default();
            }
            Action::Cancel => {
                for o in &mut self.units.others {
                    super::cancel(o, step);
                }
            }
            Action::StartPoses(plan) if self.session.capture_started => {
                for o in &mut self.units.others {
                    o.verify = None;
                    o.calibrated = None;
                    o.exported.clear();
                    o.restart_capture((**plan).clone());
                    o.error = None;
                }
            }
            _ => self.each_other(action),
        }
    }

    /// The actions that act on each unit alike.
    fn each_other(&mut self, action: &Action) {
        for o in &mut self.units.others {
            match action {
                Action::Place(p) => o.command(Command::Pose(*p)),
                Action::Redo(k) => o.redo(*k),
                Action::UndoRedo => o.undo_redo(),
                Action::CaptureAgain(k) => o.capture_again(*k),
                Action::TableStep => o.table_step(),
                Action::RunTable => o.table_auto = true,
                Action::StopTable => o.stop_table(),
                Action::Refit => o.start_fit(),
                _ => {}
            }
        }
    }
}

impl App {
    /// Export with several units: every unit whose fit is accepted written under its own
    /// serial (the single export's names: never over an earlier file), then the batch's
    /// summary `batch.csv` (`io::batch`, as `memscal calibrate` writes it) beside them, one row
    /// per unit whatever its end.
    pub(super) fn write_units(&mut self) {
        let settings = self.settings.clone();
        let first = settings.unit_serial.clone();
        let mut rows = Vec::new();
        let mut written = Vec::new();
        for s in self.each_unit() {
            let serial = units::name(s, &first);
            let mut st = settings.clone();
            st.unit_serial = serial.clone();
            // A name typed on the page is one unit's: each unit is named by its serial.
            st.export_name.clear();
            let port = s.link.as_ref().map_or(String::new(), |l| l.name.clone());
            if s.fit_accepted() {
                super::write(s, &st);
            }
            rows.push(batch_row(s, &serial, &port, &st));
            if let Some(e) = &s.export_error {
                written.push(format!("{serial}: {e}"));
            } else if let Some(f) = s.exported.first() {
                written.push(format!("{serial}: {f}"));
            }
        }
        rows.sort_by(|a, b| a.serial.cmp(&b.serial));
        let dir = std::path::Path::new(&settings.export_dir);
        let summary =
            std::fs::create_dir_all(dir).and_then(|()| crate::io::batch::write(dir, &rows));
        match summary {
            Ok(p) => {
                self.session.say(format!(
                    "the batch's summary {}: {} units ({})",
                    p.display(),
                    rows.len(),
                    written.join("; ")
                ));
                self.units.batch = Some(p);
            }
            Err(e) => {
                self.session.error = Some(format!(
                    "the batch's summary was not written in {}: {e}; each unit's files are as \
                     listed in the log",
                    dir.display()
                ))
            }
        }
    }
}

/// A unit's row of the batch's summary: its files when exported, else why not.
fn batch_row(
    s: &Session,
    serial: &str,
    port: &str,
    st: &crate::gui::state::settings::Settings,
) -> crate::io::batch::Row {
    use crate::io::batch::Row;
    let cal = s.exported.first().map(std::path::PathBuf::from);
    let rec = s
        .exported
        .get(1)
        .map(std::path::PathBuf::from)
        .unwrap_or_default();
    let file = cal
        .as_ref()
        .and_then(|p| std::fs::read_to_string(p).ok())
        .and_then(|j| crate::io::calfile::CalibrationFile::from_json(&j).ok());
    if let (Some(cal), Some(file)) = (&cal, &file) {
        return Row::passed(serial, port, file, cal, &rec);
    }
    let r = units::result_row(s, st.method, &st.unit_serial);
    let status = match r.status {
        "PASS" | "FAIL" | "refused" => r.status,
        _ => "failed",
    };
    let why = match (&s.export_error, status) {
        (Some(e), "PASS") => format!("not exported: {e}"),
        (_, "PASS") => "not exported".into(),
        (_, "failed") => format!("no calibration: {}", r.status),
        _ => r.worst.clone(),
    };
    Row {
        serial: serial.into(),
        port: port.into(),
        status: if status == "PASS" { "failed" } else { status },
        why,
        worst: r.worst,
        of_limit: r.of_limit,
        residual: r.residual,
        files: (None, rec),
    }
}

/// A simulated unit's firmware told its serial (`MC INFO`), as the card names it.
fn name_firmware(s: &Session, serial: &str) {
    if let Some(crate::gui::state::source::Source::Sim(sim)) = &s.source {
        sim.name_firmware(serial);
    }
}

/// The settings one unit's work is filed under: with several units, its own serial (its files,
/// its history records); one unit alone keeps the page's.
pub(super) fn settings_for(
    settings: &crate::gui::state::settings::Settings,
    s: &Session,
    several: bool,
) -> crate::gui::state::settings::Settings {
    let mut st = settings.clone();
    if several {
        st.unit_serial = units::name(s, &settings.unit_serial);
        st.export_name.clear();
    }
    st
}

impl App {
    /// The actions that, with several units, are every unit's and not the shown one's alone:
    /// the export, the writes into the units, Verify. Whether `action` was one.
    pub(super) fn units_effect(&mut self, action: &Action) -> bool {
        if !self.units.several() {
            return false;
        }
        match action {
            Action::Write => self.write_units(),
            Action::StartVerify {
                tolerance,
                poses_only,
                ..
            } => self.units_verify(tolerance, *poses_only, false),
            Action::VerifyOnUnit => {
                let tolerance = self.settings.tolerance_path.clone();
                self.units_verify(&tolerance, false, true)
            }
            Action::DevicePreview => self.units_device_preview(),
            Action::DeviceWrite => self.units_device_write(),
            Action::DeviceCancel => self.units_device_cancel(),
            _ => return false,
        }
        true
    }

    /// "Write to the units…": each unit with a calibration exported and not yet written has its
    /// own preview read from its own device (what it holds, what would be written).
    pub(super) fn units_device_preview(&mut self) {
        for s in self.each_unit() {
            let done = matches!(s.device, Some(DeviceStage::Written(_)));
            if done || s.exported.is_empty() || !s.can_write_device() {
                continue;
            }
            s.device_preview();
        }
    }

    /// Each previewed unit written into its own device (its backup first, every value read
    /// back, what was changed put back on a failure), recorded under its own serial. One unit's
    /// failure is that unit's: the others are written, and the log names it.
    pub(super) fn units_device_write(&mut self) {
        let settings = self.settings.clone();
        let (mut written, mut failed) = (Vec::new(), Vec::new());
        for s in self.each_unit() {
            if !matches!(s.device, Some(DeviceStage::Preview(_))) {
                continue;
            }
            let st = settings_for(&settings, s, true);
            s.device_write();
            crate::gui::pages::records::record_device_write(s, &st);
            match &s.device {
                Some(DeviceStage::Written(_)) => written.push(st.unit_serial),
                Some(DeviceStage::Failed(f)) => failed.push(format!(
                    "{} NOT written ({}): {}",
                    st.unit_serial,
                    f.cause,
                    crate::gui::pages::device_write::what_to_do(&f.rows)
                )),
                _ => {}
            }
        }
        written.sort();
        let mut line = format!(
            "written into {} of {} units ({})",
            written.len(),
            written.len() + failed.len(),
            written.join(", ")
        );
        for f in &failed {
            line.push_str("; ");
            line.push_str(f);
        }
        self.session.say(line);
        if !failed.is_empty() {
            self.session.error = Some(failed.join("; "));
        }
    }

    /// "Do not write": every preview set aside, the writes done stay done.
    pub(super) fn units_device_cancel(&mut self) {
        for s in self.each_unit() {
            if matches!(s.device, Some(DeviceStage::Preview(_))) {
                s.device = None;
            }
        }
    }

    /// Verify runs the batch again: every unit with a calibration exported captures the plan
    /// again, each checked against its own file (`on_unit`: each unit written checked on its
    /// own output, nothing applied, the rate steps with the poses). A unit with nothing to
    /// verify is said and left as it is.
    pub(super) fn units_verify(&mut self, tolerance: &str, poses_only: bool, on_unit: bool) {
        let settings = self.settings.clone();
        let mut left = Vec::new();
        for s in self.each_unit() {
            let st = settings_for(&settings, s, true);
            let written = matches!(s.device, Some(DeviceStage::Written(_)));
            let Some(cal) = s.exported.first().cloned().filter(|_| written || !on_unit) else {
                left.push(st.unit_serial);
                continue;
            };
            if on_unit {
                super::start_verify(s, &cal, tolerance, poses_only);
                super::on_unit(s);
            } else {
                super::verify_file(s, &st, &cal, tolerance, poses_only);
            }
        }
        if !left.is_empty() {
            left.sort();
            let why = match on_unit {
                true => "nothing was written into it",
                false => "no calibration exported for it",
            };
            self.session.say(format!(
                "not verified: {} ({why}); the others are each checked against their own \
                 calibration",
                left.join(", ")
            ));
        }
    }
}
