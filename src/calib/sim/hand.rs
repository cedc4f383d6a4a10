//! Hand-held moves of the simulated unit: from one attitude to the next in legs, through an
//! intermediate attitude with the hand shaking on the way, or a flip fast enough to clip the
//! gyroscope. The free session ([`crate::calib::free::sim`]) and the live unit's
//! [`Command::FreeMove`](super::Command::FreeMove) both plan their moves here; this file names
//! neither, so the unit can queue the legs without an import circle.

use nalgebra::{Unit, UnitQuaternion, Vector3};
use rand::Rng;
use rand_pcg::Pcg64Mcg;
use std::f64::consts::PI;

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
    /// To an attitude turned 0.5–1× `turn_deg` from the last about a random axis, as a hand
    /// goes on from the face it holds rather than to any face at all.
    Near {
        /// The move's typical duration, seconds (0.7–1.3× this).
        move_s: f64,
        /// Amplitude of the shake, degrees.
        shake_deg: f64,
        /// The largest turn from the last face, degrees.
        turn_deg: f64,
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
        MoveKind::Near {
            move_s,
            shake_deg,
            turn_deg,
        } => {
            let turn = turn_deg * rng.random_range(0.5..1.0);
            (jolt(rng, turn) * from, Some(move_s), shake_deg)
        }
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
