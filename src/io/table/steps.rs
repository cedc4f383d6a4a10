//! The order of a plan on the table: after the fixture's poses, each mounting in turn — the unit
//! put on the table with that axis up (its gravity waited for), the `[dynamic]` oscillations run
//! as sines from rest, every planned rate commanded and held until the tracker captures it, then the table
//! stopped and the technician asked to remount. [`Sequencer::next`] is pure: it is told what the
//! unit and the table show and returns what to say and what to order, so the headless capture
//! and the wizard run the same steps.

use super::worker::Order;
use super::{Capabilities, Travel};
use crate::calib::core::axis::SignedAxis;
use crate::calib::core::samples::Sample;
use crate::calib::plan::segments::SegmentKind;
use crate::calib::plan::Plan;
use std::time::{Duration, Instant};

/// One thing the table does at a mounting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Step {
    /// A planned rate step, °/s.
    Rate(f64),
    /// An oscillation of the `[dynamic]` section.
    Sine {
        /// Its frequency, Hz.
        freq_hz: f64,
        /// Its amplitude, °/s.
        amplitude_dps: f64,
        /// Whole cycles, covering the planned hold.
        cycles: u32,
    },
}

/// A mounting and what the table does at it, in order.
#[derive(Clone, Debug, PartialEq)]
pub struct Stage {
    /// The axis up along the spin axis.
    pub mounting: SignedAxis,
    /// The oscillations (each from rest), then the rate steps.
    pub steps: Vec<Step>,
}

/// The plan's mountings in order, each with its oscillations and then its rate steps (a
/// `[dynamic]` mounting that is also a `[gyroscope]` one is the same stage).
pub fn schedule(plan: &Plan) -> Vec<Stage> {
    let mut stages: Vec<Stage> = Vec::new();
    if let Some(g) = &plan.gyroscope {
        for &m in &g.mountings {
            stages.push(Stage {
                mounting: m,
                steps: g.rates_dps.iter().map(|&r| Step::Rate(r)).collect(),
            });
        }
    }
    if let Some(d) = &plan.dynamic {
        for &m in &d.mountings {
            let sines = d.frequencies_hz.iter().map(|&f| Step::Sine {
                freq_hz: f,
                amplitude_dps: d.amplitude_dps,
                cycles: sine_cycles(d.hold_s, plan.detection.trim_s, f),
            });
            match stages.iter_mut().find(|s| s.mounting == m) {
                // The oscillations first: each starts from rest, as the table stands after the
                // mounting, and the stage then needs no stop until its last rate step.
                Some(s) => {
                    let rates = std::mem::take(&mut s.steps);
                    s.steps = sines.chain(rates).collect();
                }
                None => stages.push(Stage {
                    mounting: m,
                    steps: sines.collect(),
                }),
            }
        }
    }
    stages
}

/// Whole cycles of an oscillation at `freq_hz`: the planned hold and the detector's trim at
/// each end (what it cuts off a run before it measures), at least three, and one more so that
/// a run cut at an up-crossing still holds them.
pub fn sine_cycles(hold_s: f64, trim_s: f64, freq_hz: f64) -> u32 {
    ((hold_s + 2.0 * trim_s) * freq_hz).ceil().max(3.0) as u32 + 1
}

/// Why the plan cannot run on the table: found before the first command.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LimitError {
    /// A planned rate beyond the table's fastest.
    #[error("the plan's rate {rate_dps:+} °/s (mounting {mounting}) is beyond the table's fastest, {max_dps} °/s, by {:.1} °/s: lower gyroscope.rates_dps, or give the table's own limit with --table-max-rate", .rate_dps.abs() - .max_dps)]
    Rate {
        /// The mounting.
        mounting: SignedAxis,
        /// The rate, °/s.
        rate_dps: f64,
        /// The table's fastest, °/s.
        max_dps: f64,
    },
    /// An oscillation whose peak is beyond the table's fastest rate.
    #[error("the plan's oscillation of ±{amplitude_dps} °/s is beyond the table's fastest, {max_dps} °/s, by {:.1} °/s: lower dynamic.amplitude_dps", .amplitude_dps - .max_dps)]
    Amplitude {
        /// The amplitude, °/s.
        amplitude_dps: f64,
        /// The table's fastest, °/s.
        max_dps: f64,
    },
    /// `--table-accel` beyond what the table takes, or not positive.
    #[error(
        "--table-accel {accel_dps2} °/s²: the table takes more than 0 and at most {max_dps2} °/s²"
    )]
    Accel {
        /// Asked, °/s².
        accel_dps2: f64,
        /// The table's largest, °/s².
        max_dps2: f64,
    },
    /// Oscillations planned on a table that runs no sinusoid.
    #[error("the plan has a [dynamic] section, and this table runs no sinusoid (a G-code table): run the oscillations on an Aerosmith table, or drop the section")]
    NoSine,
    /// A rate held longer than a limited travel allows.
    #[error("the plan's rate {rate_dps:+} °/s held {hold_s} s turns the table {turn_deg:.0}°, and its travel is ±{max_deg}°: shorten gyroscope.hold_s or lower the rate")]
    Travel {
        /// The rate, °/s.
        rate_dps: f64,
        /// The planned hold, s.
        hold_s: f64,
        /// The turn it needs, degrees.
        turn_deg: f64,
        /// The table's travel, degrees either way.
        max_deg: f64,
    },
}

/// Check every step of the plan against what the table can do, before it is asked anything.
pub fn check(plan: &Plan, caps: &Capabilities, accel_dps2: f64) -> Result<(), LimitError> {
    if !(accel_dps2 > 0.0 && accel_dps2 <= caps.max_accel_dps2) {
        return Err(LimitError::Accel {
            accel_dps2,
            max_dps2: caps.max_accel_dps2,
        });
    }
    let hold_s = plan.gyroscope.as_ref().map_or(0.0, |g| g.hold_s);
    for stage in schedule(plan) {
        for step in &stage.steps {
            match *step {
                Step::Rate(r) if r.abs() > caps.max_rate_dps => {
                    return Err(LimitError::Rate {
                        mounting: stage.mounting,
                        rate_dps: r,
                        max_dps: caps.max_rate_dps,
                    })
                }
                Step::Rate(r) => {
                    if let Travel::Limited { max_deg } = caps.travel {
                        // The ramp up and down, and the hold itself (three times over, as a
                        // hold may be captured late).
                        let turn_deg = r.abs() * (3.0 * hold_s) + r * r / accel_dps2;
                        if turn_deg > max_deg {
                            return Err(LimitError::Travel {
                                rate_dps: r,
                                hold_s,
                                turn_deg,
                                max_deg,
                            });
                        }
                    }
                }
                Step::Sine { .. } if !caps.sinusoid => return Err(LimitError::NoSine),
                Step::Sine { amplitude_dps, .. } if amplitude_dps > caps.max_rate_dps => {
                    return Err(LimitError::Amplitude {
                        amplitude_dps,
                        max_dps: caps.max_rate_dps,
                    })
                }
                Step::Sine { .. } => {}
            }
        }
    }
    Ok(())
}

/// What the sequencer is told at each turn.
#[derive(Clone, Copy)]
pub struct Observation<'a> {
    /// Now, on the host's clock.
    pub now: Instant,
    /// Every planned fixture pose is captured.
    pub poses_done: bool,
    /// The unit holds still with this axis up (within the plan's pose tolerance), if it does.
    pub up: Option<SignedAxis>,
    /// The gyro's mean over the last half second, body axes, °/s.
    pub gyro_dps: Option<[f64; 3]>,
    /// Whether the tracker has captured a kind.
    pub captured: &'a dyn Fn(SegmentKind) -> bool,
    /// Orders the table has carried out so far.
    pub orders_done: u64,
    /// The table said it is settled since its last order.
    pub settled: bool,
}

/// What to do now.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Tell the technician.
    Say(String),
    /// Order the table.
    Order(Order),
    /// The run cannot go on: why.
    Fail(String),
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Poses,
    Mount {
        k: usize,
        since: Option<Instant>,
    },
    Turning {
        k: usize,
        i: usize,
        since: Instant,
        settled: bool,
    },
    Stopping {
        k: usize,
    },
    Done,
}

/// How long the unit must hold the mounting's gravity before the table turns.
pub const MOUNT_HOLD: Duration = Duration::from_millis(1500);

/// A plan's steps on the table, one turn at a time.
#[derive(Clone, Debug)]
pub struct Sequencer {
    stages: Vec<Stage>,
    phase: Phase,
    accel_dps2: f64,
    rate_tolerance: f64,
    hold_s: f64,
    sent: u64,
    sines_done: Vec<(usize, usize)>,
    skipped: Vec<(usize, usize)>,
}

impl Sequencer {
    /// The steps of `plan` at `accel_dps2` (°/s²).
    pub fn new(plan: &Plan, accel_dps2: f64) -> Sequencer {
        Sequencer {
            stages: schedule(plan),
            phase: Phase::Poses,
            accel_dps2,
            rate_tolerance: plan.detection.rate_tolerance,
            hold_s: plan.gyroscope.as_ref().map_or(0.0, |g| g.hold_s),
            sent: 0,
            sines_done: Vec::new(),
            skipped: Vec::new(),
        }
    }

    /// The stages, in order.
    pub fn stages(&self) -> &[Stage] {
        &self.stages
    }

    /// Every stage done and the table stopped.
    pub fn done(&self) -> bool {
        self.phase == Phase::Done
    }

    /// The mounting under way, if any.
    pub fn mounting(&self) -> Option<SignedAxis> {
        match self.phase {
            Phase::Mount { k, .. } | Phase::Turning { k, .. } | Phase::Stopping { k } => {
                Some(self.stages[k].mounting)
            }
            _ => None,
        }
    }

    /// The step under way: its stage and its place in the stage (none between steps, before
    /// the first mounting and after the last).
    pub fn step_index(&self) -> Option<(usize, usize)> {
        match self.phase {
            Phase::Turning { k, i, .. } => Some((k, i)),
            _ => None,
        }
    }

    /// The step under way, if any.
    pub fn step(&self) -> Option<Step> {
        self.step_index().map(|(k, i)| self.stages[k].steps[i])
    }

    /// The step under way counted over every stage from 1, and how many steps there are.
    pub fn step_of(&self) -> (Option<usize>, usize) {
        let total = self.stages.iter().map(|s| s.steps.len()).sum();
        let at = self.step_index().map(|(k, i)| {
            self.stages[..k]
                .iter()
                .map(|s| s.steps.len())
                .sum::<usize>()
                + i
                + 1
        });
        (at, total)
    }

    /// The step the run is on, or goes to next when the one under way is done (captured, or
    /// skipped): counted over every stage from 1, with its mounting; none once every step is
    /// done or skipped. What the run's line and the grid's "next" both name.
    pub fn upcoming(
        &self,
        captured: &dyn Fn(SegmentKind) -> bool,
    ) -> Option<(usize, SignedAxis, Step)> {
        let (k0, i0) = match self.phase {
            Phase::Poses => (0, 0),
            Phase::Mount { k, .. } => (k, 0),
            Phase::Turning { k, i, .. } => (k, i),
            Phase::Stopping { k } => (k + 1, 0),
            Phase::Done => return None,
        };
        let open = |k: usize, i: usize| {
            let m = self.stages[k].mounting;
            !self.skipped.contains(&(k, i))
                && match self.stages[k].steps[i] {
                    Step::Rate(r) => !captured(SegmentKind::Rate {
                        mounting: m,
                        rate_dps: r,
                    }),
                    Step::Sine { .. } => !self.sines_done.contains(&(k, i)),
                }
        };
        let mut counted: usize = self.stages[..k0.min(self.stages.len())]
            .iter()
            .map(|s| s.steps.len())
            .sum();
        for (k, stage) in self.stages.iter().enumerate().skip(k0) {
            let from = if k == k0 { i0 } else { 0 };
            if let Some(i) = (from..stage.steps.len()).find(|&i| open(k, i)) {
                return Some((counted + i + 1, stage.mounting, stage.steps[i]));
            }
            counted += stage.steps.len();
        }
        None
    }

    /// The mounting the unit is waited for on (the table at rest), if it is.
    pub fn waiting_for_mount(&self) -> Option<SignedAxis> {
        match self.phase {
            Phase::Mount { k, .. } => Some(self.stages[k].mounting),
            _ => None,
        }
    }

    /// Whether the table was told to stop after a stage and that stop is not yet confirmed.
    pub fn stopping(&self) -> bool {
        matches!(self.phase, Phase::Stopping { .. })
    }

    /// Leave the step under way undone: the next turn goes on to the following one (a rate
    /// step skipped is not captured, and the fit goes without it).
    pub fn skip(&mut self) -> Option<Step> {
        let (k, i) = self.step_index()?;
        if !self.skipped.contains(&(k, i)) {
            self.skipped.push((k, i));
        }
        Some(self.stages[k].steps[i])
    }

    fn order(&mut self, o: Order) -> Action {
        self.sent += 1;
        Action::Order(o)
    }

    /// The unit's data stopped (its port lost): the table is stopped and the mounting waited
    /// for again once the data comes back (what was captured stays).
    pub fn pause(&mut self) -> Vec<Action> {
        match self.phase {
            Phase::Turning { k, .. } | Phase::Stopping { k } => {
                self.phase = Phase::Mount { k, since: None };
                vec![
                    self.order(Order::Stop),
                    Action::Say("the unit's data stopped: the table is stopped".into()),
                ]
            }
            _ => Vec::new(),
        }
    }

    /// The first step at stage `k` not done yet.
    fn first_open(&self, k: usize, from: usize, o: &Observation) -> Option<usize> {
        let m = self.stages[k].mounting;
        (from..self.stages[k].steps.len())
            .find(|&i| !self.skipped.contains(&(k, i)) && self.open_step(k, i, m, o))
    }

    fn open_step(&self, k: usize, i: usize, m: SignedAxis, o: &Observation) -> bool {
        match self.stages[k].steps[i] {
            Step::Rate(r) => !(o.captured)(SegmentKind::Rate {
                mounting: m,
                rate_dps: r,
            }),
            Step::Sine { .. } => !self.sines_done.contains(&(k, i)),
        }
    }

    fn start(&mut self, k: usize, i: usize, now: Instant) -> Vec<Action> {
        let m = self.stages[k].mounting;
        self.phase = Phase::Turning {
            k,
            i,
            since: now,
            settled: false,
        };
        match self.stages[k].steps[i] {
            Step::Rate(r) => vec![
                Action::Say(format!("mounting {m}: table to {r:+} °/s")),
                self.order(Order::Rate {
                    rate_dps: r,
                    accel_dps2: self.accel_dps2,
                }),
            ],
            Step::Sine {
                freq_hz,
                amplitude_dps,
                cycles,
            } => vec![
                Action::Say(format!(
                    "mounting {m}: oscillating ±{amplitude_dps} °/s at {freq_hz} Hz, {cycles} cycle(s)"
                )),
                self.order(Order::Sine {
                    amplitude_dps,
                    freq_hz,
                    cycles,
                }),
            ],
        }
    }

    /// Go on from stage `k` after step `i` (or from its first step when `i` is none).
    fn after(&mut self, k: usize, from: usize, o: &Observation) -> Vec<Action> {
        match self.first_open(k, from, o) {
            Some(i) => self.start(k, i, o.now),
            None => {
                self.phase = Phase::Stopping { k };
                vec![self.order(Order::Stop)]
            }
        }
    }

    /// One turn: what the unit and the table show now, and what to do about it.
    pub fn next(&mut self, o: &Observation) -> Vec<Action> {
        let table_settled = o.settled && o.orders_done >= self.sent;
        match self.phase {
            Phase::Poses if o.poses_done => match self.stages.first() {
                None => {
                    self.phase = Phase::Done;
                    Vec::new()
                }
                Some(s) => {
                    let m = s.mounting;
                    self.phase = Phase::Mount { k: 0, since: None };
                    vec![Action::Say(format!(
                        "poses done: mount the unit on the table with {m} up along the spin axis; the table turns once it holds still there"
                    ))]
                }
            },
            Phase::Poses | Phase::Done => Vec::new(),
            Phase::Mount { k, since } => {
                let m = self.stages[k].mounting;
                if o.up != Some(m) {
                    self.phase = Phase::Mount { k, since: None };
                    return Vec::new();
                }
                let since = since.unwrap_or(o.now);
                if o.now.duration_since(since) < MOUNT_HOLD {
                    self.phase = Phase::Mount {
                        k,
                        since: Some(since),
                    };
                    return Vec::new();
                }
                let mut out = vec![Action::Say(format!("mounting {m} held still"))];
                out.extend(self.after(k, 0, o));
                out
            }
            Phase::Turning {
                k,
                i,
                since,
                settled,
            } => self.turning(o, (k, i, since, settled), table_settled),
            Phase::Stopping { k } if table_settled => {
                let next = k + 1;
                if next >= self.stages.len() {
                    self.phase = Phase::Done;
                    return vec![Action::Say(
                        "the table's steps are done; the table is stopped".into(),
                    )];
                }
                let m = self.stages[next].mounting;
                self.phase = Phase::Mount {
                    k: next,
                    since: None,
                };
                vec![Action::Say(format!(
                    "the table stands still: remount the unit with {m} up along the spin axis"
                ))]
            }
            Phase::Stopping { .. } => Vec::new(),
        }
    }

    fn turning(
        &mut self,
        o: &Observation,
        (k, i, since, settled): (usize, usize, Instant, bool),
        table_settled: bool,
    ) -> Vec<Action> {
        let m = self.stages[k].mounting;
        if self.skipped.contains(&(k, i)) {
            return self.after(k, i + 1, o);
        }
        let waited = o.now.duration_since(since).as_secs_f64();
        match self.stages[k].steps[i] {
            Step::Rate(r) => {
                let kind = SegmentKind::Rate {
                    mounting: m,
                    rate_dps: r,
                };
                if (o.captured)(kind) {
                    return self.after(k, i + 1, o);
                }
                let gyro = o.gyro_dps.map(|g| {
                    let v = g[m.index];
                    if m.positive {
                        v
                    } else {
                        -v
                    }
                });
                let agrees =
                    gyro.is_some_and(|g| (g - r).abs() <= self.rate_tolerance * r.abs() + 0.5);
                if !settled && table_settled && agrees {
                    self.phase = Phase::Turning {
                        k,
                        i,
                        since,
                        settled: true,
                    };
                    return vec![Action::Say(format!(
                        "{}: the table is settled and the gyro agrees ({:+.2} °/s): holding",
                        kind.label(),
                        gyro.unwrap_or(f64::NAN)
                    ))];
                }
                let limit = r.abs() / self.accel_dps2 + 3.0 * self.hold_s + 60.0;
                if waited > limit {
                    let seen = gyro.map_or("no still data".into(), |g| format!("{g:+.2} °/s"));
                    let why = if settled {
                        "was not captured"
                    } else if table_settled {
                        "the gyro does not agree with the table"
                    } else {
                        "the table did not settle"
                    };
                    return vec![Action::Fail(format!(
                        "{}: {why} after {waited:.0} s (the gyro reads {seen} about {m}): check the mounting and the table",
                        kind.label()
                    ))];
                }
                Vec::new()
            }
            Step::Sine {
                freq_hz, cycles, ..
            } => {
                let run_s = f64::from(cycles) / freq_hz + 1.0;
                if waited >= run_s && table_settled {
                    self.sines_done.push((k, i));
                    return self.after(k, i + 1, o);
                }
                if waited > 3.0 * run_s + 60.0 {
                    return vec![Action::Fail(format!(
                        "mounting {m}: the oscillation at {freq_hz} Hz did not end after {waited:.0} s"
                    ))];
                }
                Vec::new()
            }
        }
    }
}

/// The last second of the unit: which axis is up when it holds still (the mounting's gravity),
/// and its gyro's mean over the last half second, °/s.
pub fn observe(
    samples: &[Sample],
    rate_hz: f64,
    tol_deg: f64,
) -> (Option<SignedAxis>, Option<[f64; 3]>) {
    let n = (rate_hz.max(1.0)) as usize;
    if samples.len() < n.max(8) {
        return (None, None);
    }
    let last = &samples[samples.len() - n..];
    let half = &last[n / 2..];
    let mean = |s: &[Sample], f: &dyn Fn(&Sample) -> [f64; 3]| {
        let mut m = [0.0; 3];
        for x in s {
            let v = f(x);
            (0..3).for_each(|i| m[i] += v[i] / s.len() as f64);
        }
        m
    };
    let g = mean(half, &|x| [x.gyro.x, x.gyro.y, x.gyro.z]).map(f64::to_degrees);
    let a = mean(last, &|x| [x.accel.x, x.accel.y, x.accel.z]);
    let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    let spread = last
        .iter()
        .map(|x| {
            let d = [x.accel.x - a[0], x.accel.y - a[1], x.accel.z - a[2]];
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
        })
        .fold(0.0, f64::max);
    let turning = g.iter().map(|v| v * v).sum::<f64>().sqrt();
    let still = norm > 1.0 && spread < 0.05 * norm && turning < 3.0;
    let up = still
        .then(|| SignedAxis::nearest(&nalgebra::Vector3::new(a[0], a[1], a[2])))
        .flatten()
        .filter(|(_, angle)| angle.to_degrees() <= tol_deg)
        .map(|(axis, _)| axis);
    (up, Some(g))
}
