//! Rate tables driven over a serial port (docs/table.md): one trait, [`Table`], and its backends —
//! Ideal Aerosmith's ASCII command set ([`aerosmith`]), G-code for stepper turntables
//! ([`gcode`]), and the simulated table that speaks the Aerosmith set and turns the simulated unit
//! ([`sim`]). [`worker`] runs a table on a thread of its own and stops it on every way out;
//! [`steps`] is the order of a plan's rate steps, mountings and oscillations on it.

pub mod aerosmith;
pub mod gcode;
pub mod line;
pub mod sim;
pub mod steps;
pub mod worker;

use std::time::{Duration, Instant};

/// How far the table may turn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Travel {
    /// Slip rings: any number of turns.
    Continuous,
    /// A cable or an end stop: the position must stay within ± this many degrees of where it
    /// started.
    Limited {
        /// The largest excursion from the start either way, degrees.
        max_deg: f64,
    },
}

/// What a table can do, checked against the plan before the first command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capabilities {
    /// The fastest rate it turns at, °/s (either way).
    pub max_rate_dps: f64,
    /// The largest acceleration it takes, °/s².
    pub max_accel_dps2: f64,
    /// Continuous or limited travel.
    pub travel: Travel,
    /// Whether it runs a sinusoid by itself (the oscillating table).
    pub sinusoid: bool,
    /// Whether its rate is measured (an encoder) or only the one commanded (a stepper).
    pub measured_rate: bool,
}

/// One reading of the table: its rate and position with the host's time of the answer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reading {
    /// The rate about the spin axis, °/s (measured, or the commanded one: [`Reading::measured`]).
    pub rate_dps: f64,
    /// The position, degrees (NaN where the table gives none).
    pub position_deg: f64,
    /// When the rate's answer arrived, on the host's clock.
    pub at: Instant,
    /// Whether the rate is the table's measured one (false: the commanded one).
    pub measured: bool,
}

/// What [`Table::identify`] learnt: the table answers, and as what.
#[derive(Clone, Debug, PartialEq)]
pub struct Identity {
    /// The protocol spoken (`aerosmith`, `gcode (Marlin)` …).
    pub protocol: String,
    /// What the table said of itself (its status or firmware line).
    pub about: String,
}

/// Why a table command failed; every variant names the port and the command.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TableError {
    /// No answer within the bound: the table is off, unplugged, or not on this port.
    #[error("table on {port}: no answer to `{command}` within {waited_ms} ms (is it powered, on this port, at this baud?)")]
    Silent {
        /// The table's port.
        port: String,
        /// The command that went unanswered.
        command: String,
        /// How long it was waited for, ms.
        waited_ms: u64,
    },
    /// The table answered the command with its refusal (`?`, `error`).
    #[error("table on {port}: `{command}` refused (answer '{reply}')")]
    Refused {
        /// The table's port.
        port: String,
        /// The command refused.
        command: String,
        /// What it answered.
        reply: String,
    },
    /// An answer that is not what this protocol answers: another device on the port.
    #[error("table on {port}: `{command}` answered '{reply}', which is no {protocol} table's answer (is this port the table's, and the protocol right?)")]
    NotATable {
        /// The port.
        port: String,
        /// The command.
        command: String,
        /// What came back (clipped, non-printing bytes escaped).
        reply: String,
        /// The protocol expected.
        protocol: &'static str,
    },
    /// The port itself failed (unplugged, closed).
    #[error("table on {port}: {error}")]
    Io {
        /// The port.
        port: String,
        /// The system's words.
        error: String,
    },
    /// The table cannot do what was asked of it (a sinusoid on a stepper).
    #[error("table on {port}: {what} is not something this table does")]
    Unsupported {
        /// The port.
        port: String,
        /// What was asked.
        what: &'static str,
    },
}

impl TableError {
    /// Whether the table stopped answering (or its port went): the run stops at once.
    pub fn is_silent(&self) -> bool {
        matches!(self, TableError::Silent { .. } | TableError::Io { .. })
    }
}

/// A rate table: what memscal asks of one, whatever it speaks.
pub trait Table: Send {
    /// Ask the table what it is; an error when the port holds no table of this protocol.
    fn identify(&mut self) -> Result<Identity, TableError>;
    /// What it can do.
    fn capabilities(&self) -> Capabilities;
    /// Turn at `rate_dps` (°/s, positive counter-clockwise seen from above), getting there at
    /// `accel_dps2`.
    fn set_rate(&mut self, rate_dps: f64, accel_dps2: f64) -> Result<(), TableError>;
    /// Come to rest at the acceleration last set.
    fn stop(&mut self) -> Result<(), TableError>;
    /// Stop as fast as the table can (its own emergency stop where it has one).
    fn emergency_stop(&mut self) -> Result<(), TableError> {
        self.stop()
    }
    /// Whether the rate is within `tolerance_dps` of the one commanded, steadily.
    fn settled(&mut self, tolerance_dps: f64) -> Result<bool, TableError>;
    /// The rate and position now, with the host's time.
    fn read(&mut self) -> Result<Reading, TableError>;
    /// Oscillate `±amplitude_dps` at `freq_hz` for `cycles` whole cycles, from rest.
    fn sinusoid(
        &mut self,
        _amplitude_dps: f64,
        _freq_hz: f64,
        _cycles: u32,
    ) -> Result<(), TableError> {
        Err(TableError::Unsupported {
            port: self.port().to_string(),
            what: "a sinusoid",
        })
    }
    /// The port it is on, for messages.
    fn port(&self) -> &str;
}

/// Which command set a table speaks (`--table-protocol`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Protocol {
    /// Ideal Aerosmith's ASCII set (the 1270VS family).
    Aerosmith,
    /// G-code: Klipper's `MANUAL_STEPPER`, Marlin's or GRBL's `G1` on a rotary axis.
    Gcode,
}

/// A `--table-protocol` that names no command set memscal speaks.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("'{0}' is no table protocol (aerosmith or gcode)")]
pub struct UnknownProtocol(pub String);

impl std::str::FromStr for Protocol {
    type Err = UnknownProtocol;
    fn from_str(s: &str) -> Result<Protocol, UnknownProtocol> {
        match s.to_ascii_lowercase().as_str() {
            "aerosmith" => Ok(Protocol::Aerosmith),
            "gcode" | "g-code" => Ok(Protocol::Gcode),
            _ => Err(UnknownProtocol(s.to_string())),
        }
    }
}

/// How to open a table.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// The serial port.
    pub port: String,
    /// Its baud rate (a pseudo-terminal ignores it).
    pub baud: u32,
    /// The command set.
    pub protocol: Protocol,
    /// The longest wait for an answer before the table counts as silent.
    pub reply_bound: Duration,
    /// The fastest rate the table may be asked for, °/s (its specification; `--table-max-rate`).
    pub max_rate_dps: Option<f64>,
    /// G-code: the rotary axis (`A`) or, for Klipper, the manual stepper's name.
    pub axis: String,
}

/// Why a table could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// The port is no serial port (the reader's words).
    #[error("--table {0}")]
    Port(#[from] crate::io::reader::OpenError),
    /// It opened, but the table did not answer as one.
    #[error("{0}")]
    Table(#[from] TableError),
}

/// Open the table's port, identify it, and return its driver: a port that is no table
/// (silent, garbage, refusing) is refused here, before any motion.
pub fn open(options: &Options) -> Result<(Box<dyn Table>, Identity), OpenError> {
    let port = crate::io::reader::preflight(&options.port, options.baud)?;
    let link = Box::new(line::LinePort::new(
        port.into_inner(),
        &options.port,
        options.reply_bound,
    ));
    let mut table: Box<dyn Table> = match options.protocol {
        Protocol::Aerosmith => Box::new(aerosmith::Aerosmith::new(link, options.max_rate_dps)),
        Protocol::Gcode => Box::new(gcode::Gcode::new(link, &options.axis, options.max_rate_dps)),
    };
    let id = table.identify()?;
    Ok((table, id))
}

/// The first number in `text` (`+1.00E+02`, `PVE= -50.0`, `100.000 deg/s`), if any.
pub fn first_number(text: &str) -> Option<f64> {
    let b = text.as_bytes();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit()
            || ((b[i] == b'-' || b[i] == b'+' || b[i] == b'.')
                && b.get(i + 1)
                    .is_some_and(|c| c.is_ascii_digit() || *c == b'.'));
        if starts {
            let mut j = i + 1;
            while j < b.len()
                && (b[j].is_ascii_digit()
                    || b[j] == b'.'
                    || ((b[j] == b'e' || b[j] == b'E')
                        && b.get(j + 1)
                            .is_some_and(|c| c.is_ascii_digit() || *c == b'-' || *c == b'+'))
                    || ((b[j] == b'-' || b[j] == b'+') && (b[j - 1] == b'e' || b[j - 1] == b'E')))
            {
                j += 1;
            }
            if let Ok(v) = text[i..j].parse::<f64>() {
                return v.is_finite().then_some(v);
            }
        }
        i += 1;
    }
    None
}

/// A reply as a message shows it: clipped to 60 characters, non-printing bytes escaped.
pub fn shown(reply: &str) -> String {
    let s: String = reply.escape_debug().collect();
    if s.chars().count() > 60 {
        format!("{}…", s.chars().take(60).collect::<String>())
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_in_answers() {
        assert_eq!(first_number("100.000"), Some(100.0));
        assert_eq!(first_number("PVE= -50.5 deg/s"), Some(-50.5));
        assert_eq!(first_number("+1.0E+02"), Some(100.0));
        assert_eq!(first_number("X:0.00 A:12.5"), Some(0.0));
        assert_eq!(first_number("ready"), None);
        assert_eq!(first_number("-"), None);
    }

    #[test]
    fn protocols_by_name() {
        assert_eq!("Aerosmith".parse(), Ok(Protocol::Aerosmith));
        assert_eq!("gcode".parse(), Ok(Protocol::Gcode));
        assert!("modbus".parse::<Protocol>().is_err());
    }
}
