//! The simulated unit as a live source: paced in real time (or faster), following commands,
//! handing batches over a bounded channel exactly as the serial reader does. With no unit
//! attached, the wizard runs on it. It speaks memscal's firmware command set
//! ([`LiveSim::firmware`]) and streams its readings corrected by what was written to it.

use super::device::memscal_cmd::Unit;
use super::device::memscal_fw::UnitLink;
use super::reader::Batch;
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
    unit: Arc<Mutex<Unit>>,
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
        let unit = Arc::new(Mutex::new(Unit::new("SIM")));
        let u2 = unit.clone();
        let handle = std::thread::Builder::new()
            .name("simulated imu".into())
            .spawn(move || run(imu, speed, btx, crx, (s2, f2, u2)))?;
        Ok(LiveSim {
            batches: brx,
            commands: ctx,
            state,
            stop,
            handle: Some(handle),
            unit,
        })
    }

    /// A link to the unit's firmware (memscal's command set): what `device write` and the wizard
    /// write a calibration through; the stream is corrected by it from the next batch on.
    pub fn firmware(&self) -> UnitLink {
        UnitLink::new(self.unit.clone())
    }

    /// False when the command queue is full (the unit is far behind).
    pub fn command(&self, c: Command) -> bool {
        self.commands.try_send(c).is_ok()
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

fn run(
    mut imu: SimImu,
    speed: f64,
    batches: Sender<Batch>,
    commands: Receiver<Command>,
    (state, stop, unit): (Arc<Mutex<LiveState>>, Arc<AtomicBool>, Arc<Mutex<Unit>>),
) {
    let start = Instant::now();
    let rate = imu.config.rate_hz * speed.max(1e-3);
    let mut sent: u64 = 0;
    let mut dropped = 0u64;
    while !stop.load(Ordering::Relaxed) {
        while let Ok(c) = commands.try_recv() {
            imu.command(c);
        }
        let due = (start.elapsed().as_secs_f64() * rate) as u64;
        let mut batch = Batch::default();
        let correction = unit.lock().map(|u| u.correction()).ok();
        while sent < due {
            let raw = imu.next_sample();
            let s = correction.map_or(raw, |c| c.apply(&raw));
            batch.device_time_s.push(s.t_s);
            batch.table_dps.push(imu.table_dps_at(s.t_s));
            batch.samples.push(s);
            sent += 1;
        }
        if !batch.samples.is_empty() {
            if let Err(TrySendError::Full(_)) = batches.try_send(batch) {
                dropped += 1;
            }
        }
        if let Ok(mut st) = state.lock() {
            *st = LiveState {
                up: imu.up_axis().to_string(),
                table_rate_dps: imu.table_rate_dps(),
                settled: imu.settled(),
                dropped_batches: dropped,
            };
        }
        std::thread::sleep(TICK);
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
                samples.extend(b.samples);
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
}
