//! The wizard's window: the step tabs, the page of the current step, the navigation bar and the
//! log. Pages only read the session and return an [`Action`]; this file carries it out and asks
//! [`wizard::next`] for the step that follows.

use crate::gui::state::session::{FitState, Session};
use crate::gui::state::settings::Settings;
use crate::gui::state::wizard::{self, Action, Effect, Step};
use std::time::Duration;

mod keep;
mod units;

/// Each page's own state that is not kept between runs.
#[derive(Default)]
pub struct Forms {
    /// The Connect page's list of serial ports, as last listed.
    pub connect: crate::gui::pages::connect::Form,
    /// The Plan page's last load or save error.
    pub plan: crate::gui::pages::plan_step::Form,
    /// The capture pages' paused time plots and their spectra.
    pub capture: crate::gui::pages::poses::Form,
    /// The Results page's in-sample card and the unit's previous calibration, cached.
    pub results: crate::gui::pages::results::Form,
    /// The Export page's folder dialog and what it said.
    pub export: crate::gui::pages::export::Form,
    /// The Noise step's hold or recording, its worker and its curves.
    pub noise: crate::gui::pages::noise_step::Form,
    /// The free plan's capture page: its worker and what it was fed.
    pub free: crate::gui::pages::free_step::Form,
    /// The Verify page's recording and its check.
    pub verify: crate::gui::pages::verify::Form,
}

/// The whole wizard.
pub struct App {
    /// Kept between runs.
    pub settings: Settings,
    /// The page shown: changed only by [`App::apply`], as [`wizard::next`] says.
    step: Step,
    /// The unit being calibrated (the one selected, when several are).
    pub session: Session,
    /// The units beside it on the fixture, when several are calibrated together.
    pub units: crate::gui::state::units::Units,
    /// Each page's own form state, apart from the session.
    pub forms: Forms,
    /// Drives the wizard by itself (demonstrations, screenshots).
    pub autopilot: Option<crate::gui::autopilot::Autopilot>,
    /// The Disconnect button was pressed: keep or discard what was captured?
    asking_disconnect: bool,
    /// Cancel was pressed: really drop the captures?
    asking_cancel: bool,
    /// The capture's recording on disk, the close question and the offer at the start.
    keep: keep::Keeping,
}

/// Repaint period of a live page while a unit streams: 12 frames a second. Live plots need
/// 10–15 redraws a second to read as moving; at 30 the window cost a whole core under software
/// OpenGL (a lab PC without a GPU, a remote desktop), most of it the rasteriser's.
pub const STREAMING: Duration = Duration::from_millis(83);

/// Repaint period of the other pages while a unit streams: they only need the samples drained
/// (the reader holds 10 s) and a status line kept current.
pub const DRAINING: Duration = Duration::from_millis(500);

impl App {
    /// A wizard on the Connect page with these settings.
    pub fn new(settings: Settings, speed: f64) -> App {
        App {
            settings,
            step: Step::Connect,
            session: Session::new(speed),
            units: Default::default(),
            forms: Forms::default(),
            autopilot: None,
            asking_disconnect: false,
            asking_cancel: false,
            keep: keep::Keeping::default(),
        }
    }

    /// The page shown.
    pub fn step(&self) -> Step {
        self.step
    }

    /// Show `step` directly, past the wizard's checks: for benches and UI tests that build a
    /// session by hand (the wizard itself moves only through [`App::apply`]).
    pub fn show_page(&mut self, step: Step) {
        self.step = step;
    }

    /// Carry out `action`, then go where [`wizard::next`] says.
    pub fn apply(&mut self, action: Action) {
        let discards = match action {
            Action::Cancel => self.step != Step::Connect || self.session.capture_started,
            Action::Disconnect { keep } => !keep,
            _ => false,
        };
        if discards {
            self.discarding();
        }
        self.take_up(&action);
        let refused = self.refused_for_units(&action);
        if !refused {
            self.effect(&action);
            self.others_effect(&action, self.step);
        }
        let t = wizard::next_units(self.step, &self.session, &self.others(), &action);
        self.step = t.to;
        for e in t.effects {
            let settings = self.settings.clone();
            let several = self.units.several();
            for s in self.each_unit() {
                // Each unit's verification is recorded under its own serial.
                let st = units::settings_for(&settings, s, several);
                carry_out(s, &st, e);
            }
        }
        let step = self.step;
        for s in self.each_unit() {
            s.table_left_for(step);
        }
    }

    /// An action that several units refuse (a plan of one unit at a time), said as an error.
    fn refused_for_units(&mut self, action: &Action) -> bool {
        let Action::StartPoses(plan) = action else {
            return false;
        };
        let Some(why) = self
            .units
            .several()
            .then(|| crate::gui::state::units::not_offered(plan))
            .flatten()
        else {
            return false;
        };
        self.session.error = Some(format!(
            "not started: {why}; {}",
            crate::gui::state::units::OFFERED
        ));
        true
    }

    fn effect(&mut self, action: &Action) {
        if self.units_effect(action) {
            return;
        }
        let s = &mut self.session;
        match action {
            Action::Open => {
                if s.source.is_some() {
                    s.close(false);
                }
                s.error = s.open(&self.settings).err().map(|e| e.to_string());
                open_chosen_table(s, &self.settings.table);
            }
            Action::OpenTable(_)
            | Action::CloseTable
            | Action::RunTableSteps(_)
            | Action::PauseTableSteps
            | Action::SkipTableStep
            | Action::StopTableNow => table_effect(s, action),
            Action::Disconnect { keep } => {
                self.forms.noise.disconnected(*keep, s.samples.len());
                s.close(*keep);
            }
            Action::Cancel => cancel(s, self.step),
            Action::StartPoses(plan) => {
                s.verify = None;
                s.calibrated = None;
                s.exported.clear();
                s.restart_capture((**plan).clone());
                s.error = None;
                held_before_capture(s, &self.settings);
            }
            Action::OnTop => s.calibrate_on_top(),
            Action::ResetUnit => reset_unit(s, &self.settings),
            Action::Place(p) => s.command(crate::calib::sim::Command::Pose(*p)),
            Action::Redo(k) => s.redo(*k),
            Action::UndoRedo => s.undo_redo(),
            Action::CaptureAgain(k) => s.capture_again(*k),
            Action::TableStep => s.table_step(),
            Action::RunTable => s.table_auto = true,
            Action::StopTable => s.stop_table(),
            Action::Oscillate => s.oscillate(),
            Action::RunOscillations => s.dynstep.auto = true,
            Action::Refit => s.start_fit(),
            Action::SetChamber(t) => s.command(crate::calib::sim::Command::Chamber(*t)),
            Action::NextPlateau => s.next_plateau(),
            Action::TurnFree { clip_gyro } => crate::gui::pages::free_step::turn(s, *clip_gyro),
            Action::Write => write(s, &self.settings),
            Action::Certificate(Some(c)) => {
                crate::gui::pages::records::certificate(s, &self.settings, c)
            }
            // Before Export, a look at the certificate: nothing exported, nothing recorded.
            Action::Certificate(None) => certificate_preview(s, &self.settings),
            Action::ExportAndVerify => {
                write(s, &self.settings);
                if let Some(cal) = s.exported.first().cloned() {
                    let tolerance = self.settings.tolerance_path.clone();
                    self.effect(&Action::StartVerify {
                        calibration: cal,
                        tolerance,
                        poses_only: false,
                    });
                }
            }
            Action::StartVerify {
                calibration,
                tolerance,
                poses_only,
            } => verify_file(s, &self.settings, calibration, tolerance, *poses_only),
            Action::NextUnit => next_unit(s, &mut self.settings),
            Action::DevicePreview => s.device_preview(),
            Action::DeviceWrite => {
                s.device_write();
                crate::gui::pages::records::record_device_write(s, &self.settings);
            }
            Action::DeviceCancel => s.device = None,
            Action::VerifyOnUnit => {
                if let Some(cal) = s.exported.first().cloned() {
                    let tolerance = self.settings.tolerance_path.clone();
                    // The plan again, its rate steps with it: the gyroscope's scales and
                    // misalignments written into the unit are checked too.
                    start_verify(s, &cal, &tolerance, false);
                    on_unit(s);
                }
            }
            Action::UseNoise(n) => use_noise(s, n),
            Action::AddUnit(port) => self.add_unit(port.clone()),
            Action::SelectUnit(k) => self.select_unit(*k),
            Action::FitHandHeld(h) => s.fit_hand_held(h),
            Action::GoTo(_)
            | Action::Resume
            | Action::KeepUnfinished
            | Action::Back
            | Action::Continue
            | Action::PosesDone
            | Action::RatesDone
            | Action::DynamicDone
            | Action::ToExport => {}
        }
    }

    /// Wait until the background work has caught up with what the last frame sent: the UI
    /// tests step frames with it, so their pace is the frame's and not the machine's.
    #[cfg(test)]
    pub(crate) fn settle(&mut self) {
        for s in self.each_unit() {
            s.settle();
        }
        self.forms.free.settle();
        crate::gui::pages::noise_step::settle(&self.forms.noise);
    }

    /// The work of every pass, whether the window is shown or not: samples, tracking, fits,
    /// the autopilot. Asks for the next pass only when something is under way.
    pub fn background(&mut self, ctx: &egui::Context) {
        // A free plan has no poses for the segment tracker: its page follows the windows.
        // Nor while the capture waits for the word on what the unit holds.
        let step = self.step;
        for s in self.each_unit() {
            let capturing =
                matches!(step, Step::Poses | Step::Rates) && !s.plan.is_free() && !s.held_pending();
            s.background(capturing);
        }
        if self.step == Step::Dynamic {
            self.session.dynamic_background();
        }
        self.keep_recording();
        if let Some(mut pilot) = self.autopilot.take() {
            if let Some(a) = pilot.drive(self.step, &self.session, &self.settings) {
                self.apply(a);
            }
            self.autopilot = Some(pilot);
        }
        let busy =
            matches!(self.session.fit, FitState::Running(_)) || self.forms.export.dialog_open();
        // Live pages follow the unit at 12 frames a second; the others only need the samples
        // drained (the reader holds 10 s), which two passes a second do.
        let live = matches!(
            self.step,
            Step::Connect | Step::Poses | Step::Rates | Step::Dynamic
        );
        if self.session.source.is_some() && live {
            ctx.request_repaint_after(STREAMING);
        } else if self.session.source.is_some() {
            ctx.request_repaint_after(DRAINING);
        } else if busy || self.autopilot.is_some() {
            ctx.request_repaint_after(Duration::from_millis(100));
        }
    }

    /// The whole window's content (also what the UI tests drive).
    pub fn show(&mut self, ui: &mut egui::Ui) {
        if ui.ctx().input(|i| i.viewport().close_requested()) {
            self.session.stop_table_now("the window is closing");
        }
        self.on_close_request(ui.ctx());
        let mut actions = Vec::new();
        // The panels leave their fill to the frame's clear ([`App::clear_color`]): under
        // software OpenGL a fill is a pass of the rasteriser over the whole window, every frame.
        let style = ui.style().clone();
        let bare = egui::Frame::side_top_panel(&style).fill(egui::Color32::TRANSPARENT);
        egui::Panel::top("steps").frame(bare).show(ui, |ui| {
            actions.extend(self.tabs(ui));
            actions.extend(self.disconnect_bar(ui));
            actions.extend(crate::gui::widgets::table_bar::show(ui, &self.session));
            // Always one row, empty or not, so the page below does not jump under the mouse.
            let error = self.session.error.clone().unwrap_or_default();
            ui.horizontal(|ui| {
                ui.set_min_height(crate::gui::widgets::palette::ROW);
                ui.colored_label(
                    crate::gui::widgets::palette::REJECTED,
                    crate::gui::plain(&error),
                );
            });
        });
        egui::Panel::bottom("log").frame(bare).show(ui, |ui| {
            actions.extend(self.nav_bar(ui));
            ui.separator();
            crate::gui::widgets::status_log::show(ui, &self.session.log);
        });
        let central = egui::Frame::central_panel(&style).fill(egui::Color32::TRANSPARENT);
        egui::CentralPanel::default().frame(central).show(ui, |ui| {
            crate::gui::widgets::form::page_scroll(ui, self.step).show(ui, |ui| {
                if self.step == Step::Connect {
                    actions.extend(self.resume_offer(ui));
                }
                actions.extend(self.page(ui));
            });
        });
        self.close_question(&ui.ctx().clone());
        self.sync_serial();
        for a in actions {
            self.apply(a);
        }
    }

    fn page(&mut self, ui: &mut egui::Ui) -> Option<Action> {
        let all = self.units.all(&self.session);
        let (s, st, f) = (&self.session, &mut self.settings, &mut self.forms);
        let mut strip = None;
        if all.len() > 1 {
            if matches!(self.step, Step::Poses | Step::Rates | Step::Dynamic) {
                strip = crate::gui::widgets::units::strip(ui, &all, s.unit.index, &st.unit_serial);
            }
            if self.step == Step::Results {
                let rows: Vec<_> = all
                    .iter()
                    .map(|u| crate::gui::state::units::result_row(u, st.method, &st.unit_serial))
                    .collect();
                strip = crate::gui::widgets::units::results_table(ui, &rows, s.unit.index);
            }
            if self.step == Step::Verify {
                let rows: Vec<_> = all
                    .iter()
                    .map(|u| crate::gui::state::units::verify_row(u, &st.unit_serial))
                    .collect();
                strip = crate::gui::widgets::units::verify_table(ui, &rows, s.unit.index);
            }
            if self.step == Step::Plan {
                ui.colored_label(
                    crate::gui::widgets::palette::HOLDING,
                    format!("{} units: {}", all.len(), crate::gui::state::units::OFFERED),
                );
            }
        }
        let others: Vec<&Session> = self.units.others.iter().collect();
        let page = match self.step {
            Step::Connect => crate::gui::pages::connect::ui(ui, s, &all, st, &mut f.connect),
            Step::Plan => crate::gui::pages::plan_step::ui(ui, s, st, &mut f.plan),
            Step::Poses if s.plan.is_free() => crate::gui::pages::free_step::ui(ui, s, &mut f.free),
            Step::Poses => crate::gui::pages::poses::ui(ui, s, &others, st, &mut f.capture),
            Step::Rates => crate::gui::pages::rates::ui(ui, s, st, &mut f.capture),
            Step::Dynamic => crate::gui::pages::dynamic_step::ui(ui, s),
            Step::Results => crate::gui::pages::results::ui(ui, s, st, &mut f.results),
            Step::Export => crate::gui::pages::export::ui(ui, s, &all, st, &mut f.export),
            Step::Verify => {
                crate::gui::pages::verify::ui(ui, s, !others.is_empty(), st, &mut f.verify)
            }
            Step::Noise => crate::gui::pages::noise_step::ui(ui, s, st, &mut f.noise),
        };
        strip.or(page)
    }

    /// One tab per step: those reached before go back to it; the others are greyed.
    fn tabs(&self, ui: &mut egui::Ui) -> Option<Action> {
        let mut out = None;
        let s = &self.session;
        // Before the capture starts, the tabs follow the plan chosen on the Plan page (a
        // loaded plan without [dynamic] has no oscillating table), then the plan captured.
        let dynamic = if s.capture_started {
            s.plan.dynamic.is_some()
        } else {
            self.settings.dynamic.is_some()
        };
        ui.horizontal(|ui| {
            for step in Step::ALL
                .into_iter()
                .filter(|t| *t != Step::Dynamic || dynamic)
            {
                let current = step == self.step;
                let open = wizard::reachable(step, s);
                let title = match step {
                    Step::Poses if s.plan.is_free() => {
                        crate::gui::pages::free_step::TAB.to_string()
                    }
                    Step::Poses | Step::Rates | Step::Dynamic
                        if s.verifying() && s.source.is_some() =>
                    {
                        format!("{} (verification)", step.title())
                    }
                    _ => step.title().to_string(),
                };
                let b = ui
                    .add_enabled(open || current, egui::Button::new(title).selected(current))
                    .on_disabled_hover_text(wizard::why_closed(step, s));
                if b.clicked() && !current {
                    out = Some(Action::GoTo(step));
                }
            }
        });
        out
    }

    /// Disconnect, with the question of what to keep.
    fn disconnect_bar(&mut self, ui: &mut egui::Ui) -> Option<Action> {
        if self.session.source.is_none() || self.step == Step::Connect {
            self.asking_disconnect = false;
            return None;
        }
        let mut out = None;
        ui.horizontal(|ui| {
            ui.label(crate::gui::plain(&self.session.connection));
            if !self.asking_disconnect {
                if ui.button("Disconnect").clicked() {
                    // One question at a time.
                    self.asking_disconnect = true;
                    self.asking_cancel = false;
                }
                return;
            }
            // Poses and rate steps, and the oscillations beside them.
            let n = self.session.tracker.captured.len() + self.session.dynstep.captured.len();
            let what = if n == 1 {
                "1 capture".to_string()
            } else {
                format!("{n} captures")
            };
            let whose = if self.session.verifying() {
                "the verification capture"
            } else {
                "the calibration capture"
            };
            let noise = self
                .forms
                .noise
                .unsaved_hold_s()
                .map_or(String::new(), |h| {
                    format!(
                        " and the noise hold ({}, its files not written)",
                        crate::gui::pages::noise_step::minutes(h)
                    )
                });
            ui.label(format!(
                "Disconnect: keep or discard {whose} ({what}){noise}?"
            ));
            if ui.button("Keep and disconnect").clicked() {
                out = Some(Action::Disconnect { keep: true });
            }
            if ui.button("Discard and disconnect").clicked() {
                out = Some(Action::Disconnect { keep: false });
            }
            if ui.button("Stay connected").clicked() {
                self.asking_disconnect = false;
            }
        });
        if out.is_some() {
            self.asking_disconnect = false;
        }
        out
    }

    /// Back and Cancel, on every step; Cancel asks first.
    fn nav_bar(&mut self, ui: &mut egui::Ui) -> Option<Action> {
        let mut out = None;
        ui.horizontal(|ui| {
            let first = self.step == Step::Connect;
            if ui
                .add_enabled(!first, egui::Button::new("Back"))
                .on_hover_text("the previous step; nothing captured is lost")
                .on_disabled_hover_text("this is the first step")
                .clicked()
            {
                out = Some(Action::Back);
            }
            if !self.asking_cancel {
                let can = self.session.source.is_some() || self.session.capture_started;
                if ui
                    .add_enabled(can, egui::Button::new("Cancel"))
                    .on_hover_text("drop this unit's captures and start again from the plan")
                    .on_disabled_hover_text(
                        "nothing to cancel: no unit connected, nothing captured",
                    )
                    .clicked()
                {
                    self.asking_cancel = true;
                    self.asking_disconnect = false;
                }
                return;
            }
            ui.label(cancel_question(&self.session));
            if ui.button("Yes, discard").clicked() {
                out = Some(Action::Cancel);
                self.asking_cancel = false;
            }
            if ui.button("No, go on").clicked() {
                self.asking_cancel = false;
            }
        });
        out
    }
}

/// The work a step change carries on one unit (decided by [`wizard::next`], so its guard is
/// there).
fn carry_out(s: &mut Session, settings: &Settings, effect: Effect) {
    match effect {
        Effect::FinishCapture => finish_capture(s, settings),
        Effect::StopTableAuto => s.table_auto = false,
        Effect::StopOscillationsAuto => s.dynstep.auto = false,
        Effect::FitOnArrival => {
            if !s.results_kept() && matches!(s.fit, FitState::Idle) {
                s.start_fit();
            }
        }
    }
}

/// Cancel: on Connect the port is closed; elsewhere the captures are discarded.
fn cancel(s: &mut Session, step: Step) {
    if step == Step::Connect {
        s.close(false);
    } else {
        s.verify = None;
        s.calibrated = None;
        s.restart_capture(s.plan.clone());
        s.capture_started = false;
        s.say("cancelled: the captures were discarded".into());
    }
}

/// With the unit just opened, the rate table chosen on Connect, if one is.
fn open_chosen_table(s: &mut Session, table: &crate::gui::state::table::TableChoice) {
    if table.enabled && s.error.is_none() {
        table_effect(s, &Action::OpenTable(Box::new(table.clone())));
    }
}

/// The rate table's actions, carried out on the session (docs/table.md, "The wizard").
fn table_effect(s: &mut Session, action: &Action) {
    match action {
        Action::OpenTable(c) => s.error = s.open_table(c).err().map(|e| e.to_string()),
        Action::CloseTable => s.close_table("closed on 1 Connect"),
        Action::RunTableSteps(kind) => s.run_table_steps(*kind),
        Action::PauseTableSteps => s.pause_table_steps(),
        Action::SkipTableStep => s.skip_table_step(),
        Action::StopTableNow => s.stop_table_now("Stop the table, or Esc"),
        _ => {}
    }
}

/// What Cancel asks: which capture goes, and what stays.
pub fn cancel_question(s: &Session) -> String {
    match &s.verify {
        Some(v) => format!(
            "Cancel the verification of {} and discard its capture? The calibration's files stay as written.",
            v.source
        ),
        None => "Cancel this calibration and discard its captures?".into(),
    }
}

/// Before a calibration capture: what the unit holds (read from it), or what the history says
/// was written into this serial when the unit cannot be read here.
fn held_before_capture(s: &mut Session, settings: &Settings) {
    if s.verifying() || s.read_unit_held() {
        return;
    }
    if let Some((when, sha256)) =
        crate::gui::pages::records::last_device_write(settings, &settings.unit_serial)
    {
        s.held = Some(crate::gui::state::held::Held {
            correction: None,
            source: crate::gui::state::held::HeldSource::History { when, sha256 },
        });
    }
}

/// The certificate of the fit as it would be exported, written into a temporary folder with
/// the calibration's JSON alone: a view, until Export writes the files and the record.
fn certificate_preview(s: &mut Session, settings: &Settings) {
    let dir = std::env::temp_dir().join("memscal-certificate-preview");
    let page = crate::gui::pages::export::preview_file(s, settings, &dir)
        .map_err(|e| e.to_string())
        .and_then(|cal| {
            crate::gui::pages::records::write_certificate(
                &cal.display().to_string(),
                &settings.tolerance_path,
            )
            .map_err(|e| e.to_string())
        });
    match page {
        Ok((p, _)) => {
            s.say(format!(
                "certificate to look at: {} (nothing exported or recorded yet: 6 Export writes \
                 the files and the record)",
                p.display()
            ));
            s.error = None;
        }
        Err(e) => s.error = Some(format!("no certificate: {e}")),
    }
}

/// Write the files and keep their names, or the error. One fit is one record: the fit just
/// exported is not written again (its files and record stand).
fn write(s: &mut Session, settings: &Settings) {
    let this = (s.fit_count, settings.unit_serial.clone(), settings.method);
    if !s.exported.is_empty() && s.exported_fit.as_ref() == Some(&this) {
        s.export_error = Some(format!(
            "nothing written: this fit is exported already as {} (one fit, one record); \
             capture again for a new calibration",
            s.exported[0]
        ));
        return;
    }
    match crate::gui::pages::export::write_files(s, settings) {
        Ok(files) => {
            s.say(format!("written: {}", files.join(", ")));
            s.exported = files;
            s.exported_fit = Some(this);
            s.device = None;
            s.error = None;
            s.export_error = None;
            crate::gui::pages::records::record_export(s, settings);
        }
        Err(e) => s.export_error = Some(e.to_string()),
    }
}

/// The capture is complete (or the technician goes on with what there is): the checks of a
/// verification, or the fit.
fn finish_capture(s: &mut Session, settings: &Settings) {
    if s.verifying() {
        s.finish_verify();
        crate::gui::pages::records::record_verification(s, settings);
    } else {
        s.start_fit();
    }
}

impl eframe::App for App {
    fn logic(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
        self.background(ctx);
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        // The demonstration's settings (its temporary folder) are not the bench's.
        if self.autopilot.is_some() {
            return;
        }
        eframe::set_value(storage, eframe::APP_KEY, &self.settings);
    }

    /// The panels' colour, cleared once per frame instead of filled by each panel.
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.panel_fill.to_normalized_gamma_f32()
    }
}

/// Load the calibration to verify and capture the plan it was made on again (its six poses
/// alone when `poses_only`), keeping the calibration's own results apart.
fn start_verify(s: &mut Session, calibration: &str, tolerance: &str, poses_only: bool) {
    match crate::gui::state::verify::VerifyState::load(calibration, tolerance) {
        Ok(mut state) => {
            // The plan the unit was calibrated on, whatever an earlier check used.
            let plan = s
                .verify
                .as_ref()
                .and_then(|v| v.calibration_plan.clone())
                .unwrap_or_else(|| s.plan.clone());
            let mut check = plan.clone();
            if poses_only {
                check.gyroscope = None;
                // A calibration by hand has no poses of its own: its quick check is the
                // fixture's six (at the plan's gravity), as the button says.
                if check.is_free() {
                    let mut six = crate::calib::plan::Plan::quick();
                    six.gyroscope = None;
                    six.gravity_mps2 = Some(check.gravity());
                    check = six;
                }
            }
            state.calibration_plan = Some(plan);
            let what = if poses_only {
                "the six poses"
            } else {
                "the plan"
            };
            s.say(format!(
                "verification of {}: capture {what} again",
                state.source
            ));
            s.keep_calibration();
            s.verify = Some(state);
            s.restart_capture(check);
            s.error = None;
        }
        Err(e) => s.error = Some(e.to_string()),
    }
}

/// Start verifying `calibration`; a copy the unit holds already is checked on its own output.
fn verify_file(
    s: &mut Session,
    st: &Settings,
    calibration: &str,
    tolerance: &str,
    poses_only: bool,
) {
    start_verify(s, calibration, tolerance, poses_only);
    if let Some(why) = copy_in_unit(s, st, calibration) {
        on_unit(s);
        s.say(format!(
            "{calibration} is in the unit already ({why}): its own output is checked, the file \
             is not applied a second time"
        ));
    }
}

/// The Noise step's curves for this unit's calibration.
fn use_noise(s: &mut Session, n: &crate::io::noisefile::NoiseFile) {
    if s.noise.is_none() {
        s.say(format!(
            "noise: the calibration's 1σ will read each segment mean's noise from the curves of \
             {} (kept for this unit)",
            n.recording
        ));
    }
    s.noise = Some(Box::new(n.clone()));
}

/// Reset the unit's correction before the capture, its values saved in the export folder.
fn reset_unit(s: &mut Session, st: &Settings) {
    let serial = crate::gui::pages::export::sanitize(&st.unit_serial);
    let cal = std::path::Path::new(&st.export_dir).join(format!("{serial}.json"));
    let backup = crate::io::device::backup_path(&cal, crate::io::device::Firmware::Memscal, 0);
    s.reset_unit(&backup);
}

/// Whether the unit applies the calibration in `cal` already, and how that is known: the values
/// read from the unit are the file's, or (a unit the wizard cannot read) the history's last
/// write into this serial is this file. `None` when it does not, or nothing says so.
fn copy_in_unit(s: &mut Session, settings: &Settings, cal: &str) -> Option<String> {
    if s.verify.as_ref().is_none_or(|v| v.on_unit) {
        return None;
    }
    if let Some(read) = s.unit_correction() {
        let held = read.ok()?;
        let file = crate::io::formats::load::from_file(std::path::Path::new(cal)).ok()?;
        let same = (held.accel.params() - file.correction.accel.params()).amax() < 1e-9
            && (held.gyro.params() - file.correction.gyro.params()).amax() < 1e-9;
        return same.then(|| "the unit holds its values".to_string());
    }
    let (when, sha) =
        crate::gui::pages::records::last_device_write(settings, &settings.unit_serial)?;
    let this = crate::io::sha::of_file(std::path::Path::new(cal)).ok()?;
    (sha == this).then(|| format!("the history says it was written into this unit on {when} UTC"))
}

/// The verification just started judges the unit's own output: the unit applies the
/// calibration written into it, so nothing more is applied.
fn on_unit(s: &mut Session) {
    let what = match s
        .plan
        .gyroscope
        .as_ref()
        .is_some_and(|g| !g.rates_dps.is_empty())
    {
        true => "the poses and the rate steps",
        false => "the poses",
    };
    let Some(v) = &mut s.verify else { return };
    v.on_unit = true;
    v.correction = crate::calib::core::correction::Correction::new(
        crate::calib::core::model::TriadCalibration::identity(),
        crate::calib::core::model::TriadCalibration::identity(),
    );
    v.source = format!(
        "the unit's own output after {} was written into it",
        v.source
    );
    let line = format!("verification of {}: {what}", v.source);
    s.say(line);
}

/// Another unit on the same plan and connection: the last one's captures, files, noise record
/// and serial number set aside.
fn next_unit(s: &mut Session, settings: &mut Settings) {
    let plan = s
        .verify
        .take()
        .and_then(|v| v.calibration_plan)
        .unwrap_or_else(|| s.plan.clone());
    s.exported.clear();
    if s.device.take().is_some() {
        if let Some(src) = &s.source {
            // The simulated unit is the next unit: nothing written into it yet.
            src.factory_reset();
        }
    }
    s.calibrated = None;
    s.noise = None;
    s.restart_capture(plan);
    // Another unit: its files and history must not be filed under the last one's
    // serial, so the field is emptied and Export asks for it.
    let last = std::mem::take(&mut settings.unit_serial);
    held_before_capture(s, settings);
    s.say(format!(
        "next unit: same plan, same connection; type its serial number on Export (the last unit \
         was {})",
        if last.trim().is_empty() {
            "unnamed"
        } else {
            last.trim()
        }
    ));
}
