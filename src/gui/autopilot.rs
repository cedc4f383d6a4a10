//! The wizard driving itself on the simulated IMU: for demonstrations and for the script that
//! takes the README's screenshots (`memscal gui --autopilot`). It sends the same actions the
//! pages do, a moment after each step appears, and says which step it is on.

use crate::calib::plan::segments::SegmentKind;
use crate::gui::state::session::{FitState, Session};
use crate::gui::state::settings::Settings;
use crate::gui::state::wizard::{Action, Step};
use std::time::{Duration, Instant};

/// The wizard's own operator.
pub struct Autopilot {
    step: Option<Step>,
    since: Instant,
    /// How long each step is shown before acting.
    pub dwell: Duration,
    sent: Option<SegmentKind>,
    verified: bool,
}

impl Autopilot {
    /// An autopilot that shows each step for `dwell` first.
    pub fn new(dwell: Duration) -> Autopilot {
        Autopilot {
            step: None,
            since: Instant::now(),
            dwell,
            sent: None,
            verified: false,
        }
    }

    /// What to do now on `step`, if anything; on the Plan page, start the plan it shows.
    pub fn drive(&mut self, step: Step, s: &Session, st: &Settings) -> Option<Action> {
        if self.step != Some(step) {
            self.step = Some(step);
            self.since = Instant::now();
            println!("step: {step:?}");
        }
        // The results are what a demonstration's audience reads: three times as long.
        let dwell = match step {
            Step::Results => self.dwell * 3,
            _ => self.dwell,
        };
        if self.since.elapsed() < dwell {
            return None;
        }
        match step {
            Step::Connect if s.source.is_none() => Some(Action::Open),
            Step::Connect => Some(Action::Continue),
            Step::Plan => st.plan().ok().map(|p| Action::StartPoses(Box::new(p))),
            Step::Poses => self.pose(s),
            Step::Rates => self.rate(s),
            Step::Dynamic => crate::gui::pages::dynamic_step::autopilot(s),
            Step::Results => match &s.fit {
                FitState::Done(r) if r.accepted() => Some(Action::ToExport),
                _ => None,
            },
            Step::Export if s.exported.is_empty() => Some(Action::Write),
            Step::Export if !self.verified => {
                self.verified = true;
                self.sent = None;
                Some(Action::StartVerify {
                    calibration: s.exported[0].clone(),
                    tolerance: String::new(),
                    poses_only: false,
                })
            }
            Step::Export | Step::Verify | Step::Noise => None,
        }
    }

    fn pose(&mut self, s: &Session) -> Option<Action> {
        let Some(next) = s.tracker.missing().into_iter().find(|k| k.is_pose()) else {
            return Some(Action::PosesDone);
        };
        let SegmentKind::Pose { pose } = next else {
            return None;
        };
        if self.sent == Some(next) {
            return None;
        }
        self.sent = Some(next);
        Some(Action::Place(pose))
    }

    fn rate(&mut self, s: &Session) -> Option<Action> {
        if s.rates_complete() {
            if s.table_turning() {
                // The table runner stops it after the last step; wait for it to spin down.
                return None;
            }
            return Some(Action::RatesDone);
        }
        (!s.table_auto).then_some(Action::RunTable)
    }
}
