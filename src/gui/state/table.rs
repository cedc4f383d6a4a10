//! The wizard's rate table (docs/table.md, "The wizard"): a device beside the unit, opened on
//! Connect, driven from the session's state — never from a page — through the table's own
//! worker ([`TableWorker`]) and the plan's steps ([`Sequencer`]), as `calibrate --table` drives
//! it. The pages only read [`RateTable`] and return actions; the session carries them out
//! (`session/table.rs`).

use crate::calib::core::axis::SignedAxis;
use crate::io::table::steps::Sequencer;
use crate::io::table::worker::TableWorker;
use crate::io::table::{Capabilities, Protocol};
use std::time::Instant;

/// Settled: within this of the commanded rate, °/s (as `calibrate --table`).
pub const SETTLED_DPS: f64 = 1.0;

/// The table the Connect page describes, kept between runs with the other settings (a value
/// that no longer reads falls back to its default).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct TableChoice {
    /// Connect a rate table with the unit.
    pub enabled: bool,
    /// The simulated table that turns the simulated unit (no port).
    pub sim: bool,
    /// The table's serial port.
    pub port: String,
    /// What it speaks.
    pub protocol: Protocol,
    /// Its baud rate.
    pub baud: u32,
    /// Its fastest rate from its specification, °/s: every planned rate is checked against it.
    pub max_rate_dps: f64,
    /// The acceleration of every rate change, °/s².
    pub accel_dps2: f64,
}

impl Default for TableChoice {
    fn default() -> Self {
        TableChoice {
            enabled: false,
            sim: true,
            port: String::new(),
            protocol: Protocol::Aerosmith,
            baud: 9600,
            max_rate_dps: 1000.0,
            accel_dps2: 100.0,
        }
    }
}

/// Why the table could not be connected; worded at the edge (the wizard's error line).
#[derive(Debug, thiserror::Error)]
pub enum TableOpenError {
    /// The simulated table turns the simulated unit only.
    #[error("the simulated table turns the simulated unit: connect the simulated IMU, or give the table's port")]
    SimNeedsSimUnit,
    /// No port typed.
    #[error("no table port: type the rate table's serial port (as /dev/ttyUSB1)")]
    NoPort,
    /// The unit's own port.
    #[error("the table's port {0} is the unit's: the table needs a port of its own")]
    UnitsPort(String),
    /// It did not open, or did not answer as a table: nothing was moved.
    #[error("{0}; nothing was moved")]
    Open(#[from] crate::io::table::OpenError),
    /// The table's thread could not start.
    #[error("the table's thread could not start ({0}); nothing was moved")]
    Thread(std::io::Error),
}

/// Which page's steps a run is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunKind {
    /// The plan's rate steps (the Gyroscope page).
    Rates,
    /// The plan's oscillations (the oscillating table's page).
    Oscillations,
}

/// A run of the plan's steps on the table, under way.
pub struct TableRun {
    /// Rate steps or oscillations.
    pub kind: RunKind,
    /// The plan's steps, in order.
    pub steps: Sequencer,
    /// The worker's orders before the run: the run counts its own from here.
    pub(in crate::gui::state) base: u64,
    /// Paused: the table stopped, the steps wait for Resume.
    pub paused: bool,
    pub(in crate::gui::state) last_turn: Instant,
    /// The simulated unit: the mounting last put on the table for it.
    pub(in crate::gui::state) mounted: Option<SignedAxis>,
    /// What the steps said last (the page's line under the step).
    pub said: String,
}

/// The connected table.
pub struct TableLink {
    /// Its port, or "the simulated table".
    pub name: String,
    /// What it said of itself, and the protocol.
    pub about: String,
    /// What it can do, its fastest rate no more than the one given on Connect.
    pub caps: Capabilities,
    /// The acceleration of every rate change, °/s².
    pub accel_dps2: f64,
    /// The table's thread: it stops the table on every way out.
    pub(in crate::gui::state) worker: TableWorker,
}

impl TableLink {
    /// The table's latest reading: its rate, °/s (measured, or only commanded), if any.
    pub fn rate_dps(&self) -> Option<(f64, bool)> {
        self.worker
            .state()
            .reading
            .map(|r| (r.rate_dps, r.measured))
    }

    /// The rate last commanded, °/s (0 after a stop; none before any order).
    pub fn commanded_dps(&self) -> Option<f64> {
        use crate::io::table::worker::Order;
        match self.worker.state().last? {
            Order::Rate { rate_dps, .. } => Some(rate_dps),
            Order::Stop => Some(0.0),
            Order::Sine { amplitude_dps, .. } => Some(amplitude_dps),
        }
    }

    /// The last order the table carried out, and how many it did.
    pub fn last_order(&self) -> (Option<crate::io::table::worker::Order>, u64) {
        let st = self.worker.state();
        (st.last, st.done)
    }
}

/// The wizard's rate table: the link, the run under way, and what was last said of it.
#[derive(Default)]
pub struct RateTable {
    /// The table, when one is connected.
    pub link: Option<TableLink>,
    /// The steps under way on it.
    pub run: Option<TableRun>,
    /// The last word on the table (a stop, a failure and what to do), and whether it is an
    /// alarm (shown in red).
    pub note: Option<(String, bool)>,
}

impl RateTable {
    /// Whether a table is connected.
    pub fn connected(&self) -> bool {
        self.link.is_some()
    }

    /// Whether a run of `kind` is under way.
    pub fn running(&self, kind: RunKind) -> bool {
        self.run.as_ref().is_some_and(|r| r.kind == kind)
    }
}
