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

    /// Move every waiting batch into `samples`.
    pub fn drain(&mut self, samples: &mut Samples) -> Drained {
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
        while let Ok(b) = batches.try_recv() {
            if !b.table_dps.is_empty() {
                out.table_dps.resize(samples.len() - start, f64::NAN);
                out.table_dps.extend_from_slice(&b.table_dps);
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
