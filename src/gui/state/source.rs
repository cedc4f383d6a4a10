//! Where samples come from: the simulated unit or a serial port, behind one face.

use crate::calib::sim::Command;
use crate::gui::state::samples::Samples;
use crate::io::livesim::LiveSim;
use crate::io::reader::{Event, Reader};

/// Where samples come from: the built-in simulated unit or a serial port's reader thread.
pub enum Source {
    /// The simulated unit, on its own thread, driven by [`Command`]s.
    Sim(LiveSim),
    /// A serial port decoded on the reader's thread.
    Serial(Reader),
}

/// What a drain brought besides samples.
#[derive(Default)]
pub struct Drained {
    /// What the reader said (lost, reconnected, gaps, decode errors), in order.
    pub events: Vec<Event>,
    /// The device's own time stamp per drained sample, s (NaN where it sent none).
    pub device_time_s: Vec<f64>,
    /// The table's rate per drained sample, °/s, as [`crate::io::reader::Batch::table_dps`].
    pub table_dps: Vec<f64>,
}

impl Source {
    /// Whether this is the simulated unit.
    pub fn is_sim(&self) -> bool {
        matches!(self, Source::Sim(_))
    }

    /// A link to the simulated unit's firmware (memscal's command set); `None` for a port.
    pub fn firmware(&self) -> Option<crate::io::device::memscal_fw::UnitLink> {
        match self {
            Source::Sim(s) => Some(s.firmware()),
            Source::Serial(_) => None,
        }
    }

    /// The simulated unit's firmware back as it left the factory (the next unit); nothing for
    /// a port.
    pub fn factory_reset(&self) {
        if let Source::Sim(s) = self {
            s.factory_reset();
        }
    }

    /// Let go of every batch waiting (a new capture is of what the unit sends from now on).
    pub fn discard_queued(&mut self) {
        let batches = match self {
            Source::Sim(s) => &s.batches,
            Source::Serial(r) => &r.batches,
        };
        while batches.try_recv().is_ok() {}
    }

    /// Move every waiting batch into `samples`, each sample's time shifted by `shift` (decided
    /// at this source's first sample by [`continue_time`]; `None`: as they come).
    pub fn drain(&mut self, samples: &mut Samples, mut shift: Option<&mut Option<f64>>) -> Drained {
        let mut out = Drained::default();
        let batches = match self {
            Source::Sim(s) => {
                s.poll();
                &s.batches
            }
            Source::Serial(r) => {
                while let Ok(e) = r.events.try_recv() {
                    out.events.push(e);
                }
                &r.batches
            }
        };
        let start = samples.len();
        while let Ok(mut b) = batches.try_recv() {
            if !b.table_dps.is_empty() {
                out.table_dps.resize(samples.len() - start, f64::NAN);
                out.table_dps.extend_from_slice(&b.table_dps);
            }
            if let Some(shift) = shift.as_deref_mut().filter(|_| !b.samples.is_empty()) {
                let by = *shift.get_or_insert_with(|| continue_time(samples, &b.samples));
                if by != 0.0 {
                    for s in &mut b.samples {
                        s.t_s += by;
                    }
                }
            }
            samples.extend_from_slice(&b.samples);
            out.device_time_s.extend_from_slice(&b.device_time_s);
        }
        out
    }

    /// Move the simulated unit; nothing for a real one.
    pub fn command(&self, c: Command) {
        if let Source::Sim(s) = self {
            s.command(c);
        }
    }
}

/// What to add to a new source's times so that its first sample comes one sample period
/// after the capture's last kept one, when its own clock starts at or before it (the simulated
/// unit starts at 0 again; a unit's clock may have reset): the capture's time then goes on,
/// as its plots, its recording and its fit read it. 0 when the capture is empty or the new
/// times already come after.
pub fn continue_time(kept: &Samples, new: &[crate::calib::core::samples::Sample]) -> f64 {
    let (Some(last), Some(first)) = (kept.last(), new.first()) else {
        return 0.0;
    };
    if first.t_s > last.t_s {
        return 0.0;
    }
    let period = match new {
        [a, b, ..] if b.t_s > a.t_s => b.t_s - a.t_s,
        _ => kept
            .tail(2)
            .windows(2)
            .map(|w| w[1].t_s - w[0].t_s)
            .find(|d| *d > 0.0)
            .unwrap_or(0.0),
    };
    last.t_s + period - first.t_s
}
