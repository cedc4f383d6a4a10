//! The simulated magnetometer: the Earth's field of a chosen magnitude and dip, seen
//! in the body (the accelerometer's true frame) and read through a chip turned against it, soft
//! iron, hard iron and white noise, with a magnet passing by now and then.
//!
//! `raw = D C_bw h_w + b + n`: `h_w` the field in the world (east-north-up: north horizontal,
//! down by the dip), `C_bw` world to body, `D = (I + S) Q` the soft iron `S` (symmetric) after the
//! chip's turn `Q`, `b` the hard iron, `n` white noise of `noise_ut` per axis. The true correction
//! into the body frame is `W = D⁻¹`, `corrected = W (raw − b)`.

use nalgebra::{Matrix3, Unit, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

/// A magnet passing the unit: a field added in the world frame, rising and falling as `sin²`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Magnet {
    /// When it starts, s.
    pub start_s: f64,
    /// How long it lasts, s.
    pub duration_s: f64,
    /// Its largest field, µT, in the world frame.
    pub peak_ut: Vector3<f64>,
}

/// The simulated magnetometer and the field it sits in.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MagSim {
    /// The field's magnitude, µT.
    pub field_ut: f64,
    /// Its inclination below the horizontal, degrees.
    pub dip_deg: f64,
    /// White noise per axis, µT.
    pub noise_ut: f64,
    /// `D`: raw from the body's field (soft iron after the chip's turn).
    pub distortion: Matrix3<f64>,
    /// The hard iron `b`, µT.
    pub hard_iron: Vector3<f64>,
    /// Magnets passing by.
    #[serde(default)]
    pub magnets: Vec<Magnet>,
    /// How the chip's errors move during the session (none: white noise, a fixed hard iron).
    #[serde(default)]
    pub drift: MagDrift,
}

/// A magnetometer's errors that move during a session, as a real chip's do: noise correlated
/// over the chip's own filter or output rate, and a hard iron that moves as the hand warms the
/// chip. Both make neighbouring residuals agree along a slow hand move.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MagDrift {
    /// Correlation time of the noise, s: a first-order Gauss–Markov noise of 1σ `noise_ut` per
    /// axis (0: white).
    pub noise_corr_s: f64,
    /// How far the hard iron moves as the chip warms, µT: `b(t) = b + d (1 − e^(−t/τ))`.
    pub iron_drift_ut: Vector3<f64>,
    /// The warm-up's time constant `τ`, s.
    pub iron_drift_s: f64,
}

impl Default for MagDrift {
    /// White noise, a fixed hard iron.
    fn default() -> Self {
        MagDrift {
            noise_corr_s: 0.0,
            iron_drift_ut: Vector3::zeros(),
            iron_drift_s: 300.0,
        }
    }
}

/// The state of a [`MagDrift`]: the correlated noise so far (per unit of `noise_ut`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MagState {
    noise: Vector3<f64>,
    started: bool,
}

impl Default for MagSim {
    /// The judged field (48 µT at 62°), 0.15 µT of noise, no iron, no magnet.
    fn default() -> Self {
        MagSim {
            field_ut: 48.0,
            dip_deg: 62.0,
            noise_ut: 0.15,
            distortion: Matrix3::identity(),
            hard_iron: Vector3::zeros(),
            magnets: Vec::new(),
            drift: MagDrift::default(),
        }
    }
}

impl MagSim {
    /// A random magnetometer as the issue judges it: hard iron up to 30 µT per axis, soft iron
    /// up to 8 % on the diagonal and 4 % off it, the chip turned `turn_deg` about a random axis.
    pub fn random(seed: u64, turn_deg: f64) -> MagSim {
        let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x6d61_676e);
        let mut s = Matrix3::identity();
        for i in 0..3 {
            s[(i, i)] += rng.random_range(-0.08..0.08);
            for j in i + 1..3 {
                let v = rng.random_range(-0.04..0.04);
                s[(i, j)] = v;
                s[(j, i)] = v;
            }
        }
        let axis = Vector3::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal));
        let q = UnitQuaternion::from_axis_angle(&Unit::new_normalize(axis), turn_deg.to_radians());
        MagSim {
            distortion: s * q.to_rotation_matrix().into_inner(),
            hard_iron: Vector3::from_fn(|_, _| rng.random_range(-30.0..30.0)),
            ..MagSim::default()
        }
    }

    /// The true correction into the body frame: `W = D⁻¹` and `b`.
    pub fn correction(&self) -> (Matrix3<f64>, Vector3<f64>) {
        (
            self.distortion
                .try_inverse()
                .unwrap_or_else(Matrix3::identity),
            self.hard_iron,
        )
    }

    /// The Earth's field in the world frame (east-north-up), µT.
    pub fn world_field(&self) -> Vector3<f64> {
        let d = self.dip_deg.to_radians();
        Vector3::new(0.0, d.cos(), -d.sin()) * self.field_ut
    }

    /// The magnets' field at `t_s` in the world frame, µT.
    pub fn magnets_at(&self, t_s: f64) -> Vector3<f64> {
        self.magnets
            .iter()
            .map(|m| {
                let x = (t_s - m.start_s) / m.duration_s.max(1e-9);
                if (0.0..1.0).contains(&x) {
                    m.peak_ut * (std::f64::consts::PI * x).sin().powi(2)
                } else {
                    Vector3::zeros()
                }
            })
            .sum()
    }

    /// The reading at `t_s` of a unit at `attitude` (body to world), noise drawn from `rng`.
    pub fn reading(
        &self,
        attitude: &UnitQuaternion<f64>,
        t_s: f64,
        rng: &mut impl Rng,
    ) -> Vector3<f64> {
        let body = attitude.inverse() * (self.world_field() + self.magnets_at(t_s));
        let noise: Vector3<f64> = Vector3::from_fn(|_, _| rng.sample(StandardNormal));
        self.distortion * body + self.hard_iron + noise * self.noise_ut
    }

    /// The hard iron at `t_s`, µT: `b`, and its drift as the chip warms.
    pub fn hard_iron_at(&self, t_s: f64) -> Vector3<f64> {
        let d = &self.drift;
        self.hard_iron + d.iron_drift_ut * (1.0 - (-t_s / d.iron_drift_s.max(1e-9)).exp())
    }

    /// [`reading`](Self::reading) `dt` after the last one, with the noise of [`MagSim::drift`]
    /// moved on in `state` and the hard iron at `t_s` (white noise and a fixed iron when it is
    /// off: then the same draws as `reading`).
    pub fn reading_after(
        &self,
        attitude: &UnitQuaternion<f64>,
        (t_s, dt): (f64, f64),
        state: &mut MagState,
        rng: &mut impl Rng,
    ) -> Vector3<f64> {
        let d = self.drift;
        if d == MagDrift::default() {
            return self.reading(attitude, t_s, rng);
        }
        let white = Vector3::<f64>::from_fn(|_, _| rng.sample(StandardNormal));
        state.noise = if d.noise_corr_s > 0.0 && state.started {
            let a = (-dt / d.noise_corr_s).exp();
            state.noise * a + white * (1.0 - a * a).sqrt()
        } else {
            white
        };
        state.started = true;
        let body = attitude.inverse() * (self.world_field() + self.magnets_at(t_s));
        self.distortion * body + self.hard_iron_at(t_s) + state.noise * self.noise_ut
    }
}

/// Clip every magnetometer reading of `samples` to the chip's full scale `±full_scale_ut` per
/// axis (a field or a hard iron stronger than the range reads its end); returns how many
/// samples had an axis clipped.
pub fn clip_readings(
    samples: &mut crate::calib::core::samples::Samples,
    full_scale_ut: f64,
) -> usize {
    use crate::calib::core::samples::Mag;
    let mut clipped = 0;
    for k in 0..samples.len() {
        if let Some(m) = samples.mag(k).get() {
            let c = m.map(|v| v.clamp(-full_scale_ut, full_scale_ut));
            if c != m {
                clipped += 1;
            }
            samples.set_mag(k, Mag::new(c));
        }
    }
    clipped
}
