//! The simulated unit's temperature: a chamber that ramps to each plateau and settles there, and
//! a known drift of the error model with temperature (offset cubic, scales and misalignments
//! linear, in correction form), so a thermal calibration can be judged against the truth.

use crate::calib::core::model::{TriadCalibration, MISALIGNMENT_CELLS};
use crate::calib::plan::Plan;
use crate::calib::sim::{plan_script, Command, Step, Truth};
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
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

/// The temperature at which the drift is zero (the unit's `Truth` holds there).
pub const DRIFT_REFERENCE_C: f64 = 25.0;

/// How one triad's correction changes with `ΔT = T − 25 °C`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TriadDrift {
    /// `c(ΔT) = c₀ + offset[0] ΔT + offset[1] ΔT² + offset[2] ΔT³` (SI per °C^k).
    pub offset: [[f64; 3]; 3],
    /// `k_i(ΔT) = k_i + scale[i] ΔT` (per °C).
    pub scale: [f64; 3],
    /// `m_ij(ΔT) = m_ij + misalignment[n] ΔT`, in the order `xy xz yx yz zx zy` (per °C).
    pub misalignment: [f64; 6],
}

impl TriadDrift {
    /// The calibration at `delta_c` away from 25 °C, starting from `base` (the one at 25 °C).
    pub fn at(&self, base: &TriadCalibration, delta_c: f64) -> TriadCalibration {
        let mut t: Matrix3<f64> = base.corrected_from_raw;
        for i in 0..3 {
            t[(i, i)] += self.scale[i] * delta_c;
        }
        for (n, &(i, j)) in MISALIGNMENT_CELLS.iter().enumerate() {
            t[(i, j)] += self.misalignment[n] * delta_c;
        }
        let mut c = base.offset;
        for (k, coef) in self.offset.iter().enumerate() {
            c += Vector3::from(*coef) * delta_c.powi(k as i32 + 1);
        }
        TriadCalibration {
            corrected_from_raw: t,
            offset: c,
        }
    }
}

/// The drift of both triads.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ThermalTruth {
    pub accel: TriadDrift,
    pub gyro: TriadDrift,
}

impl ThermalTruth {
    /// A random but realistic drift: the accelerometer offset moves by up to about 1 m/s² and
    /// the gyroscope's by about 1 °/s over 35 °C, scales by up to 150 ppm/°C, misalignments
    /// by up to 5 ppm/°C (the magnitudes of issue 13's user report).
    pub fn random(seed: u64) -> ThermalTruth {
        let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x0074_6865_726d_616c);
        let mut triad = |c: [f64; 3]| {
            let mut offset = [[0.0; 3]; 3];
            for (k, row) in offset.iter_mut().enumerate() {
                for v in row.iter_mut() {
                    *v = rng.random_range(-c[k]..c[k]);
                }
            }
            TriadDrift {
                offset,
                scale: std::array::from_fn(|_| rng.random_range(-150e-6..150e-6)),
                misalignment: std::array::from_fn(|_| rng.random_range(-5e-6..5e-6)),
            }
        };
        let accel = triad([0.015, 2e-4, 5e-6]);
        let d = 1f64.to_radians();
        let gyro = triad([0.02 * d, 3e-4 * d, 5e-6 * d]);
        ThermalTruth { accel, gyro }
    }

    /// The unit's true correction at `temp_c`.
    pub fn at(&self, truth: &Truth, temp_c: f64) -> Truth {
        let dt = temp_c - DRIFT_REFERENCE_C;
        Truth {
            accel: self.accel.at(&truth.accel, dt),
            gyro: self.gyro.at(&truth.gyro, dt),
        }
    }
}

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
    pub spec: ChamberSpec,
    /// The unit's (true) temperature, °C.
    pub temp_c: f64,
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
    fn drift_is_zero_at_the_reference_and_as_specified_elsewhere() {
        let truth = Truth::random(3);
        let d = ThermalTruth::random(3);
        assert_eq!(d.at(&truth, DRIFT_REFERENCE_C), truth);
        let hot = d.at(&truth, 35.0);
        // By hand: ΔT = 10, offset moves by 10 c1 + 100 c2 + 1000 c3, k_x by 10 s_x.
        let c = d.accel.offset;
        let want = truth.accel.offset[1] + 10.0 * c[0][1] + 100.0 * c[1][1] + 1000.0 * c[2][1];
        assert!((hot.accel.offset[1] - want).abs() < 1e-15);
        let k = truth.gyro.corrected_from_raw[(2, 2)] + 10.0 * d.gyro.scale[2];
        assert!((hot.gyro.corrected_from_raw[(2, 2)] - k).abs() < 1e-15);
        let m = truth.accel.corrected_from_raw[(1, 2)] + 10.0 * d.accel.misalignment[3];
        assert!((hot.accel.corrected_from_raw[(1, 2)] - m).abs() < 1e-15);
    }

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
