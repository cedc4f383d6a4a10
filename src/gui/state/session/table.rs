//! The rate table's work on the session: the turn the unit makes now, the simulated table's next step and its own run, and stopping it.

use super::*;
use crate::calib::core::axis::SignedAxis;
use crate::calib::plan::segments::SegmentKind;
use crate::calib::sim::Command;

impl Session {
    /// The unit's mean rate over the last half second, °/s.
    pub fn recent_rate_dps(&self) -> Option<f64> {
        let n = ((0.5 * self.rate_hz()) as usize).clamp(1, self.samples.len().max(1));
        let tail = self.samples.get(self.samples.len().checked_sub(n)?..)?;
        if tail.is_empty() {
            return None;
        }
        let mean = tail.iter().map(|s| s.gyro).sum::<nalgebra::Vector3<f64>>() / n as f64;
        Some(mean.norm().to_degrees())
    }

    /// The turn over the last half second about the axis that is up, with its sign (a
    /// rate step's own sign convention): that axis and °/s.
    pub fn recent_turn(&self) -> Option<(SignedAxis, f64)> {
        let n = ((0.5 * self.rate_hz()) as usize).clamp(10, self.samples.len().max(10));
        let tail = self.samples.get(self.samples.len().checked_sub(n)?..)?;
        let k = tail.len() as f64;
        let accel = tail.iter().map(|s| s.accel).sum::<nalgebra::Vector3<f64>>() / k;
        let gyro = tail.iter().map(|s| s.gyro).sum::<nalgebra::Vector3<f64>>() / k;
        let (up, _) = SignedAxis::nearest(&accel)?;
        Some((up, gyro.dot(&up.unit()).to_degrees()))
    }

    /// Whether the table still turns: faster than 40 % of the slowest planned rate.
    pub fn table_turning(&self) -> bool {
        let slowest = self
            .plan
            .gyroscope
            .as_ref()
            .and_then(|g| g.rates_dps.iter().map(|r| r.abs()).reduce(f64::min))
            .unwrap_or(12.5);
        self.recent_rate_dps().is_some_and(|r| r > 0.4 * slowest)
    }

    pub(super) fn slowest_rate(&self) -> f64 {
        self.plan
            .gyroscope
            .as_ref()
            .and_then(|g| g.rates_dps.iter().map(|r| r.abs()).reduce(f64::min))
            .unwrap_or(12.5)
    }

    /// The table's rate for the `n` samples a drain just brought, beside what their stream
    /// carried (`streamed`): a serial unit beside a connected table gets the table's polled
    /// rate at their arrival, as `calibrate --table` stamps it (none during a sinusoid, where a
    /// 50 ms poll is no reference); a rate the stream carries is kept, and the simulated unit's
    /// stream carries its own table's.
    pub(super) fn stamped_table(&self, streamed: &[f64], n: usize) -> Vec<f64> {
        let Some(link) = self.rate_table.link.as_ref().filter(|_| !self.is_sim()) else {
            return streamed.to_vec();
        };
        let sine = self.rate_table.run.as_ref().is_some_and(|r| {
            matches!(
                r.steps.step(),
                Some(crate::io::table::steps::Step::Sine { .. })
            )
        });
        let rate = Some(self.rate_hz());
        link.worker
            .rates()
            .stamp(n, rate, Instant::now(), streamed, sine)
    }

    /// Set the simulated table for the first rate step still missing.
    pub fn table_step(&mut self) {
        let Some(kind) = self.next_rate_step() else {
            return;
        };
        self.send_table(kind, false);
    }

    /// The rate step the grid marks next: with the table running the rate steps, the one its
    /// run is on or goes to next (what the run's line names, skipped steps passed over);
    /// otherwise the first planned one not captured yet.
    pub fn rate_step_shown_next(&self) -> Option<SegmentKind> {
        let Some(run) = self
            .rate_table
            .run
            .as_ref()
            .filter(|r| r.kind == RunKind::Rates)
        else {
            return self.next_rate_step();
        };
        let captured = |k: SegmentKind| self.tracker.captured.iter().any(|c| c.kind == k);
        match run.steps.upcoming(&captured)? {
            (_, mounting, crate::io::table::steps::Step::Rate(rate_dps)) => {
                Some(SegmentKind::Rate { mounting, rate_dps })
            }
            _ => None,
        }
    }

    /// The first planned rate step not captured yet.
    pub fn next_rate_step(&self) -> Option<SegmentKind> {
        self.tracker.missing().into_iter().find(|k| !k.is_pose())
    }

    pub(super) fn send_table(&mut self, kind: SegmentKind, remount: bool) {
        let SegmentKind::Rate { mounting, rate_dps } = kind else {
            return;
        };
        let commands = self.table_commands(mounting, rate_dps, remount);
        for c in &commands {
            self.command(*c);
        }
        self.table_sent = Some(kind);
        let words: Vec<String> = commands.iter().map(Command::to_string).collect();
        self.say(format!("simulated table: {}", words.join(", then ")));
    }

    /// What the simulated table needs for a step: remount the unit when it is not already up on
    /// that axis (or always, with `remount`), then set the rate.
    pub fn table_commands(
        &self,
        mounting: SignedAxis,
        rate_dps: f64,
        remount: bool,
    ) -> Vec<Command> {
        let up = self
            .samples
            .last()
            .and_then(|s| SignedAxis::nearest(&s.accel))
            .map(|(a, _)| a);
        let mut commands = Vec::new();
        if remount || up != Some(mounting) {
            commands.push(Command::Mount(mounting));
        }
        commands.push(Command::Rate(rate_dps));
        commands
    }

    /// Stop the table (the simulated one turns no more; a real one the technician stops).
    pub fn stop_table(&mut self) {
        self.table_auto = false;
        self.table_sent = None;
        if self.is_sim() {
            self.command(Command::Rate(0.0));
            self.say("simulated table: stopped".into());
        }
    }

    /// The simulated table running the remaining steps: the next one once the last is in.
    pub(super) fn run_table(&mut self) {
        if !self.table_auto || !self.is_sim() {
            return;
        }
        match self.next_rate_step() {
            Some(kind) if self.table_sent != Some(kind) => {
                let first = self.table_sent.is_none();
                self.send_table(kind, first);
            }
            Some(_) => {}
            None => self.stop_table(),
        }
    }
}

use crate::gui::state::table::{
    RunKind, TableChoice, TableLink, TableOpenError, TableRun, SETTLED_DPS,
};
use crate::io::table::steps::{check, observe, Action as Step, Observation};
use crate::io::table::worker::{Order, TableWorker};

/// How often the steps are looked at.
const TURN: Duration = Duration::from_millis(100);

impl Session {
    /// Connect the table the Connect page describes (after the unit): opened, identified and
    /// its thread started, nothing moved. A table connected before is closed first.
    pub fn open_table(&mut self, c: &TableChoice) -> Result<(), TableOpenError> {
        self.close_table("another table is connected");
        let (table, name, about) = if c.sim {
            let Some(Source::Sim(live)) = &self.source else {
                return Err(TableOpenError::SimNeedsSimUnit);
            };
            let about = "Aerosmith set, turning the simulated unit".into();
            (live.table(), "the simulated table".to_string(), about)
        } else {
            let port = c.port.trim().to_string();
            if port.is_empty() {
                return Err(TableOpenError::NoPort);
            }
            if self.link.as_ref().is_some_and(|l| l.name == port) {
                return Err(TableOpenError::UnitsPort(port));
            }
            let options = crate::io::table::Options {
                port: port.clone(),
                baud: c.baud,
                protocol: c.protocol,
                reply_bound: Duration::from_secs(2),
                max_rate_dps: Some(c.max_rate_dps),
                axis: "A".into(),
            };
            let (table, id) = crate::io::table::open(&options)?;
            (table, port, format!("{} ({})", id.protocol, id.about))
        };
        self.attach_table(table, name, about, c)
    }

    /// Put `table` under the wizard: its limits (its fastest rate no more than the choice's),
    /// its thread started. The tests attach pretend tables through it.
    pub(crate) fn attach_table(
        &mut self,
        table: Box<dyn crate::io::table::Table>,
        name: String,
        about: String,
        c: &TableChoice,
    ) -> Result<(), TableOpenError> {
        let mut caps = table.capabilities();
        caps.max_rate_dps = caps.max_rate_dps.min(c.max_rate_dps);
        // The simulated table of a unit stepped frame by frame (the UI tests) answers once a
        // frame: read as often as it answers, its readings follow the unit's time, not the
        // wall clock's (at 50 ms an oscillation of a few frames could pass unread).
        let every = match (&self.source, self.pacing) {
            (Some(Source::Sim(_)), crate::io::livesim::Pacing::PerPoll(_)) => Duration::ZERO,
            _ => crate::io::table::worker::POLL,
        };
        let worker =
            TableWorker::spawn_every(table, SETTLED_DPS, every).map_err(TableOpenError::Thread)?;
        self.say(format!(
            "table connected: {name}, {about}; up to {} °/s at {} °/s²{}",
            caps.max_rate_dps,
            c.accel_dps2,
            if caps.measured_rate {
                ""
            } else {
                "; it reports no measured rate: the rate shown is the one commanded"
            }
        ));
        self.rate_table.note = None;
        self.rate_table.link = Some(TableLink {
            name,
            about,
            caps,
            accel_dps2: c.accel_dps2,
            worker,
        });
        Ok(())
    }

    /// Stop the table and close it (its thread ends after the stop), saying `why`.
    pub fn close_table(&mut self, why: &str) {
        self.rate_table.run = None;
        let Some(link) = self.rate_table.link.take() else {
            return;
        };
        let st = link.worker.finish();
        let words = if st.stopped {
            format!("{}: stopped and closed ({why})", link.name)
        } else {
            format!(
                "{}: closed ({why}), the stop not confirmed: make sure it stands still",
                link.name
            )
        };
        self.say(words);
    }

    /// Stop the table now (the red button, Esc, leaving the page, the window closing): the run
    /// under way ends, what it captured stays.
    pub fn stop_table_now(&mut self, why: &str) {
        let Some(link) = &self.rate_table.link else {
            return;
        };
        link.worker.order(Order::Stop);
        let name = link.name.clone();
        let had_run = self.rate_table.run.take().is_some();
        let words = if had_run {
            format!("{name} stopped ({why}); the steps captured so far are kept: Run the steps goes on with the rest")
        } else {
            format!("{name} stopped ({why})")
        };
        self.rate_table.note = Some((words.clone(), false));
        self.say(words);
    }

    /// The plan's part that `kind` runs: its rate steps alone, or its oscillations alone.
    fn run_plan(&self, kind: RunKind) -> Plan {
        let mut plan = self.plan.clone();
        match kind {
            RunKind::Rates => plan.dynamic = None,
            RunKind::Oscillations => plan.gyroscope = None,
        }
        plan
    }

    /// What of `plan` the connected table cannot do (a rate or an oscillation beyond its
    /// fastest, an acceleration or a turn beyond it), in the wizard's words; none without a
    /// table or when it can do it all.
    pub fn beyond_the_table(&self, plan: &Plan) -> Option<String> {
        let link = self.rate_table.link.as_ref()?;
        let e = check(plan, &link.caps, link.accel_dps2).err()?;
        Some(
            format!("{}: {e}", link.name)
                .replace("--table-max-rate", "the table's max rate on 1 Connect")
                .replace("--table-accel", "the table's acceleration")
                .replace("gyroscope.rates_dps", "the rates (Rates, °/s on 2 Plan)"),
        )
    }

    /// Start running the plan's steps of `kind` on the table, once every planned rate and
    /// amplitude is checked against it (a step beyond it is named, and nothing moves).
    pub fn run_table_steps(&mut self, kind: RunKind) {
        let plan = self.run_plan(kind);
        let Some(link) = &self.rate_table.link else {
            self.error = Some("no rate table is connected: connect one on 1 Connect".into());
            return;
        };
        if let Some(why) = self.beyond_the_table(&plan) {
            let words = format!("{why}; nothing was moved");
            self.rate_table.note = Some((words.clone(), true));
            self.say(words);
            return;
        }
        let steps = crate::io::table::steps::Sequencer::new(&plan, link.accel_dps2);
        let base = link.worker.ordered();
        self.rate_table.note = None;
        self.rate_table.run = Some(TableRun {
            kind,
            steps,
            base,
            paused: false,
            last_turn: Instant::now(),
            mounted: None,
            said: String::new(),
        });
        self.say(format!(
            "{}: running the {}",
            self.rate_table
                .link
                .as_ref()
                .map_or("", |l| l.name.as_str()),
            match kind {
                RunKind::Rates => "rate steps",
                RunKind::Oscillations => "oscillations",
            }
        ));
    }

    /// Pause the run (the table stopped; the step under way starts again on Resume), or resume
    /// it.
    pub fn pause_table_steps(&mut self) {
        let (Some(run), Some(link)) = (&mut self.rate_table.run, &self.rate_table.link) else {
            return;
        };
        run.paused = !run.paused;
        let words = if run.paused {
            for a in run.steps.pause() {
                if let Step::Order(o) = a {
                    link.worker.order(o);
                }
            }
            // Stopped even between steps.
            link.worker.order(Order::Stop);
            format!("{}: paused, the table is stopped", link.name)
        } else {
            format!(
                "{}: resumed: the step starts again once the unit holds still on the table",
                link.name
            )
        };
        self.say(words);
    }

    /// Leave the step under way undone and go on to the next.
    pub fn skip_table_step(&mut self) {
        let Some(run) = &mut self.rate_table.run else {
            return;
        };
        if let Some(step) = run.steps.skip() {
            let what = match step {
                crate::io::table::steps::Step::Rate(r) => format!("the rate step {r:+} °/s"),
                crate::io::table::steps::Step::Sine { freq_hz, .. } => {
                    format!("the oscillation at {freq_hz} Hz")
                }
            };
            self.say(format!("{what} skipped: the fit goes without it"));
        }
    }

    /// The unit's data stopped (its port lost): the table is stopped at once; the steps go on
    /// when the unit holds still on its mounting again.
    pub(super) fn table_unit_lost(&mut self) {
        let (Some(run), Some(link)) = (&mut self.rate_table.run, &self.rate_table.link) else {
            return;
        };
        for a in run.steps.pause() {
            match a {
                Step::Order(o) => link.worker.order(o),
                Step::Say(s) => run.said = s,
                Step::Fail(_) => {}
            }
        }
        link.worker.order(Order::Stop);
        let words = format!("{}: stopped, the unit's port is lost", link.name);
        self.rate_table.note = Some((words.clone(), true));
        self.say(words);
    }

    /// Every pass: the table's health (silent, refusing, its thread gone) and the run's next
    /// turn.
    pub(super) fn drive_table(&mut self) {
        let Some(link) = &self.rate_table.link else {
            return;
        };
        if let Some(why) = table_fault(link) {
            self.close_table("it failed");
            self.rate_table.note = Some((why.clone(), true));
            self.error = Some(why.clone());
            self.say(why);
            return;
        }
        let due = self
            .rate_table
            .run
            .as_ref()
            .is_some_and(|r| !r.paused && r.last_turn.elapsed() >= TURN);
        if due {
            self.table_turn();
        }
    }

    fn table_turn(&mut self) {
        let rate = self.rate_hz();
        let tol = self.plan.detection.pose_tolerance_deg;
        let (up, gyro) = observe(self.samples.held(), rate, tol);
        let sim = self.is_sim();
        let captured = &self.tracker.captured;
        let is_captured = |k: SegmentKind| captured.iter().any(|c| c.kind == k);
        let (Some(run), Some(link)) = (&mut self.rate_table.run, &self.rate_table.link) else {
            return;
        };
        run.last_turn = Instant::now();
        let state = link.worker.state();
        let o = Observation {
            now: Instant::now(),
            poses_done: true,
            up,
            gyro_dps: gyro,
            captured: &is_captured,
            orders_done: state.done.saturating_sub(run.base),
            settled: state.settled,
        };
        let actions = run.steps.next(&o);
        let mut said = Vec::new();
        let mut failed = None;
        for a in actions {
            match a {
                Step::Say(s) => said.push(s),
                Step::Order(o) => link.worker.order(o),
                Step::Fail(why) => failed = Some(why),
            }
        }
        // The simulated unit is put on the table by the wizard, as a technician would.
        let mount = run
            .steps
            .waiting_for_mount()
            .filter(|m| run.mounted != Some(*m));
        let mount = mount.filter(|_| sim);
        if let Some(m) = mount {
            run.mounted = Some(m);
        }
        let done = run.steps.done();
        if let Some(s) = said.last() {
            run.said = s.clone();
        }
        if let Some(m) = mount {
            self.command(Command::Mount(m));
        }
        for s in said {
            self.say(s);
        }
        if let Some(why) = failed {
            self.stop_table_now("a step failed");
            let words = format!("{why}; the table is stopped");
            self.rate_table.note = Some((words.clone(), true));
            self.say(words);
        } else if done {
            // Said of the run that ended, so that the other page does not read it as its own.
            let what = match self.rate_table.run.as_ref().map(|r| r.kind) {
                Some(RunKind::Oscillations) => "every oscillation run",
                _ => "every rate step run",
            };
            self.rate_table.run = None;
            let words = format!("{what}; the table is stopped");
            self.rate_table.note = Some((words, false));
        }
    }
}

/// Why the table can no longer be driven, in words with what to do: silent, refusing, or its
/// thread gone.
fn table_fault(link: &TableLink) -> Option<String> {
    if let Some(f) = link.worker.failure() {
        return Some(if f.is_silent() {
            format!("{f}: the steps are stopped and the table told to stop; make sure it stands still, check its cable and power, then connect it again on 1 Connect")
        } else {
            format!("{f}: the steps are stopped and the table told to stop; check the table's mode and limits, then connect it again on 1 Connect")
        });
    }
    (!link.worker.alive()).then(|| {
        format!(
            "{}: the table's thread ended unexpectedly (a fault in memscal); the table was told to stop: make sure it stands still, then connect it again on 1 Connect",
            link.name
        )
    })
}

impl Session {
    /// The wizard went to `step`: a run of another page's steps is stopped (Back, a tab,
    /// Cancel, Disconnect all lead here).
    pub fn table_left_for(&mut self, step: crate::gui::state::wizard::Step) {
        use crate::gui::state::wizard::Step as Page;
        let page = match self.rate_table.run.as_ref().map(|r| r.kind) {
            Some(RunKind::Rates) => Page::Rates,
            Some(RunKind::Oscillations) => Page::Dynamic,
            None => return,
        };
        if step != page {
            self.stop_table_now(&format!("left for {}", step.title()));
        }
    }
}
