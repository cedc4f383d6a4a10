//! A batch on one rate table (`calibrate --table T --port P1 --port P2 …`): the table's steps are
//! commanded once for every unit bolted to it ([`Bench`], io::table::steps), while each unit's
//! holds are decided by its own tracker from its own stillness and gyro. Each unit's session
//! shows what it sees ([`UnitView`]); the steps go on from what every unit still in the batch
//! shows: the fixture's poses done by all, the mounting's gravity held by all, a step captured by
//! all. A unit that lags behind the others at a wait (its poses, a mounting, a step) for
//! `--straggler-s` is given up, named, and the others go on.

use super::bench::{Bench, Shown};
use crate::calib::core::axis::SignedAxis;
use crate::calib::plan::segments::SegmentKind;
use crate::cmd::Failure;
use crate::io::table::steps::Step;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// What one unit on the table shows, published by its session at each of its checks.
#[derive(Clone, Debug, Default)]
pub struct UnitView {
    /// The axis up when it holds still.
    pub up: Option<SignedAxis>,
    /// Its gyro's mean over the last half second, °/s.
    pub gyro_dps: Option<[f64; 3]>,
    /// Every planned fixture pose is captured.
    pub poses_done: bool,
    /// The kinds its tracker captured.
    pub captured: Vec<SegmentKind>,
    /// Its port is lost now.
    pub lost: bool,
    /// Its capture has ended (complete, or in trouble).
    pub ended: bool,
}

/// A unit's share of the table: what it shows, and the word that it is given up.
#[derive(Clone, Default)]
pub struct OnTable {
    /// What it shows.
    pub view: Arc<Mutex<UnitView>>,
    /// Set when the batch gives the unit up: why.
    pub give_up: Arc<Mutex<Option<String>>>,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl OnTable {
    /// Why the unit is given up, if it is.
    pub fn given_up(&self) -> Option<String> {
        lock(&self.give_up).clone()
    }

    fn give_up(&self, why: String) {
        lock(&self.give_up).get_or_insert(why);
    }

    /// Publish what the unit shows now.
    pub fn show(&self, v: UnitView) {
        *lock(&self.view) = v;
    }
}

/// The table's side of a batch: the table, every unit's share, and who is waited for.
pub struct Fixture {
    /// The table.
    pub bench: Bench,
    /// Each unit's serial and share, in the order of the ports.
    pub units: Vec<(String, OnTable)>,
    /// Some units are ready at a wait and these are not, since then.
    lagging: Option<(Vec<usize>, Instant)>,
}

impl Fixture {
    /// The table driven for `units`.
    pub fn new(bench: Bench, units: Vec<(String, OnTable)>) -> Fixture {
        Fixture {
            bench,
            units,
            lagging: None,
        }
    }

    /// One turn: the units looked at, the steps driven. `Some` when the table failed (every
    /// unit is then given up with why); a unit that lags behind the others for `straggler_s`,
    /// or does not capture a step the others captured, is given up and said so.
    pub fn turn(&mut self, straggler_s: f64, say: &mut dyn FnMut(&str, String)) -> Option<Failure> {
        if let Some(f) = self.bench.failed() {
            self.give_up_all(&f.message);
            return Some(f);
        }
        if !self.bench.due() {
            return None;
        }
        let views: Vec<(usize, UnitView)> = self
            .units
            .iter()
            .enumerate()
            .map(|(k, (_, u))| (k, lock(&u.view).clone()))
            .filter(|(k, v)| !v.ended && !v.lost && self.units[*k].1.given_up().is_none())
            .collect();
        if views.is_empty() {
            return None;
        }
        let step = self.bench.step();
        let shown = combine(&views, step);
        self.stragglers(&views, step, straggler_s, say);
        let captured = |k: SegmentKind| views.iter().all(|(_, v)| v.captured.contains(&k));
        let s = Shown {
            captured: &captured,
            ..shown
        };
        let failure = self.bench.drive(&s, &mut |t| say("table", t))?;
        // A step some units captured and others not: those are given up, the others go on.
        let laggards: Vec<usize> = match step {
            Some((m, Step::Rate(r))) => {
                let kind = SegmentKind::Rate {
                    mounting: m,
                    rate_dps: r,
                };
                let (done, not): (Vec<_>, Vec<_>) =
                    views.iter().partition(|(_, v)| v.captured.contains(&kind));
                if done.is_empty() {
                    Vec::new()
                } else {
                    not.iter().map(|(k, _)| *k).collect()
                }
            }
            _ => Vec::new(),
        };
        if laggards.is_empty() {
            self.give_up_all(&failure.message);
            return Some(failure);
        }
        for k in laggards {
            let why = format!("{} (the other units captured it)", failure.message);
            say(&self.units[k].0, format!("given up: {why}"));
            self.units[k].1.give_up(why);
        }
        None
    }

    fn give_up_all(&self, why: &str) {
        for (_, u) in &self.units {
            u.give_up(format!("the table failed: {why}"));
        }
    }

    /// The units not ready at a wait that the others are ready at (their poses, the mounting's
    /// gravity): given up after `straggler_s`.
    fn stragglers(
        &mut self,
        views: &[(usize, UnitView)],
        step: Option<(SignedAxis, Step)>,
        straggler_s: f64,
        say: &mut dyn FnMut(&str, String),
    ) {
        let wait = self.bench.waiting_for_mount();
        let ready = |v: &UnitView| match (step, wait) {
            (None, Some(m)) => v.poses_done && v.up == Some(m),
            (None, None) if !self.bench.done() => v.poses_done,
            _ => true,
        };
        let not: Vec<usize> = views
            .iter()
            .filter(|(_, v)| !ready(v))
            .map(|(k, _)| *k)
            .collect();
        if not.is_empty() || not.len() == views.len() {
            self.lagging = None;
            return;
        }
        let since = match &self.lagging {
            Some((who, since)) if *who == not => *since,
            _ => Instant::now(),
        };
        if since.elapsed().as_secs_f64() <= straggler_s {
            self.lagging = Some((not, since));
            return;
        }
        let what = match wait {
            Some(m) => format!("it did not hold mounting {m}'s gravity still"),
            None => "its fixture poses were not all held".to_string(),
        };
        for k in not {
            let why = format!("{what} {straggler_s} s after every other unit on the table did");
            say(&self.units[k].0, format!("given up: {why}"));
            self.units[k].1.give_up(why);
        }
        self.lagging = None;
    }
}

/// What the units show together: the poses done by all, the axis up when all hold it, and the
/// gyro of the unit farthest from the step's rate.
fn combine<'a>(views: &[(usize, UnitView)], step: Option<(SignedAxis, Step)>) -> Shown<'a> {
    let poses_done = views.iter().all(|(_, v)| v.poses_done);
    let first = views.first().and_then(|(_, v)| v.up);
    let up = first.filter(|m| views.iter().all(|(_, v)| v.up == Some(*m)));
    let off = |g: &[f64; 3]| match step {
        Some((m, Step::Rate(r))) => {
            let v = if m.positive { g[m.index] } else { -g[m.index] };
            (v - r).abs()
        }
        _ => 0.0,
    };
    let gyro_dps = if views.iter().any(|(_, v)| v.gyro_dps.is_none()) {
        None
    } else {
        views
            .iter()
            .filter_map(|(_, v)| v.gyro_dps)
            .max_by(|a, b| off(a).total_cmp(&off(b)))
    };
    Shown {
        poses_done,
        up,
        gyro_dps,
        captured: &|_| false,
    }
}
