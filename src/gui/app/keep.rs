//! Nothing captured is thrown away by closing the window: the calibration capture is recorded
//! to disk from its first sample ([`crate::gui::state::recovery`]), the window asks before it
//! closes while captures are not exported, and the next start offers to resume what an earlier
//! run left, or to keep its recording.

use super::App;
use crate::gui::state::recovery::{self, Note, Recovery, Unfinished};
use crate::gui::state::wizard::Action;
use std::path::PathBuf;

/// The recording of the capture under way and what the next start found.
#[derive(Default)]
pub struct Keeping {
    /// Where captures are recorded (`None`: not recorded, as in most UI tests).
    root: Option<PathBuf>,
    /// The recording of the capture under way.
    recovery: Option<Recovery>,
    /// What earlier runs left unfinished, newest first.
    pub unfinished: Vec<Unfinished>,
    /// The capture the technician discarded (its recording goes with it).
    discard: Option<u64>,
    /// The capture whose files are exported (nothing more to keep of it).
    saved: Option<u64>,
    /// A capture whose recording could not start (said once).
    failed: Option<u64>,
    /// The folder a resumed capture came from, and its samples: removed once the new recording
    /// holds them all.
    resumed_from: Option<(PathBuf, u64)>,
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

    /// The folder of the capture under way's recording, when it is recorded.
    pub fn recording_dir(&self) -> Option<&std::path::Path> {
        self.keep.recovery.as_ref().map(|r| r.dir.as_path())
    }

    /// How many captures closing the window would lose: captured on a calibration and not
    /// exported.
    pub fn unsaved(&self) -> usize {
        let s = &self.session;
        if !s.capture_started || s.verifying() || !s.exported.is_empty() {
            return 0;
        }
        s.tracker.captured.len()
            + s.dynstep.captured.len()
            + s.thermal.done.iter().map(|(_, c)| c.len()).sum::<usize>()
    }

    /// What is captured, in words, for the recording's note.
    fn captured_words(&self) -> Vec<String> {
        let s = &self.session;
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

    /// Mark the capture under way as discarded by the technician: its recording goes too.
    pub(super) fn discarding(&mut self) {
        self.keep.discard = Some(self.session.capture_id);
    }

    /// Every pass: the recording follows the capture (started with its first sample, closed
    /// when another capture starts, removed once its files are exported).
    pub(super) fn keep_recording(&mut self) {
        let Some(root) = self.keep.root.clone() else {
            return;
        };
        let id = self.session.capture_id;
        if !self.session.exported.is_empty() && self.keep.saved != Some(id) {
            self.keep.saved = Some(id);
            if let Some(r) = self.keep.recovery.take() {
                // The recording's samples come back into memory before its file goes.
                self.session.samples.stop_recording();
                r.remove();
            }
        }
        if self.keep.recovery.as_ref().is_some_and(|r| r.capture != id) {
            self.close_recording();
        }
        let s = &self.session;
        // A calibration, a verification or a noise hold: every sample to disk, the latest in
        // memory.
        let wanted = (s.capture_started || self.forms.noise.is_holding())
            && !s.samples.is_empty()
            && self.keep.saved != Some(id)
            && self.keep.failed != Some(id);
        if wanted && self.keep.recovery.is_none() {
            self.open_recording(&root);
        }
        let words = self.captured_words();
        let Some(r) = &mut self.keep.recovery else {
            return;
        };
        let noted = r.captured(words);
        let failure = self.session.samples.failure().map(str::to_string);
        if let Some((dir, n)) = &self.keep.resumed_from {
            if self.session.samples.written() >= *n {
                let _ = std::fs::remove_dir_all(dir);
                self.keep.resumed_from = None;
            }
        }
        if let Some(why) = failure.or(noted.err().map(|e| e.to_string())) {
            self.keep.failed = Some(id);
            if let Some(r) = self.keep.recovery.take() {
                self.session.samples.finish_recording();
                let dir = r.keep();
                self.session.error = Some(format!(
                    "the capture's recording in {} stopped ({why}): what it holds stays; export \
                     before closing the window",
                    dir.display()
                ));
            }
        }
    }

    fn open_recording(&mut self, root: &std::path::Path) {
        let s = &self.session;
        let note = Note {
            started_utc: chrono::Utc::now().format("%Y-%m-%d %H:%M").to_string(),
            serial: self.settings.unit_serial.trim().to_string(),
            plan: s.plan.clone(),
            captured: Vec::new(),
            simulated: s.is_sim(),
            verification: s.verifying(),
        };
        let started = Recovery::start(root, s.capture_id, note).and_then(|r| {
            let path = r.recording();
            match self.session.samples.record_to(&path) {
                Ok(()) => Ok(r),
                Err(source) => {
                    r.remove();
                    Err(recovery::RecoveryError::Io { path, source })
                }
            }
        });
        let s = &self.session;
        match started {
            Ok(r) => {
                let line = format!(
                    "recording the capture to {}: closing the window or a crash keeps it",
                    r.dir.join(recovery::RECORDING).display()
                );
                self.session.say(line);
                self.keep.recovery = Some(r);
            }
            Err(e) => {
                self.keep.failed = Some(s.capture_id);
                self.session.error = Some(format!(
                    "the capture is not recorded to disk ({e}): export before closing the window"
                ));
            }
        }
    }

    /// The capture under way was replaced by another: its recording is removed when it was
    /// discarded, exported or held nothing, else kept for the next start.
    fn close_recording(&mut self) {
        let Some(r) = self.keep.recovery.take() else {
            return;
        };
        let exported = !self.session.exported.is_empty();
        // The session's capture changed: its recording was closed with it.
        if self.keep.discard == Some(r.capture) || r.captures() == 0 || exported {
            r.remove();
        } else {
            let dir = r.keep();
            self.session.say(format!(
                "the capture before this one is kept in {}: the next start offers it",
                dir.display()
            ));
        }
    }

    /// The window's close button: with captures unsaved, the close waits for the question's
    /// answer.
    pub(super) fn on_close_request(&mut self, ctx: &egui::Context) {
        if !ctx.input(|i| i.viewport().close_requested()) {
            return;
        }
        if self.keep.closing || self.unsaved() == 0 {
            // Leaving: the recording's last lines go to disk first.
            self.session.samples.finish_recording();
            if let Some(r) = self.keep.recovery.take() {
                if r.captures() == 0 {
                    r.remove();
                } else {
                    r.keep();
                }
            }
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
        let recorded = self.keep.recovery.as_ref().map(|r| r.dir.clone());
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
        self.session.samples.finish_recording();
        if let Some(r) = self.keep.recovery.take() {
            if keep {
                r.keep();
            } else {
                r.remove();
            }
        }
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
                        self.keep.resumed_from = Some((u.dir, samples.len() as u64));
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
