//! A table on a thread of its own: it carries out the orders it is sent, reads the table's rate
//! and position about every 50 ms, asks whether it is settled, and keeps the last readings so
//! that each sample of the unit gets the table's rate at its time ([`TableWorker::rate_at`]).
//!
//! The table is stopped on every way out: a [`Order::Stop`], the worker dropped (the capture
//! ended, returned early or unwound from a panic), its owner's channel gone, or a panic on the
//! worker's own thread (the driver is held by a guard that stops it when dropped). A table
//! that stops answering ends the worker at once with [`TableError::Silent`] in
//! [`TableWorker::failure`].

use super::{Reading, Table, TableError};
use crossbeam_channel::{unbounded, Receiver, Sender};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What the table is asked to do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Order {
    /// Turn at this rate (°/s) with this acceleration (°/s²).
    Rate {
        /// The rate, °/s.
        rate_dps: f64,
        /// The acceleration, °/s².
        accel_dps2: f64,
    },
    /// Come to rest.
    Stop,
    /// Oscillate from rest.
    Sine {
        /// The amplitude, °/s.
        amplitude_dps: f64,
        /// The frequency, Hz.
        freq_hz: f64,
        /// Whole cycles.
        cycles: u32,
    },
}

/// What the worker knows of the table, shared with its owner.
#[derive(Clone, Debug, Default)]
pub struct TableState {
    /// The orders carried out so far.
    pub done: u64,
    /// The last order carried out, and whether the table said it was settled after it.
    pub last: Option<Order>,
    /// The table said it is settled (within the tolerance) since the last order.
    pub settled: bool,
    /// The latest reading.
    pub reading: Option<Reading>,
    /// Why the worker ended early: the table refused, failed or fell silent.
    pub failure: Option<TableError>,
    /// The table was stopped (or the stop was attempted) as the worker ended.
    pub stopped: bool,
}

/// The table's thread.
pub struct TableWorker {
    orders: Option<Sender<Order>>,
    ordered: std::sync::atomic::AtomicU64,
    state: Arc<Mutex<TableState>>,
    readings: Arc<Mutex<VecDeque<Reading>>>,
    quit: Arc<AtomicBool>,
    handle: Option<JoinHandle<()>>,
}

/// How often the table is read.
pub const POLL: Duration = Duration::from_millis(50);
/// Readings kept for [`TableWorker::rate_at`]: 30 s at [`POLL`].
const KEPT: usize = 600;

/// The driver, stopped when dropped (a normal end, or unwinding from a panic).
struct Guard {
    table: Box<dyn Table>,
    state: Arc<Mutex<TableState>>,
}

impl Drop for Guard {
    fn drop(&mut self) {
        let silent = lock(&self.state)
            .failure
            .as_ref()
            .is_some_and(|f| f.is_silent());
        // A silent table is still told to stop: it may be deaf one way only.
        let stopped = self.table.stop().is_ok() || (!silent && self.table.emergency_stop().is_ok());
        let mut st = lock(&self.state);
        st.stopped = stopped || silent;
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl TableWorker {
    /// Start the worker on `table`; "settled" means within `tolerance_dps` of the rate commanded.
    pub fn spawn(table: Box<dyn Table>, tolerance_dps: f64) -> std::io::Result<TableWorker> {
        TableWorker::spawn_every(table, tolerance_dps, POLL)
    }

    /// [`TableWorker::spawn`], the table read every `every` instead of every [`POLL`]: a table
    /// whose answers come at its own pace (the simulated table of a unit stepped frame by frame,
    /// which answers once a frame) is read as often as it answers, so that its readings follow
    /// its time and not the wall clock's.
    pub fn spawn_every(
        table: Box<dyn Table>,
        tolerance_dps: f64,
        every: Duration,
    ) -> std::io::Result<TableWorker> {
        let (tx, rx) = unbounded();
        let state = Arc::new(Mutex::new(TableState::default()));
        let readings = Arc::new(Mutex::new(VecDeque::with_capacity(KEPT)));
        let quit = Arc::new(AtomicBool::new(false));
        let (s2, r2, q2) = (state.clone(), readings.clone(), quit.clone());
        let name = format!("table {}", table.port());
        let handle = std::thread::Builder::new().name(name).spawn(move || {
            let mut guard = Guard { table, state: s2 };
            run(&mut guard, &rx, &r2, &q2, (tolerance_dps, every));
        })?;
        Ok(TableWorker {
            orders: Some(tx),
            ordered: std::sync::atomic::AtomicU64::new(0),
            state,
            readings,
            quit,
            handle: Some(handle),
        })
    }

    /// Queue an order (carried out in turn on the worker's thread).
    pub fn order(&self, order: Order) {
        if let Some(tx) = &self.orders {
            if tx.send(order).is_ok() {
                self.ordered.fetch_add(1, Ordering::SeqCst);
            }
        }
    }

    /// How many orders were queued so far (carried out or not): a run that starts now counts
    /// the orders it sends from here ([`TableState::done`] minus this).
    pub fn ordered(&self) -> u64 {
        self.ordered.load(Ordering::SeqCst)
    }

    /// Whether the worker's thread still runs: false once it ended on a failure, or unwound
    /// from a panic (the table then told to stop by its guard).
    pub fn alive(&self) -> bool {
        self.handle.as_ref().is_some_and(|h| !h.is_finished())
    }

    /// What the worker knows now.
    pub fn state(&self) -> TableState {
        lock(&self.state).clone()
    }

    /// Why the worker ended early, if it did.
    pub fn failure(&self) -> Option<TableError> {
        lock(&self.state).failure.clone()
    }

    /// The table's rate at host time `at`, °/s: see [`Rates::rate_at`].
    pub fn rate_at(&self, at: Instant) -> Option<f64> {
        self.rates().rate_at(at)
    }

    /// The table's recent readings, to be read from other threads (each unit of a batch on
    /// one table stamps its own samples).
    pub fn rates(&self) -> Rates {
        Rates {
            readings: self.readings.clone(),
        }
    }

    /// Stop the table and end the worker, waiting for it: the stop is the last command sent.
    pub fn finish(mut self) -> TableState {
        self.shut();
        self.state()
    }

    fn shut(&mut self) {
        self.quit.store(true, Ordering::SeqCst);
        self.orders.take();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

impl Drop for TableWorker {
    fn drop(&mut self) {
        self.shut();
    }
}

/// The table's last readings, shared with the worker ([`TableWorker::rates`]).
#[derive(Clone)]
pub struct Rates {
    readings: Arc<Mutex<VecDeque<Reading>>>,
}

impl Rates {
    /// The table's rate at host time `at`, °/s: interpolated between the readings either side,
    /// the nearest one within [`POLL`] × 4 of the ends, else none.
    pub fn rate_at(&self, at: Instant) -> Option<f64> {
        let r = lock(&self.readings);
        let near = POLL * 4;
        let after = r.iter().position(|x| x.at >= at);
        match after {
            Some(0) => r.front().filter(|x| x.at - at <= near).map(|x| x.rate_dps),
            Some(k) => {
                let (a, b) = (r[k - 1], r[k]);
                let span = (b.at - a.at).as_secs_f64();
                let f = if span > 0.0 {
                    (at - a.at).as_secs_f64() / span
                } else {
                    1.0
                };
                Some(a.rate_dps + f * (b.rate_dps - a.rate_dps))
            }
            None => r.back().filter(|x| at - x.at <= near).map(|x| x.rate_dps),
        }
    }

    /// The table's rate for each of `n` samples just taken, the last of them at `now` and the
    /// others `1/rate_hz` apart before it (host arrival times): a rate the unit's own stream
    /// carries (`streamed`, finite) is kept as it is — the table's rate at the sample's own
    /// instant. During a sinusoid (`sine`) the polled rate is no reference (a reading every
    /// 50 ms of an oscillation of up to tens of Hz): NaN, as where no reading is near.
    pub fn stamp(
        &self,
        n: usize,
        rate_hz: Option<f64>,
        now: Instant,
        streamed: &[f64],
        sine: bool,
    ) -> Vec<f64> {
        let dt = rate_hz.filter(|r| *r > 0.0).map_or(0.0, |r| 1.0 / r);
        (0..n)
            .map(|i| {
                if let Some(v) = streamed.get(i).copied().filter(|v| v.is_finite()) {
                    return v;
                }
                if sine {
                    return f64::NAN;
                }
                let back = Duration::from_secs_f64(dt * (n - 1 - i) as f64);
                now.checked_sub(back)
                    .and_then(|t| self.rate_at(t))
                    .unwrap_or(f64::NAN)
            })
            .collect()
    }
}

fn run(
    g: &mut Guard,
    orders: &Receiver<Order>,
    readings: &Mutex<VecDeque<Reading>>,
    quit: &AtomicBool,
    (tolerance_dps, every): (f64, Duration),
) {
    let mut next_poll = Instant::now();
    loop {
        if quit.load(Ordering::SeqCst) {
            return;
        }
        match orders.recv_timeout(next_poll.saturating_duration_since(Instant::now())) {
            Ok(order) => {
                if let Err(e) = carry_out(g.table.as_mut(), order) {
                    lock(&g.state).failure = Some(e);
                    return;
                }
                let mut st = lock(&g.state);
                st.done += 1;
                st.last = Some(order);
                st.settled = false;
                continue;
            }
            Err(crossbeam_channel::RecvTimeoutError::Disconnected) => return,
            Err(crossbeam_channel::RecvTimeoutError::Timeout) => {}
        }
        next_poll = Instant::now() + every;
        if let Err(e) = poll(g, readings, tolerance_dps) {
            lock(&g.state).failure = Some(e);
            return;
        }
    }
}

fn carry_out(table: &mut dyn Table, order: Order) -> Result<(), TableError> {
    match order {
        Order::Rate {
            rate_dps,
            accel_dps2,
        } => table.set_rate(rate_dps, accel_dps2),
        Order::Stop => table.stop(),
        Order::Sine {
            amplitude_dps,
            freq_hz,
            cycles,
        } => table.sinusoid(amplitude_dps, freq_hz, cycles),
    }
}

fn poll(g: &mut Guard, readings: &Mutex<VecDeque<Reading>>, tol: f64) -> Result<(), TableError> {
    let r = g.table.read()?;
    let settled = g.table.settled(tol)?;
    {
        let mut q = lock(readings);
        if q.len() >= KEPT {
            q.pop_front();
        }
        q.push_back(r);
    }
    let mut st = lock(&g.state);
    st.reading = Some(r);
    st.settled = settled;
    Ok(())
}
