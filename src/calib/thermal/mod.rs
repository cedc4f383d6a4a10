//! Thermal calibration (method.md §6 "Temperature", issue 13): the plan repeated at chamber
//! plateaus, and one least-squares solve over every plateau's segment means for a correction
//! that follows the temperature,
//!
//! ```text
//! r = T(ΔT) u + c(ΔT),   ΔT = T − T_ref,
//! T(ΔT) = T₀ + T₁ ΔT     (T₁: the scales' slopes, and the misalignments' where determined)
//! c(ΔT) = c₀ + c₁ ΔT + c₂ ΔT² + c₃ ΔT³
//! ```
//!
//! Linear in its coefficients, so each corrected axis is one linear regression of the reference
//! on the segment means of `[u, u ΔT, 1, ΔT, ΔT², ΔT³]` (means of the products, so a segment
//! whose temperature moves a little is still exact). The still stretches off the plateaus — the
//! unit lying in one pose while the chamber ramps — are cut into short windows and enter the
//! same solve: the gyroscope's reading there and the accelerometer's along gravity change only
//! by the drift, so they pin the offset curves between the plateaus.

pub mod noise;
pub mod verify;

use crate::calib::core::axis::{SignedAxis, AXIS_NAMES};
use crate::calib::core::correction::Correction;
use crate::calib::core::model::{Triad, TriadCalibration, PARAM_NAMES};
use crate::calib::core::samples::Sample;
use crate::calib::estimate::fit::{self, FitError, FitReport, FitSettings};
use crate::calib::estimate::uncertainty::DriftModel;
use crate::calib::plan::coverage::{self, Coverage, Gap};
use crate::calib::plan::segments::{Segment, SegmentKind};
use crate::calib::plan::{Plan, PlanError};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use noise::RowErrors;
use serde::{Deserialize, Serialize};

/// The most plateaus a plan may list.
pub const MAX_PLATEAUS: usize = 20;
/// The highest order of an offset polynomial.
pub const MAX_OFFSET_ORDER: usize = 3;
/// The highest order of a scale or misalignment polynomial.
pub const MAX_SLOPE_ORDER: usize = 1;
/// A segment within this of a plateau belongs to it, °C (the default of `tolerance_c`).
pub const DEFAULT_TOLERANCE_C: f64 = 3.0;
/// A segment whose temperature spans more than this lies on a ramp, °C.
pub const PLATEAU_SPREAD_C: f64 = 1.0;
/// Length of one still window on a ramp, seconds.
pub const RAMP_WINDOW_S: f64 = 2.0;
/// How far past the calibrated range a temperature is still corrected as it is, °C; beyond,
/// the nearest temperature within it is used (and warned about).
pub const EXTRAPOLATION_C: f64 = 5.0;
/// The temperatures a plan may name, °C.
const PLAN_RANGE_C: (f64, f64) = (-80.0, 200.0);

/// The `[thermal]` section of a plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ThermalPlan {
    /// The chamber plateaus, °C: the plan's poses and rate steps are held at each.
    pub temperatures_c: Vec<f64>,
    /// `T_ref` of the model, °C; default: the plateau nearest 25 °C.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_c: Option<f64>,
    /// A segment whose mean temperature is within this of a plateau belongs to it, °C.
    #[serde(default = "default_tolerance")]
    pub tolerance_c: f64,
    /// Order of the offset polynomials (≤ 3); default: what the plateaus determine.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset_order: Option<usize>,
    /// Order of the scale factors (≤ 1); default: what the plateaus determine.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale_order: Option<usize>,
    /// Order of the misalignments (≤ 1); default: what the plateaus determine.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub misalignment_order: Option<usize>,
}

fn default_tolerance() -> f64 {
    DEFAULT_TOLERANCE_C
}

impl ThermalPlan {
    /// A section with these plateaus and every other setting at its default.
    pub fn new(temperatures_c: Vec<f64>) -> ThermalPlan {
        ThermalPlan {
            temperatures_c,
            reference_c: None,
            tolerance_c: DEFAULT_TOLERANCE_C,
            offset_order: None,
            scale_order: None,
            misalignment_order: None,
        }
    }

    /// The plateaus finite, in range, apart by more than twice the tolerance; orders in range.
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |key, value: String, why| Err(PlanError::Invalid { key, value, why });
        let t = &self.temperatures_c;
        if t.is_empty() || t.len() > MAX_PLATEAUS {
            return bad(
                "thermal.temperatures_c",
                format!("{} plateaus", t.len()),
                "from 1 to 20 plateaus",
            );
        }
        let in_range = |v: f64| v.is_finite() && (PLAN_RANGE_C.0..=PLAN_RANGE_C.1).contains(&v);
        if let Some(v) = t.iter().find(|v| !in_range(**v)) {
            return bad(
                "thermal.temperatures_c",
                v.to_string(),
                "a plateau lies in −80 … 200 °C",
            );
        }
        let tol = self.tolerance_c;
        if !(tol.is_finite() && tol > 0.0 && tol <= 20.0) {
            return bad(
                "thermal.tolerance_c",
                tol.to_string(),
                "must lie in (0, 20] °C",
            );
        }
        for (i, a) in t.iter().enumerate() {
            if let Some(b) = t[..i].iter().find(|b| (*b - a).abs() <= 2.0 * tol) {
                return bad(
                    "thermal.temperatures_c",
                    format!("{b} and {a}"),
                    "two plateaus closer than twice tolerance_c cannot be told apart",
                );
            }
        }
        if let Some(r) = self.reference_c.filter(|r| !in_range(*r)) {
            return bad(
                "thermal.reference_c",
                r.to_string(),
                "must lie in −80 … 200 °C",
            );
        }
        let orders = [
            (
                "thermal.offset_order",
                self.offset_order,
                MAX_OFFSET_ORDER,
                "at most 3",
            ),
            (
                "thermal.scale_order",
                self.scale_order,
                MAX_SLOPE_ORDER,
                "at most 1",
            ),
            (
                "thermal.misalignment_order",
                self.misalignment_order,
                MAX_SLOPE_ORDER,
                "at most 1",
            ),
        ];
        for (key, asked, max, why) in orders {
            if let Some(o) = asked.filter(|o| *o > max) {
                return bad(key, o.to_string(), why);
            }
        }
        Ok(())
    }

    /// `T_ref`: the one given, else the plateau nearest 25 °C.
    pub fn reference(&self) -> f64 {
        self.reference_c.unwrap_or_else(|| {
            self.temperatures_c
                .iter()
                .copied()
                .min_by(|a, b| (a - 25.0).abs().total_cmp(&(b - 25.0).abs()))
                .unwrap_or(25.0)
        })
    }

    /// The index of the plateau nearest `temp_c`, and how far it is.
    pub fn nearest(&self, temp_c: f64) -> Option<(usize, f64)> {
        self.temperatures_c
            .iter()
            .enumerate()
            .map(|(k, t)| (k, (t - temp_c).abs()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }
}

/// Polynomial orders of one triad's model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Orders {
    /// Of each offset `c_i(ΔT)`.
    pub offset: usize,
    /// Of each scale factor `k_i(ΔT)`.
    pub scale: usize,
    /// Of each misalignment `m_ij(ΔT)`.
    pub misalignment: usize,
}

impl Orders {
    /// What `plateaus` distinct temperatures determine: an offset polynomial through them
    /// (order plateaus − 1, at most 3), a scale slope from two, a misalignment slope from
    /// three (a slope of a 0.01 quantity rests on the plateaus' pose errors; the third plateau
    /// gives it a residual).
    pub fn determined(plateaus: usize) -> Orders {
        Orders {
            offset: plateaus.saturating_sub(1).min(MAX_OFFSET_ORDER),
            scale: plateaus.saturating_sub(1).min(MAX_SLOPE_ORDER),
            misalignment: plateaus.saturating_sub(2).min(MAX_SLOPE_ORDER),
        }
    }
}

/// Which polynomial an order refusal is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Curve {
    Offset,
    Scale,
    Misalignment,
}

impl Curve {
    fn key(self) -> &'static str {
        match self {
            Curve::Offset => "offset_order",
            Curve::Scale => "scale_order",
            Curve::Misalignment => "misalignment_order",
        }
    }
}

/// Why the plateaus cannot give a thermal model.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ThermalError {
    /// A segment has no temperature: the recording sends no `temp_c`.
    #[error("segment {} ({}) has no temperature: a thermal plan needs the temp_c column", .segment + 1, .kind.label())]
    NoTemperature { segment: usize, kind: SegmentKind },
    /// No segment lies near a planned plateau.
    #[error("plateau {plateau_c} °C: nothing captured within {tolerance_c} °C of it{}", nearest_text(*.nearest_c))]
    PlateauEmpty {
        plateau_c: f64,
        tolerance_c: f64,
        /// The mean temperature of the nearest segment, if any.
        nearest_c: Option<f64>,
    },
    /// A plateau lacks poses or rate steps.
    #[error("plateau {plateau_c} °C: {gap}")]
    Coverage { plateau_c: f64, gap: Gap },
    /// An order asked for is beyond what the captured plateaus determine.
    #[error("thermal.{} = {asked}: {} plateau(s) ({}) determine at most order {max}", .curve.key(), .plateaus_c.len(), list_c(.plateaus_c))]
    OrderTooHigh {
        curve: Curve,
        asked: usize,
        max: usize,
        plateaus_c: Vec<f64>,
    },
    /// The normal equations of one corrected axis are singular.
    #[error("{}: the thermal model of axis {} is not determined (rank {rank} of {params})", .triad.name(), AXIS_NAMES[*.axis])]
    Singular {
        triad: Triad,
        axis: usize,
        rank: usize,
        params: usize,
    },
}

fn nearest_text(t: Option<f64>) -> String {
    t.map(|t| format!(" (nearest segment at {t:.1} °C)"))
        .unwrap_or_default()
}

fn list_c(t: &[f64]) -> String {
    t.iter()
        .map(|v| format!("{v} °C"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Why a thermal calibration is refused: the thermal rules, or the fit at the reference plateau.
#[derive(Debug, thiserror::Error)]
pub enum ThermalRefusal {
    #[error("calibration refused:\n  {}", .0.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("\n  "))]
    Thermal(Vec<ThermalError>),
    #[error(transparent)]
    Fit(#[from] FitError),
}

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
type PlateauParts = (Vec<(usize, Segment)>, Vec<Segment>);

/// The part of a pose on a plateau when the rest of it lies on a ramp (a unit already lying in
/// the pose while the chamber settles, or left lying as the next ramp starts): the longest head
/// or tail, at least a window long, within [`PLATEAU_SPREAD_C`] and the tolerance of one
/// plateau; with that plateau's index and the rest.
fn plateau_part(
    samples: &[Sample],
    seg: &Segment,
    tp: &ThermalPlan,
    window: usize,
) -> Option<PlateauParts> {
    let temps: Vec<f64> = samples
        .get(seg.start..seg.end)?
        .iter()
        .map(|s| s.temp_c)
        .collect();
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

/// Mean, minimum and maximum of the finite temperatures of `samples`.
fn temperature_span(samples: &[Sample]) -> Option<(f64, f64, f64)> {
    let (sum, n, lo, hi) = samples
        .iter()
        .map(|s| s.temp_c)
        .filter(|t| t.is_finite())
        .fold(
            (0.0, 0usize, f64::INFINITY, f64::NEG_INFINITY),
            |(s, n, lo, hi), t| (s + t, n + 1, lo.min(t), hi.max(t)),
        );
    (n > 0).then(|| (sum / n as f64, lo, hi))
}

/// Sort `segments` by the plateau nearest their mean `temp_c`. A pose whose temperature spans
/// more than [`PLATEAU_SPREAD_C`] or lies on no plateau is cut into ramp windows.
pub fn assign(
    samples: &[Sample],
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
        let Some((mean, lo, hi)) = samples.get(seg.start..seg.end).and_then(temperature_span)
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
        let spans: Vec<Sample> = p
            .segments
            .iter()
            .flat_map(|(_, s)| samples[s.start..s.end].iter().copied())
            .collect();
        p.measured_c = temperature_span(&spans).map(|t| t.0);
    }
    Ok(out)
}

fn window_len(rate_hz: f64) -> usize {
    ((RAMP_WINDOW_S * rate_hz).round() as usize).max(8)
}

/// A segment cut into windows of `len` samples (the remainder dropped).
fn split(seg: &Segment, len: usize) -> Vec<Segment> {
    (0..seg.len() / len)
        .map(|w| Segment {
            kind: seg.kind,
            start: seg.start + w * len,
            end: seg.start + (w + 1) * len,
        })
        .collect()
}

/// Per-window mean and variance (summed over the axes) of both triads.
struct Window {
    start: usize,
    accel: Vector3<f64>,
    gyro: Vector3<f64>,
    var_a: f64,
    var_g: f64,
}

fn window_of(samples: &[Sample], start: usize) -> Window {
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

fn quantile(mut v: Vec<f64>, q: f64) -> f64 {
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

/// One segment's means for the thermal regression of one triad.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThermalObs {
    pub kind: SegmentKind,
    /// The plateau it belongs to; `None` for a ramp window.
    pub plateau: Option<usize>,
    pub n: usize,
    /// Mean temperature, °C.
    pub temp_c: f64,
    /// Mean reading `ū`.
    pub u: Vector3<f64>,
    /// Mean of `u ΔT`.
    pub u_dt: Vector3<f64>,
    /// Means of `ΔT^k`, k = 0 … 3.
    pub dt_pow: [f64; 4],
    /// `Σ (u − ū)(u − ū)ᵀ`.
    pub scatter: Matrix3<f64>,
    pub reference: Vector3<f64>,
    /// Start and end of its samples, s (what the drift between two means depends on).
    pub span_s: (f64, f64),
}

impl ThermalObs {
    /// The means over `samples` (every one with a finite temperature; others take `t_ref`).
    pub fn of(samples: &[Sample], triad: Triad, t_ref: f64) -> ThermalObs {
        let n = samples.len().max(1) as f64;
        let mut u = Vector3::zeros();
        let mut u_dt = Vector3::zeros();
        let mut dt_pow = [0.0; 4];
        let mut temp = 0.0;
        for s in samples {
            let t = if s.temp_c.is_finite() {
                s.temp_c
            } else {
                t_ref
            };
            let dt = t - t_ref;
            let r = s.reading(triad);
            u += r;
            u_dt += r * dt;
            temp += t;
            for (k, p) in dt_pow.iter_mut().enumerate() {
                *p += dt.powi(k as i32);
            }
        }
        let (u, u_dt) = (u / n, u_dt / n);
        let scatter = samples
            .iter()
            .map(|s| (s.reading(triad) - u) * (s.reading(triad) - u).transpose())
            .sum();
        ThermalObs {
            kind: SegmentKind::Pose {
                pose: SignedAxis::new(2, true),
            },
            plateau: None,
            n: samples.len(),
            temp_c: temp / n,
            u,
            u_dt,
            dt_pow: dt_pow.map(|p| p / n),
            scatter,
            reference: Vector3::zeros(),
            span_s: span_of(samples),
        }
    }
}

/// The time a run of samples covers, s: first sample to one period past the last.
fn span_of(samples: &[Sample]) -> (f64, f64) {
    match (samples.first(), samples.last()) {
        (Some(a), Some(b)) if samples.len() > 1 => {
            let dt = (b.t_s - a.t_s) / (samples.len() - 1) as f64;
            (a.t_s, b.t_s + dt)
        }
        (Some(a), _) => (a.t_s, a.t_s),
        _ => (0.0, 0.0),
    }
}

/// One triad's model: `T(ΔT) = t0 + t1 ΔT`, `c(ΔT) = Σ offset[k] ΔT^k`, each with its 1σ.
#[derive(Clone, Debug, PartialEq)]
pub struct ThermalTriad {
    pub orders: Orders,
    /// Whether `T` was fitted (else `T = I`: a gyroscope without rate steps).
    pub full: bool,
    pub t0: Matrix3<f64>,
    pub t1: Matrix3<f64>,
    pub offset: [Vector3<f64>; 4],
    pub std_t0: Matrix3<f64>,
    pub std_t1: Matrix3<f64>,
    pub std_offset: [Vector3<f64>; 4],
    /// Per corrected axis, χ²/dof of the segment means about the model (1σ widened by its
    /// root where significant).
    pub misfit: Vector3<f64>,
}

impl ThermalTriad {
    /// The correction at `dt` °C from the reference.
    pub fn at(&self, dt: f64) -> TriadCalibration {
        let offset = (0..4).map(|k| self.offset[k] * dt.powi(k as i32)).sum();
        TriadCalibration {
            corrected_from_raw: self.t0 + self.t1 * dt,
            offset,
        }
    }

    /// The correction of one observation, from its means (exact for the linear model).
    fn predict(&self, o: &ThermalObs) -> Vector3<f64> {
        let c: Vector3<f64> = (0..4).map(|k| self.offset[k] * o.dt_pow[k]).sum();
        self.t0 * o.u + self.t1 * o.u_dt + c
    }

    /// Polynomial coefficients (ascending powers of ΔT) of each parameter, named as
    /// [`PARAM_NAMES`], with their 1σ.
    pub fn coefficients(&self) -> Vec<(&'static str, Vec<f64>, Vec<f64>)> {
        PARAM_NAMES
            .iter()
            .enumerate()
            .map(|(p, &name)| {
                let (values, stds) = match p {
                    0..=8 => {
                        let (i, j) = param_cell(p);
                        let order = if i == j {
                            self.orders.scale
                        } else {
                            self.orders.misalignment
                        };
                        let v = [self.t0[(i, j)], self.t1[(i, j)]];
                        let s = [self.std_t0[(i, j)], self.std_t1[(i, j)]];
                        (v[..=order].to_vec(), s[..=order].to_vec())
                    }
                    _ => {
                        let i = p - 9;
                        let o = self.orders.offset;
                        let v: Vec<f64> = (0..=o).map(|k| self.offset[k][i]).collect();
                        let s: Vec<f64> = (0..=o).map(|k| self.std_offset[k][i]).collect();
                        (v, s)
                    }
                };
                (name, values, stds)
            })
            .collect()
    }
}

/// `(row, column)` of parameter `p` (< 9) of [`PARAM_NAMES`].
fn param_cell(p: usize) -> (usize, usize) {
    if p < 3 {
        (p, p)
    } else {
        crate::calib::core::model::MISALIGNMENT_CELLS[p - 3]
    }
}

/// Where a coefficient sits in one row's regression.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Term {
    /// `T₀[i][j]`, regressor `ū_j`.
    Matrix(usize),
    /// `T₁[i][j]`, regressor mean of `u_j ΔT`.
    Slope(usize),
    /// `c_k[i]`, regressor mean of `ΔT^k`.
    Offset(usize),
}

fn terms(row: usize, orders: Orders, full: bool) -> Vec<Term> {
    let mut t = Vec::new();
    if full {
        t.extend((0..3).map(Term::Matrix));
        for j in 0..3 {
            let order = if j == row {
                orders.scale
            } else {
                orders.misalignment
            };
            if order >= 1 {
                t.push(Term::Slope(j));
            }
        }
    }
    t.extend((0..=orders.offset).map(Term::Offset));
    t
}

fn regressor(o: &ThermalObs, term: Term) -> f64 {
    match term {
        Term::Matrix(j) => o.u[j],
        Term::Slope(j) => o.u_dt[j],
        Term::Offset(k) => o.dt_pow[k],
    }
}

/// Solve one row by equilibrated Cholesky: the coefficients and `G⁻¹`, or the rank.
fn solve_row(
    h: &DMatrix<f64>,
    w: &DVector<f64>,
    r: &DVector<f64>,
) -> Result<(DVector<f64>, DMatrix<f64>), usize> {
    let hw = DMatrix::from_fn(h.nrows(), h.ncols(), |a, b| h[(a, b)] * w[a]);
    let gram = hw.transpose() * h;
    let rhs = hw.transpose() * r;
    let d = DVector::from_iterator(
        gram.nrows(),
        gram.diagonal()
            .iter()
            .map(|v| if *v > 0.0 { 1.0 / v.sqrt() } else { 1.0 }),
    );
    let dm = DMatrix::from_diagonal(&d);
    let scaled = &dm * &gram * &dm;
    let rank = |m: &DMatrix<f64>| {
        m.clone()
            .svd(false, false)
            .singular_values
            .iter()
            .filter(|s| **s > 1e-12)
            .count()
    };
    let min_eig = scaled.clone().symmetric_eigenvalues().min();
    if min_eig <= 1e-12 {
        return Err(rank(&scaled));
    }
    let chol = scaled.clone().cholesky().ok_or_else(|| rank(&scaled))?;
    let inv = &dm * chol.inverse() * &dm;
    Ok((&inv * rhs, inv))
}

/// Fit one triad's thermal model to its observations, row by row.
///
/// Each segment mean is weighted by the inverse of its variance: the reading noise over its
/// samples (the within-segment scatter through the row), and for the accelerometer's cross axes
/// a reference error. A pose placed with a small tilt θ reads `g sin θ` on the axes across
/// gravity, where the reference says 0, but `g cos θ ≈ g (1 − θ²/2)` along it: a first pass
/// estimates that variance from the cross residuals, the second weighs them by it, so the
/// offsets and scales rest on the axial readings (as each axis's ± pose pair gives them) and the
/// misalignments on the cross ones. The ramp windows then join the same solve for the offset
/// curves alone (the unit does not move, so they say nothing of `T`: their `T(ΔT) ū` is taken
/// from the plateaus), the accelerometer's along gravity only; where the model's order cannot
/// follow them, a variance estimated from their residuals weighs them down.
///
/// The 1σ are those of the resulting linear estimator under the whole error model
/// ([`crate::calib::thermal::noise`]): with `drift` (the noise record's model) the bias drift between
/// the means, and for the gyroscope the tilt of each rate-table mounting.
pub fn fit_triad(
    obs: &[ThermalObs],
    triad: Triad,
    orders: Orders,
    full: bool,
    drift: Option<&DriftModel>,
) -> Result<ThermalTriad, ThermalError> {
    let mut m = ThermalTriad {
        orders,
        full,
        t0: Matrix3::identity(),
        t1: Matrix3::zeros(),
        offset: [Vector3::zeros(); 4],
        std_t0: Matrix3::zeros(),
        std_t1: Matrix3::zeros(),
        std_offset: [Vector3::zeros(); 4],
        misfit: Vector3::zeros(),
    };
    let variogram = drift.map(|d| {
        let spans: Vec<(f64, f64)> = obs.iter().map(|o| o.span_s).collect();
        noise::sparse(d).variogram(&spans)
    });
    let rows: Vec<RowFit> = (0..3)
        .map(|i| fit_row(obs, triad, orders, full, i, variogram.as_ref()))
        .collect::<Result<_, _>>()?;
    // One fixture: the mountings' tilt variance is the same on every axis.
    let parts: Vec<(f64, f64)> = rows
        .iter()
        .map(|row| {
            let r = row.errors.residual_maker();
            noise::moment(
                &row.residuals(),
                &r,
                &row.errors.sigma(0.0),
                &row.errors.tilt,
            )
        })
        .collect();
    let tilt_var = noise::pooled(&parts);
    for (i, row) in rows.iter().enumerate() {
        let cov = row.errors.covariance(tilt_var);
        let (chi2, expected) = row.errors.chi2(&row.residuals(), &row.w, tilt_var);
        let dof = row.w.len().saturating_sub(row.ts.len());
        let misfit = if expected > 0.0 { chi2 / expected } else { 0.0 };
        let widen = if dof > 0 && misfit * dof as f64 > crate::calib::estimate::ls::chi2_q99(dof) {
            misfit
        } else {
            1.0
        };
        m.misfit[i] = misfit;
        for (b, term) in row.ts.iter().enumerate() {
            let (x, s) = (row.x[b], (widen * cov[(b, b)]).max(0.0).sqrt());
            match *term {
                Term::Matrix(j) => (m.t0[(i, j)], m.std_t0[(i, j)]) = (x, s),
                Term::Slope(j) => (m.t1[(i, j)], m.std_t1[(i, j)]) = (x, s),
                Term::Offset(k) => (m.offset[k][i], m.std_offset[k][i]) = (x, s),
            }
        }
    }
    Ok(m)
}

/// One row's solution, its weights and its estimator with the errors' make-up.
struct RowFit {
    ts: Vec<Term>,
    x: DVector<f64>,
    /// The targets of the observations used (the ramp windows' before `T(ΔT) ū` is taken off).
    r: DVector<f64>,
    w: DVector<f64>,
    errors: RowErrors,
}

impl RowFit {
    fn residuals(&self) -> DVector<f64> {
        &self.r - &self.errors.h * &self.x
    }
}

/// The solution of a weighted design and its estimator `L` (`x = L r`).
fn solve_l(
    h: &DMatrix<f64>,
    w: &DVector<f64>,
    r: &DVector<f64>,
) -> Result<(DVector<f64>, DMatrix<f64>), usize> {
    let (x, inv) = solve_row(h, w, r)?;
    let htw = DMatrix::from_fn(h.ncols(), h.nrows(), |b, a| h[(a, b)] * w[a]);
    Ok((x, inv * htw))
}

/// The observations row `i` uses: the plateau segments, then the ramp windows (the
/// accelerometer's along gravity only).
fn row_observations(obs: &[ThermalObs], triad: Triad, i: usize) -> (Vec<usize>, usize) {
    let plateau = (0..obs.len()).filter(|&k| obs[k].plateau.is_some());
    let ramp = (0..obs.len()).filter(|&k| {
        obs[k].plateau.is_none() && (triad == Triad::Gyroscope || obs[k].kind.up().index == i)
    });
    let used: Vec<usize> = plateau.collect();
    let np = used.len();
    (used.into_iter().chain(ramp).collect(), np)
}

/// Per rate-table mounting at a plateau, the loading of its tilt on row `i`: each rate step
/// on a mounting across `i` reads `ω θ_i` more than its reference.
fn tilt_loading(obs: &[ThermalObs], used: &[usize], triad: Triad, i: usize) -> DMatrix<f64> {
    let mut groups: Vec<(Option<usize>, SignedAxis)> = Vec::new();
    let mut cells: Vec<(usize, usize, f64)> = Vec::new();
    for (a, &k) in used.iter().enumerate() {
        let o = &obs[k];
        let SegmentKind::Rate { mounting, rate_dps } = o.kind else {
            continue;
        };
        if triad != Triad::Gyroscope || mounting.index == i {
            continue;
        }
        let key = (o.plateau, mounting);
        let g = groups.iter().position(|x| *x == key).unwrap_or_else(|| {
            groups.push(key);
            groups.len() - 1
        });
        cells.push((a, g, rate_dps.to_radians()));
    }
    let mut z = DMatrix::zeros(used.len(), groups.len());
    for (a, g, w) in cells {
        z[(a, g)] = w;
    }
    z
}

/// The drift's variogram of row `i` over the observations used: each axis's weighted by the
/// square of the row's matrix coefficient on it.
fn row_drift(variogram: &[DMatrix<f64>; 3], used: &[usize], t_row: Vector3<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(used.len(), used.len(), |a, b| {
        (0..3)
            .map(|j| t_row[j] * t_row[j] * variogram[j][(used[a], used[b])])
            .sum()
    })
}

/// The selection columns of the observations flagged.
fn selection(flags: &[bool]) -> DMatrix<f64> {
    let picked: Vec<usize> = (0..flags.len()).filter(|&a| flags[a]).collect();
    DMatrix::from_fn(flags.len(), picked.len(), |a, c| {
        f64::from(u8::from(picked[c] == a))
    })
}

/// The variance of the flagged observations beyond the rest of the error model, by moments.
fn excess(errors: &RowErrors, e: &DVector<f64>, flags: &[bool]) -> f64 {
    let r = errors.residual_maker();
    let part = noise::moment(e, &r, &errors.sigma(0.0), &selection(flags));
    noise::pooled(&[part])
}

fn fit_row(
    obs: &[ThermalObs],
    triad: Triad,
    orders: Orders,
    full: bool,
    i: usize,
    variogram: Option<&[DMatrix<f64>; 3]>,
) -> Result<RowFit, ThermalError> {
    let ts = terms(i, orders, full);
    let singular = |rank| ThermalError::Singular {
        triad,
        axis: i,
        rank,
        params: ts.len(),
    };
    let (used, np) = row_observations(obs, triad, i);
    let n = used.len();
    // Without a fitted T the reading itself is moved to the left: r − u = c(ΔT).
    let target = |o: &ThermalObs| o.reference[i] - if full { 0.0 } else { o.u[i] };
    let h = DMatrix::from_fn(n, ts.len(), |a, b| regressor(&obs[used[a]], ts[b]));
    let r = DVector::from_iterator(n, used.iter().map(|&k| target(&obs[k])));
    let plateau: Vec<&ThermalObs> = used[..np].iter().map(|&k| &obs[k]).collect();
    let hp = h.rows(0, np).into_owned();
    let rp = r.rows(0, np).into_owned();
    let var = row_variance(&plateau, &hp, &rp, i, full, &ts).max(f64::MIN_POSITIVE);
    let base: Vec<f64> = used.iter().map(|&k| var / obs[k].n.max(1) as f64).collect();
    let total: f64 = used.iter().map(|&k| obs[k].n as f64).sum();
    let c0 = ts.iter().position(|t| *t == Term::Offset(0)).unwrap_or(0);
    let mut errors = RowErrors {
        h: hp.clone(),
        l: DMatrix::zeros(ts.len(), np),
        white: DVector::from_column_slice(&base[..np]),
        drift: None,
        tilt: DMatrix::zeros(np, 0),
        share: DVector::from_iterator(np, used[..np].iter().map(|&k| obs[k].n as f64 / total)),
        c0,
    };
    let mut extra = vec![0.0; n];
    let (mut x1, mut l1) = solve_l(&hp, &weights(&base[..np], &[]), &rp).map_err(singular)?;
    let t_row = Vector3::from_fn(|j, _| {
        ts.iter()
            .position(|t| *t == Term::Matrix(j))
            .map_or(f64::from(u8::from(j == i)), |b| x1[b])
    });
    let drift_all = variogram.map(|v| row_drift(v, &used, t_row));
    errors.drift = drift_all
        .as_ref()
        .map(|d| d.view((0, 0), (np, np)).into_owned());
    errors.l = l1.clone();
    if triad == Triad::Accelerometer {
        let is_cross: Vec<bool> = plateau.iter().map(|o| o.kind.up().index != i).collect();
        let v = excess(&errors, &(&rp - &hp * &x1), &is_cross);
        if v > 0.0 {
            for (e, c) in extra.iter_mut().zip(&is_cross) {
                *e = if *c { v } else { 0.0 };
            }
            (x1, l1) = solve_l(&hp, &weights(&base[..np], &extra[..np]), &rp).map_err(singular)?;
        }
    }
    let (x, l, w) = if n == np {
        let w = weights(&base, &extra);
        (x1, l1, w)
    } else {
        ramp_solve(
            &h,
            &r,
            &ts,
            np,
            &base,
            &mut extra,
            (&x1, &l1),
            drift_all.as_ref(),
        )
        .map_err(singular)?
    };
    errors.h = h;
    errors.l = l;
    errors.white = DVector::from_iterator(n, base.iter().zip(&extra).map(|(b, e)| b + e));
    errors.drift = drift_all;
    errors.tilt = tilt_loading(obs, &used, triad, i);
    errors.share = DVector::from_iterator(n, used.iter().map(|&k| obs[k].n as f64 / total));
    Ok(RowFit {
        ts,
        x,
        r,
        w,
        errors,
    })
}

/// A row's solution, its estimator `x = L r` and its weights.
type Solved = (DVector<f64>, DMatrix<f64>, DVector<f64>);

/// The second solve, with the ramp windows: their `T(ΔT) ū` from the plateaus' solve `x1`, the
/// offset terms free; then their excess variance, and again. Returns the solution, the whole
/// estimator `x = L r` over every observation (through `x1 = L1 r_plateau`), and the weights.
#[allow(clippy::too_many_arguments)]
fn ramp_solve(
    h: &DMatrix<f64>,
    r: &DVector<f64>,
    ts: &[Term],
    np: usize,
    base: &[f64],
    extra: &mut [f64],
    (x1, l1): (&DVector<f64>, &DMatrix<f64>),
    drift: Option<&DMatrix<f64>>,
) -> Result<Solved, usize> {
    let (n, p) = (h.nrows(), ts.len());
    // K: the ramp rows' T terms; the stacked design keeps only their offset terms.
    let k = DMatrix::from_fn(n - np, p, |a, b| match ts[b] {
        Term::Offset(_) => 0.0,
        _ => h[(np + a, b)],
    });
    let mut h2 = h.clone();
    for a in np..n {
        for (b, t) in ts.iter().enumerate() {
            if !matches!(t, Term::Offset(_)) {
                h2[(a, b)] = 0.0;
            }
        }
    }
    let mut r2 = r.clone();
    let known = &k * x1;
    for a in np..n {
        r2[a] -= known[a - np];
    }
    let whole = |l2: DMatrix<f64>| {
        let correction = l2.columns(np, n - np) * &k * l1;
        let mut l = l2;
        let mut left = l.columns_mut(0, np);
        left -= correction;
        l
    };
    let w = weights(base, extra);
    let (mut x, l2) = solve_l(&h2, &w, &r2)?;
    let mut l = whole(l2);
    let errors = RowErrors {
        h: h.clone(),
        l: l.clone(),
        white: DVector::from_iterator(n, base.iter().zip(extra.iter()).map(|(b, e)| b + e)),
        drift: drift.cloned(),
        tilt: DMatrix::zeros(n, 0),
        share: DVector::zeros(n),
        c0: 0,
    };
    let is_ramp: Vec<bool> = (0..n).map(|a| a >= np).collect();
    let v = excess(&errors, &(r - h * &x), &is_ramp);
    if v > 0.0 {
        for e in extra.iter_mut().skip(np) {
            *e = v;
        }
        let l2;
        (x, l2) = solve_l(&h2, &weights(base, extra), &r2)?;
        l = whole(l2);
    }
    Ok((x, l, weights(base, extra)))
}

/// Inverse variances: each observation's base variance plus its extra (none when shorter).
fn weights(base: &[f64], extra: &[f64]) -> DVector<f64> {
    DVector::from_iterator(
        base.len(),
        base.iter()
            .enumerate()
            .map(|(a, b)| 1.0 / (b + extra.get(a).copied().unwrap_or(0.0))),
    )
}

/// The per-sample noise variance of row `i`: the within-segment scatter mapped through the
/// row's matrix coefficients (from an unweighted first solve), per degree of freedom.
fn row_variance(
    rows: &[&ThermalObs],
    h: &DMatrix<f64>,
    r: &DVector<f64>,
    i: usize,
    full: bool,
    ts: &[Term],
) -> f64 {
    let mut xu = Vector3::zeros();
    xu[i] = 1.0;
    if full {
        let w = DVector::from_iterator(rows.len(), rows.iter().map(|o| o.n as f64));
        if let Ok((x, _)) = solve_row(h, &w, r) {
            for (b, t) in ts.iter().enumerate() {
                if let Term::Matrix(j) = t {
                    xu[*j] = x[b];
                }
            }
        }
    }
    let (within, dof) = rows.iter().fold((0.0, 0usize), |(s, d), o| {
        (
            s + (xu.transpose() * o.scatter * xu)[0],
            d + o.n.saturating_sub(1),
        )
    });
    within / dof.max(1) as f64
}

/// The residual of the model over one plateau (or over the ramp windows).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct PlateauResidual {
    /// The planned plateau, °C; `None` for the ramp windows.
    pub plateau_c: Option<f64>,
    /// Mean temperature of its segments, °C.
    pub measured_c: f64,
    /// Segments (or windows) used.
    pub segments: usize,
    /// RMS over its segments of the mean residual `r − (T(ΔT) ū + c(ΔT))`, per axis, SI.
    pub accelerometer_rms: [f64; 3],
    pub gyroscope_rms: [f64; 3],
    /// Largest segment-mean residual of any axis: m/s² and °/s.
    pub accelerometer_max: f64,
    pub gyroscope_max_dps: f64,
}

/// The fitted thermal model of a unit.
#[derive(Clone, Debug, PartialEq)]
pub struct ThermalModel {
    /// `T_ref`, °C.
    pub reference_c: f64,
    /// The plateaus' measured temperatures, lowest and highest, °C.
    pub range_c: [f64; 2],
    pub accel: ThermalTriad,
    pub gyro: ThermalTriad,
    /// Per plateau, then the ramps (when any window was used).
    pub residuals: Vec<PlateauResidual>,
}

/// What a temperature became before the model was evaluated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Clamp {
    /// Within the calibrated range (or within [`EXTRAPOLATION_C`] of it).
    Inside,
    /// No temperature: the reference was used.
    Missing,
    /// Further outside than [`EXTRAPOLATION_C`]: the nearest valid temperature was used.
    Outside,
}

impl ThermalModel {
    /// The temperature the model is evaluated at for `temp_c`, and what was done to it.
    pub fn valid_temperature(&self, temp_c: f64) -> (f64, Clamp) {
        if !temp_c.is_finite() {
            return (self.reference_c, Clamp::Missing);
        }
        let (lo, hi) = (
            self.range_c[0] - EXTRAPOLATION_C,
            self.range_c[1] + EXTRAPOLATION_C,
        );
        if (lo..=hi).contains(&temp_c) {
            (temp_c, Clamp::Inside)
        } else {
            (temp_c.clamp(lo, hi), Clamp::Outside)
        }
    }

    /// The whole unit's correction at `temp_c` (taken as [`ThermalModel::valid_temperature`]).
    pub fn correction_at(&self, temp_c: f64) -> Correction {
        let dt = self.valid_temperature(temp_c).0 - self.reference_c;
        Correction::new(self.accel.at(dt), self.gyro.at(dt))
    }

    /// One sample corrected at its own temperature (time and temperature pass through).
    pub fn apply(&self, s: &Sample) -> Sample {
        self.correction_at(s.temp_c).apply(s)
    }
}

/// A thermal calibration: the model, the ordinary fit at the reference plateau (the file's
/// top-level blocks), and how the segments fell on the plateaus.
#[derive(Clone, Debug)]
pub struct ThermalReport {
    pub model: ThermalModel,
    pub reference: FitReport,
    pub assignment: Assignment,
    pub warnings: Vec<String>,
}

/// Coverage of every plateau: each refusal names its plateau; warnings likewise.
fn plateau_coverage(
    a: &Assignment,
    tp: &ThermalPlan,
    plan: &Plan,
    mode: Coverage,
    samples: &[Sample],
) -> (Vec<ThermalError>, Vec<String>) {
    let mut errors = Vec::new();
    let mut warnings = Vec::new();
    for p in &a.plateaus {
        if p.segments.is_empty() {
            let nearest_c = a
                .off_plateau
                .iter()
                .map(|o| o.2)
                .chain(
                    a.ramp
                        .iter()
                        .filter_map(|s| temperature_span(&samples[s.start..s.end]).map(|t| t.0)),
                )
                .min_by(|x, y| (x - p.planned_c).abs().total_cmp(&(y - p.planned_c).abs()));
            errors.push(ThermalError::PlateauEmpty {
                plateau_c: p.planned_c,
                tolerance_c: tp.tolerance_c,
                nearest_c,
            });
            continue;
        }
        let segs: Vec<Segment> = p.segments.iter().map(|s| s.1).collect();
        let acc = coverage::accelerometer(&segs, plan, mode);
        let gyr = coverage::gyroscope(&segs, plan, mode);
        for gap in acc.refusals.into_iter().chain(gyr.refusals) {
            errors.push(ThermalError::Coverage {
                plateau_c: p.planned_c,
                gap,
            });
        }
        for g in acc.warnings.iter().chain(&gyr.warnings) {
            warnings.push(format!("plateau {} °C: {g}", p.planned_c));
        }
        for w in coverage::repeated(&segs) {
            warnings.push(format!("plateau {} °C: {w}", p.planned_c));
        }
    }
    (errors, warnings)
}

/// The orders to fit: those asked for, else what the captured plateaus determine; an order
/// asked beyond that is refused.
pub fn choose_orders(tp: &ThermalPlan, captured_c: &[f64]) -> Result<Orders, Vec<ThermalError>> {
    let max = Orders::determined(captured_c.len());
    let mut errors = Vec::new();
    let mut pick = |curve, asked: Option<usize>, max: usize| match asked {
        Some(a) if a > max => {
            errors.push(ThermalError::OrderTooHigh {
                curve,
                asked: a,
                max,
                plateaus_c: captured_c.to_vec(),
            });
            max
        }
        Some(a) => a,
        None => max,
    };
    let orders = Orders {
        offset: pick(Curve::Offset, tp.offset_order, max.offset),
        scale: pick(Curve::Scale, tp.scale_order, max.scale),
        misalignment: pick(Curve::Misalignment, tp.misalignment_order, max.misalignment),
    };
    if errors.is_empty() {
        Ok(orders)
    } else {
        Err(errors)
    }
}

/// The observations of one triad: every plateau segment the triad uses, and the ramp windows.
fn observations(
    samples: &[Sample],
    a: &Assignment,
    plan: &Plan,
    triad: Triad,
    t_ref: f64,
) -> Vec<ThermalObs> {
    let plateau_segs = a
        .plateaus
        .iter()
        .enumerate()
        .flat_map(|(p, set)| set.segments.iter().map(move |(_, s)| (Some(p), *s)));
    let ramps = a.ramp.iter().map(|s| (None, *s));
    plateau_segs
        .chain(ramps)
        .filter(|(_, s)| s.used_for(triad))
        .map(|(plateau, s)| ThermalObs {
            kind: s.kind,
            plateau,
            reference: s.reference(triad, plan),
            ..ThermalObs::of(&samples[s.start..s.end], triad, t_ref)
        })
        .collect()
}

/// Residual figures of the observations in one group.
fn residual(
    group: &[(ThermalObs, ThermalObs)],
    model: &ThermalModel,
    plateau_c: Option<f64>,
    count: usize,
) -> PlateauResidual {
    let rms_max = |items: Vec<Vector3<f64>>| {
        let n = items.len().max(1) as f64;
        let rms =
            std::array::from_fn(|i| (items.iter().map(|e| e[i] * e[i]).sum::<f64>() / n).sqrt());
        let max = items.iter().map(|e| e.amax()).fold(0.0, f64::max);
        (rms, max)
    };
    let acc: Vec<Vector3<f64>> = group
        .iter()
        .filter(|(a, _)| a.kind.is_pose())
        .map(|(a, _)| a.reference - model.accel.predict(a))
        .collect();
    let gyr: Vec<Vector3<f64>> = group
        .iter()
        .map(|(_, g)| g.reference - model.gyro.predict(g))
        .collect();
    let temps: Vec<f64> = group.iter().map(|(_, g)| g.temp_c).collect();
    let (accelerometer_rms, accelerometer_max) = rms_max(acc);
    let (gyroscope_rms, gmax) = rms_max(gyr);
    PlateauResidual {
        plateau_c,
        measured_c: temps.iter().sum::<f64>() / temps.len().max(1) as f64,
        segments: count,
        accelerometer_rms,
        gyroscope_rms,
        accelerometer_max,
        gyroscope_max_dps: gmax.to_degrees(),
    }
}

/// Residuals per plateau and over the ramps.
fn residuals(
    model: &ThermalModel,
    samples: &[Sample],
    a: &Assignment,
    plan: &Plan,
) -> Vec<PlateauResidual> {
    let t_ref = model.reference_c;
    let both = |s: &Segment| {
        let g = ThermalObs {
            kind: s.kind,
            reference: s.reference(Triad::Gyroscope, plan),
            ..ThermalObs::of(&samples[s.start..s.end], Triad::Gyroscope, t_ref)
        };
        let acc = ThermalObs {
            kind: s.kind,
            reference: s.reference(Triad::Accelerometer, plan),
            ..ThermalObs::of(&samples[s.start..s.end], Triad::Accelerometer, t_ref)
        };
        (acc, g)
    };
    let mut out: Vec<PlateauResidual> = a
        .plateaus
        .iter()
        .map(|p| {
            let group: Vec<_> = p.segments.iter().map(|(_, s)| both(s)).collect();
            residual(&group, model, Some(p.planned_c), group.len())
        })
        .collect();
    if !a.ramp.is_empty() {
        let group: Vec<_> = a.ramp.iter().map(both).collect();
        out.push(residual(&group, model, None, group.len()));
    }
    out
}

/// Calibrate a chamber session: plateaus, coverage per plateau, orders, the fit at the reference
/// plateau, then one solve over every plateau and the ramps.
pub fn calibrate(
    samples: &[Sample],
    rate_hz: f64,
    segments: &[Segment],
    plan: &Plan,
    tp: &ThermalPlan,
    settings: &FitSettings,
) -> Result<ThermalReport, ThermalRefusal> {
    let mut a =
        assign(samples, segments, tp, rate_hz).map_err(|e| ThermalRefusal::Thermal(vec![e]))?;
    let labels = fit::label_checks(samples, segments, &settings.limits);
    if !labels.is_empty() {
        return Err(FitError::Refused(labels).into());
    }
    let (mut errors, mut warnings) = plateau_coverage(&a, tp, plan, settings.coverage, samples);
    let captured: Vec<f64> = a
        .plateaus
        .iter()
        .filter(|p| !p.segments.is_empty())
        .map(|p| p.planned_c)
        .collect();
    let orders = choose_orders(tp, &captured).unwrap_or_else(|e| {
        errors.extend(e);
        Orders::determined(0)
    });
    if !errors.is_empty() {
        return Err(ThermalRefusal::Thermal(errors));
    }
    let mut all: Vec<Segment> = segments.to_vec();
    all.extend(a.ramp.iter().copied());
    a.ramp.extend(still_windows(samples, rate_hz, &all, plan));
    a.ramp.sort_by_key(|s| s.start);
    let t_ref = tp.reference();
    let (reference, ref_plateau) = reference_fit(samples, rate_hz, &a, plan, t_ref, settings)?;
    let has_rates = a
        .plateaus
        .iter()
        .flat_map(|p| &p.segments)
        .any(|(_, s)| !s.kind.is_pose());
    let gyro_full = plan.gyroscope.is_some() && has_rates;
    let acc_obs = observations(samples, &a, plan, Triad::Accelerometer, t_ref);
    let gyr_obs = observations(samples, &a, plan, Triad::Gyroscope, t_ref);
    let refuse = |e| ThermalRefusal::Thermal(vec![e]);
    let drift = |t: Triad| {
        let record = settings.noise.as_ref()?;
        DriftModel::from_curve(record.of(t))
    };
    let (acc_drift, gyr_drift) = (drift(Triad::Accelerometer), drift(Triad::Gyroscope));
    let accel = fit_triad(
        &acc_obs,
        Triad::Accelerometer,
        orders,
        true,
        acc_drift.as_ref(),
    )
    .map_err(refuse)?;
    let gyro = fit_triad(
        &gyr_obs,
        Triad::Gyroscope,
        orders,
        gyro_full,
        gyr_drift.as_ref(),
    )
    .map_err(refuse)?;
    let measured: Vec<f64> = a.plateaus.iter().filter_map(|p| p.measured_c).collect();
    let lo = measured.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = measured.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut model = ThermalModel {
        reference_c: t_ref,
        range_c: [lo, hi],
        accel,
        gyro,
        residuals: Vec::new(),
    };
    model.residuals = residuals(&model, samples, &a, plan);
    for (k, kind, cut) in &a.trimmed {
        warnings.push(format!(
            "segment {} ({}): {:.1} s of it lie on a ramp; the part on the plateau is used",
            k + 1,
            kind.label(),
            *cut as f64 / rate_hz
        ));
    }
    for (k, kind, t) in &a.off_plateau {
        warnings.push(format!(
            "segment {} ({}) at {t:.1} °C lies on no plateau: not used",
            k + 1,
            kind.label()
        ));
    }
    warnings.push(format!(
        "thermal: reference {t_ref} °C (the top-level blocks are the fit at the {ref_plateau} °C plateau); {} still window(s) off the holds feed the offset curves",
        a.ramp.len()
    ));
    Ok(ThermalReport {
        model,
        reference,
        assignment: a,
        warnings,
    })
}

/// The ordinary fit of the plateau nearest `t_ref`: what a calibration without temperature
/// would be, for the file's top-level blocks and every reader that knows no thermal block.
fn reference_fit(
    samples: &[Sample],
    rate_hz: f64,
    a: &Assignment,
    plan: &Plan,
    t_ref: f64,
    settings: &FitSettings,
) -> Result<(FitReport, f64), ThermalRefusal> {
    let nearest = a
        .plateaus
        .iter()
        .filter(|p| !p.segments.is_empty())
        .min_by(|x, y| {
            (x.planned_c - t_ref)
                .abs()
                .total_cmp(&(y.planned_c - t_ref).abs())
        });
    let Some(p) = nearest else {
        return Err(ThermalRefusal::Thermal(Vec::new()));
    };
    let segs: Vec<Segment> = p.segments.iter().map(|s| s.1).collect();
    let report = fit::fit(samples, rate_hz, &segs, plan, settings)?;
    Ok((report, p.planned_c))
}

/// One plateau fitted on its own (ordinary LS): the points the wizard plots against the curves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlateauPoint {
    /// Mean temperature of its segments, °C.
    pub temp_c: f64,
    pub accel: TriadCalibration,
    pub gyro: TriadCalibration,
}

/// Each plateau's own ordinary LS fit (where its segments determine one).
pub fn plateau_points(samples: &[Sample], a: &Assignment, plan: &Plan) -> Vec<PlateauPoint> {
    use crate::calib::estimate::ls::{self, LsSettings, ModelScope, Observation};
    use crate::calib::plan::segments::SegmentStats;
    let triad_fit = |segs: &[Segment], triad: Triad, scope: ModelScope| {
        let obs: Vec<Observation> = segs
            .iter()
            .filter(|s| s.used_for(triad))
            .map(|s| Observation {
                stats: SegmentStats::of(&samples[s.start..s.end], triad),
                reference: s.reference(triad, plan),
            })
            .collect();
        ls::fit(&obs, scope, LsSettings::default())
            .ok()
            .map(|e| e.cal)
    };
    a.plateaus
        .iter()
        .filter_map(|p| {
            let segs: Vec<Segment> = p.segments.iter().map(|s| s.1).collect();
            let rates = segs.iter().any(|s| !s.kind.is_pose()) && plan.gyroscope.is_some();
            let scope = if rates {
                ModelScope::Full
            } else {
                ModelScope::OffsetOnly
            };
            Some(PlateauPoint {
                temp_c: p.measured_c?,
                accel: triad_fit(&segs, Triad::Accelerometer, ModelScope::Full)?,
                gyro: triad_fit(&segs, Triad::Gyroscope, scope)?,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orders_follow_the_plateau_count() {
        assert_eq!(
            Orders::determined(1),
            Orders {
                offset: 0,
                scale: 0,
                misalignment: 0
            }
        );
        assert_eq!(
            Orders::determined(2),
            Orders {
                offset: 1,
                scale: 1,
                misalignment: 0
            }
        );
        assert_eq!(
            Orders::determined(3),
            Orders {
                offset: 2,
                scale: 1,
                misalignment: 1
            }
        );
        assert_eq!(
            Orders::determined(5),
            Orders {
                offset: 3,
                scale: 1,
                misalignment: 1
            }
        );
    }

    #[test]
    fn an_order_beyond_the_plateaus_is_refused_by_name() {
        let mut tp = ThermalPlan::new(vec![0.0, 50.0]);
        tp.offset_order = Some(3);
        let e = choose_orders(&tp, &[0.0, 50.0]).unwrap_err();
        assert_eq!(e.len(), 1);
        let text = e[0].to_string();
        assert!(
            text.contains("thermal.offset_order = 3") && text.contains("at most order 1"),
            "{text}"
        );
        assert!(text.contains("0 °C, 50 °C"), "{text}");
    }

    #[test]
    fn plateaus_too_close_are_refused() {
        let tp = ThermalPlan::new(vec![20.0, 24.0]);
        let e = tp.validate().unwrap_err().to_string();
        assert!(
            e.contains("thermal.temperatures_c") && e.contains("20 and 24"),
            "{e}"
        );
        assert!(ThermalPlan::new(vec![-10.0, 10.0, 25.0, 40.0, 60.0])
            .validate()
            .is_ok());
        assert_eq!(ThermalPlan::new(vec![-10.0, 10.0, 40.0]).reference(), 10.0);
    }

    /// A simulated unit's true thermal model (correction form, reference 25 °C).
    fn truth() -> ThermalTriad {
        ThermalTriad {
            orders: Orders::determined(5),
            full: true,
            t0: Matrix3::new(1.01, 0.002, -0.003, 0.001, 0.99, 0.004, -0.002, 0.003, 1.02),
            t1: Matrix3::new(1e-4, 2e-6, 0.0, -3e-6, -5e-5, 1e-6, 4e-6, 0.0, 8e-5),
            offset: [
                Vector3::new(0.1, -0.2, 0.05),
                Vector3::new(0.01, 0.003, -0.007),
                Vector3::new(1e-4, -2e-4, 5e-5),
                Vector3::new(3e-6, 1e-6, -4e-6),
            ],
            std_t0: Matrix3::zeros(),
            std_t1: Matrix3::zeros(),
            std_offset: [Vector3::zeros(); 4],
            misfit: Vector3::zeros(),
        }
    }

    /// The six poses' exact segment means of `truth` at each of the plateaus `dts` (°C from
    /// the reference).
    fn exact_obs(truth: &ThermalTriad, dts: &[f64]) -> Vec<ThermalObs> {
        let mut obs = Vec::new();
        for (p, &dt) in dts.iter().enumerate() {
            let cal = truth.at(dt);
            for pose in SignedAxis::ALL {
                let r = pose.unit() * 9.8;
                let u = cal.invert(&r).unwrap();
                obs.push(ThermalObs {
                    kind: SegmentKind::Pose { pose },
                    plateau: Some(p),
                    n: 10,
                    temp_c: 25.0 + dt,
                    u,
                    u_dt: u * dt,
                    dt_pow: [1.0, dt, dt * dt, dt * dt * dt],
                    scatter: Matrix3::identity() * 1e-6,
                    reference: r,
                    span_s: (0.0, 0.0),
                });
            }
        }
        obs
    }

    /// The orders the plateaus are said to determine are exactly those they do: against a
    /// simulated unit whose offsets are polynomials of that order, the stated orders recover
    /// it exactly, and an offset order one higher is not determined (the solve is singular) —
    /// and is refused by name before any solve.
    #[test]
    fn the_stated_orders_are_what_the_plateaus_determine() {
        let all = [-35.0, -15.0, 0.0, 15.0, 35.0];
        for plateaus in 1..=4 {
            let dts = &all[..plateaus];
            let orders = Orders::determined(plateaus);
            let mut unit = truth();
            unit.orders = orders;
            for k in orders.offset + 1..4 {
                unit.offset[k] = Vector3::zeros();
            }
            if orders.scale == 0 {
                unit.t1 = Matrix3::zeros();
            } else if orders.misalignment == 0 {
                unit.t1 = Matrix3::from_diagonal(&unit.t1.diagonal());
            }
            let obs = exact_obs(&unit, dts);
            let m = fit_triad(&obs, Triad::Accelerometer, orders, true, None).unwrap();
            let err = (m.t0 - unit.t0).amax().max((m.t1 - unit.t1).amax());
            let off = (0..4)
                .map(|k| (m.offset[k] - unit.offset[k]).amax())
                .fold(0.0, f64::max);
            assert!(
                err < 1e-9 && off < 1e-8,
                "{plateaus} plateaus: {err:e} {off:e}"
            );
            let higher = Orders {
                offset: orders.offset + 1,
                ..orders
            };
            if higher.offset <= MAX_OFFSET_ORDER {
                let e = fit_triad(&obs, Triad::Accelerometer, higher, true, None).unwrap_err();
                assert!(
                    matches!(e, ThermalError::Singular { .. }),
                    "{plateaus}: {e}"
                );
            }
            let captured: Vec<f64> = dts.iter().map(|d| 25.0 + d).collect();
            let tp = ThermalPlan {
                offset_order: Some(higher.offset),
                ..ThermalPlan::new(captured.clone())
            };
            let refused = choose_orders(&tp, &captured).unwrap_err();
            assert!(
                matches!(refused[..], [ThermalError::OrderTooHigh { curve: Curve::Offset, asked, max, .. }] if asked == higher.offset && max == orders.offset),
                "{refused:?}"
            );
        }
    }

    /// A pose the unit was already lying in while the chamber settled: its ramp part goes to
    /// the ramp windows, its plateau part to the plateau (not the whole pose to the ramp, which
    /// left the plateau without it).
    #[test]
    fn a_pose_that_began_on_the_ramp_keeps_its_plateau_part() {
        let tp = ThermalPlan::new(vec![10.0, 25.0]);
        let rate = 50.0;
        // 10 s rising from 20 to 25 °C, then 20 s at 25 °C, in one pose.
        let samples: Vec<Sample> = (0..1500)
            .map(|k| Sample {
                t_s: k as f64 / rate,
                accel: Vector3::new(0.0, 0.0, 9.8),
                gyro: Vector3::zeros(),
                temp_c: (20.0 + k as f64 / 100.0).min(25.0),
            })
            .collect();
        let seg = Segment {
            kind: SegmentKind::Pose {
                pose: SignedAxis::new(2, true),
            },
            start: 0,
            end: 1500,
        };
        let a = assign(&samples, &[seg], &tp, rate).unwrap();
        let held = a.plateaus[1].segments[0].1;
        assert_eq!((held.start, held.end), (400, 1500));
        assert!(a.plateaus[0].segments.is_empty());
        assert_eq!(a.ramp.len(), 4, "{:?}", a.ramp);
        assert!(a.ramp.iter().all(|w| w.end <= 400));
        assert_eq!(a.trimmed, [(0, seg.kind, 400)]);
        // Left lying from the 10 °C plateau through the ramp to 25 °C: one part to each.
        let through: Vec<Sample> = (0..2500)
            .map(|k| Sample {
                temp_c: (10.0 + (k as f64 - 1000.0).max(0.0) / 33.3).min(25.0),
                ..samples[0]
            })
            .collect();
        let seg = Segment { end: 2500, ..seg };
        let a = assign(&through, &[seg], &tp, rate).unwrap();
        let ends: Vec<(usize, usize)> = a
            .plateaus
            .iter()
            .map(|p| (p.segments[0].1.start, p.segments[0].1.end))
            .collect();
        assert_eq!(ends[0].0, 0);
        assert!(
            ends[0].1 >= 1000 && ends[1].1 == 2500 && ends[1].0 < 2000,
            "{ends:?}"
        );
    }

    /// Noise-free observations of a known model are fitted exactly, by hand-built means.
    #[test]
    fn a_known_model_is_recovered_exactly_from_its_means() {
        let truth = truth();
        let obs = exact_obs(&truth, &[-35.0, -15.0, 0.0, 15.0, 35.0]);
        let m = fit_triad(
            &obs,
            Triad::Accelerometer,
            Orders::determined(5),
            true,
            None,
        )
        .unwrap();
        assert!((m.t0 - truth.t0).amax() < 1e-10, "{}", m.t0 - truth.t0);
        assert!((m.t1 - truth.t1).amax() < 1e-12);
        for k in 0..4 {
            assert!(
                (m.offset[k] - truth.offset[k]).amax() < 1e-9 / 10f64.powi(k as i32),
                "{k}"
            );
        }
    }
}
