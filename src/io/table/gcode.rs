//! A stepper turntable behind G-code firmware (docs/table.md): Klipper's `MANUAL_STEPPER
//! STEPPER=… SPEED=… ACCEL=… MOVE=…`, Marlin's and GRBL's `G1 A… F…` on a rotary axis in degrees
//! (`G91`, relative), `M400` to wait for the moves, `M114` to read the position. Such a table has
//! no rate mode and no encoder: a rate is a run of moves at that feed, topped up as it goes, and
//! the rate it reports is the **commanded** one ([`super::Reading::measured`] false).

use super::line::Lines;
use super::{Capabilities, Identity, Reading, Table, TableError, Travel};
use std::time::{Duration, Instant};

/// The fastest rate assumed of a stepper turntable when `--table-max-rate` is not given, °/s.
pub const DEFAULT_MAX_RATE_DPS: f64 = 360.0;
/// The largest acceleration assumed of one, °/s².
pub const DEFAULT_MAX_ACCEL_DPS2: f64 = 2000.0;
/// Each move covers this long at the rate; the next is queued once less than half is left.
const CHUNK_S: f64 = 2.0;
const PROTOCOL: &str = "G-code";

/// Which firmware is behind the port (from `M115`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flavour {
    /// Klipper: `MANUAL_STEPPER`, absolute positions.
    Klipper,
    /// Marlin: `G91` and `G1 A… F…`, `M204 S…`, `M410` quick stop.
    Marlin,
    /// GRBL: `G91` and `G1 A… F…`, `!` feed hold and Ctrl-X reset to stop.
    Grbl,
}

/// A G-code turntable.
pub struct Gcode {
    link: Box<dyn Lines>,
    axis: String,
    flavour: Flavour,
    caps: Capabilities,
    /// The rate commanded, °/s, and since when.
    rate_dps: f64,
    since: Instant,
    accel_dps2: f64,
    from_dps: f64,
    /// The position commanded so far, degrees, and when the queued motion runs out.
    position_deg: f64,
    queued_until: Instant,
}

impl Gcode {
    /// The table on `link`, turning `axis` (a G-code axis letter, or Klipper's stepper name).
    pub fn new(link: Box<dyn Lines>, axis: &str, max_rate_dps: Option<f64>) -> Gcode {
        Gcode {
            link,
            axis: if axis.is_empty() {
                "A".into()
            } else {
                axis.into()
            },
            flavour: Flavour::Marlin,
            caps: Capabilities {
                max_rate_dps: max_rate_dps.unwrap_or(DEFAULT_MAX_RATE_DPS),
                max_accel_dps2: DEFAULT_MAX_ACCEL_DPS2,
                travel: Travel::Continuous,
                sinusoid: false,
                measured_rate: false,
            },
            rate_dps: 0.0,
            since: Instant::now(),
            accel_dps2: 100.0,
            from_dps: 0.0,
            position_deg: 0.0,
            queued_until: Instant::now(),
        }
    }

    /// Send one line and wait for its `ok`; an `error`/`!!` answer is a refusal.
    fn command(&mut self, command: &str) -> Result<Vec<String>, TableError> {
        let done = |l: &[String]| {
            l.iter().any(|x| {
                let x = x.trim().to_ascii_lowercase();
                x.starts_with("ok") || x.starts_with("error") || x.starts_with("!!")
            })
        };
        let lines = self.link.ask(command, PROTOCOL, &done, self.link.bound())?;
        let refused = lines.iter().find(|x| {
            let x = x.trim().to_ascii_lowercase();
            x.starts_with("error") || x.starts_with("!!") || x.starts_with("unknown command")
        });
        if let Some(r) = refused {
            return Err(TableError::Refused {
                port: self.link.name().to_string(),
                command: command.to_string(),
                reply: r.trim().to_string(),
            });
        }
        if !lines
            .iter()
            .any(|x| x.trim().to_ascii_lowercase().starts_with("ok"))
        {
            return Err(TableError::NotATable {
                port: self.link.name().to_string(),
                command: command.to_string(),
                reply: super::shown(&lines.join(" | ")),
                protocol: PROTOCOL,
            });
        }
        Ok(lines)
    }

    /// Queue the next stretch of motion at the commanded rate, when less than half is left.
    fn top_up(&mut self) -> Result<(), TableError> {
        if self.rate_dps == 0.0 {
            return Ok(());
        }
        let now = Instant::now();
        let left = self
            .queued_until
            .saturating_duration_since(now)
            .as_secs_f64();
        if left > CHUNK_S / 2.0 {
            return Ok(());
        }
        let step = self.rate_dps * CHUNK_S;
        let feed = self.rate_dps.abs();
        let line = match self.flavour {
            Flavour::Klipper => format!(
                "MANUAL_STEPPER STEPPER={} SPEED={} ACCEL={} MOVE={} SYNC=0",
                self.axis,
                super::aerosmith::arg(feed),
                super::aerosmith::arg(self.accel_dps2),
                super::aerosmith::arg(self.position_deg + step)
            ),
            Flavour::Marlin | Flavour::Grbl => format!(
                "G1 {}{} F{}",
                self.axis,
                super::aerosmith::arg(step),
                super::aerosmith::arg(feed * 60.0)
            ),
        };
        self.command(&line)?;
        self.position_deg += step;
        self.queued_until = now.max(self.queued_until) + Duration::from_secs_f64(CHUNK_S);
        Ok(())
    }

    /// The commanded rate now, with the ramp from the last one at the acceleration set.
    fn commanded_now(&self) -> f64 {
        let t = self.since.elapsed().as_secs_f64();
        let d = self.rate_dps - self.from_dps;
        let ramp = d.abs() / self.accel_dps2.max(1e-9);
        if t >= ramp {
            self.rate_dps
        } else {
            self.from_dps + d.signum() * self.accel_dps2 * t
        }
    }
}

impl Table for Gcode {
    fn identify(&mut self) -> Result<Identity, TableError> {
        let about = match self.command("M115") {
            Ok(lines) => lines.join(" "),
            // GRBL knows no M115.
            Err(TableError::Refused { .. }) => {
                self.flavour = Flavour::Grbl;
                "GRBL".into()
            }
            Err(e) => return Err(e),
        };
        if about.to_ascii_lowercase().contains("klipper") {
            self.flavour = Flavour::Klipper;
        }
        if self.flavour != Flavour::Klipper {
            self.command("G91")?;
        }
        Ok(Identity {
            protocol: format!("gcode ({:?})", self.flavour),
            about: about.trim().to_string(),
        })
    }

    fn capabilities(&self) -> Capabilities {
        self.caps
    }

    fn set_rate(&mut self, rate_dps: f64, accel_dps2: f64) -> Result<(), TableError> {
        if self.flavour == Flavour::Marlin {
            self.command(&format!("M204 S{}", super::aerosmith::arg(accel_dps2)))?;
        }
        self.from_dps = self.commanded_now();
        self.accel_dps2 = accel_dps2;
        self.rate_dps = rate_dps;
        self.since = Instant::now();
        self.queued_until = Instant::now();
        self.top_up()
    }

    fn stop(&mut self) -> Result<(), TableError> {
        self.from_dps = self.commanded_now();
        self.rate_dps = 0.0;
        self.since = Instant::now();
        match self.flavour {
            Flavour::Marlin => self.command("M410").map(|_| ()),
            Flavour::Grbl => {
                self.link.send_raw(b"!")?;
                self.link.send_raw(&[0x18])
            }
            // Klipper cannot cut a queued move short: the last stretch (at most CHUNK_S) ends it.
            Flavour::Klipper => Ok(()),
        }
    }

    fn emergency_stop(&mut self) -> Result<(), TableError> {
        self.rate_dps = 0.0;
        self.from_dps = 0.0;
        match self.flavour {
            Flavour::Grbl => self.stop(),
            _ => self.command("M112").map(|_| ()),
        }
    }

    fn settled(&mut self, _tolerance_dps: f64) -> Result<bool, TableError> {
        self.top_up()?;
        if self.rate_dps == 0.0 {
            // At rest once the queued moves are done.
            return self.command("M400").map(|_| true);
        }
        Ok(self.commanded_now() == self.rate_dps)
    }

    fn read(&mut self) -> Result<Reading, TableError> {
        self.top_up()?;
        let at = Instant::now();
        let rate_dps = self.commanded_now();
        let position_deg = match self.flavour {
            Flavour::Marlin => {
                let lines = self.command("M114")?;
                let key = format!("{}:", self.axis.to_ascii_uppercase());
                lines
                    .iter()
                    .find_map(|l| l.find(&key).map(|i| &l[i + key.len()..]))
                    .and_then(super::first_number)
                    .unwrap_or(f64::NAN)
            }
            _ => self.position_deg,
        };
        Ok(Reading {
            rate_dps,
            position_deg,
            at,
            measured: false,
        })
    }

    fn port(&self) -> &str {
        self.link.name()
    }
}
