//! Which segment belongs to which chamber plateau, and the still windows on the ramps between.

use crate::calib::core::axis::SignedAxis;
use crate::calib::core::samples::{Sample, Samples};
use crate::calib::plan::segments::{Segment, SegmentKind};
use crate::calib::plan::thermal::*;
use crate::calib::plan::Plan;
use nalgebra::Vector3;

/// The segments of one plateau.
#[derive(Clone, Debug, PartialEq)]
pub struct PlateauSet {
    /// The planned temperature.
    pub planned_c: f64,
    /// Indices into the fit's segment list, with the segments.
    pub segments: Vec<(usize, Segment)>,
    /// Mean temperature over its segments' samples.
    pub measured_c: Option<f64>,
}

/// The segments sorted by plateau, and the still windows off the plateaus.
#[derive(Clone, Debug, PartialEq)]
pub struct Assignment {
    /// One set per planned plateau, in the plan's order (a plateau may have no segment).
    pub plateaus: Vec<PlateauSet>,
    /// Still windows (pose kind) on the ramps and between the holds.
    pub ramp: Vec<Segment>,
    /// Rate steps on no plateau (not used): segment index, kind, mean temperature.
    pub off_plateau: Vec<(usize, SegmentKind, f64)>,
    /// Poses that began (or ended) on a ramp, their plateau part kept: segment index, kind,
    /// samples left to the ramp.
    pub trimmed: Vec<(usize, SegmentKind, usize)>,
}

/// The parts of a pose on plateaus (plateau index, part), and the rest.
pub(super) type PlateauParts = (Vec<(usize, Segment)>, Vec<Segment>);

/// The part of a pose on a plateau when the rest of it lies on a ramp (a unit already lying in
/// the pose while the chamber settles, or left lying as the next ramp starts): the longest head
/// or tail, at least a window long, within [`PLATEAU_SPREAD_C`] and the tolerance of one
/// plateau; with that plateau's index and the rest.
pub(super) fn plateau_part(
    samples: &Samples,
    seg: &Segment,
    tp: &ThermalPlan,
    window: usize,
) -> Option<PlateauParts> {
    samples.get(seg.start..seg.end)?;
    let temps: Vec<f64> = samples.temps(seg.start..seg.end).map(f64::from).collect();
    let n = temps.len();
    // The longest run from one end within the spread (one pass: the spread only grows), and
    // the plateau its mean lies on.
    let longest = |order: &mut dyn Iterator<Item = usize>| {
        let (mut lo, mut hi, mut sum, mut count) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0);
        for k in order {
            let t = temps[k];
            if t.is_finite() {
                let (l, h) = (lo.min(t), hi.max(t));
                if h - l > PLATEAU_SPREAD_C {
                    break;
                }
                (lo, hi, sum) = (l, h, sum + t);
            }
            count += 1;
        }
        let mean = sum / count.max(1) as f64;
        tp.nearest(mean)
            .filter(|(_, d)| count >= window && *d <= tp.tolerance_c)
            .map(|(p, _)| (count, p))
    };
    let tail = longest(&mut (0..n).rev()).map(|(c, p)| (n - c, p));
    let head = longest(&mut (0..n));
    let cut = |a: usize, b: usize| Segment {
        kind: seg.kind,
        start: seg.start + a,
        end: seg.start + b,
    };
    // Both ends on plateaus (a hold that went on through a whole ramp): each end to its own.
    match (head, tail) {
        (Some((j, ph)), Some((k, pt))) if j <= k && ph != pt => {
            Some((vec![(ph, cut(0, j)), (pt, cut(k, n))], vec![cut(j, k)]))
        }
        (Some((j, p)), Some((k, _))) if j > n - k => Some((vec![(p, cut(0, j))], vec![cut(j, n)])),
        (_, Some((k, p))) => Some((vec![(p, cut(k, n))], vec![cut(0, k)])),
        (Some((j, p)), None) => Some((vec![(p, cut(0, j))], vec![cut(j, n)])),
        (None, None) => None,
    }
}

/// Mean, minimum and maximum of the finite temperatures `temps`, °C.
pub(super) fn temperature_span(temps: impl Iterator<Item = f32>) -> Option<(f64, f64, f64)> {
    let (sum, n, lo, hi) = temps.map(f64::from).filter(|t| t.is_finite()).fold(
        (0.0, 0usize, f64::INFINITY, f64::NEG_INFINITY),
        |(s, n, lo, hi), t| (s + t, n + 1, lo.min(t), hi.max(t)),
    );
    (n > 0).then(|| (sum / n as f64, lo, hi))
}

/// Sort `segments` by the plateau nearest their mean `temp_c`. A pose whose temperature spans
/// more than [`PLATEAU_SPREAD_C`] or lies on no plateau is cut into ramp windows.
pub fn assign(
    samples: &Samples,
    segments: &[Segment],
    tp: &ThermalPlan,
    rate_hz: f64,
) -> Result<Assignment, ThermalError> {
    let mut out = Assignment {
        plateaus: tp
            .temperatures_c
            .iter()
            .map(|&planned_c| PlateauSet {
                planned_c,
                segments: Vec::new(),
                measured_c: None,
            })
            .collect(),
        ramp: Vec::new(),
        off_plateau: Vec::new(),
        trimmed: Vec::new(),
    };
    let window = window_len(rate_hz);
    for (k, seg) in segments.iter().enumerate() {
        let Some((mean, lo, hi)) = samples
            .get(seg.start..seg.end)
            .and_then(|_| temperature_span(samples.temps(seg.start..seg.end)))
        else {
            return Err(ThermalError::NoTemperature {
                segment: k,
                kind: seg.kind,
            });
        };
        let on = tp
            .nearest(mean)
            .filter(|(_, d)| *d <= tp.tolerance_c && hi - lo <= PLATEAU_SPREAD_C);
        let part = match (on, seg.kind) {
            (None, SegmentKind::Pose { .. }) => plateau_part(samples, seg, tp, window),
            _ => None,
        };
        match (on, seg.kind, part) {
            (Some((p, _)), _, _) => out.plateaus[p].segments.push((k, *seg)),
            (None, SegmentKind::Pose { .. }, Some((held, rest))) => {
                for (p, part) in &held {
                    out.plateaus[*p].segments.push((k, *part));
                }
                out.ramp.extend(rest.iter().flat_map(|r| split(r, window)));
                out.trimmed
                    .push((k, seg.kind, rest.iter().map(|r| r.len()).sum()));
            }
            (None, SegmentKind::Pose { .. }, None) => out.ramp.extend(split(seg, window)),
            (None, kind, _) => out.off_plateau.push((k, kind, mean)),
        }
    }
    for p in &mut out.plateaus {
        let spans = p
            .segments
            .iter()
            .flat_map(|(_, s)| samples.temps(s.start..s.end));
        p.measured_c = temperature_span(spans).map(|t| t.0);
    }
    Ok(out)
}

pub(super) fn window_len(rate_hz: f64) -> usize {
    ((RAMP_WINDOW_S * rate_hz).round() as usize).max(8)
}

/// A segment cut into windows of `len` samples (the remainder dropped).
pub(super) fn split(seg: &Segment, len: usize) -> Vec<Segment> {
    (0..seg.len() / len)
        .map(|w| Segment {
            kind: seg.kind,
            start: seg.start + w * len,
            end: seg.start + (w + 1) * len,
        })
        .collect()
}

/// Per-window mean and variance (summed over the axes) of both triads.
pub(super) struct Window {
    start: usize,
    accel: Vector3<f64>,
    gyro: Vector3<f64>,
    var_a: f64,
    var_g: f64,
}

pub(super) fn window_of(samples: &[Sample], start: usize) -> Window {
    let n = samples.len().max(1) as f64;
    let (sa, sg) = samples
        .iter()
        .fold((Vector3::zeros(), Vector3::zeros()), |(a, g), s| {
            (a + s.accel, g + s.gyro)
        });
    let (accel, gyro) = (sa / n, sg / n);
    let (var_a, var_g) = samples.iter().fold((0.0, 0.0), |(a, g), s| {
        (
            a + (s.accel - accel).norm_squared(),
            g + (s.gyro - gyro).norm_squared(),
        )
    });
    Window {
        start,
        accel,
        gyro,
        var_a: var_a / n,
        var_g: var_g / n,
    }
}

pub(super) fn quantile(mut v: Vec<f64>, q: f64) -> f64 {
    v.retain(|x| x.is_finite());
    v.sort_by(f64::total_cmp);
    v.get(((v.len().max(1) - 1) as f64 * q).round() as usize)
        .copied()
        .unwrap_or(0.0)
}

/// Still windows outside every segment, in a pose: the unit resting while the chamber ramps
/// (or between holds). A window is used when it and both neighbours are as quiet as the
/// detector's steady limit (its noise factor over the recording's own floor), it points within
/// the pose tolerance of an axis at about 1 g, and it does not turn.
pub fn still_windows(
    samples: &[Sample],
    rate_hz: f64,
    segments: &[Segment],
    plan: &Plan,
) -> Vec<Segment> {
    let len = window_len(rate_hz);
    let windows: Vec<Window> = samples
        .chunks_exact(len)
        .enumerate()
        .map(|(k, c)| window_of(c, k * len))
        .collect();
    let factor = plan.detection.noise_factor;
    let thr_a = factor * quantile(windows.iter().map(|w| w.var_a).collect(), 0.1) + 1e-12;
    let thr_g = factor * quantile(windows.iter().map(|w| w.var_g).collect(), 0.1) + 1e-14;
    let slowest = plan
        .gyroscope
        .as_ref()
        .and_then(|g| g.rates_dps.iter().map(|r| r.abs()).reduce(f64::min))
        .unwrap_or(25.0);
    let g = plan.gravity();
    let still = |w: &Window| {
        let pose = SignedAxis::nearest(&w.accel)
            .filter(|(_, a)| a.to_degrees() <= plan.detection.pose_tolerance_deg);
        w.var_a <= thr_a
            && w.var_g <= thr_g
            && pose.is_some()
            && (w.accel.norm() / g - 1.0).abs() < 0.2
            && w.gyro.norm().to_degrees() < 0.4 * slowest
    };
    let flags: Vec<bool> = windows.iter().map(still).collect();
    let overlaps = |s: usize| segments.iter().any(|x| x.start < s + len && s < x.end);
    (1..windows.len().saturating_sub(1))
        .filter(|&k| flags[k - 1] && flags[k] && flags[k + 1] && !overlaps(windows[k].start))
        .filter_map(|k| {
            let w = &windows[k];
            let (pose, _) = SignedAxis::nearest(&w.accel)?;
            Some(Segment {
                kind: SegmentKind::Pose { pose },
                start: w.start,
                end: w.start + len,
            })
        })
        .collect()
}
