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
use crate::calib::core::samples::{Mag, Sample};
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
fn window_means(samples: &[Sample], windows: &[MagWindow]) -> Vec<Option<Vector3<f64>>> {
    windows
        .iter()
        .map(|w| {
            let xs: Vec<Vector3<f64>> = samples
                [w.start.min(samples.len())..w.end.min(samples.len())]
                .iter()
                .filter_map(|s| s.mag.get())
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
    samples: &[Sample],
    windows: &[MagWindow],
    (lo, hi): (usize, usize),
) -> (Vec<Sample>, Vec<MagWindow>) {
    let mut s = samples.to_vec();
    for x in &mut s[lo..hi] {
        x.mag = Mag::NONE;
    }
    let w = windows
        .iter()
        .filter(|w| w.end <= lo || w.start >= hi)
        .copied()
        .collect();
    (s, w)
}

/// Each shape's held-out heading errors over `turns`, part by part (`None` where a part's fit
/// failed), and the raw readings' over the same moves.
fn held_out(
    samples: &[Sample],
    windows: &[MagWindow],
    settings: &MagSettings,
    turns: &[Turn],
) -> (Vec<Option<Vec<f64>>>, Vec<f64>) {
    let means = window_means(samples, windows);
    let raw: Vec<f64> = turns
        .iter()
        .filter_map(|t| turn_error_deg(t, windows, &means, &|x| *x))
        .collect();
    let mut scores: Vec<Option<Vec<f64>>> = vec![Some(Vec::new()); SHAPES.len()];
    let per = turns.len().div_ceil(FOLDS);
    for part in turns.chunks(per.max(1)) {
        let (first, last) = (part[0], part[part.len() - 1]);
        let range = (
            windows[first.from].start,
            windows[last.to].end.min(samples.len()),
        );
        let (train, train_windows) = without(samples, windows, range);
        for (k, &shape) in SHAPES.iter().enumerate() {
            let Some(errs) = scores[k].as_mut() else {
                continue;
            };
            match fit_shape(&train, &train_windows, settings, shape) {
                Ok(f) => errs.extend(
                    part.iter()
                        .filter_map(|t| turn_error_deg(t, windows, &means, &|x| f.apply(x))),
                ),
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
    samples: &[Sample],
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
    let (errs, raw) = held_out(samples, windows, settings, &turns);
    let scores: Vec<ShapeScore> = SHAPES
        .iter()
        .zip(&errs)
        .map(|(&shape, e)| ShapeScore {
            shape,
            held_out_deg: e.as_ref().filter(|v| !v.is_empty()).map(|v| rms(v)),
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
        // No shape fits every part: the whole session's fit says why.
        return fit(samples, windows, settings);
    };
    let check = HeadingCheck {
        moves: raw.len(),
        raw_deg: rms(&raw),
        held_out_deg: kept.held_out_deg.unwrap_or(f64::NAN),
        shape: kept.shape,
        scores: scores.clone(),
    };
    if check.held_out_deg.partial_cmp(&check.raw_deg) != Some(std::cmp::Ordering::Less) {
        return Err(MagError::WorseThanRaw {
            held_out_deg: check.held_out_deg,
            raw_deg: check.raw_deg,
            moves: check.moves,
            shape: kept.shape.name(),
        });
    }
    let mut f = fit_shape(samples, windows, settings, kept.shape)?;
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
