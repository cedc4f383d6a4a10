//! The heading check: a magnetometer calibration must not turn the field. The norm residual
//! cannot see an error that turns the corrected field (a wrong soft iron on a thin cloud bends
//! it without changing its length); the gyroscope can. The field is constant in the world, so
//! between two still windows `a` and `b` the field read in `b`, turned back by the rotation the
//! calibrated gyroscope integrates over the move, must point where the field read in `a` does.
//! The angle between the two about gravity (the accelerometer's up in `a`) is the heading error
//! of that move.
//!
//! [`fit_checked`] fits each shape of `W` ([`Shape`]: the hard iron alone, with the soft iron's
//! diagonal, the ellipsoid) on the session without one part of its windows and measures the
//! heading error on that part's moves, part after part ([`FOLDS`]): every figure is on data the
//! fit did not see. It keeps the simplest shape within [`SIMPLER_WITHIN`] of the best, fits it on
//! the whole session, and declines (saying why) when it does not beat the raw readings on the
//! same moves.

use super::lm::Shape;
use super::*;
use crate::calib::core::model::TriadCalibration;
use crate::calib::core::samples::{Mag, Sample, Samples};
use nalgebra::UnitQuaternion;

/// The parts the moves are held out in, one after another: enough that what is left of a
/// session of a dozen faces keeps the windows its alignment needs ([`MIN_DIP_WINDOWS`]).
pub const FOLDS: usize = 8;
/// The fewest moves between still windows the check needs.
pub const MIN_TURNS: usize = 8;
/// A move longer than this, s, is not integrated (the gyroscope's drift).
pub const MAX_MOVE_S: f64 = 10.0;
/// A simpler shape is kept while its held-out heading error is within this factor of the best.
pub const SIMPLER_WITHIN: f64 = 1.05;
/// The shapes tried, simplest first.
pub const SHAPES: [Shape; 3] = [Shape::Scalar, Shape::Diagonal, Shape::Symmetric];

/// One move between consecutive still windows and the turn the gyroscope integrates over it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Turn {
    /// The window before, an index into the windows.
    pub from: usize,
    /// The window after.
    pub to: usize,
    /// The body's turn: a vector in the body after the move is this times it before.
    pub delta: Matrix3<f64>,
}

/// One shape's held-out heading error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ShapeScore {
    /// The shape.
    pub shape: Shape,
    /// RMS heading error over the held-out moves, degrees (absent when a part did not fit).
    pub held_out_deg: Option<f64>,
}

/// What the heading check found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct HeadingCheck {
    /// Moves the figures are over.
    pub moves: usize,
    /// RMS heading error of the raw readings over them, degrees.
    pub raw_deg: f64,
    /// RMS heading error of the shape kept, fitted without each move's part, degrees.
    pub held_out_deg: f64,
    /// The shape kept.
    pub shape: Shape,
    /// Every shape tried.
    pub scores: Vec<ShapeScore>,
}

/// The moves between consecutive `windows` with the turn `gyro` integrates over each: those no
/// longer than [`MAX_MOVE_S`] whose gyroscope does not clip.
pub fn turns(samples: &[Sample], windows: &[MagWindow], gyro: &TriadCalibration) -> Vec<Turn> {
    let clips = crate::calib::free::gyro::clip_runs(samples);
    let mut out = Vec::new();
    for (k, pair) in windows.windows(2).enumerate() {
        let (a, b) = (&pair[0], &pair[1]);
        if a.end == 0 || b.start < a.end || b.start >= samples.len() {
            continue;
        }
        let (lo, hi) = (a.end - 1, b.start);
        if samples[hi].t_s - samples[lo].t_s > MAX_MOVE_S
            || clips.iter().any(|r| r.start < hi && r.end > lo)
        {
            continue;
        }
        // C_b = C_a Π exp([ω dt]×): a world vector's body reading after is Δᵀ times before.
        let mut q = UnitQuaternion::identity();
        for i in lo..hi {
            let dt = samples[i + 1].t_s - samples[i].t_s;
            if !(dt.is_finite() && dt > 0.0 && dt < 1.0) {
                continue;
            }
            q *= UnitQuaternion::from_scaled_axis(gyro.apply(&samples[i].gyro) * dt);
        }
        out.push(Turn {
            from: k,
            to: k + 1,
            delta: q.to_rotation_matrix().into_inner().transpose(),
        });
    }
    out
}

/// Each window's mean raw field over its samples with a field (none for a window without).
fn window_means(samples: &Samples, windows: &[MagWindow]) -> Vec<Option<Vector3<f64>>> {
    windows
        .iter()
        .map(|w| {
            let xs: Vec<Vector3<f64>> = samples
                .mags(w.start.min(samples.len())..w.end.min(samples.len()))
                .filter_map(|m| m.get())
                .collect();
            (xs.len() >= 2).then(|| xs.iter().sum::<Vector3<f64>>() / xs.len() as f64)
        })
        .collect()
}

/// The heading error of `turn` under the correction `corr`, degrees: the field of the window
/// before against the one after turned back, about gravity before.
fn turn_error_deg(
    turn: &Turn,
    windows: &[MagWindow],
    means: &[Option<Vector3<f64>>],
    corr: &dyn Fn(&Vector3<f64>) -> Vector3<f64>,
) -> Option<f64> {
    let (a, b) = (means[turn.from]?, means[turn.to]?);
    let up = windows[turn.from].up;
    let ma = corr(&a);
    let mb = turn.delta.transpose() * corr(&b);
    let ha = ma - up * up.dot(&ma);
    let hb = mb - up * up.dot(&mb);
    let e = up.dot(&ha.cross(&hb)).atan2(ha.dot(&hb)).to_degrees();
    e.is_finite().then_some(e)
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// The session without samples `lo..hi`' fields and without the windows that touch them.
fn without(
    samples: &Samples,
    windows: &[MagWindow],
    (lo, hi): (usize, usize),
) -> (Samples, Vec<MagWindow>) {
    let mut s = samples.clone();
    for k in lo..hi {
        s.set_mag(k, Mag::NONE);
    }
    let w = windows
        .iter()
        .filter(|w| w.end <= lo || w.start >= hi)
        .copied()
        .collect();
    (s, w)
}

/// The most samples with a field each held-out fit is made on: a long session at a high rate is
/// thinned evenly in time (neighbouring samples of a hand move hold little new), so that the
/// parts' fits cost what a short session's does.
pub const MAX_CHECK_POINTS: usize = 2000;

/// `samples` with every `k`-th field kept, `k` the least that leaves at most
/// [`MAX_CHECK_POINTS`].
fn thin_out(samples: &mut Samples) {
    let with: Vec<usize> = (0..samples.len())
        .filter(|&i| samples.mag(i).is_some())
        .collect();
    let k = with.len().div_ceil(MAX_CHECK_POINTS).max(1);
    if k == 1 {
        return;
    }
    for (seen, &i) in with.iter().enumerate() {
        if !seen.is_multiple_of(k) {
            samples.set_mag(i, Mag::NONE);
        }
    }
}

/// Each held-out move's heading error, degrees: the raw readings' and the fit's.
type Pairs = Vec<(f64, f64)>;

/// Each shape's held-out heading errors over `turns`, part by part (`None` where a part's fit
/// failed), and the raw readings' over the same moves.
fn held_out(
    samples: &Samples,
    windows: &[MagWindow],
    settings: &MagSettings,
    turns: &[Turn],
    aligned: bool,
) -> (Vec<Option<Pairs>>, Vec<f64>) {
    let means = window_means(samples, windows);
    let raw: Vec<f64> = turns
        .iter()
        .filter_map(|t| turn_error_deg(t, windows, &means, &|x| *x))
        .collect();
    let mut scores: Vec<Option<Pairs>> = vec![Some(Vec::new()); SHAPES.len()];
    let per = turns.len().div_ceil(FOLDS);
    for part in turns.chunks(per.max(1)) {
        let (first, last) = (part[0], part[part.len() - 1]);
        let range = (
            windows[first.from].start,
            windows[last.to].end.min(samples.len()),
        );
        let (mut train, mut train_windows) = without(samples, windows, range);
        if !aligned {
            // A session without still windows is a long hand move: thinned (still windows'
            // sessions are fitted whole, as their few faces need).
            thin_out(&mut train);
            train_windows.clear();
        }
        for (k, &shape) in SHAPES.iter().enumerate() {
            let Some(errs) = scores[k].as_mut() else {
                continue;
            };
            match fit_shape(&train, &train_windows, settings, shape) {
                Ok(f) => errs.extend(part.iter().filter_map(|t| {
                    let fitted = turn_error_deg(t, windows, &means, &|x| f.apply(x))?;
                    Some((turn_error_deg(t, windows, &means, &|x| *x)?, fitted))
                })),
                Err(_) => scores[k] = None,
            }
        }
    }
    (scores, raw)
}

/// The magnetometer of a free session checked on heading: each shape fitted without each part
/// of the moves and scored on it, the simplest within [`SIMPLER_WITHIN`] of the best kept and
/// fitted on the whole session; declined ([`MagError::WorseThanRaw`]) when it does not beat the
/// raw readings. With fewer than [`MIN_TURNS`] moves it is [`fit`], said unchecked.
pub fn fit_checked(
    samples: &Samples,
    windows: &[MagWindow],
    settings: &MagSettings,
    gyro: &TriadCalibration,
) -> Result<MagFit, MagError> {
    let turns = turns(samples, windows, gyro);
    if turns.len() < MIN_TURNS {
        let mut f = fit(samples, windows, settings)?;
        f.warnings.push(format!(
            "magnetometer: not checked on heading ({} moves between still windows the gyroscope can integrate, {MIN_TURNS} are needed)",
            turns.len()
        ));
        return Ok(f);
    }
    checked(samples, (windows, true), settings, &turns)
}

/// How many standard errors the shape kept must gain on the raw readings, move by move.
pub const BEATS_RAW_SIGMA: f64 = 2.0;

/// Whether the fitted errors beat the raw ones on the same moves by more than chance: the mean
/// of `raw² − fitted²` over the moves at least [`BEATS_RAW_SIGMA`] of its standard error. A
/// chip its maker has calibrated reads within a few tenths of a degree of any fit, and a fit
/// that gains that on the moves it was scored on can lose it on the rest.
fn beats_raw(pairs: &[(f64, f64)]) -> bool {
    let n = pairs.len();
    if n < 2 {
        return false;
    }
    let d: Vec<f64> = pairs.iter().map(|(r, f)| r * r - f * f).collect();
    let mean = d.iter().sum::<f64>() / n as f64;
    let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    mean > BEATS_RAW_SIGMA * (var / n as f64).sqrt()
}

/// The check itself over `turns` between `windows` (`aligned`: whether the fits use the windows
/// as still ones), the shape kept fitted on the whole session, or why not.
pub(super) fn checked(
    samples: &Samples,
    (windows, aligned): (&[MagWindow], bool),
    settings: &MagSettings,
    turns: &[Turn],
) -> Result<MagFit, MagError> {
    let fit_windows: &[MagWindow] = if aligned { windows } else { &[] };
    let (errs, raw) = held_out(samples, windows, settings, turns, aligned);
    let scores: Vec<ShapeScore> = SHAPES
        .iter()
        .zip(&errs)
        .map(|(&shape, e)| ShapeScore {
            shape,
            held_out_deg: e
                .as_ref()
                .filter(|v| !v.is_empty())
                .map(|v| rms(&v.iter().map(|p| p.1).collect::<Vec<_>>())),
        })
        .collect();
    let best = scores
        .iter()
        .filter_map(|s| s.held_out_deg)
        .fold(f64::INFINITY, f64::min);
    let Some(kept) = scores
        .iter()
        .find(|s| s.held_out_deg.is_some_and(|d| d <= SIMPLER_WITHIN * best))
    else {
        // No shape fits every part: none is determined (the whole session's fit would run on
        // into its minimiser's patience to say so).
        return Err(MagError::NoShapeHolds);
    };
    let check = HeadingCheck {
        moves: raw.len(),
        raw_deg: rms(&raw),
        held_out_deg: kept.held_out_deg.unwrap_or(f64::NAN),
        shape: kept.shape,
        scores: scores.clone(),
    };
    let pairs = SHAPES
        .iter()
        .position(|&sh| sh == kept.shape)
        .and_then(|k| errs[k].as_deref())
        .unwrap_or(&[]);
    if check.held_out_deg.partial_cmp(&check.raw_deg) != Some(std::cmp::Ordering::Less)
        || !beats_raw(pairs)
    {
        return Err(MagError::WorseThanRaw {
            held_out_deg: check.held_out_deg,
            raw_deg: check.raw_deg,
            moves: check.moves,
            shape: kept.shape.name(),
        });
    }
    let mut f = fit_shape(samples, fit_windows, settings, kept.shape)?;
    if kept.shape != Shape::Symmetric {
        f.warnings.push(format!(
            "magnetometer: {} only: on moves it was not fitted on, the full ellipsoid turned the heading more ({}); the cloud is too thin or gappy to determine it",
            kept.shape.name(),
            scores
                .iter()
                .map(|s| format!(
                    "{} {}",
                    s.shape.name(),
                    s.held_out_deg.map_or("did not fit".into(), |d| format!("{d:.2}°"))
                ))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    f.heading = Some(check);
    Ok(f)
}
