//! Nothing captured is thrown away by closing the window: the calibration capture is recorded
//! to disk from its first sample ([`crate::gui::state::recovery`]), each unit's on its own when
//! several are calibrated together, the window asks before it closes while captures are not
//! exported, and the next start offers to resume what an earlier run left, or to keep its
//! recording.

use super::App;
use crate::gui::state::recovery::{self, Note, Recovery, Unfinished};
use crate::gui::state::session::Session;
use crate::gui::state::wizard::Action;
use std::path::{Path, PathBuf};

/// Where captures are recorded and what the next start found (each unit's own recording is
/// its session's, [`crate::gui::state::recovery::Kept`]).
#[derive(Default)]
pub struct Keeping {
    /// Where captures are recorded (`None`: not recorded, as in most UI tests).
    root: Option<PathBuf>,
    /// What earlier runs left unfinished, newest first.
    pub unfinished: Vec<Unfinished>,
    /// The window's close was asked with captures unsaved: the question is open.
    pub asking_close: bool,
    /// The technician answered: the window may close.
    closing: bool,
}

impl App {
    /// Record every calibration capture under `root` from its first sample, and offer what an
    /// earlier run left there.
    pub fn with_recovery(mut self, root: PathBuf) -> App {
        self.keep.unfinished = recovery::unfinished(&root);
        self.keep.root = Some(root);
        self
    }

    /// The folder of the selected unit's capture recording, when it is recorded.
    pub fn recording_dir(&self) -> Option<&std::path::Path> {
        self.session.kept.recovery.as_ref().map(|r| r.dir.as_path())
    }

    /// How many captures closing the window would lose: captured on a calibration and not
    /// exported, over every unit.
    pub fn unsaved(&self) -> usize {
        self.all_units().iter().map(|s| unsaved(s)).sum()
    }

    /// Mark the captures under way as discarded by the technician: their recordings go too.
    pub(super) fn discarding(&mut self) {
        for s in self.each_unit() {
            s.kept.discard = Some(s.capture_id);
        }
    }

    /// Every pass: each unit's recording follows its capture (started with its first sample,
    /// closed when another capture starts, removed once its files are exported).
    pub(super) fn keep_recording(&mut self) {
        let Some(root) = self.keep.root.clone() else {
            return;
        };
        // A noise hold is the selected unit's.
        let holding = self.forms.noise.is_holding();
        let first = self.settings.unit_serial.trim().to_string();
        keep_unit(&root, &mut self.session, holding, &first);
        for s in &mut self.units.others {
            keep_unit(&root, s, false, &first);
        }
    }

    /// Every unit's recording closed and kept (captures in it) or removed, before the window
    /// closes.
    fn leave_recordings(&mut self, keep: bool) {
        for s in self.each_unit() {
            s.samples.finish_recording();
            if let Some(r) = s.kept.recovery.take() {
                if keep && r.captures() > 0 && !r.is_exported() {
                    r.keep();
                } else {
                    r.remove();
                }
            }
        }
    }

    /// The window's close button: with captures unsaved, the close waits for the question's
    /// answer.
    pub(super) fn on_close_request(&mut self, ctx: &egui::Context) {
        if !ctx.input(|i| i.viewport().close_requested()) {
            return;
        }
        if self.keep.closing || self.unsaved() == 0 {
            // Leaving: the recordings' last lines go to disk first.
            self.leave_recordings(true);
            return;
        }
        ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
        self.keep.asking_close = true;
    }

    /// The question before closing with captures unsaved.
    pub(super) fn close_question(&mut self, ctx: &egui::Context) {
        if !self.keep.asking_close {
            return;
        }
        let n = self.unsaved();
        let serial = match self.settings.unit_serial.trim() {
            "" => "this unit".to_string(),
            s => s.to_string(),
        };
        let recorded = self
            .all_units()
            .iter()
            .find_map(|s| s.kept.recovery.as_ref().map(|r| r.dir.clone()));
        let mut answer = None;
        egui::Modal::new(egui::Id::unique("close question")).show(ctx, |ui| {
            ui.heading("Close memscal?");
            ui.label(format!(
                "{n} captures of {serial} are not exported (6 Export writes them)."
            ));
            match &recorded {
                Some(dir) => {
                    ui.label(format!(
                        "Their recording is kept in {}: the next start offers to resume the \
                         calibration or to keep the recording.",
                        dir.display()
                    ));
                    if ui.button("Keep the recording and close").clicked() {
                        answer = Some(true);
                    }
                }
                None => {
                    ui.label("They are not recorded to disk: closing loses them.");
                }
            }
            if ui.button("Discard the captures and close").clicked() {
                answer = Some(false);
            }
            if ui.button("Go back to the calibration").clicked() {
                self.keep.asking_close = false;
            }
        });
        let Some(keep) = answer else { return };
        self.keep.asking_close = false;
        self.keep.closing = true;
        self.leave_recordings(keep);
        ctx.send_viewport_cmd(egui::ViewportCommand::Close);
    }

    /// On Connect: what an earlier run left unfinished, and the two ways to take it up.
    pub(super) fn resume_offer(&self, ui: &mut egui::Ui) -> Option<Action> {
        let u = self.keep.unfinished.first()?;
        if !self.session.tracker.captured.is_empty() {
            return None;
        }
        let mut out = None;
        ui.group(|ui| {
            ui.colored_label(crate::gui::widgets::palette::HOLDING, u.words());
            if self.keep.unfinished.len() > 1 {
                ui.label(format!(
                    "(and {} older ones in the same folder)",
                    self.keep.unfinished.len() - 1
                ));
            }
            ui.horizontal(|ui| {
                // A verification is checked again from its start, not resumed.
                if !u.note.verification
                    && ui
                        .button("Resume this calibration")
                        .on_hover_text(
                            "its plan and its captures come back; connect the unit and go on",
                        )
                        .clicked()
                {
                    out = Some(Action::Resume);
                }
                if ui
                    .button("Keep its recording in the export folder")
                    .on_hover_text(format!(
                        "copied into {} under a name of its own; nothing resumed",
                        self.settings.export_dir
                    ))
                    .clicked()
                {
                    out = Some(Action::KeepUnfinished);
                }
            });
        });
        out
    }

    /// The answers to the offer.
    pub(super) fn take_up(&mut self, action: &Action) {
        if self.keep.unfinished.is_empty() {
            return;
        }
        match action {
            Action::Resume => {
                let u = self.keep.unfinished.remove(0);
                match u.load() {
                    Ok((samples, segments)) => {
                        self.settings.unit_serial = u.note.serial.clone();
                        self.settings.apply_plan(&u.note.plan);
                        self.session.resume(u.note.plan.clone(), &samples, segments);
                        self.session.kept.resumed_from = Some((u.dir, samples.len() as u64));
                        self.session.error = None;
                    }
                    Err(e) => {
                        self.session.error = Some(format!(
                            "the unfinished calibration does not read back ({e}): its folder \
                             stays as it is"
                        ))
                    }
                }
            }
            Action::KeepUnfinished => {
                let u = self.keep.unfinished.remove(0);
                let folder = PathBuf::from(&self.settings.export_dir);
                match u.keep_in(&folder) {
                    Ok(p) => {
                        self.session.say(format!(
                            "the unfinished capture's recording is kept as {}",
                            p.display()
                        ));
                        self.session.error = None;
                    }
                    Err(e) => {
                        self.keep.unfinished.insert(0, u);
                        self.session.error = Some(format!(
                            "the recording was not copied ({e}): it stays where it is"
                        ));
                    }
                }
            }
            _ => {}
        }
    }
}

/// How many of `s`'s captures closing the window would lose.
fn unsaved(s: &Session) -> usize {
    if !s.capture_started || s.verifying() || !s.exported.is_empty() {
        return 0;
    }
    s.tracker.captured.len()
        + s.dynstep.captured.len()
        + s.thermal.done.iter().map(|(_, c)| c.len()).sum::<usize>()
}

/// What `s` has captured, in words, for the recording's note.
fn captured_words(s: &Session) -> Vec<String> {
    let mut out: Vec<String> = s
        .thermal
        .done
        .iter()
        .flat_map(|(t, c)| {
            c.iter()
                .map(move |x| format!("{} at {t} °C", x.kind.label()))
        })
        .collect();
    out.extend(s.tracker.captured.iter().map(|x| x.kind.label()));
    out.extend((0..s.dynstep.captured.len()).map(|k| format!("oscillation {}", k + 1)));
    out
}

/// One unit's recording follows its capture (`holding`: a noise hold of it is under way).
fn keep_unit(root: &Path, s: &mut Session, holding: bool, first: &str) {
    let id = s.capture_id;
    if !s.exported.is_empty() && s.kept.saved != Some(id) {
        s.kept.saved = Some(id);
        // Exported: the recording goes on (the unit streams on, memory holds its tail) until
        // the capture closes, its note saying it is not to be offered again.
        if let Some(r) = s.kept.recovery.as_mut().filter(|r| r.capture == id) {
            let _ = r.exported();
        }
    }
    if s.kept.recovery.as_ref().is_some_and(|r| r.capture != id) {
        close_recording(s);
    }
    // A calibration, a verification or a noise hold: every sample to disk, the latest in
    // memory.
    let wanted = (s.capture_started || holding)
        && !s.samples.is_empty()
        && s.kept.saved != Some(id)
        && s.kept.failed != Some(id);
    if wanted && s.kept.recovery.is_none() {
        open_recording(s, root, &crate::gui::state::units::name(s, first));
    }
    let words = captured_words(s);
    let Some(r) = &mut s.kept.recovery else {
        return;
    };
    let noted = r.captured(words);
    let failure = s.samples.failure().map(str::to_string);
    if let Some((dir, n)) = &s.kept.resumed_from {
        if s.samples.written() >= *n {
            let _ = std::fs::remove_dir_all(dir);
            s.kept.resumed_from = None;
        }
    }
    if let Some(why) = failure.or(noted.err().map(|e| e.to_string())) {
        s.kept.failed = Some(id);
        if let Some(r) = s.kept.recovery.take() {
            s.samples.finish_recording();
            let dir = r.keep();
            s.error = Some(format!(
                "the capture's recording in {} stopped ({why}): what it holds stays; export \
                 before closing the window",
                dir.display()
            ));
        }
    }
}

/// Start `s`'s recording under `root`, its note naming the unit `serial`.
fn open_recording(s: &mut Session, root: &Path, serial: &str) {
    let note = Note {
        started_utc: chrono::Utc::now().format("%Y-%m-%d %H:%M").to_string(),
        serial: serial.to_string(),
        plan: s.plan.clone(),
        captured: Vec::new(),
        simulated: s.data_simulated(),
        verification: s.verifying(),
        exported: false,
    };
    let started = Recovery::start(root, s.capture_id, note).and_then(|r| {
        let path = r.recording();
        match s.samples.record_to(&path) {
            Ok(()) => Ok(r),
            Err(source) => {
                r.remove();
                Err(recovery::RecoveryError::Io { path, source })
            }
        }
    });
    match started {
        Ok(r) => {
            s.say(format!(
                "recording the capture to {}: closing the window or a crash keeps it",
                r.dir.join(recovery::RECORDING).display()
            ));
            s.kept.recovery = Some(r);
        }
        Err(e) => {
            s.kept.failed = Some(s.capture_id);
            s.error = Some(format!(
                "the capture is not recorded to disk ({e}): export before closing the window"
            ));
        }
    }
}

/// `s`'s capture under way was replaced by another: its recording is removed when it was
/// discarded, exported or held nothing, else kept for the next start.
fn close_recording(s: &mut Session) {
    let Some(r) = s.kept.recovery.take() else {
        return;
    };
    // The session's capture changed: its recording was closed with it.
    if s.kept.discard == Some(r.capture)
        || r.captures() == 0
        || !s.exported.is_empty()
        || r.is_exported()
    {
        r.remove();
    } else {
        let dir = r.keep();
        s.say(format!(
            "the capture before this one is kept in {}: the next start offers it",
            dir.display()
        ));
    }
}
