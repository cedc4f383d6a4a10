//! The simulators' shared types: what the simulated unit truly is (its error model, its noise
//! and range, its drift with temperature, its gyro's dynamics) and what the operator tells it
//! (the commands, the steps of a script, a plan's script). The unit ([`super::SimImu`]), the
//! chamber, the oscillating table and the free session all build on this file, and it on none of
//! them: that is what keeps the simulators' files free of an import circle.

use crate::calib::core::axis::SignedAxis;
use crate::calib::core::model::{Params, TriadCalibration, MISALIGNMENT_CELLS};
use crate::calib::dynamic::freqresp::LowPassModel;
use crate::calib::plan::{Plan, STANDARD_GRAVITY};
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

/// Noise and range of one simulated triad, SI units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TriadSpec {
    /// White noise density (m/s²/√Hz or rad/s/√Hz), one-sided as datasheets give it: per
    /// sample σ = density·√(rate/2), so a Welch spectrum of the readings reads this density.
    /// (Kalibr's `noise_density` and the Allan deviation's N, σ(1 s), are two-sided:
    /// σ = density·√rate, so they read `noise_density / √2`.)
    pub noise_density: f64,
    /// Bias random walk (m/s³/√Hz or rad/s²/√Hz): the bias is a Wiener process whose
    /// variance grows by `bias_walk²` per second (per-sample step σ = bias_walk·√(1/rate)).
    /// That is the Allan deviation's K (σ²(τ) = K²τ/3, read at τ = 3 s) and Kalibr's
    /// `random_walk`; unlike `noise_density` there is no one-/two-sided factor to mind.
    pub bias_walk: f64,
    /// Quantisation step of one count; 0 for none.
    pub lsb: f64,
    /// Readings saturate at ± this.
    pub full_scale: f64,
    /// Bias change per °C away from 25 °C.
    pub bias_per_deg_c: f64,
    /// A first-order Gauss–Markov bias on each axis (off when `None`, the default, so every
    /// record made without it is unchanged sample for sample).
    #[serde(default)]
    pub gauss_markov: Option<GaussMarkov>,
}

/// A stationary first-order Gauss–Markov process, `ḃ = −b/τc + w`: exponentially correlated,
/// `E[b(t) b(t+Δ)] = σ² e^{−|Δ|/τc}`. Simulated exactly at the sample times
/// (`b ← φ b + σ √(1 − φ²) w`, `φ = e^{−dt/τc}`), starting from its stationary distribution.
/// Its Allan deviation rises as a random walk well below τc, peaks near 1.9 τc at about
/// 0.62 σ, and falls as white noise of density `σ √(2 τc)` well above.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GaussMarkov {
    /// Standard deviation of the bias (m/s² or rad/s).
    pub sigma: f64,
    /// Correlation time τc, seconds.
    pub correlation_s: f64,
}

/// How the simulated unit samples and moves: its rate, both triads' noise and range, gravity,
/// the fixture's tilt, how long moves and the table's spin-up take, the Earth rate and the
/// temperature channel.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    /// Samples per second, Hz.
    pub rate_hz: f64,
    /// The accelerometer's noise and range, m/s² units.
    pub accel: TriadSpec,
    /// The gyroscope's noise and range, rad/s units.
    pub gyro: TriadSpec,
    /// Local gravity, m/s² (a scripted session takes the plan's).
    pub gravity: f64,
    /// 1σ of the random tilt of each placement, degrees (an imperfect fixture).
    pub tilt_deg: f64,
    /// Duration of a move from one pose to the next, seconds.
    pub transition_s: f64,
    /// Table angular acceleration during spin-up, °/s².
    pub table_accel_dps2: f64,
    /// How far the unit sits from the rate table's spin axis, metres (0: on the axis). Its
    /// accelerometer then reads the centripetal `ω² r` of each step and the tangential `α r` of
    /// each spin-up and stop, as a unit on a real table's face does.
    #[serde(default)]
    pub lever_arm_m: f64,
    /// How far the rate table's spin axis leans from the vertical, degrees, toward the world's
    /// x (0: a level table). Gravity then lies off the spin axis in the unit's frame and turns
    /// about it as the table turns, so the accelerometer no longer reads the spin axis as a
    /// level table lets it.
    #[serde(default)]
    pub table_tilt_deg: f64,
    /// Add the full Earth rate (the fit references only its vertical part).
    pub earth_rate: bool,
    /// Latitude, degrees north: the Earth rate's direction (used only with `earth_rate`).
    pub latitude_deg: f64,
    /// Send a temperature channel (a slow warm-up from 25 °C).
    pub temperature: bool,
    /// A magnetometer and the field it reads; none when `None`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mag: Option<super::mag::MagSim>,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            rate_hz: 200.0,
            accel: TriadSpec {
                noise_density: 150e-6 * STANDARD_GRAVITY,
                bias_walk: 0.0,
                lsb: 32.0 * STANDARD_GRAVITY / 65536.0,
                full_scale: 16.0 * STANDARD_GRAVITY,
                bias_per_deg_c: 0.0,
                gauss_markov: None,
            },
            gyro: TriadSpec {
                noise_density: 0.01f64.to_radians(),
                bias_walk: 0.0,
                lsb: 4000f64.to_radians() / 65536.0,
                full_scale: 2000f64.to_radians(),
                bias_per_deg_c: 0.0,
                gauss_markov: None,
            },
            gravity: STANDARD_GRAVITY,
            tilt_deg: 0.0,
            transition_s: 3.0,
            table_accel_dps2: 200.0,
            lever_arm_m: 0.0,
            table_tilt_deg: 0.0,
            earth_rate: false,
            latitude_deg: 45.0,
            temperature: false,
            mag: None,
        }
    }
}

impl SimConfig {
    /// No noise, no quantisation: the readings are the error model exactly.
    pub fn noise_free(rate_hz: f64) -> SimConfig {
        let mut c = SimConfig {
            rate_hz,
            ..SimConfig::default()
        };
        for t in [&mut c.accel, &mut c.gyro] {
            t.noise_density = 0.0;
            t.lsb = 0.0;
        }
        c
    }
}

/// The true error model of both triads, in correction form.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Truth {
    /// The accelerometer's true correction, `r = T u + c`.
    pub accel: TriadCalibration,
    /// The gyroscope's true correction, `r = T u + c`.
    pub gyro: TriadCalibration,
}

impl Truth {
    /// A random but plausible unit: scale within ±3 %, misalignment within ±0.01,
    /// bias within ±0.3 m/s² and ±2 °/s.
    pub fn random(seed: u64) -> Truth {
        let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x7275_7468);
        let mut triad = |bias: f64| {
            let mut p = Params::zeros();
            for i in 0..3 {
                p[i] = 1.0 + rng.random_range(-0.03..0.03);
            }
            for i in 3..9 {
                p[i] = rng.random_range(-0.01..0.01);
            }
            let mut cal = TriadCalibration::from_params(&p);
            let b = Vector3::from_fn(|_, _| rng.random_range(-bias..bias));
            cal.offset = -(cal.corrected_from_raw * b);
            cal
        };
        let accel = triad(0.3);
        let gyro = triad(2f64.to_radians());
        Truth { accel, gyro }
    }
}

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
    /// How the accelerometer's correction drifts.
    pub accel: TriadDrift,
    /// How the gyroscope's correction drifts.
    pub gyro: TriadDrift,
}

impl ThermalTruth {
    /// A random but realistic drift: the accelerometer offset moves by up to about 1 m/s² and
    /// the gyroscope's by about 1 °/s over 35 °C, scales by up to 150 ppm/°C, misalignments
    /// by up to 5 ppm/°C (the magnitudes a user reported).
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

/// The true dynamics of each raw gyro channel (static gain 1; the static error model is the
/// unit's [`Truth`]).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct GyroDynamics {
    /// Each raw channel's delay and low-pass, index 0 = x (gain 1).
    pub axes: [LowPassModel; 3],
}

impl GyroDynamics {
    /// A plausible unit: delay 2–5 ms, damping 0.5–0.8, −3 dB bandwidth 50–90 Hz per axis.
    pub fn random(seed: u64) -> GyroDynamics {
        let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x6479_6e61);
        let axes = std::array::from_fn(|_| {
            let damping = rng.random_range(0.5..0.8);
            let unit = LowPassModel {
                gain: 1.0,
                delay_s: rng.random_range(0.002..0.005),
                natural_hz: 1.0,
                damping,
            };
            let bandwidth = rng.random_range(50.0..90.0);
            LowPassModel {
                natural_hz: bandwidth / unit.bandwidth_hz(),
                ..unit
            }
        });
        GyroDynamics { axes }
    }
}

/// What the operator (or the wizard, on the simulated unit) does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command {
    /// Put the unit down with this axis up.
    Pose(SignedAxis),
    /// Mount the unit on the rate table with this axis up (the table stopped).
    Mount(SignedAxis),
    /// Set the table's rate, °/s (positive counter-clockwise seen from above).
    Rate(f64),
    /// Set the temperature chamber, °C (a unit made [`SimImu::with_thermal`](super::SimImu::with_thermal); else nothing).
    Chamber(f64),
    /// Turn the unit by hand to a random new attitude (a free session's next orientation),
    /// through an intermediate one with the hand shaking; with `clip_gyro`, a flip fast enough
    /// to clip the gyroscope instead.
    FreeMove {
        /// A flip fast enough to clip the gyroscope, instead of a hand's turn.
        clip_gyro: bool,
    },
    /// Oscillate the table about its spin axis, `ω(t) = A sin(2π f t)` °/s, for a whole number
    /// of cycles after a short rest; a rate step or a move ends it sooner, a rate
    /// step at the end of the cycle under way. The gyro sees it through
    /// [`SimImu::with_dynamics`](super::SimImu::with_dynamics)'s delay and low-pass.
    Oscillate {
        /// Frequency `f`, Hz.
        freq_hz: f64,
        /// Amplitude `A`, °/s.
        amplitude_dps: f64,
        /// Whole cycles to run (none at all when 0).
        cycles: u32,
    },
}

/// A command in the words the wizard logs it with ("turn at +100 °/s").
impl std::fmt::Display for Command {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let words: String = match self {
            Command::Pose(p) => format!("place {p} up"),
            Command::Mount(m) => format!("mount with {m} up"),
            Command::Rate(r) if *r == 0.0 => "stop".into(),
            Command::Rate(r) => format!("turn at {r:+} °/s"),
            Command::Chamber(t) => format!("set the chamber to {t} °C"),
            Command::FreeMove { clip_gyro: false } => "turn it by hand to a new face".into(),
            Command::FreeMove { clip_gyro: true } => {
                "flip it fast enough to clip the gyroscope".into()
            }
            Command::Oscillate {
                freq_hz,
                amplitude_dps,
                cycles,
            } => format!("oscillate ±{amplitude_dps} °/s at {freq_hz} Hz for {cycles} cycles"),
        };
        f.write_str(&words)
    }
}

/// One step of a scripted session: a command, then this long settled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// What the operator does.
    pub command: Command,
    /// How long the unit is then held settled, s (0: the next step at once).
    pub hold_s: f64,
}

/// The script of a whole plan: every pose, then each mounting's rate steps.
/// `order_seed` shuffles the poses (any order must work) when given.
pub fn plan_script(plan: &Plan, order_seed: Option<u64>) -> Vec<Step> {
    let mut poses = plan.accelerometer.poses.clone();
    if let Some(seed) = order_seed {
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        for i in (1..poses.len()).rev() {
            poses.swap(i, rng.random_range(0..=i));
        }
    }
    let mut steps: Vec<Step> = poses
        .iter()
        .map(|&p| Step {
            command: Command::Pose(p),
            hold_s: plan.accelerometer.hold_s,
        })
        .collect();
    if let Some(g) = &plan.gyroscope {
        for &m in &g.mountings {
            steps.push(Step {
                command: Command::Mount(m),
                hold_s: 0.0,
            });
            for &r in &g.rates_dps {
                steps.push(Step {
                    command: Command::Rate(r),
                    hold_s: g.hold_s,
                });
            }
            steps.push(Step {
                command: Command::Rate(0.0),
                hold_s: 0.0,
            });
        }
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
}
