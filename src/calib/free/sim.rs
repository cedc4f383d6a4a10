//! A simulated free session: a still start, then random orientations held by hand, each reached
//! through an intermediate attitude with the hand shaking on the way (the test oracle of the
//! free fit, and `memscal simulate --plan free`).
use crate::calib::core::samples::Samples;
use crate::calib::plan::FreePlan;
use crate::calib::sim::hand::{plan_move, MoveKind};
use crate::calib::sim::truth::{Command, SimConfig, Step, Truth};
use crate::calib::sim::SimImu;
use nalgebra::UnitQuaternion;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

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
    /// Each face a turn of 0.5–1× this from the last, degrees (a hand going on from where it
    /// is); 0: each face a uniformly random attitude.
    pub turn_deg: f64,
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
            turn_deg: 0.0,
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
    pub samples: Samples,
    /// Each hold (the still start first) as samples `start..end`.
    pub holds: Vec<(usize, usize)>,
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
    samples: Samples,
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
        samples: Samples::new(),
    };
    let mut holds = vec![run.hold(sim.init_s)];
    for k in 0..sim.poses {
        let from = run.imu.attitude_now();
        let how = if sim.fast_move == Some(k) {
            MoveKind::Flip {
                shake_deg: sim.shake_deg,
            }
        } else if sim.turn_deg > 0.0 {
            MoveKind::Near {
                move_s: sim.move_s,
                shake_deg: sim.shake_deg,
                turn_deg: sim.turn_deg,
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
