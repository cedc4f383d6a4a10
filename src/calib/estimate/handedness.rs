//! Handedness: does each gyroscope axis turn the way the accelerometer says the unit turned?
//!
//! Between two still segments the unit is moved by hand or by the fixture. The accelerometer
//! sees gravity's direction before and after; the gyroscope, integrated through the move, predicts
//! the after from the before. An axis wired reversed (or a mirrored triad) predicts the turn the
//! wrong way round, by tens of degrees, which no scale error of a few per cent can explain. The
//! rate steps cannot see this: they are labelled by the sign the gyroscope itself measures, so a
//! reversed axis fits there with k ≈ +1. Each move votes, per axis, for the sign that predicts it
//! best, where the data can tell the two signs apart; an axis outvoted as reversed is refused.

use crate::calib::core::samples::Sample;
use crate::calib::plan::segments::Segment;
use nalgebra::{UnitQuaternion, Vector3};

/// A move shorter than this (seconds) is integrated; a longer gap may be a pause or a
/// reconnection, over which the gyro's offset error would have grown too large to trust.
pub const MAX_MOVE_S: f64 = 15.0;
/// A move that tilts gravity less than this says nothing about the tilting axes.
const MIN_TURN_DEG: f64 = 20.0;
/// The other sign of an axis must predict worse by this much before the move votes on it.
const DISCRIMINATES_DEG: f64 = 20.0;
/// The fewest moves that must decide an axis before it can be called reversed: one move alone
/// is undecided, whatever it says.
pub const MIN_DECIDING_MOVES: usize = 2;

/// What one move between two still segments says.
#[derive(Clone, Debug, PartialEq)]
pub struct MoveCheck {
    /// The windows before and after the move (indices into the list checked).
    pub from: usize,
    /// See `from`.
    pub to: usize,
    /// How far gravity's direction turned, degrees (from the accelerometer).
    pub turned_deg: f64,
    /// The angle between the measured and the predicted direction with the axes as wired.
    pub error_deg: f64,
    /// The sign pattern that predicts best: `true` = that axis reversed.
    pub best_reversed: [bool; 3],
    /// The angle with that pattern, degrees.
    pub best_error_deg: f64,
    /// Whether the move tells the two signs of each axis apart.
    pub decides: [bool; 3],
}

/// Votes for one axis over the moves that decide it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Votes {
    /// Moves that read this axis reversed.
    pub reversed: usize,
    /// Moves that decide this axis at all.
    pub of: usize,
}

/// Every move's check and the votes per gyroscope axis.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Handedness {
    /// Each move between consecutive windows that was short enough and turned enough.
    pub moves: Vec<MoveCheck>,
    /// Per axis x, y, z.
    pub votes: [Votes; 3],
}

/// A gyroscope axis that turns the other way from what the accelerometer saw.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "gyroscope {axis} reads reversed relative to the accelerometer over {reversed} of {of} moves \
     (an axis wired or configured with the wrong sign, or a mirrored triad): fix the sign, then \
     calibrate again"
)]
pub struct Reversed {
    /// `x`, `y` or `z`.
    pub axis: char,
    /// Moves that read it reversed.
    pub reversed: usize,
    /// Moves that decide it.
    pub of: usize,
}

impl Handedness {
    /// The axes read reversed: four in five of the moves that decide them, and at least
    /// [`MIN_DECIDING_MOVES`] of them (a move decides only with a margin of tens of degrees,
    /// which no scale error explains). An axis fewer moves decide is undecided, never refused.
    pub fn reversed(&self) -> Vec<Reversed> {
        (0..3)
            .filter_map(|k| {
                let v = self.votes[k];
                (v.of >= MIN_DECIDING_MOVES && v.reversed >= 1 && 5 * v.reversed >= 4 * v.of)
                    .then_some(Reversed {
                        axis: ['x', 'y', 'z'][k],
                        reversed: v.reversed,
                        of: v.of,
                    })
            })
            .collect()
    }
}

/// A stretch of a recording where gravity's direction in the body is steady: samples
/// `start..end`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    /// First sample.
    pub start: usize,
    /// One past the last sample.
    pub end: usize,
    /// The unit lies still (a pose), as opposed to spinning about the vertical on a table:
    /// only still windows tell the gyroscope's offset.
    pub still: bool,
}

/// The windows of a session's segments: its poses (still) and rate steps (steady about the
/// vertical).
pub fn windows_of(segments: &[Segment]) -> Vec<Window> {
    segments
        .iter()
        .map(|s| Window {
            start: s.start,
            end: s.end,
            still: s.kind.is_pose(),
        })
        .collect()
}

/// Check every move between consecutive `windows` (in any order) of `samples`.
pub fn check(samples: &[Sample], windows: &[Window], rate_hz: f64) -> Handedness {
    let sums = Sums::of(samples, windows);
    let offset = sums.still_gyro_offset(windows);
    let mut order: Vec<usize> = (0..windows.len())
        .filter(|&i| windows[i].start < windows[i].end && windows[i].end <= samples.len())
        .collect();
    order.sort_by_key(|&i| windows[i].start);
    let mut out = Handedness::default();
    for w in order.windows(2) {
        let (a, b) = (&windows[w[0]], &windows[w[1]]);
        if b.start < a.end {
            continue;
        }
        let gap_s = (b.start - a.end) as f64 / rate_hz;
        if gap_s > MAX_MOVE_S {
            continue;
        }
        let ends = (sums.direction(w[0]), sums.direction(w[1]));
        let Some(m) = check_move(samples, (a, b), ends, &offset, rate_hz) else {
            continue;
        };
        for k in 0..3 {
            if m.decides[k] {
                out.votes[k].of += 1;
                out.votes[k].reversed += usize::from(m.best_reversed[k]);
            }
        }
        out.moves.push(MoveCheck {
            from: w[0],
            to: w[1],
            ..m
        });
    }
    out
}

/// Each window's sums of the accelerometer's and the gyroscope's readings, from one pass over
/// it: the moves' end directions and the still offset read them (three passes over every
/// still sample before, a tenth of a long session's checks).
struct Sums {
    /// Per window: Σ accel, Σ gyro, count (zero for a window outside the samples).
    of: Vec<(Vector3<f64>, Vector3<f64>, usize)>,
}

impl Sums {
    fn of(samples: &[Sample], windows: &[Window]) -> Sums {
        let of = windows
            .iter()
            .map(|w| match samples.get(w.start..w.end) {
                Some(part) => part.iter().fold(
                    (Vector3::zeros(), Vector3::zeros(), 0usize),
                    |(a, g, n), s| (a + s.accel, g + s.gyro, n + 1),
                ),
                None => (Vector3::zeros(), Vector3::zeros(), 0),
            })
            .collect();
        Sums { of }
    }

    /// The gyroscope's reading while the unit lies still (the static poses), as its offset for
    /// the integration; zero when there are none (an error of a few °/s over a move of a few
    /// seconds is a few degrees, far below a reversed axis's tens).
    fn still_gyro_offset(&self, windows: &[Window]) -> Vector3<f64> {
        let (sum, n) = windows
            .iter()
            .zip(&self.of)
            .filter(|(w, _)| w.still)
            .fold((Vector3::zeros(), 0usize), |(acc, n), (_, (_, g, k))| {
                (acc + g, n + k)
            });
        if n == 0 {
            Vector3::zeros()
        } else {
            sum / n as f64
        }
    }

    /// Gravity's direction over window `k`: its mean specific force, normalised.
    fn direction(&self, k: usize) -> Option<Vector3<f64>> {
        let sum = self.of.get(k)?.0;
        let n = sum.norm();
        (n.is_finite() && n > 0.0).then(|| sum / n)
    }
}

/// The rotation from the body at the move's end to the body at its start, integrating
/// `signs ⊙ (gyro − offset)` sample by sample (each sample's rate holds until the next one).
fn integrate(
    samples: &[Sample],
    offset: &Vector3<f64>,
    signs: &Vector3<f64>,
    rate_hz: f64,
) -> UnitQuaternion<f64> {
    let nominal = 1.0 / rate_hz;
    let mut q = UnitQuaternion::identity();
    for (k, s) in samples.iter().enumerate() {
        let dt = samples
            .get(k + 1)
            .map(|n| n.t_s - s.t_s)
            .filter(|d| d.is_finite() && *d > 0.0 && *d < 10.0 * nominal)
            .unwrap_or(nominal);
        let w = (s.gyro - offset).component_mul(signs);
        q *= UnitQuaternion::from_scaled_axis(w * dt);
    }
    q
}

/// The angle between gravity after the move and the one predicted through it, for each of the
/// eight sign patterns (bit k set = axis k reversed).
fn errors(
    move_samples: &[Sample],
    before: &Vector3<f64>,
    after: &Vector3<f64>,
    offset: &Vector3<f64>,
    rate_hz: f64,
) -> [f64; 8] {
    std::array::from_fn(|bits| {
        let signs = Vector3::from_fn(|k, _| if bits & (1 << k) != 0 { -1.0 } else { 1.0 });
        let q = integrate(move_samples, offset, &signs, rate_hz);
        let predicted = q.inverse() * before;
        predicted.angle(after).to_degrees()
    })
}

/// The move from window `a` to `b`, whose gravity directions are `ends`.
fn check_move(
    samples: &[Sample],
    (a, b): (&Window, &Window),
    ends: (Option<Vector3<f64>>, Option<Vector3<f64>>),
    offset: &Vector3<f64>,
    rate_hz: f64,
) -> Option<MoveCheck> {
    let (before, after) = (ends.0?, ends.1?);
    let turned_deg = before.angle(&after).to_degrees();
    if turned_deg < MIN_TURN_DEG {
        return None;
    }
    // From the last still sample through the move to the first still one after it.
    let e = errors(
        &samples[a.end - 1..b.start],
        &before,
        &after,
        offset,
        rate_hz,
    );
    let best = (0..8).min_by(|&i, &j| e[i].total_cmp(&e[j]))?;
    // The gyroscope must see the move too: gravity turned through it by at least as much. A
    // stretch where the accelerometer's reading wanders (its offset drifting on a chamber's
    // ramp) but the unit does not turn is no move, and says nothing about any axis's sign.
    let q = integrate(
        &samples[a.end - 1..b.start],
        offset,
        &Vector3::from_fn(|k, _| if best & (1 << k) != 0 { -1.0 } else { 1.0 }),
        rate_hz,
    );
    if (q.inverse() * before).angle(&before).to_degrees() < MIN_TURN_DEG {
        return None;
    }
    // Gravity's direction has two degrees of freedom and a turn three, so two sign patterns can
    // predict a move equally well: an axis is decided only if every pattern with its other sign
    // predicts worse.
    let decides = std::array::from_fn(|k| {
        let other = (0..8)
            .filter(|p| (p ^ best) & (1 << k) != 0)
            .map(|p| e[p])
            .fold(f64::INFINITY, f64::min);
        other - e[best] > DISCRIMINATES_DEG
    });
    Some(MoveCheck {
        from: 0,
        to: 0,
        turned_deg,
        error_deg: e[0],
        best_reversed: std::array::from_fn(|k| best & (1 << k) != 0),
        best_error_deg: e[best],
        decides,
    })
}

/// One line: how many moves were integrated and each axis's votes.
impl std::fmt::Display for Handedness {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.moves.is_empty() {
            return write!(
                f,
                "handedness: no move between segments to check the gyroscope's axis signs"
            );
        }
        let axes: Vec<String> = ['x', 'y', 'z']
            .iter()
            .zip(&self.votes)
            .map(|(a, v)| match (v.of, v.reversed) {
                (0, _) => format!("{a} undecided"),
                (n, r) if n < MIN_DECIDING_MOVES => format!(
                    "{a} undecided (only {n} move decides it, {r} of them reversed; \
                     {MIN_DECIDING_MOVES} needed)"
                ),
                (n, 0) => format!("{a} as wired ({n} of {n})"),
                (n, r) => format!("{a} reversed in {r} of {n}"),
            })
            .collect();
        let mut errors: Vec<f64> = self.moves.iter().map(|m| m.error_deg).collect();
        errors.sort_by(f64::total_cmp);
        write!(
            f,
            "handedness: {} move(s) integrated against gravity (median {:.1}°): gyroscope {}",
            self.moves.len(),
            errors[errors.len() / 2],
            axes.join(", ")
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::plan::detect::detect;
    use crate::calib::plan::Plan;
    use crate::calib::sim::{simulate_plan, SimConfig, Truth};

    /// The quick plan on a realistic unit (noise, bias drift, tilted placements), with the given
    /// gyroscope rows reversed as wired.
    fn session(seed: u64, reversed: &[usize]) -> Handedness {
        let plan = Plan::quick();
        let mut truth = Truth::random(seed);
        for &k in reversed {
            truth.gyro.corrected_from_raw.row_mut(k).neg_mut();
        }
        let config = SimConfig {
            rate_hz: 100.0,
            tilt_deg: 2.0,
            ..SimConfig::default()
        };
        let samples = simulate_plan(&plan, &config, truth, seed, Some(seed));
        let segments = detect(&samples, 100.0, &plan).segments;
        check(&samples, &windows_of(&segments), 100.0)
    }

    #[test]
    fn a_unit_as_wired_is_never_called_reversed() {
        for seed in 1..=6 {
            let h = session(seed, &[]);
            assert!(h.reversed().is_empty(), "seed {seed}: {:?}", h.votes);
            assert!(h.moves.len() >= 4, "seed {seed}: {} moves", h.moves.len());
            for m in &h.moves {
                assert!(m.error_deg < 8.0, "seed {seed}: {m:?}");
            }
        }
    }

    #[test]
    fn each_reversed_axis_is_named() {
        let mut named = 0;
        for k in 0..3 {
            for seed in [10, 11, 12] {
                let h = session(seed + 7 * k as u64, &[k]);
                let r = h.reversed();
                if h.votes[k].of < MIN_DECIDING_MOVES {
                    // One move alone is no verdict, whatever it says.
                    assert!(r.is_empty(), "axis {k} seed {seed}: {:?}", h.votes);
                    assert!(h.to_string().contains("undecided"), "{h}");
                    continue;
                }
                assert_eq!(r.len(), 1, "axis {k} seed {seed}: {:?}", h.votes);
                assert_eq!(r[0].axis, ['x', 'y', 'z'][k]);
                assert_eq!(r[0].reversed, r[0].of, "{:#?}", h.moves);
                assert!(r[0].to_string().contains("reads reversed"), "{}", r[0]);
                named += 1;
            }
        }
        // The quick plan's moves decide most axes twice or more.
        assert!(named >= 5, "{named} of 9 named");
    }

    /// Samples at 100 Hz: still with `accel` for `still` samples, then `turn` samples turning at
    /// `rate` (rad/s, raw gyro), the accelerometer's reading during the turn unused.
    fn stretch(
        out: &mut Vec<Sample>,
        accel: Vector3<f64>,
        still: usize,
        turn: usize,
        rate: Vector3<f64>,
    ) {
        for k in 0..still + turn {
            let t_s = out.len() as f64 / 100.0;
            let gyro = if k < still { Vector3::zeros() } else { rate };
            out.push(Sample { t_s, accel, gyro });
        }
    }

    #[test]
    fn one_move_is_no_verdict_and_a_turn_the_gyro_does_not_see_is_no_move() {
        let g = 9.8;
        let quarter = std::f64::consts::FRAC_PI_2;
        // z up, a quarter turn about x in 1 s (gravity to +y in the body), back again, with the
        // gyroscope's x wired reversed.
        let mut s = Vec::new();
        stretch(
            &mut s,
            Vector3::new(0.0, 0.0, g),
            100,
            100,
            Vector3::new(-quarter, 0.0, 0.0),
        );
        stretch(
            &mut s,
            Vector3::new(0.0, g, 0.0),
            100,
            100,
            Vector3::new(quarter, 0.0, 0.0),
        );
        stretch(&mut s, Vector3::new(0.0, 0.0, g), 100, 0, Vector3::zeros());
        let w = |start: usize| Window {
            start,
            end: start + 100,
            still: true,
        };
        let one = check(&s, &[w(0), w(200)], 100.0);
        assert_eq!(one.votes[0], Votes { reversed: 1, of: 1 }, "{one:?}");
        assert!(one.reversed().is_empty(), "one move: undecided");
        assert!(
            one.to_string().contains("x undecided (only 1 move"),
            "{one}"
        );
        let two = check(&s, &[w(0), w(200), w(400)], 100.0);
        let named: Vec<char> = two.reversed().iter().map(|r| r.axis).collect();
        assert_eq!(named, ['x'], "{:?}", two.votes);
        // The accelerometer's reading wanders by 25° (its offset drifting on a chamber's ramp)
        // while the gyroscope sees the unit turn about the vertical only: no move.
        let mut s = Vec::new();
        let drifted = Vector3::new(
            g * 25f64.to_radians().sin(),
            0.0,
            g * 25f64.to_radians().cos(),
        );
        stretch(
            &mut s,
            Vector3::new(0.0, 0.0, g),
            100,
            50,
            Vector3::new(0.0, 0.0, 5.0),
        );
        stretch(&mut s, drifted, 100, 0, Vector3::zeros());
        let h = check(&s, &[w(0), w(150)], 100.0);
        assert!(h.moves.is_empty(), "{h:?}");
    }

    #[test]
    fn a_mirrored_triad_names_every_axis() {
        for (seed, reversed) in [(5u64, vec![0usize, 1, 2]), (6, vec![0, 2])] {
            let h = session(seed, &reversed);
            let axes: Vec<char> = h.reversed().iter().map(|r| r.axis).collect();
            // Every reversed axis that two moves decide, and no other.
            let want: Vec<char> = reversed
                .iter()
                .filter(|&&k| h.votes[k].of >= MIN_DECIDING_MOVES)
                .map(|&k| ['x', 'y', 'z'][k])
                .collect();
            assert!(want.len() >= 2, "{:?}", h.votes);
            assert_eq!(axes, want, "{:?}", h.votes);
        }
    }
}
