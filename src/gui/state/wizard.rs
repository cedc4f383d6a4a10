//! The wizard's steps and the one place that decides which step follows which: a pure function
//! of the step, what the session holds, and what the technician (or the autopilot) did.

use crate::calib::core::axis::SignedAxis;
use crate::calib::plan::segments::SegmentKind;
use crate::calib::plan::Plan;
use crate::gui::state::session::Session;
use serde::{Deserialize, Serialize};

/// A page of the wizard.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Step {
    /// Choose and open the unit's source.
    Connect,
    /// Choose, load or edit the plan.
    Plan,
    /// The accelerometer's static poses (or a free plan's turns by hand).
    Poses,
    /// The gyroscope's rate-table steps.
    Rates,
    /// The fit, its uncertainty and its checks.
    Results,
    /// Write the calibration files and the history record.
    Export,
    /// Check an exported calibration on a fresh capture.
    Verify,
    /// Optional: a long still hold and its Allan deviation.
    Noise,
    /// The oscillating table (plans with `[dynamic]`), after the rate steps.
    Dynamic,
}

impl Step {
    /// Every step, in the order of the tabs.
    pub const ALL: [Step; 9] = [
        Step::Connect,
        Step::Plan,
        Step::Poses,
        Step::Rates,
        Step::Dynamic,
        Step::Results,
        Step::Export,
        Step::Verify,
        Step::Noise,
    ];

    /// The tab's text.
    pub fn title(self) -> &'static str {
        match self {
            Step::Connect => "1 Connect",
            Step::Plan => "2 Plan",
            Step::Poses => "3 Accelerometer poses",
            Step::Rates => "4 Gyroscope rate steps",
            Step::Results => "5 Results",
            Step::Export => "6 Export",
            Step::Verify => "7 Verify",
            Step::Noise => "Noise (optional)",
            Step::Dynamic => "4b Dynamic (oscillating table)",
        }
    }

    /// Whether the step has a tab: the oscillating table's only when the plan has one.
    pub fn shown(self, s: &Session) -> bool {
        self != Step::Dynamic || s.plan.dynamic.is_some()
    }
}

/// Something the technician asked for. The steps' pages return these; the app carries out the
/// effect on the session, then asks [`next`] where to go.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// A tab: go to that step if it was reached before.
    GoTo(Step),
    /// The previous step.
    Back,
    /// Drop this unit's captures and start again from the plan.
    Cancel,
    /// Open the source chosen on the Connect page (the simulated unit goes straight on).
    Open,
    /// From Connect: on to the plan, once samples decode.
    Continue,
    /// Close the source; `keep` keeps the samples and captures for a later reconnection.
    Disconnect {
        /// Keep the samples and captures for a later reconnection.
        keep: bool,
    },
    /// Start the capture of this plan.
    StartPoses(Box<Plan>),
    /// Move the simulated unit into a pose.
    Place(SignedAxis),
    /// Forget the captures of a pose or step so it is held again.
    Redo(SegmentKind),
    /// Bring back what the last Redo discarded.
    UndoRedo,
    /// A captured pose or step is held again: capture it a second time.
    CaptureAgain(SegmentKind),
    /// The poses are done: on to the rate steps (or past them).
    PosesDone,
    /// Set the simulated table for the next rate step.
    TableStep,
    /// Let the simulated table run every remaining rate step by itself.
    RunTable,
    /// Stop the (simulated) table.
    StopTable,
    /// The rate steps are done (or skipped): on to the fit or the verification.
    RatesDone,
    /// Fit again (after a refusal the technician fixed).
    Refit,
    /// From Results: on to the export.
    ToExport,
    /// Write the calibration files.
    Write,
    /// Write the files, then start verifying them on a fresh capture.
    ExportAndVerify,
    /// Start verifying the calibration in this file against this tolerance file, on the
    /// whole plan or on its poses alone.
    StartVerify {
        /// The calibration file to check.
        calibration: String,
        /// The tolerance file (empty: the defaults).
        tolerance: String,
        /// Check on the six poses alone (no rate table at hand).
        poses_only: bool,
    },
    /// A new unit on the same plan and connection.
    NextUnit,
    /// Export: show what writing the exported calibration into the unit would do.
    DevicePreview,
    /// Export: write it (the technician confirmed the preview).
    DeviceWrite,
    /// Export: put the preview away, nothing written.
    DeviceCancel,
    /// Capture the six poses from the unit's own (corrected) output and judge them against g.
    VerifyOnUnit,
    /// The Noise step's curves of this unit: the calibration's 1σ read each segment mean's
    /// noise from them, and its file carries them.
    UseNoise(Box<crate::io::noisefile::NoiseFile>),
    /// Fit a hand-held session from a recording (a memscal CSV, a flight log or a bag) in place
    /// of a capture, as `memscal fit LOG --plan free` fits it; on to Results.
    FitHandHeld(Box<crate::gui::state::open_recording::HandHeld>),
    /// Write the certificate of this calibration file (`None`: write the files first).
    Certificate(Option<String>),
    /// Set the simulated temperature chamber, °C.
    SetChamber(f64),
    /// The plateau under way is captured: keep it and go on to the next.
    NextPlateau,
    /// Turn the simulated unit by hand to a new face (a free plan); with `clip_gyro`, fast
    /// enough to clip its gyroscope.
    TurnFree {
        /// Turn fast enough to clip the gyroscope (to show the refusal).
        clip_gyro: bool,
    },
    /// Oscillate the simulated table for the next oscillation still missing.
    Oscillate,
    /// Let the simulated table run every remaining oscillation by itself.
    RunOscillations,
    /// The oscillations are done (or skipped): on to the fit.
    DynamicDone,
    /// Before the capture: calibrate on top of the correction the unit holds.
    OnTop,
    /// Before the capture: reset the unit's correction first.
    ResetUnit,
    /// Take up the calibration an earlier run left unfinished: its plan and its captures.
    Resume,
    /// Keep the unfinished calibration's recording in the export folder, nothing resumed.
    KeepUnfinished,
    /// Connect the rate table described (the unit is connected already).
    OpenTable(Box<crate::gui::state::table::TableChoice>),
    /// Stop the rate table and close it.
    CloseTable,
    /// Run the plan's rate steps, or its oscillations, on the connected table.
    RunTableSteps(crate::gui::state::table::RunKind),
    /// Pause the run (the table stopped), or resume it.
    PauseTableSteps,
    /// Leave the table's step under way undone and go on to the next.
    SkipTableStep,
    /// Stop the rate table now (the red button, Esc).
    StopTableNow,
    /// Connect: add one more unit beside those connected, calibrated with them on the one
    /// fixture: the serial port given, or (`None`) one more simulated unit, a different one.
    AddUnit(Option<String>),
    /// Show the unit of this index (its card clicked): its plots and pages.
    SelectUnit(usize),
}

/// Whether `target` is a step the technician has already reached and may go back to.
pub fn reachable(target: Step, s: &Session) -> bool {
    // Connected means samples decode: a silent port leads nowhere past Connect.
    let connected = s.decoding();
    let has_gyro = s.plan.gyroscope.is_some();
    match target {
        Step::Connect => true,
        Step::Plan => connected,
        Step::Poses => connected && s.capture_started,
        Step::Rates => connected && s.capture_started && has_gyro && s.poses_complete(),
        Step::Results => s.fit_started || s.results_kept(),
        Step::Export => s.fit_accepted(),
        // A calibration file can be checked on a recording without a unit.
        Step::Verify => true,
        // A recording can be characterised without a unit.
        Step::Noise => true,
        Step::Dynamic => {
            connected && s.capture_started && s.plan.dynamic.is_some() && s.poses_complete()
        }
    }
}

/// Why a step's tab is greyed: what opens it.
pub fn why_closed(target: Step, s: &Session) -> &'static str {
    let connected = s.decoding();
    match target {
        Step::Connect | Step::Noise | Step::Verify => "",
        Step::Plan if !connected => "connect a unit first (1 Connect)",
        Step::Plan => "",
        Step::Poses | Step::Rates | Step::Dynamic if !connected => {
            "connect a unit first (1 Connect)"
        }
        Step::Poses | Step::Rates | Step::Dynamic if !s.capture_started => {
            "start the poses on the plan first (2 Plan)"
        }
        Step::Rates if s.plan.gyroscope.is_none() => "this plan has no rate steps",
        Step::Rates | Step::Dynamic => "every accelerometer pose first (3)",
        Step::Poses => "",
        Step::Results => "capture the plan first: Results open with its fit",
        Step::Export if s.verifying() => {
            "a verification is under way: the calibration's files are written already (7 Verify, then Next unit)"
        }
        Step::Export if s.fit_started => "an accepted calibration first (5 Results)",
        Step::Export => "capture and fit the plan first",
    }
}

/// The step before `step` on the way the wizard went.
fn previous(step: Step, s: &Session) -> Step {
    match step {
        Step::Connect | Step::Plan => Step::Connect,
        Step::Noise if s.decoding() => Step::Plan,
        Step::Noise => Step::Connect,
        Step::Poses => Step::Plan,
        Step::Rates => Step::Poses,
        Step::Results if s.plan.dynamic.is_some() => Step::Dynamic,
        Step::Results | Step::Dynamic if s.plan.gyroscope.is_some() => Step::Rates,
        Step::Results | Step::Dynamic => Step::Poses,
        Step::Export => Step::Results,
        Step::Verify if s.verify.as_ref().is_some_and(|v| v.result.is_some()) => {
            if s.plan.gyroscope.is_some() {
                Step::Rates
            } else {
                Step::Poses
            }
        }
        Step::Verify => Step::Export,
    }
}

/// Whether a calibration capture with captures is kept: connecting again leads back to it.
fn resumable(s: &Session) -> bool {
    s.capture_started && !s.verifying() && !s.tracker.captured.is_empty()
}

/// Where the capture leads once it is complete (the checks of a verification, or the fit), and
/// the work that completes it.
fn after_capture(s: &Session) -> Transition {
    let to = if s.verifying() {
        Step::Verify
    } else {
        Step::Results
    };
    Transition {
        to,
        effects: vec![Effect::FinishCapture],
    }
}

/// What a transition asks of the session besides the page: the work that belongs to the step
/// change itself, so that its guard is the transition's and is written once.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Effect {
    /// The capture is complete: check the verification, or start the fit.
    FinishCapture,
    /// The simulated table stops running the rate steps by itself.
    StopTableAuto,
    /// The simulated table stops running the oscillations by itself.
    StopOscillationsAuto,
    /// Results is shown: its fit starts if the current captures have none (nothing to decide
    /// before it), unless Results shows the calibration kept during a verification.
    FitOnArrival,
}

/// The step after an action, and the work the step change carries.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition {
    /// The step shown next (the same step when the action does not move the wizard).
    pub to: Step,
    /// In order, what the session does for the change.
    pub effects: Vec<Effect>,
}

impl Transition {
    /// A change of step with no work of its own.
    fn to(step: Step) -> Transition {
        Transition {
            to: step,
            effects: Vec::new(),
        }
    }

    fn with(mut self, e: Effect) -> Transition {
        self.effects.insert(0, e);
        self
    }
}

/// The step after `action` on `step`, given what the session holds once the action's own effect
/// is done, and the work of the change. Pure: the same inputs give the same transition, and
/// nothing is changed.
pub fn next(step: Step, s: &Session, action: &Action) -> Transition {
    let mut t = move_to(step, s, action);
    if t.to == Step::Results {
        t.effects.push(Effect::FitOnArrival);
    }
    t
}

/// [`next`] with several units on the fixture: `s` the selected one, `others` the rest. The
/// poses lead on only once every unit holds each of them captured, the rate steps only once no
/// unit's table turns, Export opens on any unit's accepted fit, and a plan that calibrates one
/// unit at a time ([`crate::gui::state::units::not_offered`]) starts no capture. Pure, as
/// [`next`] is; with no other unit it is [`next`].
pub fn next_units(step: Step, s: &Session, others: &[&Session], action: &Action) -> Transition {
    if others.is_empty() {
        return next(step, s, action);
    }
    let stay = Transition::to(step);
    match action {
        Action::PosesDone if others.iter().any(|o| !o.poses_complete()) => stay,
        Action::RatesDone if others.iter().any(|o| o.table_turning()) => stay,
        Action::StartPoses(plan) if crate::gui::state::units::not_offered(plan).is_some() => stay,
        Action::ToExport if !s.fit_accepted() && others.iter().any(|o| o.fit_accepted()) => {
            Transition::to(Step::Export)
        }
        _ => next(step, s, action),
    }
}

fn move_to(step: Step, s: &Session, action: &Action) -> Transition {
    let stay = Transition::to(step);
    let to = match action {
        Action::GoTo(t) if reachable(*t, s) => *t,
        Action::GoTo(_) => step,
        Action::Back => previous(step, s),
        Action::Cancel => {
            if s.source.is_some() {
                Step::Plan
            } else {
                Step::Connect
            }
        }
        // A capture kept (a disconnection, a resumed calibration) goes on where it stands.
        Action::Open | Action::Continue if s.source.is_some() && resumable(s) => {
            if step == Step::Connect && (s.is_sim() || s.decoding()) {
                Step::Poses
            } else {
                step
            }
        }
        Action::Open if s.source.as_ref().is_some_and(|x| x.is_sim()) => Step::Plan,
        Action::Open => step,
        Action::Continue if step == Step::Connect && s.decoding() => Step::Plan,
        Action::Continue => step,
        Action::Disconnect { .. } => Step::Connect,
        Action::StartPoses(_) if s.capture_started => Step::Poses,
        Action::StartPoses(_) => step,
        Action::PosesDone if !s.poses_complete() => step,
        Action::PosesDone if s.plan.gyroscope.is_some() => Step::Rates,
        Action::PosesDone if s.dynamic_planned() => Step::Dynamic,
        Action::PosesDone => return after_capture(s),
        // The table still turns: not done. (On a plan with an oscillating table, its rate
        // steps stop running by themselves once asked.)
        Action::RatesDone if s.table_turning() && s.dynamic_planned() => {
            return stay.with(Effect::StopTableAuto)
        }
        Action::RatesDone if s.table_turning() => step,
        Action::RatesDone if s.dynamic_planned() => {
            return Transition::to(Step::Dynamic).with(Effect::StopTableAuto)
        }
        Action::RatesDone => return after_capture(s).with(Effect::StopTableAuto),
        Action::DynamicDone if s.table_oscillating() => step,
        Action::DynamicDone => return after_capture(s).with(Effect::StopOscillationsAuto),
        Action::Oscillate | Action::RunOscillations => step,
        Action::Refit => Step::Results,
        Action::ToExport if s.fit_accepted() => Step::Export,
        Action::ToExport => step,
        Action::StartVerify { .. } | Action::ExportAndVerify | Action::VerifyOnUnit
            if s.verifying() =>
        {
            Step::Poses
        }
        Action::StartVerify { .. } | Action::ExportAndVerify | Action::VerifyOnUnit => step,
        Action::DevicePreview | Action::DeviceWrite | Action::DeviceCancel => step,
        Action::NextUnit => Step::Poses,
        Action::UseNoise(_) => step,
        Action::FitHandHeld(_) => Step::Results,
        Action::Place(_)
        | Action::Redo(_)
        | Action::UndoRedo
        | Action::CaptureAgain(_)
        | Action::TableStep
        | Action::RunTable
        | Action::StopTable
        | Action::Write
        | Action::Certificate(_)
        | Action::SetChamber(_)
        | Action::Resume
        | Action::KeepUnfinished
        | Action::OnTop
        | Action::ResetUnit
        | Action::TurnFree { .. }
        | Action::OpenTable(_)
        | Action::CloseTable
        | Action::RunTableSteps(_)
        | Action::PauseTableSteps
        | Action::SkipTableStep
        | Action::StopTableNow
        | Action::AddUnit(_)
        | Action::SelectUnit(_) => step,
        // The next plateau starts with its poses again.
        Action::NextPlateau => Step::Poses,
    };
    Transition::to(to)
}

#[cfg(test)]
mod tests {
    /// The step alone of [`super::next`]: most tests ask only where the wizard goes.
    fn next(step: Step, s: &Session, action: &Action) -> Step {
        super::next(step, s, action).to
    }
    use super::*;
    use crate::calib::plan::segments::Segment;
    use crate::calib::verify::Tolerances;
    use nalgebra::Vector3;

    fn session() -> Session {
        let mut s = Session::new(1.0);
        s.restart_capture(Plan::quick());
        s
    }

    /// Every planned pose captured (as if held), with samples at rest behind them.
    fn with_poses(s: &mut Session) {
        rest(s, 0.0);
        for pose in SignedAxis::ALL {
            s.tracker.captured.push(Segment {
                kind: SegmentKind::Pose { pose },
                start: 0,
                end: 10,
            });
        }
    }

    /// Half a second of samples turning at `dps` about z.
    fn rest(s: &mut Session, dps: f64) {
        let g = Vector3::new(0.0, 0.0, 9.81);
        let w = Vector3::new(0.0, 0.0, dps.to_radians());
        let t0 = s.samples.last().map_or(0.0, |x| x.t_s);
        let new: Vec<Sample> = (1..=200)
            .map(|k| Sample {
                t_s: t0 + k as f64 * 0.005,
                accel: g,
                gyro: w,
            })
            .collect();
        s.samples.extend(new.into_iter().map(Reading::of));
    }

    use crate::calib::core::samples::{Reading, Sample};

    #[test]
    fn a_tab_goes_only_to_a_step_reached_before() {
        let s = session();
        // Nothing connected: the plan and later steps are not reached.
        assert_eq!(
            next(Step::Connect, &s, &Action::GoTo(Step::Results)),
            Step::Connect
        );
        assert_eq!(
            next(Step::Connect, &s, &Action::GoTo(Step::Plan)),
            Step::Connect
        );
        assert_eq!(
            next(Step::Poses, &s, &Action::GoTo(Step::Connect)),
            Step::Connect
        );
    }

    #[test]
    fn the_poses_lead_to_the_rates_only_when_all_are_captured() {
        let mut s = session();
        assert_eq!(next(Step::Poses, &s, &Action::PosesDone), Step::Poses);
        with_poses(&mut s);
        assert_eq!(next(Step::Poses, &s, &Action::PosesDone), Step::Rates);
        s.plan.gyroscope = None;
        assert_eq!(next(Step::Poses, &s, &Action::PosesDone), Step::Results);
    }

    #[test]
    fn only_a_complete_capture_is_finished_and_results_fit_on_arrival() {
        let mut s = session();
        s.plan.gyroscope = None;
        // Poses missing: nothing moves, nothing is finished.
        let t = super::next(Step::Poses, &s, &Action::PosesDone);
        assert_eq!((t.to, t.effects), (Step::Poses, vec![]));
        with_poses(&mut s);
        let t = super::next(Step::Poses, &s, &Action::PosesDone);
        assert_eq!(t.to, Step::Results);
        assert_eq!(t.effects, [Effect::FinishCapture, Effect::FitOnArrival]);
        // With rate steps still to come the poses only lead on.
        s.plan.gyroscope = Plan::quick().gyroscope;
        let t = super::next(Step::Poses, &s, &Action::PosesDone);
        assert_eq!((t.to, t.effects), (Step::Rates, vec![]));
        // The rate table still turning: the steps are not done.
        rest(&mut s, 90.0);
        let t = super::next(Step::Rates, &s, &Action::RatesDone);
        assert_eq!((t.to, t.effects), (Step::Rates, vec![]));
        rest(&mut s, 0.0);
        let t = super::next(Step::Rates, &s, &Action::RatesDone);
        assert_eq!(
            t.effects,
            [
                Effect::StopTableAuto,
                Effect::FinishCapture,
                Effect::FitOnArrival
            ]
        );
        // A tab back to Results asks for the fit too (the session decides if one is needed).
        s.fit_started = true;
        let t = super::next(Step::Export, &s, &Action::GoTo(Step::Results));
        assert_eq!(t.effects, [Effect::FitOnArrival]);
    }

    #[test]
    fn a_verification_capture_leads_to_verify_not_to_a_fit() {
        let mut s = session();
        with_poses(&mut s);
        s.verify = Some(crate::gui::state::verify::VerifyState {
            correction: crate::calib::core::correction::Correction::new(
                crate::calib::core::model::TriadCalibration::identity(),
                crate::calib::core::model::TriadCalibration::identity(),
            ),
            source: "x.json".into(),
            path: "x.json".into(),
            binding: Default::default(),
            tolerances: Tolerances::default(),
            result: None,
            saved: None,
            calibration_plan: None,
            on_unit: false,
            file: None,
        });
        assert_eq!(next(Step::Rates, &s, &Action::RatesDone), Step::Verify);
        s.plan.gyroscope = None;
        assert_eq!(next(Step::Poses, &s, &Action::PosesDone), Step::Verify);
    }

    #[test]
    fn the_rates_are_not_left_while_the_table_turns() {
        let mut s = session();
        with_poses(&mut s);
        rest(&mut s, 300.0);
        assert!(s.table_turning());
        assert_eq!(next(Step::Rates, &s, &Action::RatesDone), Step::Rates);
        rest(&mut s, 0.0);
        assert!(!s.table_turning());
        assert_eq!(next(Step::Rates, &s, &Action::RatesDone), Step::Results);
    }

    #[test]
    fn back_retraces_the_way_the_wizard_went() {
        let mut s = session();
        assert_eq!(next(Step::Rates, &s, &Action::Back), Step::Poses);
        assert_eq!(next(Step::Poses, &s, &Action::Back), Step::Plan);
        assert_eq!(next(Step::Plan, &s, &Action::Back), Step::Connect);
        assert_eq!(next(Step::Results, &s, &Action::Back), Step::Rates);
        s.plan.gyroscope = None;
        assert_eq!(next(Step::Results, &s, &Action::Back), Step::Poses);
        assert_eq!(next(Step::Export, &s, &Action::Back), Step::Results);
    }

    #[test]
    fn disconnect_and_cancel_without_a_unit_lead_to_connect() {
        let s = session();
        assert_eq!(
            next(Step::Rates, &s, &Action::Disconnect { keep: true }),
            Step::Connect
        );
        assert_eq!(next(Step::Poses, &s, &Action::Cancel), Step::Connect);
        // Continue waits for decoded samples.
        assert_eq!(next(Step::Connect, &s, &Action::Continue), Step::Connect);
    }

    #[test]
    fn export_needs_an_accepted_fit_and_local_actions_stay() {
        let s = session();
        assert_eq!(next(Step::Results, &s, &Action::ToExport), Step::Results);
        for a in [
            Action::UndoRedo,
            Action::TableStep,
            Action::StopTable,
            Action::Write,
        ] {
            assert_eq!(next(Step::Rates, &s, &a), Step::Rates, "{a:?}");
        }
    }
}
