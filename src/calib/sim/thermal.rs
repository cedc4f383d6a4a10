//! The simulated unit's temperature: a chamber that ramps to each plateau and settles there, and
//! a known drift of the error model with temperature (offset cubic, scales and misalignments
//! linear, in correction form), so a thermal calibration can be judged against the truth.

pub use crate::calib::sim::truth::{ThermalTruth, TriadDrift, DRIFT_REFERENCE_C};

use crate::calib::plan::Plan;
use crate::calib::sim::truth::{plan_script, Command, Step};
use serde::{Deserialize, Serialize};

/// The plateaus `simulate --thermal` uses when the plan names none.
pub const DEFAULT_PLATEAUS_C: [f64; 5] = [-10.0, 10.0, 25.0, 40.0, 60.0];

/// The room temperature a chamber session starts at, °C.
pub const ROOM_C: f64 = 25.0;
/// How long the unit soaks at a plateau once the chamber has settled, s.
pub const SOAK_S: f64 = 2.0;
/// The accelerometer's bias random walk in a chamber session, m/s³/√Hz (a good MEMS unit).
pub const CHAMBER_ACCEL_WALK: f64 = 2e-5;
/// The gyroscope's bias random walk in a chamber session, rad/s²/√Hz (Kalibr's example IMU).
pub const CHAMBER_GYRO_WALK: f64 = 4e-6;

/// How the simulated chamber moves the unit's temperature.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChamberSpec {
    /// The fastest ramp, °C/s (a real chamber: about 1 °C/min; simulated sessions run faster).
    pub ramp_c_per_s: f64,
    /// Time constant of the final approach to the setpoint, s.
    pub settle_tau_s: f64,
    /// Settled when within this of the setpoint, °C.
    pub settled_within_c: f64,
    /// White noise of the temperature sensor, °C (1σ).
    pub sensor_noise_c: f64,
}

impl Default for ChamberSpec {
    fn default() -> Self {
        ChamberSpec {
            ramp_c_per_s: 0.5,
            settle_tau_s: 4.0,
            settled_within_c: 0.05,
            sensor_noise_c: 0.02,
        }
    }
}

/// The chamber's state: the unit's temperature follows the setpoint at most at the ramp rate,
/// then settles exponentially.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chamber {
    /// How the chamber ramps and settles.
    pub spec: ChamberSpec,
    /// The unit's (true) temperature, °C.
    pub temp_c: f64,
    /// The temperature it is set to, °C ([`Command::Chamber`]).
    pub setpoint_c: f64,
    /// The current rate of change, °C/s.
    pub rate_c_per_s: f64,
}

impl Chamber {
    /// A chamber at rest at `temp_c`.
    pub fn new(spec: ChamberSpec, temp_c: f64) -> Chamber {
        Chamber {
            spec,
            temp_c,
            setpoint_c: temp_c,
            rate_c_per_s: 0.0,
        }
    }

    /// One step of `dt` seconds.
    pub fn advance(&mut self, dt: f64) {
        let tau = self.spec.settle_tau_s.max(dt);
        let r = self.spec.ramp_c_per_s;
        self.rate_c_per_s = ((self.setpoint_c - self.temp_c) / tau).clamp(-r, r);
        self.temp_c += self.rate_c_per_s * dt;
    }

    /// Whether the unit is within the settled band of the setpoint.
    pub fn settled(&self) -> bool {
        (self.setpoint_c - self.temp_c).abs() <= self.spec.settled_within_c
    }
}

/// The plateaus of a plan: its `[thermal]` section's, else [`DEFAULT_PLATEAUS_C`].
pub fn plateaus_of(plan: &Plan) -> Vec<f64> {
    plan.thermal
        .as_ref()
        .map_or(DEFAULT_PLATEAUS_C.to_vec(), |t| t.temperatures_c.clone())
}

/// A chamber session: at each plateau the chamber is set, the unit (still in the last pose)
/// waits for it to settle and soaks `soak_s`, then the whole plan is run.
pub fn chamber_script(
    plan: &Plan,
    plateaus: &[f64],
    soak_s: f64,
    order_seed: Option<u64>,
) -> Vec<Step> {
    let mut steps = Vec::new();
    for (k, &t) in plateaus.iter().enumerate() {
        steps.push(Step {
            command: Command::Chamber(t),
            hold_s: soak_s,
        });
        steps.extend(plan_script(plan, order_seed.map(|s| s + k as u64)));
    }
    steps
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chamber_ramps_at_its_rate_then_settles() {
        let mut ch = Chamber::new(ChamberSpec::default(), 25.0);
        ch.setpoint_c = 35.0;
        ch.advance(1.0);
        assert!((ch.temp_c - 25.5).abs() < 1e-12, "{}", ch.temp_c);
        assert!(!ch.settled());
        for _ in 0..600 {
            ch.advance(0.1);
        }
        assert!(ch.settled(), "{}", ch.temp_c);
    }
}
