//! The wizard driving itself on the simulated IMU: for demonstrations and for the script that
//! takes the README's screenshots (`memscal gui --autopilot`). It does what an operator would,
//! a moment after each step appears, and says which step it is on.

use super::app::{App, FitState, Step};
use crate::calib::sim::Command;
use std::time::{Duration, Instant};

pub struct Autopilot {
    step: Option<Step>,
    since: Instant,
    /// How long each step is shown before acting.
    pub dwell: Duration,
    sent: Option<String>,
}

impl Autopilot {
    pub fn new(dwell: Duration) -> Autopilot {
        Autopilot {
            step: None,
            since: Instant::now(),
            dwell,
            sent: None,
        }
    }

    pub fn drive(&mut self, app: &mut App) {
        if self.step != Some(app.step) {
            self.step = Some(app.step);
            self.since = Instant::now();
            println!("step: {:?}", app.step);
        }
        if self.since.elapsed() < self.dwell {
            return;
        }
        match app.step {
            Step::Connect => {
                app.settings.use_sim = true;
                super::connect::connect(app);
            }
            Step::Plan => super::plan_step::start(app),
            Step::Poses | Step::Rates => self.next_move(app),
            Step::Results => match &app.fit {
                FitState::Idle => app.start_fit(),
                FitState::Done(r) if r.accepted() => app.step = Step::Export,
                _ => {}
            },
            Step::Export if app.exported.is_empty() => {
                let dir = std::env::temp_dir().join("memscal-autopilot");
                let _ = std::fs::create_dir_all(&dir);
                app.settings.export_dir = dir.display().to_string();
                super::export::write_files(app);
            }
            Step::Export if app.verify.is_none() => {
                if let Ok(state) = super::verify::VerifyState::load(&app.exported[0], "") {
                    self.sent = None;
                    super::verify::begin(app, state);
                }
            }
            Step::Export | Step::Verify => {}
        }
    }

    fn next_move(&mut self, app: &mut App) {
        let Some(next) = app.tracker.missing().into_iter().next() else {
            if app.step == Step::Poses && app.plan.gyroscope.is_some() {
                app.step = Step::Rates;
            } else if app.verify.is_some() {
                super::verify::finish(app);
            } else {
                app.step = Step::Results;
            }
            return;
        };
        let key = next.label();
        if self.sent.as_deref() == Some(key.as_str()) {
            return;
        }
        if next.is_pose() && app.step == Step::Rates {
            app.step = Step::Poses;
            return;
        }
        if !next.is_pose() && app.step == Step::Poses {
            app.step = Step::Rates;
            return;
        }
        let commands = match next {
            crate::calib::segments::SegmentKind::Pose { pose } => vec![Command::Pose(pose)],
            crate::calib::segments::SegmentKind::Rate { mounting, rate_dps } => {
                super::rates::table_commands(app, mounting, rate_dps, self.sent.is_none())
            }
        };
        if let Some(src) = &app.source {
            for c in commands {
                src.command(c);
            }
        }
        self.sent = Some(key);
    }
}
