//! Ideal Aerosmith's ASCII command set (the 1270VS family, docs/table.md): each command one
//! line ending CR LF, answered by a response line and then a prompt line. `ACLn` sets the
//! acceleration (°/s²), `JOGn` turns at n °/s, `STO` stops, `PVE` reads the rate, `PPO` the
//! position, `MCOn` answers `1` when the rate is within n °/s of the one commanded, `STA` the
//! status; `AMPa`, `FRQf`, `CYCn` and `SGO` run a sinusoid. A `?` answers a command the table
//! refuses.

use super::line::Lines;
use super::{first_number, Capabilities, Identity, Reading, Table, TableError, Travel};
use std::time::{Duration, Instant};

/// The fastest rate assumed of a 1270VS-family table when `--table-max-rate` is not given, °/s.
pub const DEFAULT_MAX_RATE_DPS: f64 = 1000.0;
/// The largest acceleration assumed of one, °/s².
pub const DEFAULT_MAX_ACCEL_DPS2: f64 = 1000.0;

const PROTOCOL: &str = "Aerosmith";
/// How long after its response line a prompt line may still come.
const PROMPT_GRACE: Duration = Duration::from_millis(150);

/// A table speaking the Aerosmith set.
pub struct Aerosmith {
    link: Box<dyn Lines>,
    caps: Capabilities,
}

/// A number as a command's argument: at most three decimals, no trailing zeros.
pub fn arg(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

impl Aerosmith {
    /// The table on `link`, its fastest rate `max_rate_dps` (else [`DEFAULT_MAX_RATE_DPS`]).
    pub fn new(link: Box<dyn Lines>, max_rate_dps: Option<f64>) -> Aerosmith {
        Aerosmith {
            link,
            caps: Capabilities {
                max_rate_dps: max_rate_dps.unwrap_or(DEFAULT_MAX_RATE_DPS),
                max_accel_dps2: DEFAULT_MAX_ACCEL_DPS2,
                travel: Travel::Continuous,
                sinusoid: true,
                measured_rate: true,
            },
        }
    }

    /// Send one command; its response line (the prompt read and dropped), or the refusal.
    fn command(&mut self, command: &str) -> Result<String, TableError> {
        let lines = self.link.ask(
            command,
            PROTOCOL,
            &|l: &[String]| l.len() >= 2,
            PROMPT_GRACE,
        )?;
        let response = lines.first().cloned().unwrap_or_default();
        if response.trim().starts_with('?') {
            return Err(TableError::Refused {
                port: self.link.name().to_string(),
                command: command.to_string(),
                reply: response.trim().to_string(),
            });
        }
        Ok(response)
    }

    /// A command whose response is a number.
    fn number(&mut self, command: &str) -> Result<f64, TableError> {
        let r = self.command(command)?;
        first_number(&r).ok_or_else(|| TableError::NotATable {
            port: self.link.name().to_string(),
            command: command.to_string(),
            reply: super::shown(&r),
            protocol: PROTOCOL,
        })
    }
}

impl Table for Aerosmith {
    fn identify(&mut self) -> Result<Identity, TableError> {
        let status = self.command("STA")?;
        // A table's rate is a number: garbage or another device's chatter is not.
        self.number("PVE")?;
        Ok(Identity {
            protocol: "aerosmith".into(),
            about: status.trim().to_string(),
        })
    }

    fn capabilities(&self) -> Capabilities {
        self.caps
    }

    fn set_rate(&mut self, rate_dps: f64, accel_dps2: f64) -> Result<(), TableError> {
        self.command(&format!("ACL{}", arg(accel_dps2)))?;
        self.command(&format!("JOG{}", arg(rate_dps)))?;
        Ok(())
    }

    fn stop(&mut self) -> Result<(), TableError> {
        self.command("STO").map(|_| ())
    }

    fn settled(&mut self, tolerance_dps: f64) -> Result<bool, TableError> {
        Ok(self.number(&format!("MCO{}", arg(tolerance_dps)))? == 1.0)
    }

    fn read(&mut self) -> Result<Reading, TableError> {
        let rate_dps = self.number("PVE")?;
        let at = Instant::now();
        let position_deg = self.number("PPO")?;
        Ok(Reading {
            rate_dps,
            position_deg,
            at,
            measured: true,
        })
    }

    fn sinusoid(
        &mut self,
        amplitude_dps: f64,
        freq_hz: f64,
        cycles: u32,
    ) -> Result<(), TableError> {
        self.command(&format!("AMP{}", arg(amplitude_dps)))?;
        self.command(&format!("FRQ{}", arg(freq_hz)))?;
        self.command(&format!("CYC{cycles}"))?;
        self.command("SGO").map(|_| ())
    }

    fn port(&self) -> &str {
        self.link.name()
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn arguments_as_the_table_reads_them() {
        assert_eq!(super::arg(100.0), "100");
        assert_eq!(super::arg(-50.0), "-50");
        assert_eq!(super::arg(0.25), "0.25");
        assert_eq!(super::arg(-0.0001), "0");
        assert_eq!(super::arg(12.34567), "12.346");
    }
}
