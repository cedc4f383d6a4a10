//! The simulated unit as a live source: paced in real time (or faster), following commands,
//! handing batches over a bounded channel exactly as the serial reader does. With no unit
//! attached, the wizard runs on it. It speaks memscal's firmware command set
//! ([`LiveSim::firmware`]) and streams its readings corrected by what was written to it. Its
//! rate table is a [`Table`](super::table::Table) too ([`LiveSim::table`]): the simulated table
//! of `io::table::sim`, spoken to in the Aerosmith set as a real one is over its port.

use super::device::memscal_cmd::Unit;
use super::device::memscal_fw::UnitLink;
use super::reader::Batch;
use super::table::sim::SimTable;
use crate::calib::sim::{Command, SimImu};
use crossbeam_channel::{bounded, Receiver, Sender, TrySendError};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What the simulated unit is doing now, for the wizard's buttons and instructions.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LiveState {
    /// The unit's axis nearest to up, signed (`+z`, `-y`).
    pub up: String,
    /// The rate table's rate now, °/s (ramping towards the one set).
    pub table_rate_dps: f64,
    /// No move under way and the table at its set rate: a hold may start.
    pub settled: bool,
    /// Batches dropped because the channel was full (the wizard far behind).
    pub dropped_batches: u64,
}

/// The simulated unit running on its own thread, paced at `speed` × real time: its batches come
/// as the serial reader's do. Dropping it stops the thread and waits for it.
pub struct LiveSim {
    /// Samples, about one batch per 10 ms of wall time (the simulated time and table rate as the
    /// device's); when full, new batches are dropped and counted.
    pub batches: Receiver<Batch>,
    commands: Sender<Command>,
    state: Arc<Mutex<LiveState>>,
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<()>>,
    /// The unit itself when it is stepped by [`LiveSim::poll`] instead of a thread.
    stepped: Option<Box<Stepped>>,
    /// The unit's firmware: the calibration written to it, applied to what it streams.
    unit: Arc<Mutex<Unit>>,
    /// Command lines for the simulated table, each with where its answer goes.
    table: Sender<TableLine>,
}

/// A command line for the simulated table and where its answer goes.
type TableLine = (String, Sender<String>);

/// The simulated table's side of the unit's loop: its state and its command lines.
struct TableSide {
    table: SimTable,
    lines: Receiver<TableLine>,
}

impl TableSide {
    fn new() -> (Sender<TableLine>, TableSide) {
        let (tx, rx) = bounded(64);
        (
            tx,
            TableSide {
                table: SimTable::default(),
                lines: rx,
            },
        )
    }

    /// Answer the lines waiting, on the unit.
    fn serve(&mut self, imu: &mut SimImu) {
        self.table.advance(imu);
        while let Ok((line, reply)) = self.lines.try_recv() {
            let _ = reply.send(self.table.handle(&line, imu));
        }
    }
}

/// The in-process conversation with the simulated table ([`LiveSim::table`]).
struct SimLines {
    tx: Sender<TableLine>,
}

/// The simulated table's name in messages.
const SIM_TABLE: &str = "the simulated table";

impl super::table::line::Lines for SimLines {
    fn ask(
        &mut self,
        command: &str,
        _protocol: &'static str,
        _done: &dyn Fn(&[String]) -> bool,
        _grace: Duration,
    ) -> Result<Vec<String>, super::table::TableError> {
        let (rtx, rrx) = bounded(1);
        let silent = || super::table::TableError::Silent {
            port: SIM_TABLE.into(),
            command: command.to_string(),
            waited_ms: self.bound().as_millis() as u64,
        };
        self.tx
            .send_timeout((command.to_string(), rtx), self.bound())
            .map_err(|_| silent())?;
        let answer = rrx.recv_timeout(self.bound()).map_err(|_| silent())?;
        Ok(answer.lines().map(str::to_string).collect())
    }

    fn send_raw(&mut self, _bytes: &[u8]) -> Result<(), super::table::TableError> {
        Ok(())
    }

    fn name(&self) -> &str {
        SIM_TABLE
    }

    fn bound(&self) -> Duration {
        Duration::from_secs(2)
    }
}

/// How the simulated unit's time goes on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pacing {
    /// On its own thread, `speed` × real time: what a technician sees.
    RealTime,
    /// No thread: each [`LiveSim::poll`] (one per frame of the wizard) moves the unit on by this
    /// many simulated seconds. The UI tests step frames with it, so their pace is the frame's
    /// and not the machine's: a loaded machine runs them slower, never differently.
    PerPoll(f64),
}

/// The stepped unit's own state: the thread's loop variables, kept between polls.
struct Stepped {
    imu: SimImu,
    per_poll_s: f64,
    sent: u64,
    dropped: u64,
    polls: u64,
    tx: Sender<Batch>,
    rx: Receiver<Command>,
    table: TableSide,
}

const TICK: Duration = Duration::from_millis(10);

impl LiveSim {
    /// Start the unit `imu` at `speed` × real time (at least 0.001); an error when the thread
    /// cannot be started.
    pub fn spawn(imu: SimImu, speed: f64) -> std::io::Result<LiveSim> {
        let (btx, brx) = bounded(1000);
        let (ctx, crx) = bounded(64);
        let state = Arc::new(Mutex::new(LiveState::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let (s2, f2) = (state.clone(), stop.clone());
        let unit = new_unit();
        let u2 = unit.clone();
        let (table, side) = TableSide::new();
        let handle = std::thread::Builder::new()
            .name("simulated imu".into())
            .spawn(move || run(imu, speed, btx, crx, (s2, f2, u2), side))?;
        Ok(LiveSim {
            batches: brx,
            commands: ctx,
            state,
            stop,
            handle: Some(handle),
            stepped: None,
            unit,
            table,
        })
    }

    /// The unit `imu` paced as `pacing` says (at `speed` × real time when on its thread).
    pub fn start(imu: SimImu, speed: f64, pacing: Pacing) -> std::io::Result<LiveSim> {
        match pacing {
            Pacing::RealTime => LiveSim::spawn(imu, speed),
            Pacing::PerPoll(s) => Ok(LiveSim::stepped(imu, s)),
        }
    }

    /// The unit `imu` with no thread, moved on by `per_poll_s` simulated seconds at each
    /// [`LiveSim::poll`].
    pub fn stepped(imu: SimImu, per_poll_s: f64) -> LiveSim {
        let (btx, brx) = bounded(1000);
        let (ctx, crx) = bounded(64);
        let (table, side) = TableSide::new();
        LiveSim {
            batches: brx,
            commands: ctx,
            state: Arc::new(Mutex::new(LiveState::default())),
            stop: Arc::new(AtomicBool::new(false)),
            handle: None,
            stepped: Some(Box::new(Stepped {
                imu,
                per_poll_s: per_poll_s.max(0.0),
                sent: 0,
                dropped: 0,
                polls: 0,
                tx: btx,
                rx: crx,
                table: side,
            })),
            unit: new_unit(),
            table,
        }
    }

    /// A stepped unit's next step: its commands followed, `per_poll_s` more of its samples in
    /// [`LiveSim::batches`]. Nothing for a unit on its own thread.
    pub fn poll(&mut self) {
        let Some(st) = self.stepped.as_deref_mut() else {
            return;
        };
        st.polls += 1;
        // Counted from the start, as the thread does, so that rounding never drifts.
        let due = (st.polls as f64 * st.per_poll_s * st.imu.config.rate_hz) as u64;
        st.table.serve(&mut st.imu);
        tick(
            &mut st.imu,
            &st.rx,
            &st.tx,
            (&self.state, &self.unit),
            due,
            &mut st.sent,
            &mut st.dropped,
        );
    }

    /// A link to the unit's firmware (memscal's command set): what `device write` and the wizard
    /// write a calibration through; the stream is corrected by it from the next batch on.
    pub fn firmware(&self) -> UnitLink {
        UnitLink::new(self.unit.clone())
    }

    /// The unit's firmware as it left the factory again, what was written into it forgotten:
    /// the wizard's next unit is another unit.
    pub fn factory_reset(&self) {
        if let Ok(mut u) = self.unit.lock() {
            *u = Unit::new(&u.serial);
        }
    }

    /// Name the unit's firmware (`MC INFO`'s serial), as `memscal simulate --units` names each
    /// unit of the fixture.
    pub fn name_firmware(&self, serial: &str) {
        if let Ok(mut u) = self.unit.lock() {
            u.serial = serial.to_string();
        }
    }

    /// Make the unit's firmware refuse every write of a triad with a reason (`MC ERR reason`):
    /// a unit whose calibration storage is locked, for the tests of one unit's failed write;
    /// `None` takes writes again.
    pub fn refuse_writes(&self, refuse: Option<(crate::calib::core::model::Triad, &str)>) {
        if let Ok(mut u) = self.unit.lock() {
            u.refuses = refuse.map(|(t, why)| (t, why.to_string()));
        }
    }

    /// False when the command queue is full (the unit is far behind).
    pub fn command(&self, c: Command) -> bool {
        self.commands.try_send(c).is_ok()
    }

    /// The simulated rate table, as a [`Table`](super::table::Table) speaking the Aerosmith set
    /// (`io::table::sim`): its `JOG`, `STO` and `SGO` turn this unit. A stepped unit answers it
    /// at each [`LiveSim::poll`], so it is to be driven from another thread
    /// ([`super::table::worker::TableWorker`]).
    pub fn table(&self) -> Box<dyn super::table::Table> {
        let lines = SimLines {
            tx: self.table.clone(),
        };
        Box::new(super::table::aerosmith::Aerosmith::new(
            Box::new(lines),
            Some(super::table::sim::MAX_RATE_DPS),
        ))
    }

    /// What the unit is doing, as of its last tick (10 ms).
    pub fn state(&self) -> LiveState {
        self.state.lock().map(|s| s.clone()).unwrap_or_default()
    }
}

impl Drop for LiveSim {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// The simulated unit's firmware, as it leaves the factory (no calibration).
fn new_unit() -> Arc<Mutex<Unit>> {
    Arc::new(Mutex::new(Unit::new("SIM")))
}

fn run(
    mut imu: SimImu,
    speed: f64,
    batches: Sender<Batch>,
    commands: Receiver<Command>,
    (state, stop, unit): (Arc<Mutex<LiveState>>, Arc<AtomicBool>, Arc<Mutex<Unit>>),
    mut table: TableSide,
) {
    let start = Instant::now();
    let rate = imu.config.rate_hz * speed.max(1e-3);
    let mut sent: u64 = 0;
    let mut dropped = 0u64;
    while !stop.load(Ordering::Relaxed) {
        let due = (start.elapsed().as_secs_f64() * rate) as u64;
        table.serve(&mut imu);
        tick(
            &mut imu,
            &commands,
            &batches,
            (&state, &unit),
            due,
            &mut sent,
            &mut dropped,
        );
        std::thread::sleep(TICK);
    }
}

/// One step of the unit, on its thread or polled: follow the commands, send the samples up to
/// the `due`-th as one batch (dropped and counted when the channel is full), publish the state.
fn tick(
    imu: &mut SimImu,
    commands: &Receiver<Command>,
    batches: &Sender<Batch>,
    (state, unit): (&Mutex<LiveState>, &Mutex<Unit>),
    due: u64,
    sent: &mut u64,
    dropped: &mut u64,
) {
    while let Ok(c) = commands.try_recv() {
        imu.command(c);
    }
    let mut batch = Batch::default();
    let correction = unit.lock().map(|u| u.correction()).ok();
    while *sent < due {
        let raw = imu.next_sample();
        let s = correction.map_or(raw, |c| c.apply_reading(&raw));
        batch.device_time_s.push(s.t_s);
        batch.table_dps.push(imu.table_dps_at(s.t_s));
        batch.samples.push(s);
        *sent += 1;
    }
    if !batch.samples.is_empty() {
        if let Err(TrySendError::Full(_)) = batches.try_send(batch) {
            *dropped += 1;
        }
    }
    if let Ok(mut st) = state.lock() {
        *st = LiveState {
            up: imu.up_axis().to_string(),
            table_rate_dps: imu.table_rate_dps(),
            settled: imu.settled(),
            dropped_batches: *dropped,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::sim::{SimConfig, Truth};

    #[test]
    fn paced_and_following_commands() {
        let imu = SimImu::new(SimConfig::noise_free(200.0), Truth::random(1), 1);
        let sim = LiveSim::spawn(imu, 20.0).unwrap();
        assert!(sim.command(Command::Pose("-y".parse().unwrap())));
        let t0 = Instant::now();
        let mut samples = Vec::new();
        while t0.elapsed() < Duration::from_millis(1500) {
            while let Ok(b) = sim.batches.try_recv() {
                samples.extend(b.samples.rows);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        // 1.5 s at 20 × 200 Hz: 6000 samples, give or take the scheduler.
        assert!((4500..=6500).contains(&samples.len()), "{}", samples.len());
        let last = samples.last().unwrap();
        assert!(last.accel.y < -9.0, "{:?}", last.accel);
        assert_eq!(sim.state().up, "-y");
        assert!(sim.state().settled);
    }

    #[test]
    fn its_table_turns_it() {
        let imu = SimImu::new(SimConfig::noise_free(200.0), Truth::random(1), 1);
        let sim = LiveSim::spawn(imu, 20.0).unwrap();
        let mut table = sim.table();
        assert!(table.identify().is_ok());
        table.set_rate(100.0, 500.0).unwrap();
        let t0 = Instant::now();
        while !table.settled(1.0).unwrap() && t0.elapsed() < Duration::from_secs(3) {
            std::thread::sleep(Duration::from_millis(10));
        }
        assert_eq!(table.read().unwrap().rate_dps, 100.0);
        assert_eq!(sim.state().table_rate_dps, 100.0);
        table.stop().unwrap();
        assert!(table.set_rate(5000.0, 100.0).is_err());
    }

    #[test]
    fn stepped_goes_on_by_its_polls_alone() {
        let imu = SimImu::new(SimConfig::noise_free(200.0), Truth::random(1), 1);
        let mut sim = LiveSim::stepped(imu, 0.25);
        assert!(sim.command(Command::Pose("-y".parse().unwrap())));
        let mut samples = Vec::new();
        for _ in 0..40 {
            sim.poll();
            while let Ok(b) = sim.batches.try_recv() {
                samples.extend(b.samples.rows);
            }
        }
        // 40 polls of a quarter second at 200 Hz: exactly 2000 samples, 10 s of the unit's time.
        assert_eq!(samples.len(), 2000);
        let dt = samples[1999].t_s - samples[0].t_s;
        assert!((dt - 1999.0 / 200.0).abs() < 1e-9, "{dt}");
        assert!(samples[1999].accel.y < -9.0, "{:?}", samples[1999].accel);
        assert_eq!(sim.state().up, "-y");
    }
}
