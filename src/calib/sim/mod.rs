//! A virtual IMU: the test oracle and the live demo device.
//!
//! The unit has an attitude (body to world, world = east-north-up) that follows commands: place it
//! in a pose, mount an axis on the rate table, set the table's rate. Each sample is the ideal
//! specific force and angular rate in the body frame, passed through the true error model
//! (`u = T⁻¹ (r − c)`), plus bias random walk, white noise, quantisation and saturation.
//! Deterministic for a seed.

pub mod dynamic;
pub mod hand;
pub mod mag;
pub mod table;
pub mod thermal;
pub mod truth;

pub use truth::{plan_script, Command, GaussMarkov, SimConfig, Step, TriadSpec, Truth};

use crate::calib::core::axis::SignedAxis;
use crate::calib::core::model::TriadCalibration;
use crate::calib::core::samples::{Mag, Reading, Samples};
use crate::calib::plan::{Plan, EARTH_RATE};
use crate::calib::sim::hand::{plan_move, Leg, MoveKind};
use crate::calib::sim::table::LiveTable;
use crate::calib::sim::thermal::Chamber;
use crate::calib::sim::truth::{GyroDynamics, ThermalTruth};
use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;
use std::collections::VecDeque;
use std::f64::consts::PI;

/// A hand-held move's typical duration, seconds ([`Command::FreeMove`]).
pub const FREE_MOVE_S: f64 = 3.0;
/// The hand's shake on the way, degrees ([`Command::FreeMove`]).
pub const FREE_SHAKE_DEG: f64 = 3.0;

/// A move in progress between two attitudes.
#[derive(Clone, Copy, Debug)]
struct Move {
    from: UnitQuaternion<f64>,
    to: UnitQuaternion<f64>,
    elapsed: f64,
}

/// The live simulated unit.
#[derive(Clone, Debug)]
pub struct SimImu {
    /// Its noise, range and timing; `transition_s` is changed move by move during a hand-held move.
    pub config: SimConfig,
    /// Its true error model at 25 °C, in correction form (the readings are `T⁻¹ (r − c)`).
    pub truth: Truth,
    rng: Pcg64Mcg,
    n: u64,
    /// Attitude of the unit on the bench or table top (before the table's turn).
    placement: UnitQuaternion<f64>,
    motion: Option<Move>,
    table_angle: f64,
    table_rate: f64,
    target_rate: f64,
    accel_walk: Vector3<f64>,
    gyro_walk: Vector3<f64>,
    /// The Gauss–Markov biases' states (zero while the model is off).
    accel_gm: Vector3<f64>,
    gyro_gm: Vector3<f64>,
    prev_attitude: UnitQuaternion<f64>,
    /// The bias each triad's last sample carried beyond the true offset (random walk,
    /// Gauss–Markov, temperature), in reading units: the test oracle of a drifting bias.
    last_drift: [Vector3<f64>; 2],
    /// The temperature chamber and the drift with temperature, when on.
    thermal: Option<(Chamber, ThermalTruth)>,
    /// The legs still to go of a [`Command::FreeMove`], and the transition time to restore
    /// after them.
    free_legs: Option<(VecDeque<Leg>, f64)>,
    /// The oscillating table.
    live_table: LiveTable,
    /// The magnetometer's own noise stream: turning it on changes no other reading.
    mag_rng: Pcg64Mcg,
    /// The magnetometer's moving errors so far.
    mag_state: mag::MagState,
}

/// Attitude (body to world) that puts `up` along world up, turned by `heading` about it.
pub fn attitude_for(up: SignedAxis, heading: f64) -> UnitQuaternion<f64> {
    let (axis, angle) = match (up.index, up.positive) {
        (0, true) => (Vector3::y_axis(), -PI / 2.0),
        (0, false) => (Vector3::y_axis(), PI / 2.0),
        (1, true) => (Vector3::x_axis(), PI / 2.0),
        (1, false) => (Vector3::x_axis(), -PI / 2.0),
        (_, true) => (Vector3::z_axis(), 0.0),
        (_, false) => (Vector3::x_axis(), PI),
    };
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), heading)
        * UnitQuaternion::from_axis_angle(&axis, angle)
}

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

impl SimImu {
    /// A unit lying `+z` up, the table stopped, no chamber and an ideal gyro, deterministic for
    /// `seed` (the Gauss–Markov biases, when on, start from their stationary distribution).
    pub fn new(config: SimConfig, truth: Truth, seed: u64) -> SimImu {
        let start = attitude_for(SignedAxis::new(2, true), 0.0);
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        // Draw only for a model that is on: the random sequence of every other record stays.
        let mut stationary = |spec: &TriadSpec| match spec.gauss_markov {
            Some(gm) => Vector3::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal) * gm.sigma),
            None => Vector3::zeros(),
        };
        let accel_gm = stationary(&config.accel);
        let gyro_gm = stationary(&config.gyro);
        SimImu {
            config,
            truth,
            rng,
            n: 0,
            placement: start,
            motion: None,
            table_angle: 0.0,
            table_rate: 0.0,
            target_rate: 0.0,
            accel_walk: Vector3::zeros(),
            gyro_walk: Vector3::zeros(),
            accel_gm,
            gyro_gm,
            prev_attitude: start,
            last_drift: [Vector3::zeros(); 2],
            thermal: None,
            free_legs: None,
            live_table: Default::default(),
            mag_rng: Pcg64Mcg::seed_from_u64(seed ^ 0x6d61_6731),
            mag_state: mag::MagState::default(),
        }
    }

    /// Put the unit in a temperature chamber at `chamber.temp_c`, drifting by `drift`: the
    /// temperature column is then always sent, and [`Command::Chamber`] sets the chamber.
    pub fn with_thermal(mut self, chamber: Chamber, drift: ThermalTruth) -> SimImu {
        self.thermal = Some((chamber, drift));
        self
    }

    /// Give the gyro a delay and a low-pass per axis, seen by [`Command::Oscillate`].
    pub fn with_dynamics(mut self, dynamics: GyroDynamics) -> SimImu {
        self.live_table.dynamics = Some(dynamics);
        self
    }

    /// The table's rate about its spin axis at sample time `t_s`, °/s: the steady rate and
    /// the oscillation (what a table's encoder column reads).
    pub fn table_dps_at(&self, t_s: f64) -> f64 {
        self.table_rate.to_degrees() + self.live_table.table_dps(t_s)
    }

    /// Whether the table oscillates now or is about to ([`Command::Oscillate`]).
    pub fn oscillating(&self) -> bool {
        self.live_table.active(self.time_s())
    }

    /// The chamber, when the unit is in one.
    pub fn chamber(&self) -> Option<&Chamber> {
        self.thermal.as_ref().map(|(c, _)| c)
    }

    /// The drift with temperature, when the unit is in a chamber.
    pub fn drift(&self) -> Option<&ThermalTruth> {
        self.thermal.as_ref().map(|(_, d)| d)
    }

    /// The next sample's time, s: the samples so far over the rate.
    pub fn time_s(&self) -> f64 {
        self.n as f64 / self.config.rate_hz
    }

    /// No move under way and the table at its set rate.
    pub fn settled(&self) -> bool {
        self.motion.is_none()
            && self.free_legs.is_none()
            && self.table_rate == self.target_rate
            && self.chamber().is_none_or(|c| c.settled())
    }

    /// The axis that points up now (nearest).
    pub fn up_axis(&self) -> SignedAxis {
        let up_in_body = self.attitude().inverse() * Vector3::z();
        SignedAxis::nearest(&up_in_body).map_or(SignedAxis::new(2, true), |(a, _)| a)
    }

    /// The table's steady rate now, °/s (on its way to the set rate; without an oscillation, which
    /// [`SimImu::table_dps_at`] adds).
    pub fn table_rate_dps(&self) -> f64 {
        self.table_rate.to_degrees()
    }

    /// Carry out `cmd` from the next sample on; [`SimImu::settled`] says when it is done.
    pub fn command(&mut self, cmd: Command) {
        match cmd {
            Command::Pose(up) | Command::Mount(up) => {
                self.live_table.lift();
                // Lifting the unit off the table stops the table first.
                self.table_rate = 0.0;
                self.target_rate = 0.0;
                let from = self.attitude();
                self.table_angle = 0.0;
                self.placement = from;
                let heading = self.rng.random_range(-PI..PI);
                let tilt_axis = self.rng.random_range(-PI..PI);
                let tilt: f64 =
                    self.rng.sample::<f64, _>(StandardNormal) * self.config.tilt_deg.to_radians();
                let tilt_q = UnitQuaternion::from_axis_angle(
                    &nalgebra::Unit::new_normalize(Vector3::new(
                        tilt_axis.cos(),
                        tilt_axis.sin(),
                        0.0,
                    )),
                    tilt,
                );
                let heading = if matches!(cmd, Command::Mount(_)) {
                    0.0
                } else {
                    heading
                };
                let to = tilt_q * attitude_for(up, heading);
                self.motion = Some(Move {
                    from,
                    to,
                    elapsed: 0.0,
                });
            }
            Command::Rate(dps) => {
                self.live_table.stop(self.time_s());
                self.target_rate = dps.to_radians();
            }
            Command::Oscillate {
                freq_hz,
                amplitude_dps,
                cycles,
            } => {
                self.target_rate = 0.0;
                self.table_rate = 0.0;
                self.live_table
                    .request(self.time_s(), freq_hz, amplitude_dps, cycles);
            }
            Command::Chamber(t) => {
                if let Some((c, _)) = &mut self.thermal {
                    c.setpoint_c = t;
                }
            }
            Command::FreeMove { clip_gyro } => self.free_move(clip_gyro),
        }
    }

    /// Queue the legs of a hand-held move from where the unit will be once any move under
    /// way is over; they run one after the other from the next sample.
    fn free_move(&mut self, clip_gyro: bool) {
        let queued = self
            .free_legs
            .as_ref()
            .and_then(|(l, _)| l.back())
            .map(|l| l.to);
        let from = queued
            .or(self.motion.map(|m| m.to))
            .unwrap_or_else(|| self.attitude());
        let how = if clip_gyro {
            MoveKind::Clip {
                full_scale: self.config.gyro.full_scale,
            }
        } else {
            MoveKind::Hand {
                move_s: FREE_MOVE_S,
                shake_deg: FREE_SHAKE_DEG,
            }
        };
        let legs = plan_move(&mut self.rng, from, how);
        let base = self.config.transition_s;
        let (queue, _) = self
            .free_legs
            .get_or_insert_with(|| (VecDeque::new(), base));
        queue.extend(legs);
    }

    /// Start the next leg of a free move once the last one is over.
    fn next_free_leg(&mut self) {
        if self.motion.is_some() {
            return;
        }
        let Some((legs, base)) = &mut self.free_legs else {
            return;
        };
        match legs.pop_front() {
            Some(leg) => {
                self.config.transition_s = leg.seconds;
                self.move_to(leg.to);
            }
            None => {
                self.config.transition_s = *base;
                self.free_legs = None;
            }
        }
    }

    /// Start a move to any attitude (body to world), the table stopped: a free session's
    /// orientations, which need not put an axis up. It lasts `config.transition_s`.
    pub fn move_to(&mut self, to: UnitQuaternion<f64>) {
        self.table_rate = 0.0;
        self.target_rate = 0.0;
        let from = self.attitude();
        self.table_angle = 0.0;
        self.placement = from;
        self.motion = Some(Move {
            from,
            to,
            elapsed: 0.0,
        });
    }

    /// The unit's attitude now (body to world).
    pub fn attitude_now(&self) -> UnitQuaternion<f64> {
        self.attitude()
    }

    fn attitude(&self) -> UnitQuaternion<f64> {
        let axis = nalgebra::Unit::new_unchecked(self.spin_axis_world());
        UnitQuaternion::from_axis_angle(&axis, self.table_angle) * self.placement
    }

    /// The rate table's lean from the vertical ([`SimConfig::table_tilt_deg`]), a turn about
    /// the world's y.
    fn table_lean(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), self.config.table_tilt_deg.to_radians())
    }

    /// The table's spin axis in the world frame (the vertical on a level table).
    fn spin_axis_world(&self) -> Vector3<f64> {
        self.table_lean() * Vector3::z()
    }

    fn advance(&mut self, dt: f64) {
        self.next_free_leg();
        if let Some(m) = &mut self.motion {
            m.elapsed += dt;
            let x = smoothstep(m.elapsed / self.config.transition_s.max(dt));
            self.placement = m.from.slerp(&m.to, x);
            if m.elapsed >= self.config.transition_s {
                self.placement = m.to;
                self.motion = None;
            }
        } else {
            let step = self.config.table_accel_dps2.to_radians() * dt;
            let diff = self.target_rate - self.table_rate;
            self.table_rate = if diff.abs() <= step {
                self.target_rate
            } else {
                self.table_rate + step * diff.signum()
            };
        }
        self.table_angle = (self.table_angle + self.table_rate * dt) % (2.0 * PI);
    }

    /// The acceleration of a unit [`SimConfig::lever_arm_m`] off the table's axis, in the world
    /// frame: centripetal `−ω² p` and tangential `α ẑ × p`, `p` its position about the axis
    /// (along the table top's x at angle 0).
    fn lever_arm_accel(&self, rate_before: f64, dt: f64) -> Vector3<f64> {
        let r = self.config.lever_arm_m;
        let p = Vector3::new(r * self.table_angle.cos(), r * self.table_angle.sin(), 0.0);
        let alpha = (self.table_rate - rate_before) / dt;
        self.table_lean() * (-self.table_rate.powi(2) * p + alpha * Vector3::z().cross(&p))
    }

    fn temperature(&self) -> f64 {
        if let Some(c) = self.chamber() {
            return c.temp_c;
        }
        25.0 + 8.0 * (1.0 - (-self.time_s() / 900.0).exp())
    }

    /// The next sample.
    pub fn next_sample(&mut self) -> Reading {
        self.next_sample_with(Vector3::zeros())
    }

    /// The table's spin axis in the body frame (the unit's vertical on a level table).
    pub fn spin_axis_body(&self) -> Vector3<f64> {
        self.attitude().inverse() * self.spin_axis_world()
    }

    /// The next sample with `gyro_raw_extra` added to the ideal raw gyro reading before bias,
    /// noise, quantisation and saturation: how `calib::dynsim` puts the filtered response to an
    /// oscillating table into the stream.
    pub fn next_sample_with(&mut self, gyro_raw_extra: Vector3<f64>) -> Reading {
        let dt = 1.0 / self.config.rate_hz;
        let t_s = self.time_s();
        let gyro_raw_extra = gyro_raw_extra + self.table_oscillation(t_s);
        let rate_before = self.table_rate;
        self.advance(dt);
        if let Some((c, _)) = &mut self.thermal {
            c.advance(dt);
        }
        let att = self.attitude();
        // Mean body rate over the interval: R(t+dt) = R(t) exp([ω dt]×).
        let mut omega = (self.prev_attitude.inverse() * att).scaled_axis() / dt;
        self.prev_attitude = att;
        let world_to_body = att.inverse();
        let mut force = world_to_body * Vector3::new(0.0, 0.0, self.config.gravity);
        if let Some(m) = &self.motion {
            // Hand-held moves jostle the unit: a smooth lateral push, zero at both ends.
            let x = m.elapsed / self.config.transition_s;
            force += world_to_body
                * Vector3::new(1.5 * (2.0 * PI * x).sin(), 0.8 * (4.0 * PI * x).sin(), 0.0);
        }
        if self.config.lever_arm_m > 0.0 {
            force += world_to_body * self.lever_arm_accel(rate_before, dt);
        }
        if self.config.earth_rate {
            let lat = self.config.latitude_deg.to_radians();
            omega += world_to_body * Vector3::new(0.0, lat.cos(), lat.sin()) * EARTH_RATE;
        }
        let temp = self.temperature();
        let cfg = self.config.clone();
        let truth = match self.drift() {
            Some(d) => d.at(&self.truth, temp),
            None => self.truth,
        };
        let accel = self.sense(
            &cfg.accel,
            (&truth.accel, Vector3::zeros()),
            force,
            temp,
            true,
            dt,
        );
        let gyro = self.sense(
            &cfg.gyro,
            (&truth.gyro, gyro_raw_extra),
            omega,
            temp,
            false,
            dt,
        );
        self.n += 1;
        let temp_c = match self.chamber().map(|c| c.spec.sensor_noise_c) {
            Some(noise) => temp + noise * self.rng.sample::<f64, _>(StandardNormal),
            None if cfg.temperature => temp,
            None => f64::NAN,
        };
        let mag = cfg
            .mag
            .as_ref()
            .map(|m| m.reading_after(&att, (t_s, dt), &mut self.mag_state, &mut self.mag_rng));
        Reading {
            t_s,
            accel,
            gyro,
            temp_c: temp_c as f32,
            mag: Mag::from(mag),
        }
    }

    fn sense(
        &mut self,
        spec: &TriadSpec,
        (cal, raw_extra): (&TriadCalibration, Vector3<f64>),
        truth: Vector3<f64>,
        temp: f64,
        accel: bool,
        dt: f64,
    ) -> Vector3<f64> {
        let ideal = cal.invert(&truth).unwrap_or(truth) + raw_extra;
        let step = spec.bias_walk * dt.sqrt();
        let sigma = spec.noise_density * (0.5 / dt).sqrt();
        let walk_noise: Vector3<f64> = Vector3::from_fn(|_, _| self.rng.sample(StandardNormal));
        let white: Vector3<f64> = Vector3::from_fn(|_, _| self.rng.sample(StandardNormal));
        let walk = if accel {
            &mut self.accel_walk
        } else {
            &mut self.gyro_walk
        };
        *walk += walk_noise * step;
        let walk = *walk;
        let gm = self.gauss_markov_step(spec, accel, dt);
        let drift = walk + gm + Vector3::repeat(spec.bias_per_deg_c * (temp - 25.0));
        self.last_drift[usize::from(!accel)] = drift;
        let mut u = ideal + drift + white * sigma;
        if spec.lsb > 0.0 {
            u = u.map(|v| (v / spec.lsb).round() * spec.lsb);
        }
        u.map(|v| v.clamp(-spec.full_scale, spec.full_scale))
    }
}

impl SimImu {
    /// The oscillating table's share of the raw gyro reading at `t_s` (zero unless commanded).
    fn table_oscillation(&mut self, t_s: f64) -> Vector3<f64> {
        if self.live_table.idle() {
            return Vector3::zeros();
        }
        let spin = self.spin_axis_body();
        let share = self.truth.gyro.raw_from_true().map_or(spin, |g| g * spin);
        self.live_table.step(t_s, self.motion.is_none(), share);
        self.live_table.gyro_extra(t_s)
    }

    /// Advance one triad's Gauss–Markov bias by `dt` and return it (zero when it is off).
    fn gauss_markov_step(&mut self, spec: &TriadSpec, accel: bool, dt: f64) -> Vector3<f64> {
        let Some(gm) = spec.gauss_markov else {
            return Vector3::zeros();
        };
        let phi = (-dt / gm.correlation_s.max(f64::MIN_POSITIVE)).exp();
        let drive = gm.sigma * (1.0 - phi * phi).sqrt();
        let w: Vector3<f64> = Vector3::from_fn(|_, _| self.rng.sample(StandardNormal));
        let state = if accel {
            &mut self.accel_gm
        } else {
            &mut self.gyro_gm
        };
        *state = *state * phi + w * drive;
        *state
    }

    /// The bias drift (random walk, Gauss–Markov and temperature terms, reading units) in the
    /// last sample of the accelerometer and of the gyroscope.
    pub fn last_drift(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.last_drift[0], self.last_drift[1])
    }

    /// A still record: `seconds` of samples with the unit lying z up, the table stopped.
    pub fn still(&mut self, seconds: f64) -> Samples {
        let n = (seconds * self.config.rate_hz).round() as usize;
        (0..n).map(|_| self.next_sample()).collect()
    }
}

/// A scripted session as a stream of samples, generated lazily.
pub struct Session {
    imu: SimImu,
    steps: VecDeque<Step>,
    current: Option<Step>,
    hold_left: usize,
    waiting: bool,
    tail: usize,
    holds: Vec<Hold>,
}

/// Where a step's settled hold lies in the stream: samples `start..end`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hold {
    /// The step's command.
    pub command: Command,
    /// First sample of the hold, an index into the session's stream.
    pub start: usize,
    /// One past its last sample.
    pub end: usize,
}

impl Hold {
    /// The segment this hold is, given the mounting the table had then: poses and non-zero
    /// rate steps; `None` for a mounting, a stopped table, the chamber, a free move or an
    /// oscillation (none of them a segment of the six-pose and rate-table fit).
    pub fn kind(&self, mounting: SignedAxis) -> Option<crate::calib::plan::segments::SegmentKind> {
        use crate::calib::plan::segments::SegmentKind;
        match self.command {
            Command::Pose(pose) => Some(SegmentKind::Pose { pose }),
            Command::Rate(rate_dps) if rate_dps != 0.0 => {
                Some(SegmentKind::Rate { mounting, rate_dps })
            }
            Command::Mount(_)
            | Command::Rate(_)
            | Command::Chamber(_)
            | Command::FreeMove { .. }
            | Command::Oscillate { .. } => None,
        }
    }
}

/// The simulator's own holds as segments (the test oracle of where each pose and rate step
/// lies): each non-empty hold with a [`Hold::kind`], the mounting followed through the
/// `Mount` commands (`+z` up before the first).
pub fn hold_segments(holds: &[Hold]) -> Vec<crate::calib::plan::segments::Segment> {
    let mut mounting = SignedAxis::new(2, true);
    let mut out = Vec::new();
    for h in holds {
        if let Command::Mount(m) = h.command {
            mounting = m;
        }
        if let Some(kind) = h.kind(mounting).filter(|_| h.end > h.start) {
            out.push(crate::calib::plan::segments::Segment {
                kind,
                start: h.start,
                end: h.end,
            });
        }
    }
    out
}

impl Session {
    /// The session of `steps` on `imu`: a second at rest, each step's command once the unit is
    /// settled followed by its hold, and a fifth of a second at rest at the end.
    pub fn new(imu: SimImu, steps: Vec<Step>) -> Session {
        let lead = (imu.config.rate_hz * 1.0) as usize;
        Session {
            imu,
            steps: steps.into(),
            current: None,
            hold_left: lead,
            waiting: false,
            tail: 0,
            holds: Vec::new(),
        }
    }

    /// The unit, with its truth and its state now.
    pub fn imu(&self) -> &SimImu {
        &self.imu
    }

    /// The unit, to command it between samples.
    pub fn imu_mut(&mut self) -> &mut SimImu {
        &mut self.imu
    }

    /// The holds so far: the ground truth of where each step was settled.
    pub fn holds(&self) -> &[Hold] {
        &self.holds
    }
}

impl Iterator for Session {
    type Item = Reading;
    fn next(&mut self) -> Option<Reading> {
        loop {
            if self.waiting {
                if self.imu.settled() {
                    self.waiting = false;
                    if let Some(step) = self.current {
                        let start = self.imu.n as usize;
                        self.holds.push(Hold {
                            command: step.command,
                            start,
                            end: start + self.hold_left,
                        });
                    }
                } else {
                    return Some(self.imu.next_sample());
                }
            }
            if self.hold_left > 0 {
                self.hold_left -= 1;
                return Some(self.imu.next_sample());
            }
            match self.steps.pop_front() {
                Some(step) => {
                    self.current = Some(step);
                    self.imu.command(step.command);
                    self.waiting = true;
                    self.hold_left = (step.hold_s * self.imu.config.rate_hz).round() as usize;
                }
                None if self.tail == 0 => {
                    // A moment of rest at the end, too short to be taken for a pose.
                    self.tail = 1;
                    self.hold_left = (self.imu.config.rate_hz * 0.2) as usize;
                }
                None => return None,
            }
        }
    }
}

/// Convenience: the whole scripted session of `plan`, in memory.
pub fn simulate_plan(
    plan: &Plan,
    config: &SimConfig,
    truth: Truth,
    seed: u64,
    order_seed: Option<u64>,
) -> Samples {
    simulate_steps(plan, config, truth, seed, plan_script(plan, order_seed)).0
}

/// A session of any script, in memory, with the ground truth of its holds.
pub fn simulate_steps(
    plan: &Plan,
    config: &SimConfig,
    truth: Truth,
    seed: u64,
    steps: Vec<Step>,
) -> (Samples, Vec<Hold>) {
    let mut config = config.clone();
    config.gravity = plan.gravity();
    let mut session = Session::new(SimImu::new(config, truth, seed), steps);
    let samples: Samples = session.by_ref().collect();
    (samples, session.holds)
}
