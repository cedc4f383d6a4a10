//! `calibrate --table`: the rate table driven through the plan's rate steps, mountings and
//! oscillations (io::table::steps), its rate stamped on every sample (the recording's
//! `table_dps`), and stopped on every way out (docs/table.md).

use super::Live;
use crate::calib::plan::segments::SegmentKind;
use crate::calib::plan::Plan;
use crate::cmd::{Exit, Failure};
use crate::io::reader::Batch;
use crate::io::table::steps::{check, observe, Action, Observation, Sequencer, Step};
use crate::io::table::worker::TableWorker;
use crate::io::table::{Options, Protocol};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The rate table of a `calibrate` run (`--table …`).
#[derive(Clone, Debug, clap::Args)]
pub struct TableFlags {
    /// The rate table's serial port: memscal commands the plan's rate steps and oscillations
    /// and records the table's rate as `table_dps` (docs/table.md).
    #[arg(long)]
    pub table: Option<PathBuf>,
    /// What the table speaks: aerosmith (Ideal Aerosmith's ASCII set) or gcode (Klipper,
    /// Marlin, GRBL).
    #[arg(long, default_value = "aerosmith", value_parser = protocol)]
    pub table_protocol: Protocol,
    /// The table port's baud rate.
    #[arg(long, default_value_t = 9600)]
    pub table_baud: u32,
    /// The acceleration of every rate change, °/s².
    #[arg(long, default_value_t = 100.0, value_parser = accel)]
    pub table_accel: f64,
    /// The table's fastest rate, °/s, from its specification [default: aerosmith 1000, gcode 360].
    #[arg(long, value_parser = max_rate)]
    pub table_max_rate: Option<f64>,
    /// G-code: the rotary axis letter, or Klipper's manual stepper's name.
    #[arg(long, default_value = "A")]
    pub table_axis: String,
    /// The longest wait for the table's answer before it counts as silent, seconds.
    #[arg(long, default_value_t = 2.0, value_parser = reply_s)]
    pub table_reply_s: f64,
}

fn protocol(s: &str) -> Result<Protocol, crate::io::table::UnknownProtocol> {
    s.parse()
}

fn accel(s: &str) -> Result<f64, crate::cmd::ValueError> {
    crate::cmd::parse::number_in(s, 0.01, 100_000.0, "°/s²")
}

fn max_rate(s: &str) -> Result<f64, crate::cmd::ValueError> {
    crate::cmd::parse::number_in(s, 0.01, 100_000.0, "°/s")
}

fn reply_s(s: &str) -> Result<f64, crate::cmd::ValueError> {
    crate::cmd::parse::number_in(s, 0.05, 60.0, "seconds")
}

/// The table's share of a capture: its worker, the plan's steps, what was last said of it.
pub(super) struct Bench {
    worker: TableWorker,
    steps: Sequencer,
    port: String,
    /// The table reports only its commanded rate.
    pub(super) commanded: bool,
    last_turn: Instant,
    pose_tolerance_deg: f64,
    stamper: Stamper,
}

/// Stamps a unit's samples with the table's rate: shared by every unit on the table.
#[derive(Clone)]
pub(super) struct Stamper {
    rates: crate::io::table::worker::Rates,
    /// A sinusoid is under way.
    sine: Arc<AtomicBool>,
}

impl Stamper {
    /// Stamp each sample of a batch just taken with the table's rate at its (host) time: the
    /// last sample arrived about now, the others `1/rate` apart before it. A rate the unit's
    /// own stream carries (its `table` column: an acquisition sampling the table with the
    /// unit) is kept as it is: it is the table's rate at the sample's own instant. During a
    /// sinusoid the polled rate is no reference (a reading every 50 ms of an oscillation of
    /// up to tens of Hz): it is left empty, and the oscillations' gains come from the planned
    /// amplitude ([`crate::cmd::dynamic::run`]).
    pub(super) fn stamp(&self, batch: &mut Batch, rate_hz: Option<f64>) {
        let streamed = std::mem::take(&mut batch.table_dps);
        let sine = self.sine.load(Ordering::Relaxed);
        let n = batch.samples.len();
        batch.table_dps = self
            .rates
            .stamp(n, rate_hz, Instant::now(), &streamed, sine);
    }
}

/// What the units on the table show, for one turn of the steps.
pub(super) struct Shown<'a> {
    /// Every planned fixture pose is captured (by every unit).
    pub poses_done: bool,
    /// The axis up (the same for every unit), if held still.
    pub up: Option<crate::calib::core::axis::SignedAxis>,
    /// The gyro's mean, °/s (the unit farthest from the step's rate).
    pub gyro_dps: Option<[f64; 3]>,
    /// Whether a kind is captured (by every unit).
    pub captured: &'a dyn Fn(SegmentKind) -> bool,
}

/// How often the steps are looked at.
const TURN: Duration = Duration::from_millis(100);
/// Settled: within this of the commanded rate, °/s.
const SETTLED_DPS: f64 = 1.0;

impl Bench {
    /// Open the table, make sure it is one, check the plan against it: all before any motion.
    pub(super) fn open(
        flags: &TableFlags,
        table: &std::path::Path,
        plan: &Plan,
        unit_ports: &[&str],
        say: &mut dyn FnMut(String),
    ) -> Result<Bench, Failure> {
        let port = table.display().to_string();
        let same = |a: &str, b: &str| {
            a == b
                || std::fs::canonicalize(a)
                    .ok()
                    .zip(std::fs::canonicalize(b).ok())
                    .is_some_and(|(x, y)| x == y)
        };
        if unit_ports.iter().any(|p| same(&port, p)) {
            return Err(Failure::error(format!(
                "--table {port} is the unit's --port: the table needs a port of its own"
            )));
        }
        let options = Options {
            port: port.clone(),
            baud: flags.table_baud,
            protocol: flags.table_protocol,
            reply_bound: Duration::from_secs_f64(flags.table_reply_s),
            max_rate_dps: flags.table_max_rate,
            axis: flags.table_axis.clone(),
        };
        let (table, id) = crate::io::table::open(&options).map_err(|e| match e {
            crate::io::table::OpenError::Port(p) => Failure::error(p.to_string()),
            crate::io::table::OpenError::Table(t) => {
                Failure::new(Exit::TableFailed, format!("{t}; nothing was moved"))
            }
        })?;
        let caps = table.capabilities();
        check(plan, &caps, flags.table_accel)
            .map_err(|e| Failure::error(format!("table on {port}: {e}; nothing was moved")))?;
        say(format!(
            "table on {port}: {} ({}), up to {} °/s, {}",
            id.protocol,
            id.about,
            caps.max_rate_dps,
            if caps.measured_rate {
                "its measured rate recorded as table_dps"
            } else {
                "no measured rate: table_dps is the commanded rate (marked table_commanded)"
            }
        ));
        let worker = TableWorker::spawn(table, SETTLED_DPS)
            .map_err(|e| Failure::error(format!("starting the table's thread: {e}")))?;
        let stamper = Stamper {
            rates: worker.rates(),
            sine: Arc::new(AtomicBool::new(false)),
        };
        Ok(Bench {
            stamper,
            worker,
            steps: Sequencer::new(plan, flags.table_accel),
            port,
            commanded: !caps.measured_rate,
            last_turn: Instant::now(),
            pose_tolerance_deg: plan.detection.pose_tolerance_deg,
        })
    }

    /// Stamp each sample of a batch just taken with the table's rate ([`Stamper::stamp`]).
    pub(super) fn stamp(&self, batch: &mut Batch, rate_hz: Option<f64>) {
        self.stamper.stamp(batch, rate_hz);
    }

    /// What stamps a unit's samples with the table's rate, for a unit on another thread.
    pub(super) fn stamper(&self) -> Stamper {
        self.stamper.clone()
    }

    /// The unit's data stopped: the table is stopped at once.
    pub(super) fn pause(&mut self, live: &mut Live) {
        for a in self.steps.pause() {
            self.act(a, &mut |s| live.say(s));
        }
    }

    /// Whether every step is done and the table stopped.
    pub(super) fn done(&self) -> bool {
        self.steps.done()
    }

    fn act(&mut self, a: Action, say: &mut dyn FnMut(String)) -> Option<Failure> {
        match a {
            Action::Say(s) => say(s),
            Action::Order(o) => self.worker.order(o),
            Action::Fail(why) => return Some(Failure::new(Exit::TableFailed, why)),
        }
        None
    }

    /// The table failed or fell silent: why, as the run's end.
    pub(super) fn failed(&self) -> Option<Failure> {
        let f = self.worker.failure()?;
        let why = if f.is_silent() {
            format!("{f}: the run is stopped, the table told to stop (STO)")
        } else {
            format!("{f}: the run is stopped and the table told to stop")
        };
        Some(Failure::new(Exit::TableFailed, why))
    }

    /// Whether it is time for the next turn of the steps (every [`TURN`]).
    pub(super) fn due(&mut self) -> bool {
        if self.last_turn.elapsed() < TURN {
            return false;
        }
        self.last_turn = Instant::now();
        true
    }

    /// The step under way, if any, with its mounting.
    pub(super) fn step(&self) -> Option<(crate::calib::core::axis::SignedAxis, Step)> {
        self.steps.mounting().zip(self.steps.step())
    }

    /// The mounting the units are waited for on (the table at rest), if they are.
    pub(super) fn waiting_for_mount(&self) -> Option<crate::calib::core::axis::SignedAxis> {
        self.steps.waiting_for_mount()
    }

    /// One turn of the steps on what the units show; `Some` when the run must end (a step
    /// never settled or was never captured).
    pub(super) fn drive(&mut self, shown: &Shown, say: &mut dyn FnMut(String)) -> Option<Failure> {
        let state = self.worker.state();
        let o = Observation {
            now: Instant::now(),
            poses_done: shown.poses_done,
            up: shown.up,
            gyro_dps: shown.gyro_dps,
            captured: shown.captured,
            orders_done: state.done,
            settled: state.settled,
        };
        let actions = self.steps.next(&o);
        let mut failure = None;
        for a in actions {
            if let Some(f) = self.act(a, say) {
                failure = Some(f);
                break;
            }
        }
        let sine = matches!(self.steps.step(), Some(Step::Sine { .. }));
        self.stamper.sine.store(sine, Ordering::Relaxed);
        failure
    }

    /// One turn of the steps; `Some` when the run must end (the table failed or fell silent, a
    /// step never settled).
    pub(super) fn turn(&mut self, live: &mut Live) -> Option<Failure> {
        if let Some(f) = self.failed() {
            return Some(f);
        }
        if !self.due() {
            return None;
        }
        let rate = crate::calib::core::samples::rate_from_time(live.window.tail(4000));
        let (up, gyro) = rate.map_or((None, None), |r| {
            observe(&live.window.samples, r, self.pose_tolerance_deg)
        });
        let plan_poses = live.tracker.planned();
        let captured = live.tracker.captured.clone();
        let poses_done = plan_poses
            .iter()
            .filter(|k| matches!(k, SegmentKind::Pose { .. }))
            .all(|k| captured.iter().any(|c| c.kind == *k));
        let is_captured = |k: SegmentKind| captured.iter().any(|c| c.kind == k);
        let shown = Shown {
            poses_done,
            up,
            gyro_dps: gyro,
            captured: &is_captured,
        };
        self.drive(&shown, &mut |s| live.say(s))
    }

    /// Stop the table and end its thread; say that it stands still (or that the stop could
    /// not be confirmed).
    pub(super) fn finish(self, say: &mut dyn FnMut(String)) {
        let port = self.port.clone();
        let st = self.worker.finish();
        if st.failure.as_ref().is_some_and(|f| f.is_silent()) {
            say(format!(
                "table on {port}: STO sent, unconfirmed (the table is silent): make sure it stands still"
            ));
        } else if st.stopped {
            say(format!("table on {port}: stopped"));
        } else {
            say(format!(
                "table on {port}: the stop was not confirmed: make sure it stands still"
            ));
        }
    }
}
