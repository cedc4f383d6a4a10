//! The simulated rate table: it speaks the Aerosmith set ([`super::aerosmith`]) and turns the
//! simulated unit ([`SimImu`]) — `JOG` sets the unit's table rate (reached at the `ACL`
//! acceleration), `STO` stops it, `AMP`/`FRQ`/`CYC`/`SGO` oscillate it, `PVE` and `PPO` read
//! the rate and the position the unit's table has, `MCO` says whether it has settled. Each
//! answer is a response line and a prompt line, as the real table's; a command it does not
//! know, or a rate or acceleration beyond its limits, is answered `?`.

use crate::calib::sim::{Command, SimImu};

/// The simulated table's fastest rate, °/s.
pub const MAX_RATE_DPS: f64 = 1000.0;
/// Its largest acceleration, °/s².
pub const MAX_ACCEL_DPS2: f64 = 1000.0;
/// The prompt line that follows each response.
pub const PROMPT: &str = ">";

/// The table's own state beside the unit's.
#[derive(Clone, Debug, PartialEq)]
pub struct SimTable {
    target_dps: f64,
    position_deg: f64,
    last_t_s: f64,
    last_rate_dps: f64,
    amplitude_dps: f64,
    freq_hz: f64,
    cycles: u32,
    /// The unit's time the last [`SimTable::advance`] covered, s: a reading is taken somewhere
    /// in it.
    span_s: f64,
    /// Readings answered so far (where in the span the next one falls).
    readings: u64,
}

impl Default for SimTable {
    fn default() -> Self {
        SimTable {
            target_dps: 0.0,
            position_deg: 0.0,
            last_t_s: 0.0,
            last_rate_dps: 0.0,
            amplitude_dps: 0.0,
            freq_hz: 1.0,
            cycles: 1,
            span_s: 0.0,
            readings: 0,
        }
    }
}

/// What a line asks, with its argument.
fn split(line: &str) -> (String, Option<f64>) {
    let line = line.trim();
    let verb: String = line
        .chars()
        .take_while(|c| c.is_ascii_alphabetic())
        .collect::<String>()
        .to_ascii_uppercase();
    let rest = line[verb.len()..].trim();
    (verb, rest.parse::<f64>().ok().filter(|v| v.is_finite()))
}

impl SimTable {
    /// Follow the unit's time: the position goes on by the rate (the mean of the rates at
    /// the two ends of the step: called often, as the simulators do at every tick, it follows
    /// the ramps closely).
    pub fn advance(&mut self, imu: &SimImu) {
        let t = imu.time_s();
        let dt = (t - self.last_t_s).max(0.0);
        let rate = imu.table_dps_at(t);
        let turned = 0.5 * (rate + self.last_rate_dps) * dt;
        self.position_deg = (self.position_deg + turned).rem_euclid(360.0);
        self.last_t_s = t;
        self.last_rate_dps = rate;
        if dt > 0.0 {
            self.span_s = dt;
        }
    }

    /// The rate a reading gives now: the table's at an instant within the unit's time since
    /// the last advance (a real table is read at any instant; the simulated unit's time moves in
    /// steps, and a reading always at a step's end would see an oscillation at one phase only —
    /// at a whole number of cycles per step, always zero).
    fn reading_dps(&mut self, imu: &SimImu) -> f64 {
        // Spread over the span by the golden ratio's fraction: never the same phase twice.
        let at = (self.readings as f64 * 0.618_033_988_749_895).fract();
        self.readings += 1;
        imu.table_dps_at(imu.time_s() - at * self.span_s)
    }

    /// Whether the table turns at its commanded rate now, within `tol` °/s, no oscillation on.
    fn settled(&self, imu: &SimImu, tol: f64) -> bool {
        !imu.oscillating() && (imu.table_rate_dps() - self.target_dps).abs() <= tol
    }

    /// The answer to one command line: the response line, then the prompt line, each ending
    /// CR LF. A blank line is answered by the prompt alone.
    pub fn handle(&mut self, line: &str, imu: &mut SimImu) -> String {
        self.advance(imu);
        if line.trim().is_empty() {
            return format!("{PROMPT}\r\n");
        }
        let response = self.respond(line, imu).unwrap_or_else(|| "?".into());
        format!("{response}\r\n{PROMPT}\r\n")
    }

    fn respond(&mut self, line: &str, imu: &mut SimImu) -> Option<String> {
        let (verb, n) = split(line);
        let ok = || Some("OK".to_string());
        match verb.as_str() {
            "ACL" => {
                let a = n.filter(|a| *a > 0.0 && *a <= MAX_ACCEL_DPS2)?;
                imu.config.table_accel_dps2 = a;
                ok()
            }
            "JOG" => {
                let r = n.filter(|r| r.abs() <= MAX_RATE_DPS)?;
                self.target_dps = r;
                imu.command(Command::Rate(r));
                ok()
            }
            "STO" => {
                self.target_dps = 0.0;
                imu.command(Command::Rate(0.0));
                ok()
            }
            "PVE" => Some(format!("{:.4}", self.reading_dps(imu))),
            "PPO" => Some(format!("{:.4}", self.position_deg)),
            "MCO" => {
                let tol = n.filter(|t| *t >= 0.0)?;
                Some(if self.settled(imu, tol) { "1" } else { "0" }.into())
            }
            "STA" => Some(format!(
                "SIMULATED RATE TABLE {} {:.3}",
                if self.settled(imu, 0.01) {
                    "AT RATE"
                } else {
                    "MOVING"
                },
                self.target_dps
            )),
            "AMP" => {
                self.amplitude_dps = n.filter(|a| *a > 0.0 && *a <= MAX_RATE_DPS)?;
                ok()
            }
            "FRQ" => {
                self.freq_hz = n.filter(|f| *f > 0.0 && *f <= 100.0)?;
                ok()
            }
            "CYC" => {
                self.cycles = n.filter(|c| *c >= 1.0 && c.fract() == 0.0)? as u32;
                ok()
            }
            "SGO" => {
                self.target_dps = 0.0;
                imu.command(Command::Oscillate {
                    freq_hz: self.freq_hz,
                    amplitude_dps: self.amplitude_dps,
                    cycles: self.cycles,
                });
                ok()
            }
            "HOM" | "ZER" if self.settled(imu, 0.0) && self.target_dps == 0.0 => {
                self.position_deg = 0.0;
                ok()
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::sim::{SimConfig, Truth};

    #[test]
    fn the_table_turns_the_unit_and_answers_as_the_set_says() {
        let mut imu = SimImu::new(SimConfig::noise_free(200.0), Truth::random(2), 2);
        let mut t = SimTable::default();
        assert_eq!(t.handle("ACL100", &mut imu), "OK\r\n>\r\n");
        assert_eq!(t.handle("JOG5000", &mut imu), "?\r\n>\r\n");
        assert_eq!(t.handle("FOO", &mut imu), "?\r\n>\r\n");
        t.handle("JOG50", &mut imu);
        assert_eq!(t.handle("MCO1", &mut imu), "0\r\n>\r\n");
        // 50 °/s at 100 °/s² takes half a second; a second of samples later it is there.
        for _ in 0..200 {
            imu.next_sample();
            t.advance(&imu);
        }
        assert_eq!(t.handle("MCO1", &mut imu), "1\r\n>\r\n");
        let pve = t.handle("PVE", &mut imu);
        assert!(pve.starts_with("50.0000\r\n"), "{pve}");
        // The unit's gyro sees the table: +z up, 50 °/s about z (its error model aside).
        let s = imu.next_sample();
        assert!((s.gyro.z.to_degrees() - 50.0).abs() < 5.0, "{:?}", s.gyro);
        // Half a second of ramp (12.5°) and half a second at rate (25°).
        let ppo = t.handle("PPO", &mut imu);
        let p: f64 = ppo.lines().next().unwrap().parse().unwrap();
        assert!((p - 37.5).abs() < 1.0, "{p}");
        t.handle("STO", &mut imu);
        for _ in 0..200 {
            imu.next_sample();
        }
        assert!(t.handle("PVE", &mut imu).starts_with("0.0000"));
    }
}
