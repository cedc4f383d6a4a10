//! Each rate-table mounting's axis, read from the accelerometer.
//!
//! A mounting is placed as the poses are, and tilts as they do: by a few hundredths of a degree
//! on a good fixture. The gyroscope cannot see it (one mounting per axis: the tilt goes whole
//! into that axis's misalignments), but the accelerometer can. On a table whose axis is
//! vertical, gravity lies along the spin axis in the unit's frame whatever the table's angle,
//! so the corrected accelerometer mean over a mounting's steps, extrapolated to rest (a lever
//! arm's centripetal term grows as `ω²`), is the axis the table turned about, in the accelerometer's frame. The gyroscope's references then use that axis,
//! and its misalignments are relative to the accelerometer's frame (which is what a user of both
//! needs); their 1σ carry the accelerometer's own (see [`shared_errors`]).

use crate::calib::core::axis::SignedAxis;
use crate::calib::core::model::{offset_index, param_index, Triad};
use crate::calib::core::samples::Sample;
use crate::calib::estimate::ls::{Estimate, Observation, SharedErrors};
use crate::calib::plan::segments::{Segment, SegmentKind, SegmentStats};
use nalgebra::Vector3;

/// Farther than this from the nominal axis, the reading is not a tilt but a wrong mounting or
/// a table that is not level: the nominal axis is kept and a warning says why.
const MAX_OFF_DEG: f64 = 2.0;

/// The corrected magnitude must be gravity's within this fraction: a smaller one means the table's
/// axis is not vertical (gravity turns in the unit's frame), a larger one a lever arm's
/// centripetal term.
const MAGNITUDE_TOLERANCE: f64 = 0.02;

/// One mounting's axis as the accelerometer read it.
#[derive(Clone, Debug, PartialEq)]
pub struct MountingAxis {
    /// The mounting (the axis the plan puts up).
    pub mounting: SignedAxis,
    /// The up direction in the accelerometer's corrected frame (unit vector).
    pub axis: Vector3<f64>,
    /// The slowest step.
    pub segment: Segment,
    /// The steps read and the weight of each one's mean in the axis (they sum to 1; one step
    /// of weight 1 when the mounting turned at one speed).
    pub weights: Vec<(Segment, f64)>,
    /// Each step's share of the axis's white noise, in units of its mean's variance: the
    /// weight squared for a plain mean; `n Σ h²` over its samples' weights `h` where gravity's
    /// turn about a leaning table's axis is fitted (see [`TableLean`]).
    pub white: Vec<f64>,
    /// How the table's axis leans from the vertical, where the accelerometer shows it.
    pub lean: Option<TableLean>,
    /// Variance of the corrected mean's error on each axis beside the calibration's (m/s²)²:
    /// its noise, and how far a drifting bias moved between the poses and this step. Zero until
    /// the fit sets it (`calib::estimate::fit`, from the accelerometer's noise model).
    pub mean_var: Vector3<f64>,
    /// Angle from the nominal axis, degrees.
    pub off_deg: f64,
}

/// A table whose axis leans from the vertical: gravity lies off the spin axis in the unit's
/// frame and turns about it as the table turns, so a step's mean is not the axis unless it
/// spans whole turns. Each step's samples are fitted as the axis's reading plus a vector turning
/// at the step's rate (`α cos ωt + β sin ωt` on each component, two terms per step and
/// component, beside the lever arm's `ω²` term), and the axis is the part that does not turn.
/// Kept only when the turning part is well beyond the noise (F over [`LEAN_F`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableLean {
    /// The turning part's size against gravity, degrees (the lean of the table's axis).
    pub lean_deg: f64,
    /// The F statistic of the turning terms.
    pub f_stat: f64,
}

/// The F statistic the turning terms must exceed (far beyond the 99.9th percentile of
/// F(2K·3, ν) for any K ≥ 1 and large ν, which is under 7).
pub const LEAN_F: f64 = 12.0;

/// The mountings whose axes were read, and why others were not.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mountings {
    /// The axes read.
    pub axes: Vec<MountingAxis>,
    /// One line per mounting whose nominal axis was kept, saying why.
    pub warnings: Vec<String>,
}

impl Mountings {
    /// The axis read for `mounting`, if any.
    pub fn axis(&self, mounting: SignedAxis) -> Option<&MountingAxis> {
        self.axes.iter().find(|a| a.mounting == mounting)
    }

    /// The largest angle between a read axis and its nominal one, degrees.
    pub fn worst_off_deg(&self) -> f64 {
        self.axes.iter().map(|a| a.off_deg).fold(0.0, f64::max)
    }
}

/// Read each mounting's axis from the accelerometer means of its rate steps, corrected by
/// `accel` (`corrected = T raw + c`), against `gravity` (m/s²). A unit off the table's axis reads
/// the centripetal `ω² r` on top of gravity, the same in its frame at `+ω` and `−ω`: where the
/// steps turn at two or more speeds, each axis component is fitted as `g u + ω² v` over them
/// (weighted by their samples) and the axis is the fit at `ω = 0`; with one speed, the slowest
/// step's mean is taken as it is.
pub fn read(
    samples: &[Sample],
    segments: &[Segment],
    accel: &crate::calib::core::model::TriadCalibration,
    gravity: f64,
) -> Mountings {
    let mut out = Mountings::default();
    let mut mountings: Vec<SignedAxis> = Vec::new();
    for s in segments {
        if let SegmentKind::Rate { mounting, .. } = s.kind {
            if !mountings.contains(&mounting) {
                mountings.push(mounting);
            }
        }
    }
    for mounting in mountings {
        let steps: Vec<Segment> = segments
            .iter()
            .filter(|s| matches!(s.kind, SegmentKind::Rate { mounting: m, .. } if m == mounting))
            .filter(|s| !s.is_empty() && s.end <= samples.len())
            .copied()
            .collect();
        let Some(slowest) = steps
            .iter()
            .min_by(|a, b| rate_of(a).abs().total_cmp(&rate_of(b).abs()))
            .copied()
        else {
            continue;
        };
        let plain = at_rest_weights(&steps);
        let two_speeds = plain.is_some();
        let weights = plain.unwrap_or_else(|| vec![(slowest, 1.0)]);
        let mut white: Vec<f64> = weights.iter().map(|(_, c)| c * c).collect();
        let mut raw: Vector3<f64> = weights
            .iter()
            .map(|(s, c)| {
                SegmentStats::of(&samples[s.start..s.end], Triad::Accelerometer).mean * *c
            })
            .sum();
        let mut weights = weights;
        let mut lean = None;
        if let Some(t) = turning_fit(samples, &steps, two_speeds, accel, gravity) {
            raw = t.raw;
            weights = t.weights;
            white = t.white;
            lean = Some(t.lean);
        }
        let corrected = accel.corrected_from_raw * raw + accel.offset;
        let norm = corrected.norm();
        let at = if weights.len() > 1 {
            "at rest (extrapolated from its steps)".to_string()
        } else {
            format!("at {} °/s", rate_of(&slowest))
        };
        if !norm.is_finite() || (norm / gravity - 1.0).abs() > MAGNITUDE_TOLERANCE {
            out.warnings.push(format!(
                "gyroscope: mounting {mounting}: the accelerometer reads {norm:.3} m/s² {at}, \
                 not gravity's {gravity:.3}: the table's axis is taken as nominal (is it \
                 vertical?)"
            ));
            continue;
        }
        let axis = corrected / norm;
        let off_deg = axis
            .dot(&mounting.unit())
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees();
        if off_deg > MAX_OFF_DEG {
            out.warnings.push(format!(
                "gyroscope: mounting {mounting}: the accelerometer puts the table's axis \
                 {off_deg:.2}° from {mounting}: the nominal axis is kept (is the unit mounted \
                 as the plan says?)"
            ));
            continue;
        }
        out.axes.push(MountingAxis {
            mounting,
            axis,
            segment: slowest,
            weights,
            white,
            lean,
            mean_var: Vector3::zeros(),
            off_deg,
        });
    }
    out
}

/// The axis read with gravity's turn about a leaning table's axis fitted ([`TableLean`]): the
/// raw reading at rest, each step's weight (the sum of its samples' weights) and white-noise
/// share.
struct Turning {
    raw: Vector3<f64>,
    weights: Vec<(Segment, f64)>,
    white: Vec<f64>,
    lean: TableLean,
}

/// Fit each step's samples as `a + ω² v + α_k cos ω_k t + β_k sin ω_k t` (per component, one
/// design for all three), `a` the reading at rest; `None` when the turning terms are not
/// beyond [`LEAN_F`], a step is too short, or the design is singular.
fn turning_fit(
    samples: &[Sample],
    steps: &[Segment],
    two_speeds: bool,
    accel: &crate::calib::core::model::TriadCalibration,
    gravity: f64,
) -> Option<Turning> {
    use nalgebra::DMatrix;
    let base = if two_speeds { 2 } else { 1 };
    let p = base + 2 * steps.len();
    // A sample's row of the design has at most four entries that are not zero (the reading at
    // rest, the lever arm's ω², the step's own cos and sin): kept as (column, value) pairs, so
    // each pass over a long session costs a few multiplications a sample, not a p × p product.
    let row = |k: usize, s: &Segment, i: usize| -> SparseRow {
        let w = rate_of(s).to_radians();
        let (sin, cos) = (w * (samples[i].t_s - samples[s.start].t_s)).sin_cos();
        let lever = if two_speeds { (1, w * w) } else { (0, 0.0) };
        [
            (0, 1.0),
            lever,
            (base + 2 * k, cos),
            (base + 2 * k + 1, sin),
        ]
    };
    let mut xtx = DMatrix::<f64>::zeros(p, p);
    let mut xty = DMatrix::<f64>::zeros(p, 3);
    let mut n = 0usize;
    for (k, s) in steps.iter().enumerate() {
        if s.end - s.start < 8 {
            return None;
        }
        for i in s.start..s.end {
            let r = row(k, s, i);
            let y = samples[i].accel;
            for &(a, va) in &r {
                for &(b, vb) in &r {
                    xtx[(a, b)] += va * vb;
                }
                for j in 0..3 {
                    xty[(a, j)] += va * y[j];
                }
            }
            n += 1;
        }
    }
    let inv = xtx.clone().try_inverse()?;
    let coef = &inv * &xty;
    // Residual sums with and without the turning terms (the plain fit: `a` and `v` only).
    let plain = xtx.view((0, 0), (base, base)).into_owned().try_inverse()?;
    let plain_coef = &plain * xty.rows(0, base);
    let (mut rss, mut rss0) = (0.0, 0.0);
    for (k, s) in steps.iter().enumerate() {
        for i in s.start..s.end {
            let r = row(k, s, i);
            let y = samples[i].accel;
            for j in 0..3 {
                let fit: f64 = r.iter().map(|&(a, v)| coef[(a, j)] * v).sum();
                // The first two entries are the plain fit's columns (with one speed the
                // second is column 0 times zero).
                let fit0: f64 = r[..2].iter().map(|&(a, v)| plain_coef[(a, j)] * v).sum();
                rss += (y[j] - fit).powi(2);
                rss0 += (y[j] - fit0).powi(2);
            }
        }
    }
    let dof = (3 * n).checked_sub(3 * p)?.max(1) as f64;
    let extra = (3 * 2 * steps.len()) as f64;
    let f_stat = ((rss0 - rss) / extra) / (rss / dof);
    if !f_stat.is_finite() || f_stat <= LEAN_F {
        return None;
    }
    let (weights, white) = rest_weights(steps, &row, &inv);
    let raw = Vector3::new(coef[(0, 0)], coef[(0, 1)], coef[(0, 2)]);
    // The turning part's size (a vector of size A turning in a plane gives α and β of size A
    // each), through the calibration's matrix, against gravity.
    let amplitude = (0..steps.len())
        .map(|k| {
            let pick = |m: usize| Vector3::from_fn(|j, _| coef[(base + 2 * k + m, j)]);
            let (a, b) = (pick(0), pick(1));
            let t = &accel.corrected_from_raw;
            ((t * a).norm_squared() + (t * b).norm_squared()).sqrt() / std::f64::consts::SQRT_2
        })
        .sum::<f64>()
        / steps.len() as f64;
    Some(Turning {
        raw,
        weights,
        white,
        lean: TableLean {
            lean_deg: (amplitude / gravity).min(1.0).asin().to_degrees(),
            f_stat,
        },
    })
}

/// A row of the turning fit's design: its entries that are not zero, as (column, value).
type SparseRow = [(usize, f64); 4];

/// Each step's weight in the reading at rest `a` (the sum of its samples' weights, the first row
/// of (XᵀX)⁻¹ Xᵀ) and its white-noise share (`n Σ h²`), from the design's sparse rows.
fn rest_weights(
    steps: &[Segment],
    row: &dyn Fn(usize, &Segment, usize) -> SparseRow,
    inv: &nalgebra::DMatrix<f64>,
) -> (Vec<(Segment, f64)>, Vec<f64>) {
    let (mut weights, mut white) = (Vec::new(), Vec::new());
    for (k, s) in steps.iter().enumerate() {
        let (mut c, mut c2) = (0.0, 0.0);
        for i in s.start..s.end {
            let h: f64 = row(k, s, i).iter().map(|&(a, v)| inv[(0, a)] * v).sum();
            c += h;
            c2 += h * h;
        }
        weights.push((*s, c));
        white.push((s.end - s.start) as f64 * c2);
    }
    (weights, white)
}

/// The coefficients `c_k` (summing to 1, `Σ c_k ω_k² = 0`) that make `Σ c_k mean_k` the
/// sample-weighted straight-line fit of the steps' means against `ω²`, read at `ω = 0`; `None`
/// unless the steps turn at two speeds or more.
fn at_rest_weights(steps: &[Segment]) -> Option<Vec<(Segment, f64)>> {
    let x = |s: &Segment| rate_of(s).to_radians().powi(2);
    let w = |s: &Segment| (s.end - s.start) as f64;
    let (sw, sx, sxx) = steps.iter().fold((0.0, 0.0, 0.0), |(a, b, c), s| {
        (a + w(s), b + w(s) * x(s), c + w(s) * x(s) * x(s))
    });
    let det = sw * sxx - sx * sx;
    // Two speeds at least, apart by more than rounding (the relative spread of ω²).
    if det.is_nan() || det <= 1e-9 * sw * sxx {
        return None;
    }
    Some(
        steps
            .iter()
            .map(|s| (*s, w(s) * (sxx - x(s) * sx) / det))
            .collect(),
    )
}

fn rate_of(s: &Segment) -> f64 {
    match s.kind {
        SegmentKind::Rate { rate_dps, .. } => rate_dps,
        SegmentKind::Pose { .. } => 0.0,
    }
}

/// The gyroscope's reference for a segment: the plan's, with a rate step's axis replaced by
/// its mounting's axis where it was read.
pub fn reference(
    segment: &Segment,
    nominal: Vector3<f64>,
    mountings: Option<&Mountings>,
) -> Vector3<f64> {
    match (segment.kind, mountings) {
        (SegmentKind::Rate { mounting, .. }, Some(m)) => match m.axis(mounting) {
            Some(a) => a.axis * nominal.dot(&mounting.unit()),
            None => nominal,
        },
        _ => nominal,
    }
}

/// The errors the read axes carry into the gyroscope's references, one source per cause: for
/// axis `a` and each cross component `j`, the accelerometer's misalignment `T_ja` (shared by the
/// `+a` and `−a` mountings, which it tilts the same way about the fixed frame), and per mounting
/// its offset `c_j` and the noise of the mean, over gravity (which tilt the two mountings
/// opposite ways). `kinds[k]` is observation `k`'s segment kind.
pub fn shared_errors(
    kinds: &[SegmentKind],
    obs: &[Observation],
    mountings: &Mountings,
    accel: &Estimate,
    gravity: f64,
) -> SharedErrors {
    let mut sources = Vec::new();
    let mounting_of = |k: usize| match kinds.get(k) {
        Some(SegmentKind::Rate { mounting, .. }) => mountings.axis(*mounting),
        _ => None,
    };
    for a in 0..3 {
        for j in (0..3).filter(|&j| j != a) {
            let sd = accel.std[param_index(j, a)];
            let source: Vec<Vector3<f64>> = (0..obs.len())
                .map(|k| match mounting_of(k) {
                    Some(m) if m.mounting.index == a => {
                        Vector3::ith(j, 1.0) * obs[k].reference[a] * sd
                    }
                    _ => Vector3::zeros(),
                })
                .collect();
            sources.push(source);
        }
    }
    for m in &mountings.axes {
        let a = m.mounting.index;
        for j in (0..3).filter(|&j| j != a) {
            let var = accel.std[offset_index(j)].powi(2) + m.mean_var[j];
            let sd = var.sqrt() / gravity;
            let source: Vec<Vector3<f64>> = (0..obs.len())
                .map(|k| match mounting_of(k) {
                    Some(x) if x.mounting == m.mounting => {
                        Vector3::ith(j, 1.0) * obs[k].reference.dot(&m.axis) * sd
                    }
                    _ => Vector3::zeros(),
                })
                .collect();
            sources.push(source);
        }
    }
    SharedErrors { sources }
}
