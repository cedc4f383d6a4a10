//! A simulated free session: a still start, then random orientations held by hand, each reached
//! through an intermediate attitude with the hand shaking on the way (the test oracle of the
//! free fit, and `memscal simulate --plan free`).

use crate::calib::core::samples::Sample;
use crate::calib::plan::FreePlan;
use crate::calib::sim::{Command, SimConfig, SimImu, Step, Truth};
use nalgebra::{Unit, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use std::f64::consts::PI;

/// How the simulated operator runs a free session.
#[derive(Clone, Debug, PartialEq)]
pub struct FreeSim {
    /// The unit: noise, quantisation, bias walk, full scale.
    pub config: SimConfig,
    /// Still orientations after the start.
    pub poses: usize,
    /// Still at the start, seconds.
    pub init_s: f64,
    /// The shortest hold, seconds (each is 1.2–2× this).
    pub hold_s: f64,
    /// A move's typical duration, seconds (0.7–1.3× this).
    pub move_s: f64,
    /// Amplitude of the hand's shake on the way, degrees.
    pub shake_deg: f64,
    /// Make this move (0 = into the first orientation) a fast flip that saturates the gyroscope
    /// when its full scale is a few hundred °/s.
    pub fast_move: Option<usize>,
}

impl Default for FreeSim {
    /// 24 orientations at 100 Hz on a realistic unit: noise, 16-bit quantisation and bias
    /// random walk on both triads.
    fn default() -> Self {
        let mut config = SimConfig {
            rate_hz: 100.0,
            ..SimConfig::default()
        };
        config.accel.bias_walk = 5e-5;
        config.gyro.bias_walk = 2e-5;
        FreeSim {
            config,
            poses: 24,
            init_s: 20.0,
            hold_s: 2.0,
            move_s: 3.0,
            shake_deg: 3.0,
            fast_move: None,
        }
    }
}

impl FreeSim {
    /// The plan a fit of this session should use.
    pub fn plan(&self) -> FreePlan {
        FreePlan {
            init_s: self.init_s,
            poses: self.poses,
            hold_s: self.hold_s,
            max_move_s: 10.0,
        }
    }

    /// The operator of a free plan.
    pub fn for_plan(free: &FreePlan, config: SimConfig) -> FreeSim {
        FreeSim {
            config,
            poses: free.poses,
            init_s: free.init_s,
            hold_s: free.hold_s,
            move_s: 3.0,
            ..FreeSim::default()
        }
    }
}

/// The samples of a simulated free session and where the unit was held still.
#[derive(Clone, Debug)]
pub struct FreeSession {
    /// Every sample.
    pub samples: Vec<Sample>,
    /// Each hold (the still start first) as samples `start..end`.
    pub holds: Vec<(usize, usize)>,
}

/// A uniformly random attitude (Shoemake's method).
fn random_attitude(rng: &mut Pcg64Mcg) -> UnitQuaternion<f64> {
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let q = nalgebra::Quaternion::new(
        a * (2.0 * PI * u2).sin(),
        a * (2.0 * PI * u2).cos(),
        b * (2.0 * PI * u3).sin(),
        b * (2.0 * PI * u3).cos(),
    );
    UnitQuaternion::from_quaternion(q)
}

/// A rotation of `deg` degrees about a random axis.
fn jolt(rng: &mut Pcg64Mcg, deg: f64) -> UnitQuaternion<f64> {
    let axis = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
    match Unit::try_new(axis, 1e-9) {
        Some(axis) => UnitQuaternion::from_axis_angle(&axis, deg.to_radians()),
        None => UnitQuaternion::identity(),
    }
}

/// One leg of a move: turn to `to` in `seconds` (a smooth start and stop).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leg {
    /// Attitude at the end of the leg (body to world).
    pub to: UnitQuaternion<f64>,
    /// How long the leg lasts.
    pub seconds: f64,
}

/// How the operator moves the unit to its next orientation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MoveKind {
    /// To a random attitude through an intermediate one, the hand shaking on the way.
    Hand {
        /// The move's typical duration, seconds (0.7–1.3× this).
        move_s: f64,
        /// Amplitude of the shake, degrees.
        shake_deg: f64,
    },
    /// A fast 170° flip in half a second (it clips a gyroscope of a few hundred °/s).
    Flip {
        /// Amplitude of the shake, degrees.
        shake_deg: f64,
    },
    /// A flip of about 170° quick enough to clip a gyroscope of this full scale (rad/s) on
    /// at least one axis: its peak rate about that axis is 1.5× the full scale.
    Clip {
        /// The gyroscope's full scale, rad/s.
        full_scale: f64,
    },
}

/// The legs of one move from `from`, drawn from `rng` (the same draws for the same seed).
pub fn plan_move(rng: &mut Pcg64Mcg, from: UnitQuaternion<f64>, how: MoveKind) -> Vec<Leg> {
    let (to, move_s, shake_deg) = match how {
        MoveKind::Hand { move_s, shake_deg } => (random_attitude(rng), Some(move_s), shake_deg),
        MoveKind::Flip { shake_deg } => (jolt(rng, 170.0) * from, None, shake_deg),
        MoveKind::Clip { full_scale } => return vec![clip_flip(rng, from, full_scale)],
    };
    // Through an attitude off the direct way, the hand shaking on each leg.
    let via = jolt(rng, 35.0) * from.slerp(&to, 0.5);
    let total = move_s.map_or(0.5, |s| s * rng.random_range(0.7..1.3));
    let mut legs = Vec::with_capacity(4);
    for (a, b) in [(from, via), (via, to)] {
        let wobble = jolt(rng, shake_deg) * a.slerp(&b, 0.5);
        legs.push(Leg {
            to: wobble,
            seconds: total / 4.0,
        });
        legs.push(Leg {
            to: b,
            seconds: total / 4.0,
        });
    }
    legs
}

/// One direct flip whose smooth-step rate peaks at 1.5× `full_scale` on its largest body axis.
fn clip_flip(rng: &mut Pcg64Mcg, from: UnitQuaternion<f64>, full_scale: f64) -> Leg {
    let turn = jolt(rng, 170.0);
    let to = turn * from;
    // The body rate's axis: the world-frame turn seen from the body.
    let axis_body = (from.inverse() * to)
        .axis()
        .map_or(Vector3::z(), |a| a.into_inner());
    let largest = axis_body.amax();
    // Smooth step: the peak rate is 1.5 × angle / duration.
    let seconds = (turn.angle() * largest / full_scale.max(1e-6)).max(1e-3);
    Leg { to, seconds }
}

/// A free session as a script of the live simulated unit (`memscal simulate --pty --auto` on a
/// free plan): still for the still start, then half as many faces again as the plan wants,
/// each turned to by hand ([`Command::FreeMove`]) and held 1.5× the plan's hold, since a
/// random face now and then lands within 10° of an earlier one and does not count.
pub fn free_script(free: &FreePlan) -> Vec<Step> {
    // The table is stopped already: a command that changes nothing, then the still start.
    let mut steps = vec![Step {
        command: Command::Rate(0.0),
        hold_s: free.init_s,
    }];
    let faces = free.poses + free.poses.div_ceil(2);
    steps.extend((0..faces).map(|_| Step {
        command: Command::FreeMove { clip_gyro: false },
        hold_s: 1.5 * free.hold_s,
    }));
    steps
}

struct Run {
    imu: SimImu,
    samples: Vec<Sample>,
}

impl Run {
    /// One leg of a move, `seconds` long, until the unit is settled.
    fn leg(&mut self, to: UnitQuaternion<f64>, seconds: f64) {
        self.imu.config.transition_s = seconds;
        self.imu.move_to(to);
        while !self.imu.settled() {
            self.samples.push(self.imu.next_sample());
        }
    }

    fn hold(&mut self, seconds: f64) -> (usize, usize) {
        let start = self.samples.len();
        let n = (seconds * self.imu.config.rate_hz).round() as usize;
        self.samples.extend((0..n).map(|_| self.imu.next_sample()));
        (start, self.samples.len())
    }
}

/// Simulate a free session of `truth`, deterministic for `seed`.
pub fn simulate_free(sim: &FreeSim, truth: Truth, seed: u64) -> FreeSession {
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x6672_6565);
    let mut run = Run {
        imu: SimImu::new(sim.config.clone(), truth, seed),
        samples: Vec::new(),
    };
    let mut holds = vec![run.hold(sim.init_s)];
    for k in 0..sim.poses {
        let from = run.imu.attitude_now();
        let how = if sim.fast_move == Some(k) {
            MoveKind::Flip {
                shake_deg: sim.shake_deg,
            }
        } else {
            MoveKind::Hand {
                move_s: sim.move_s,
                shake_deg: sim.shake_deg,
            }
        };
        for leg in plan_move(&mut rng, from, how) {
            run.leg(leg.to, leg.seconds);
        }
        holds.push(run.hold(sim.hold_s * rng.random_range(1.2..2.0)));
    }
    // A moment of rest at the end, too short to be taken for a hold.
    run.hold(0.2);
    FreeSession {
        samples: run.samples,
        holds,
    }
}
