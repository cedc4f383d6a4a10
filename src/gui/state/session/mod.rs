//! One unit's calibration as the wizard holds it: the source, the samples, the plan and its
//! tracker (on its own thread), the fit, the verification and the files written. The pages only
//! read it; the app changes it, on an action or in the background work of every pass.

mod device;
mod dynamic;
mod fits;
mod free;
mod link;
mod live;
mod resume;
#[cfg(test)]
mod settle;
#[cfg(test)]
pub(crate) use settle::HANG;
mod table;
mod thermal;
mod verify;

use crate::calib::core::samples::{self as core, rate_from_time};
use crate::calib::estimate::fit::{FitReport, FitSettings, Refusal};
use crate::calib::plan::detect::Unusable;
use crate::calib::plan::progress::{ProgressEvent, Tracker};
use crate::calib::plan::segments::{Segment, SegmentKind};
use crate::calib::plan::Plan;
use crate::calib::sim::Command;
use crate::gui::state::samples::{Samples, SamplesError, Whole};
#[cfg(test)]
use crate::gui::state::settings::Settings;
use crate::gui::state::source::Source;
use crate::gui::state::tracking::{Snapshot, TrackerWorker};
use crate::gui::state::verify::VerifyState;
use crate::io::livesim::Pacing;
use crate::io::reader::Status;
use crossbeam_channel::Receiver;
use std::time::{Duration, Instant};

/// How long a serial port may stay silent before the wizard says so.
pub const SILENCE: Duration = Duration::from_secs(5);

/// Where the fit stands.
pub enum FitState {
    /// Not started (or thrown away after the captures changed).
    Idle,
    /// On its own thread.
    Running(Receiver<Result<Fitted, SamplesError>>),
    /// Finished with a result (which may still break a sanity limit).
    Done(Box<FitReport>),
    /// The segments cannot give a calibration; each reason names what is missing.
    Refused(Vec<Refusal>),
    /// The fit could not run at all (no thread).
    Failed(String),
    /// The fit of a free plan (no fixture): its own report.
    Free(crate::gui::state::free::FreeFit),
}

impl FitState {
    /// The fit of a free plan, if this is one.
    pub fn free(&self) -> Option<&crate::gui::state::free::FreeFit> {
        match self {
            FitState::Free(f) => Some(f),
            _ => None,
        }
    }
}

/// What a fit's thread answers: the fit, and the samples it read back from the capture's
/// recording (none when they were all in memory).
pub struct Fitted {
    /// The fit, or why the segments cannot give one.
    pub result: Result<Box<FitReport>, Vec<Refusal>>,
    /// The samples read back.
    pub read_back: Option<core::Samples>,
}

/// What the capture on the current plan is for: asked by name wherever a page or a transition
/// depends on it, decided here alone. The plan's optional parts (a chamber's plateaus, an
/// oscillating table) are features of the plan, not modes: [`Plan::thermal`], [`Plan::dynamic`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// A calibration on a fixture: poses and rate steps, then the fit.
    Fixture,
    /// A calibration by hand, with no fixture (a free plan): still windows, then its own fit.
    Free,
    /// A check of an exported calibration on a fresh capture: leads to Verify, not to a fit.
    Verification,
}

/// A calibration's fit and the data it rests on, kept aside while a verification capture
/// replaces the samples, so that Results can still be read.
pub struct Calibrated {
    /// The plan the calibration was captured on.
    pub plan: Plan,
    /// The calibration capture (the samples of its fit).
    pub samples: core::Samples,
    /// Its fit.
    pub fit: FitState,
}

/// What the Results page shows: a fit, the samples it rests on and their plan.
pub struct ResultsView<'a> {
    /// The fit.
    pub fit: &'a FitState,
    /// The samples its segments index.
    pub samples: &'a core::Samples,
    /// The plan of those samples.
    pub plan: &'a Plan,
    /// Whether these are the calibration's, kept during a verification capture.
    pub kept: bool,
    /// The oscillating table's result of the current fit (none for a kept calibration).
    pub dynamic: Option<&'a crate::calib::dynamic::DynamicResult>,
}

impl ResultsView<'_> {
    /// The sample rate of the samples shown (as [`Session::rate_hz`]).
    pub fn rate_hz(&self) -> f64 {
        let n = self.samples.len().min(4000);
        rate_from_time(&self.samples[self.samples.len() - n..]).unwrap_or(200.0)
    }
}

/// A planned pose or step being held now.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Holding {
    /// The planned pose or rate step.
    pub kind: SegmentKind,
    /// How much of the planned hold is done, 0 to 1.
    pub fraction: f64,
    /// Seconds of the hold left.
    pub left_s: f64,
}

/// How still the unit is against the detector's own limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stillness {
    /// Motion over the limit: below 1 is steady. Finite and at most [`Stillness::MAX`].
    pub ratio: f64,
    /// Which triad moves most.
    pub accelerometer: bool,
    /// The mean rate about the up axis, °/s, when the unit turns (a rate step).
    pub turning_dps: Option<f64>,
}

impl Stillness {
    /// The largest ratio shown: beyond it "far over the limit" says enough.
    pub const MAX: f64 = 99.0;
}

/// The open connection: what it is and what the reader last said of it.
pub struct Link {
    /// The port path, or "simulated IMU".
    pub name: String,
    /// When it was opened: a serial port silent for [`Session::silence`] after it is named.
    pub opened: Instant,
    /// The reader's last status (bytes, lines, decode errors); none for the simulated unit.
    pub status: Option<Status>,
    /// How many samples there were when it opened (kept ones from an earlier connection).
    pub start: usize,
    /// What is added to its samples' times so that they go on from the capture's kept ones
    /// (a resumed capture, or a unit connected again): none until its first sample.
    pub shift_s: Option<f64>,
}

/// One unit's calibration as the wizard holds it (see the module's text); no egui and no page in it.
pub struct Session {
    /// The plan being captured.
    pub plan: Plan,
    /// Every sample since the capture began: the latest in memory, all in the capture's
    /// recording when there is one ([`Samples`]).
    pub samples: Samples,
    /// The samples the fit shown read back from the recording (none when they are all in
    /// memory): what Results and Export show of it.
    fitted: Option<core::Samples>,
    /// The latest snapshot of the live tracker.
    pub tracker: Tracker,
    tracking: Option<TrackerWorker>,
    tracking_active: bool,
    /// The unit, when connected.
    pub source: Option<Source>,
    /// What is connected (set with the source).
    pub link: Option<Link>,
    /// The connection's status line (connected, lost, …).
    pub connection: String,
    /// The planned pose or step held now.
    pub holding: Option<Holding>,
    /// The latest steady interval that was not used, until what it concerns is captured.
    pub rejection: Option<Unusable>,
    /// A captured pose or step held again, waiting for the technician's word.
    pub held_again: Option<SegmentKind>,
    /// The last pose or step the log said was held again: a unit lying there is said once,
    /// not at every detection pass.
    said_again: Option<SegmentKind>,
    /// The hold a lost port broke, until it is held again.
    pub interrupted: Option<SegmentKind>,
    /// The fit of the current captures.
    pub fit: FitState,
    /// Whether a capture has started on the current plan.
    pub capture_started: bool,
    /// The recording whose samples the current capture holds (a hand-held session opened from
    /// a file, its name as typed): what is fitted is that file's, not the connected unit's.
    pub opened: Option<String>,
    /// Which capture this is: a new number at every [`Session::restart_capture`] (its
    /// recording on disk follows it).
    pub capture_id: u64,
    /// Whether the fit was asked for on the current captures.
    pub fit_started: bool,
    /// A calibration under verification: the capture steps then lead to Verify.
    pub verify: Option<VerifyState>,
    /// This session's calibration, kept while a verification capture runs.
    pub calibrated: Option<Box<Calibrated>>,
    /// The files the last export wrote.
    pub exported: Vec<String>,
    /// Why the last "Write the files" wrote nothing, shown beside its button.
    pub export_error: Option<String>,
    /// Which fit (its [`Session::fit_count`]), serial and method the last export wrote.
    pub exported_fit: Option<(u64, String, crate::calib::estimate::fit::Method)>,
    /// How many fits were started in this session: a fit's number.
    pub fit_count: u64,
    /// Export's write of the calibration into the unit, once asked for.
    pub device: Option<crate::gui::state::device::DeviceStage>,
    /// A correction the unit applied when the capture started (read from it, or the history's).
    pub held: Option<crate::gui::state::held::Held>,
    /// What the technician chose about it.
    pub held_choice: Option<crate::gui::state::held::HeldChoice>,
    /// What happened, in sentences (at most 200).
    pub log: Vec<String>,
    /// The captures the last Redo threw away, for an undo.
    pub undo: Option<Vec<Segment>>,
    /// The fit the last Redo set aside (and whether it had started), brought back by the undo
    /// when nothing else was captured in between.
    undo_fit: Option<(FitState, bool, Option<core::Samples>)>,
    /// The simulated table runs the remaining rate steps by itself.
    pub table_auto: bool,
    table_sent: Option<SegmentKind>,
    /// How long a port may stay silent before the wizard says so.
    pub silence: Duration,
    /// The simulated unit's speed over real time.
    pub speed: f64,
    /// How the simulated unit's time goes on: real time for a technician, by frames in the UI
    /// tests.
    pub pacing: Pacing,
    /// The latest error to show at the top, if any.
    pub error: Option<String>,
    /// A chamber session's plateaus (a plan with `[thermal]`).
    pub thermal: crate::gui::state::thermal::ThermalRun,
    /// The oscillating table's result, when the plan has `[dynamic]` and the fit found it.
    pub dynamic: Option<crate::calib::dynamic::DynamicResult>,
    /// This unit's noise from the Noise step, for the fit's 1σ and the file (kept over a
    /// cancelled capture of the same unit; dropped with the unit).
    pub noise: Option<Box<crate::io::noisefile::NoiseFile>>,
    /// The oscillating table's live capture (a plan with `[dynamic]`) and the table column.
    pub dynstep: crate::gui::state::dynamic::DynamicRun,
    /// The rate table driven by the wizard, when one is connected (`session/table.rs`).
    pub rate_table: crate::gui::state::table::RateTable,
    /// Which unit this is when several are calibrated together (`gui/state/units.rs`).
    pub unit: crate::gui::state::unit_tag::UnitTag,
    /// This unit's capture recording (opened, kept and removed by the app).
    pub kept: crate::gui::state::recovery::Kept,
}

impl Session {
    /// A session with nothing connected, on the quick plan.
    pub fn new(speed: f64) -> Session {
        let plan = Plan::quick();
        let tracking = TrackerWorker::spawn(&plan);
        let mut log = Vec::new();
        if let Err(e) = &tracking {
            log.push(format!(
                "the segment tracker could not start ({e}): nothing will be captured"
            ));
        }
        Session {
            tracker: tracker_for(&plan),
            plan,
            samples: Samples::new(),
            fitted: None,
            tracking: tracking.ok(),
            tracking_active: false,
            source: None,
            link: None,
            connection: String::new(),
            holding: None,
            rejection: None,
            held_again: None,
            said_again: None,
            interrupted: None,
            fit: FitState::Idle,
            capture_started: false,
            opened: None,
            capture_id: 0,
            fit_started: false,
            verify: None,
            calibrated: None,
            exported: Vec::new(),
            exported_fit: None,
            export_error: None,
            fit_count: 0,
            device: None,
            held: None,
            held_choice: None,
            log,
            undo: None,
            undo_fit: None,
            table_auto: false,
            table_sent: None,
            silence: SILENCE,
            speed,
            pacing: Pacing::RealTime,
            error: None,
            thermal: Default::default(),
            dynamic: None,
            noise: None,
            dynstep: Default::default(),
            rate_table: Default::default(),
            unit: Default::default(),
            kept: Default::default(),
        }
    }

    /// Add a sentence to the log.
    pub fn say(&mut self, s: String) {
        self.log.push(crate::gui::plain(&s));
        if self.log.len() > 200 {
            self.log.remove(0);
        }
    }

    /// Whether the unit is the built-in simulator.
    pub fn is_sim(&self) -> bool {
        self.source.as_ref().is_some_and(|s| s.is_sim())
    }

    /// Whether the samples captured (and what is fitted of them) are the built-in simulator's:
    /// not when they were read from a recording, whatever unit is connected.
    pub fn data_simulated(&self) -> bool {
        self.is_sim() && self.opened.is_none()
    }

    /// Whether samples decode from the source opened last (not only kept from an earlier one).
    pub fn decoding(&self) -> bool {
        self.link
            .as_ref()
            .is_some_and(|l| self.source.is_some() && self.samples.len() > l.start)
    }

    /// A sentence when a serial port has sent nothing usable for [`Session::silence`].
    pub fn silent(&self) -> Option<String> {
        let link = self.link.as_ref()?;
        if self.is_sim() || self.decoding() || link.opened.elapsed() < self.silence {
            return None;
        }
        let secs = self.silence.as_secs_f64();
        let bytes = link.status.as_ref().map_or(0, |s| s.bytes);
        Some(if bytes == 0 {
            format!(
                "no bytes from {} in {secs:.0} s: check the cable and the baud rate",
                link.name
            )
        } else {
            format!(
                "{bytes} bytes from {} but no sample decoded: check the protocol, the column map and the baud rate",
                link.name
            )
        })
    }

    /// The sample rate over the last samples (200 Hz before there are any).
    pub fn rate_hz(&self) -> f64 {
        rate_from_time(self.samples.tail(4000)).unwrap_or(200.0)
    }

    /// The samples of the fit shown: every sample, from memory or as the fit read them back.
    /// Empty when neither holds them (a fit still to come on a capture longer than memory).
    pub fn fitted_samples(&self) -> &core::Samples {
        static NONE: core::Samples = core::Samples::new();
        self.samples
            .whole()
            .or(self.fitted.as_ref())
            .unwrap_or(&NONE)
    }

    /// Keep (or forget) the samples a fit read back: what Results and Export show of it.
    pub(crate) fn keep_fitted(&mut self, samples: Option<core::Samples>) {
        self.fitted = samples;
    }

    /// Whether every planned pose is captured.
    pub fn poses_complete(&self) -> bool {
        !self.tracker.missing().iter().any(|k| k.is_pose())
    }

    /// Whether every planned rate step is captured.
    pub fn rates_complete(&self) -> bool {
        self.tracker.missing().iter().all(|k| k.is_pose())
    }

    /// Whether the fit gave a result within the sanity limits.
    pub fn fit_accepted(&self) -> bool {
        matches!(&self.fit, FitState::Done(r) if r.accepted())
            || self.fit.free().is_some_and(|f| f.accepted())
    }

    /// Before a verification capture: keep this session's finished fit and its samples aside
    /// (an earlier one stays kept when there is no new fit).
    pub fn keep_calibration(&mut self) {
        if matches!(self.fit, FitState::Done(_)) {
            let samples = match self.fitted.take() {
                Some(v) => v,
                None => self.samples.whole().cloned().unwrap_or_default(),
            };
            self.samples.clear();
            self.calibrated = Some(Box::new(Calibrated {
                plan: self.plan.clone(),
                samples,
                fit: std::mem::replace(&mut self.fit, FitState::Idle),
            }));
        }
    }

    /// What the capture is for (see [`Mode`]).
    pub fn mode(&self) -> Mode {
        if self.verify.is_some() {
            Mode::Verification
        } else if self.plan.is_free() {
            Mode::Free
        } else {
            Mode::Fixture
        }
    }

    /// Whether the capture checks an exported calibration ([`Mode::Verification`]).
    pub fn verifying(&self) -> bool {
        self.mode() == Mode::Verification
    }

    /// Whether Results shows the kept calibration (a verification capture is under way).
    pub fn results_kept(&self) -> bool {
        self.verifying() && self.calibrated.is_some()
    }

    /// The fit Results shows: the kept calibration during a verification, else the current one.
    pub fn results(&self) -> ResultsView<'_> {
        match (&self.verify, &self.calibrated) {
            (Some(_), Some(c)) => ResultsView {
                fit: &c.fit,
                samples: &c.samples,
                plan: &c.plan,
                kept: true,
                dynamic: None,
            },
            _ => ResultsView {
                fit: &self.fit,
                samples: self.fitted_samples(),
                plan: &self.plan,
                kept: false,
                dynamic: self.dynamic.as_ref(),
            },
        }
    }

    /// Start a new capture on `plan`: no samples, nothing captured, no fit.
    pub fn restart_capture(&mut self, plan: Plan) {
        self.capture_id += 1;
        self.opened = None;
        self.export_error = None;
        self.samples.clear();
        // The new capture is of what the unit sends from now on: the batches queued before it
        // (the output before its correction was reset, the last capture's) are let go.
        if let Some(src) = &mut self.source {
            src.discard_queued();
        }
        self.fitted = None;
        self.tracker = tracker_for(&plan);
        if let Some(w) = &mut self.tracking {
            w.reset(&plan);
        }
        self.plan = plan;
        self.holding = None;
        self.rejection = None;
        self.held_again = None;
        self.interrupted = None;
        self.undo = None;
        self.table_auto = false;
        self.table_sent = None;
        self.fit = FitState::Idle;
        self.fit_started = false;
        self.capture_started = true;
        self.thermal = Default::default();
        self.dynstep = Default::default();
    }

    /// The plateau under way is captured: keep its captures and start the next one.
    pub fn next_plateau(&mut self) {
        let Some(t) = self.thermal.plateau_c(&self.plan) else {
            return;
        };
        let kept = std::mem::take(&mut self.tracker.captured);
        let kinds: std::collections::BTreeSet<String> =
            kept.iter().map(|s| s.kind.label()).collect();
        if let Some(w) = &mut self.tracking {
            for seg in &kept {
                w.redo(seg.kind);
            }
        }
        self.say(format!(
            "plateau {t} °C kept: {} captures ({} kinds)",
            kept.len(),
            kinds.len()
        ));
        self.thermal.done.push((t, kept));
        self.thermal.current += 1;
        self.captures_changed();
        if let (true, Some(next)) = (self.is_sim(), self.thermal.plateau_c(&self.plan)) {
            self.command(Command::Chamber(next));
        }
    }

    /// Append samples from elsewhere than the source (a loaded recording, a benchmark), and let
    /// the tracker see them too.
    pub fn push_samples(&mut self, new: &core::Samples) {
        self.samples.extend_from_slice(new);
        if let Some(w) = &mut self.tracking {
            w.samples(new);
        }
    }

    /// Forget the captures of `kind` so it is held again; they can be brought back.
    pub fn redo(&mut self, kind: SegmentKind) {
        let gone: Vec<Segment> = self
            .tracker
            .captured
            .iter()
            .filter(|s| s.kind == kind)
            .copied()
            .collect();
        self.tracker.captured.retain(|s| s.kind != kind);
        if let Some(w) = &mut self.tracking {
            w.redo(kind);
        }
        self.say(format!("{} discarded: hold it again", kind.label()));
        self.undo = Some(gone);
        let fit = (
            std::mem::replace(&mut self.fit, FitState::Idle),
            self.fit_started,
            self.fitted.take(),
        );
        self.captures_changed();
        self.undo_fit = Some(fit);
    }

    /// Bring back what the last Redo discarded.
    pub fn undo_redo(&mut self) {
        let Some(back) = self.undo.take() else { return };
        let fit = self.undo_fit.take();
        for seg in &back {
            self.tracker.captured.push(*seg);
        }
        if let Some(w) = &mut self.tracking {
            w.restore(back.clone());
        }
        if let Some(s) = back.first() {
            self.say(format!("{} restored", s.kind.label()));
        }
        self.captures_changed();
        // The captures are as they were when that fit was made: it stands again (and with it
        // the Results tab it opened).
        if let Some((fit, started, fitted)) = fit {
            self.fit = fit;
            self.fit_started = started;
            self.fitted = fitted;
        }
    }

    /// The technician agreed that a captured kind, held again, is captured once more.
    pub fn capture_again(&mut self, kind: SegmentKind) {
        self.tracker.allow_again(kind);
        if let Some(w) = &mut self.tracking {
            w.allow_again(kind);
        }
        self.held_again = None;
        self.captures_changed();
    }

    fn captures_changed(&mut self) {
        self.fit = FitState::Idle;
        self.fitted = None;
        self.fit_started = false;
        self.undo_fit = None;
    }

    /// Move the simulated unit (nothing for a real one).
    pub fn command(&self, c: Command) {
        if let Some(s) = &self.source {
            s.command(c);
        }
    }

    /// The work of every pass, shown or not: pull samples, follow the plan, run the simulated
    /// table, collect a finished fit. `capturing` says whether a capture step is on.
    pub fn background(&mut self, capturing: bool) {
        self.drain();
        if capturing != self.tracking_active {
            self.tracking_active = capturing;
            if let Some(w) = &mut self.tracking {
                w.active(capturing);
            }
        }
        let snapshots: Vec<Snapshot> = match &self.tracking {
            Some(w) => w.snapshots.try_iter().collect(),
            None => Vec::new(),
        };
        for snap in snapshots {
            self.take_snapshot(snap);
        }
        self.run_table();
        self.drive_table();
        self.thermal.poll();
        // While the chamber moves nothing is captured: the tracker starts after the ramp.
        if self.plan.thermal.is_some() && capturing && !self.chamber_settled() {
            let n = self.samples.len();
            if n > self.thermal.held_back_at {
                self.thermal.held_back_at = n;
                self.tracker.interrupt(n);
                self.holding = None;
                if let Some(w) = &mut self.tracking {
                    w.interrupt(n);
                }
            }
        }
        if let FitState::Running(rx) = &self.fit {
            if let Ok(r) = rx.try_recv() {
                self.fit = match r {
                    Ok(Fitted { result, read_back }) => {
                        self.fitted = read_back;
                        match result {
                            Ok(report) => FitState::Done(report),
                            Err(why) => FitState::Refused(why),
                        }
                    }
                    Err(e) => FitState::Failed(format!(
                        "the fit could not read the capture back: {e}; export its recording \
                         from the folder named and fit it with memscal fit"
                    )),
                };
                self.dynamic = self.dynamic_estimate();
            }
        }
        if let FitState::Free(f) = &mut self.fit {
            f.poll();
        }
    }

    fn drain(&mut self) {
        let Some(src) = &mut self.source else { return };
        let before = self.samples.len();
        let shift = self.link.as_mut().map(|l| &mut l.shift_s);
        let drained = src.drain(&mut self.samples, shift);
        let table = self.stamped_table(&drained.table_dps, self.samples.len() - before);
        self.dynstep.sync_table(before, &table, self.samples.len());
        if self.plan.dynamic.is_none() {
            self.dynstep.follow(self.samples.held_from());
        }
        if let Some(w) = &mut self.tracking {
            w.samples(self.samples.since(before));
        }
        for e in drained.events {
            self.on_event(e);
        }
    }

    /// A reader event: connection changes go to the status line and the log once each.
    pub fn on_event(&mut self, e: crate::io::reader::Event) {
        use crate::io::reader::Event;
        let line = match e {
            Event::Connected { path } => format!("connected to {path}"),
            Event::Status(st) => {
                if let Some(l) = &mut self.link {
                    l.status = Some(st);
                }
                return;
            }
            Event::Disconnected { error } => {
                self.table_unit_lost();
                let broken = self.interrupt();
                format!(
                    "port lost ({error}): {} samples kept;{broken} plug the unit back in, it reconnects by itself",
                    self.samples.len()
                )
            }
            _ => return,
        };
        self.connection = line.clone();
        self.say(line);
    }

    /// The data stopped: a hold under way is broken and starts again. Returns the words for it.
    fn interrupt(&mut self) -> String {
        let under_way = self.holding.take().map(|h| h.kind);
        let broken = self
            .tracker
            .interrupt(self.samples.len())
            .map(|h| format!(" {h} was interrupted and starts again;"))
            .unwrap_or_default();
        if let Some(w) = &mut self.tracking {
            w.interrupt(self.samples.len());
        }
        self.interrupted = under_way;
        broken
    }

    fn take_snapshot(&mut self, snap: Snapshot) {
        let current = self.tracking.as_ref().map_or(0, |w| w.edits());
        // A snapshot taken before the latest redo or reset would undo it here.
        if snap.edits == current {
            self.tracker = snap.tracker;
        }
        for e in snap.events {
            self.on_progress(&e);
            match e {
                ProgressEvent::HeldAgain { kind } if self.said_again == Some(kind) => continue,
                ProgressEvent::HeldAgain { kind } => self.said_again = Some(kind),
                ProgressEvent::Captured { .. } => self.said_again = None,
                ProgressEvent::Holding { kind, .. } if self.said_again != Some(kind) => {
                    self.said_again = None
                }
                _ => {}
            }
            self.say(e.to_string());
        }
    }

    fn on_progress(&mut self, e: &ProgressEvent) {
        match e {
            ProgressEvent::Holding {
                kind,
                fraction,
                left_s,
            } => {
                if self.interrupted == Some(*kind) {
                    self.interrupted = None;
                }
                self.holding = Some(Holding {
                    kind: *kind,
                    fraction: *fraction,
                    left_s: *left_s,
                });
            }
            ProgressEvent::Captured { kind, .. } => {
                // Captured again: what the last Redo threw away of it is not to be brought back.
                if self
                    .undo
                    .as_ref()
                    .is_some_and(|u| u.iter().any(|s| s.kind == *kind))
                {
                    self.undo = None;
                }
                self.holding = None;
                self.interrupted = None;
                self.held_again = None;
                // A rejection about what is now captured is no longer news.
                if self.rejection.is_some_and(|r| concerns(&r, *kind)) {
                    self.rejection = None;
                }
                self.captures_changed();
            }
            ProgressEvent::Rejected { reason } | ProgressEvent::NotUsable { reason } => {
                self.rejection = Some(*reason)
            }
            ProgressEvent::HeldAgain { kind } => {
                self.holding = None;
                self.held_again = Some(*kind);
            }
        }
    }
}

/// A tracker that asks before capturing a pose or step a second time.
fn tracker_for(plan: &Plan) -> Tracker {
    let mut t = Tracker::new(plan);
    t.ask_again = true;
    t
}

/// Whether a rejection speaks of the pose or step `kind` (the same kind, or its axis up).
fn concerns(r: &Unusable, kind: SegmentKind) -> bool {
    r.kind() == Some(kind) || r.axis() == Some(kind.up())
}

#[cfg(test)]
mod memory;
#[cfg(test)]
mod tests;
