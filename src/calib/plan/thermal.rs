//! The `[thermal]` section of a plan and why its plateaus may not give a model: here,
//! below both the plan and the estimators, so that neither depends on the thermal fit.

use crate::calib::core::axis::AXIS_NAMES;
use crate::calib::core::model::Triad;
use crate::calib::plan::coverage::Gap;
use crate::calib::plan::segments::SegmentKind;
use crate::calib::plan::PlanError;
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
    /// The offset polynomials `c_i(ΔT)` (`thermal.offset_order`).
    Offset,
    /// The scale factors `k_i(ΔT)` (`thermal.scale_order`).
    Scale,
    /// The misalignments `m_ij(ΔT)` (`thermal.misalignment_order`).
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
    NoTemperature {
        /// Index of the segment among the fit's (from 0; the message counts from 1).
        segment: usize,
        /// What the segment is.
        kind: SegmentKind,
    },
    /// No segment lies near a planned plateau.
    #[error("plateau {plateau_c} °C: nothing captured within {tolerance_c} °C of it{}", nearest_text(*.nearest_c))]
    PlateauEmpty {
        /// The planned plateau, °C.
        plateau_c: f64,
        /// The plan's `tolerance_c`, °C.
        tolerance_c: f64,
        /// The mean temperature of the nearest segment, if any.
        nearest_c: Option<f64>,
    },
    /// A plateau lacks poses or rate steps.
    #[error("plateau {plateau_c} °C: {gap}")]
    Coverage {
        /// The plateau, °C.
        plateau_c: f64,
        /// What its segments lack.
        gap: Gap,
    },
    /// An order asked for is beyond what the captured plateaus determine.
    #[error("thermal.{} = {asked}: {} plateau(s) ({}) determine at most order {max}", .curve.key(), .plateaus_c.len(), list_c(.plateaus_c))]
    OrderTooHigh {
        /// The polynomial.
        curve: Curve,
        /// The order the plan asks for.
        asked: usize,
        /// The highest order the captured plateaus determine ([`Orders::determined`]).
        max: usize,
        /// The plateaus captured, °C.
        plateaus_c: Vec<f64>,
    },
    /// The normal equations of one corrected axis are singular.
    #[error("{}: the thermal model of axis {} is not determined (rank {rank} of {params})", .triad.name(), AXIS_NAMES[*.axis])]
    Singular {
        /// The triad whose thermal model it is.
        triad: Triad,
        /// The corrected axis (0 = x, 1 = y, 2 = z): one row of the model.
        axis: usize,
        /// The rank of its normal equations.
        rank: usize,
        /// Its number of parameters (the rank a determined row has).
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
