//! Quality figures shown with every result (method.md §5).

use crate::calib::core::model::{Params, Triad, TriadCalibration, PARAM_NAMES};
use crate::calib::estimate::ls::{Estimate, ModelScope};
use crate::calib::plan::segments::{Segment, SegmentKind, SegmentStats};
use crate::calib::plan::Plan;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Sanity limits on a result (method.md §5); a result outside them is rejected.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Limits {
    /// The smallest scale factor `k_i` accepted (default 0.8).
    pub scale_min: f64,
    /// The largest scale factor `k_i` accepted (default 1.2).
    pub scale_max: f64,
    /// Each misalignment's `|m_ij|` must stay under this (default 0.1).
    pub misalignment_max: f64,
    /// In g.
    pub accel_bias_max_g: f64,
    /// Each gyroscope bias `|b_i|` (sensor form, `b = −T⁻¹ c`) must stay under this, °/s
    /// (default 30).
    pub gyro_bias_max_dps: f64,
    /// Largest angle between a segment's gravity and its expected pose, degrees.
    pub pose_tolerance_deg: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            scale_min: 0.8,
            scale_max: 1.2,
            misalignment_max: 0.1,
            accel_bias_max_g: 0.5,
            gyro_bias_max_dps: 30.0,
            pose_tolerance_deg: 10.0,
        }
    }
}

/// Residual figures of one segment under one calibration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SegmentResidual {
    /// The segment's index in the fit's list (from 0).
    // `schemars(description = "")`: the docs added for the schema stay out of the calibration
    // file's schema (see the note on `Plan`).
    #[schemars(description = "")]
    pub segment: usize,
    /// The segment's kind as the operator reads it (`pose +x`, `rate +z -100 °/s`).
    #[schemars(description = "")]
    pub label: String,
    /// How many samples the segment has.
    #[schemars(description = "")]
    pub samples: usize,
    /// Mean of `r − (T u + c)`, SI.
    pub mean: [f64; 3],
    /// RMS of `r − (T u + c)` over the samples, SI.
    pub rms: [f64; 3],
    /// Accelerometer poses: `|T ū + c| − g`, m/s².
    #[serde(skip_serializing_if = "Option::is_none")]
    pub norm_error: Option<f64>,
    /// Rate steps: error along the spin axis, °/s, and in ppm of the largest planned rate.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate_error_dps: Option<f64>,
    /// Rate steps: that error in ppm of the largest planned rate (the plan's full scale).
    #[schemars(description = "")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate_error_ppm_fs: Option<f64>,
}

/// Residuals of each segment from its statistics alone (exact, no second pass over samples).
pub fn segment_residuals(
    cal: &TriadCalibration,
    triad: Triad,
    plan: &Plan,
    items: &[(usize, Segment, SegmentStats)],
) -> Vec<SegmentResidual> {
    let full_scale = plan
        .gyroscope
        .as_ref()
        .and_then(|g| g.rates_dps.iter().map(|r| r.abs()).reduce(f64::max))
        .unwrap_or(1.0);
    items
        .iter()
        .map(|(idx, seg, st)| {
            let reference = seg.reference(triad, plan);
            let corrected = cal.apply(&st.mean);
            let mean = reference - corrected;
            let n = st.n.max(1) as f64;
            let t = cal.corrected_from_raw;
            let spread = (t * st.scatter * t.transpose()).diagonal() / n;
            let rms = Vector3::from_fn(|i, _| (mean[i] * mean[i] + spread[i].max(0.0)).sqrt());
            let (mut norm_error, mut rate_error_dps, mut rate_error_ppm_fs) = (None, None, None);
            match (triad, seg.kind) {
                (Triad::Accelerometer, _) => norm_error = Some(corrected.norm() - plan.gravity()),
                (Triad::Gyroscope, SegmentKind::Rate { mounting, .. }) => {
                    let err = (corrected - reference).dot(&mounting.unit()).to_degrees();
                    rate_error_dps = Some(err);
                    rate_error_ppm_fs = Some(err / full_scale * 1e6);
                }
                _ => {}
            }
            SegmentResidual {
                segment: *idx,
                label: seg.kind.label(),
                samples: st.n,
                mean: mean.into(),
                rms: rms.into(),
                norm_error,
                rate_error_dps,
                rate_error_ppm_fs,
            }
        })
        .collect()
}

/// RMS residual per axis over all samples of the segments.
pub fn overall_rms(res: &[SegmentResidual]) -> [f64; 3] {
    let n: f64 = res.iter().map(|r| r.samples as f64).sum::<f64>().max(1.0);
    std::array::from_fn(|i| {
        (res.iter()
            .map(|r| r.rms[i].powi(2) * r.samples as f64)
            .sum::<f64>()
            / n)
            .sqrt()
    })
}

/// `|θ_other − θ_LS| / max(σ_LS, σ_other)` per parameter; zero where σ_LS is zero (a fixed
/// parameter). LS is the efficient one of the two under its error model, so the difference's
/// variance is at most the other's (`Var(other) − Var(LS)`): the larger 1σ is the yardstick
/// the difference must stay within. Over LS's 1σ alone, a less efficient estimator (RLS and FT
/// weigh hand-held poses by count) reads many σ off when it is as right as its own 1σ says.
pub fn agreement(ls: &Estimate, other: &Estimate) -> Params {
    let d = other.cal.params() - ls.cal.params();
    Params::from_fn(|k, _| {
        let s = ls.std[k].max(other.std[k]);
        if ls.std[k] > 0.0 {
            d[k].abs() / s
        } else {
            0.0
        }
    })
}

/// A sanity limit a result breaks, with the value and the limit.
#[derive(Clone, Debug, PartialEq)]
pub enum LimitBreak {
    /// A scale factor outside `[min, max]`; `param` indexes [`PARAM_NAMES`].
    Scale {
        /// Which triad's result.
        triad: Triad,
        /// Index in [`PARAM_NAMES`] (0 … 2: `k_x k_y k_z`).
        param: usize,
        /// The scale factor found.
        value: f64,
        /// The lower limit, [`Limits::scale_min`].
        min: f64,
        /// The upper limit, [`Limits::scale_max`].
        max: f64,
    },
    /// A misalignment at or over its limit.
    Misalignment {
        /// Which triad's result.
        triad: Triad,
        /// Index in [`PARAM_NAMES`] (3 … 8: `m_xy` … `m_zy`).
        param: usize,
        /// The misalignment found.
        value: f64,
        /// The limit, [`Limits::misalignment_max`].
        max: f64,
    },
    /// Some parameter is NaN or infinite.
    NotFinite {
        /// Which triad's result.
        triad: Triad,
    },
    /// `T` cannot be inverted, so there is no sensor-form bias.
    Singular {
        /// Which triad's result.
        triad: Triad,
    },
    /// A bias at or over its limit, in g or °/s (`unit`).
    Bias {
        /// Which triad's result.
        triad: Triad,
        /// The raw axis (0 = x, 1 = y, 2 = z) of the sensor-form bias `b = −T⁻¹ c`.
        axis: usize,
        /// The bias, in `unit`.
        value: f64,
        /// The limit, in `unit`.
        max: f64,
        /// `g` for the accelerometer, `°/s` for the gyroscope.
        unit: &'static str,
    },
}

impl std::fmt::Display for LimitBreak {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            LimitBreak::Scale {
                triad,
                param,
                value,
                min,
                max,
            } => {
                write!(
                    f,
                    "{}: scale {} = {value:.4} outside [{min}, {max}]",
                    triad.name(),
                    PARAM_NAMES[param]
                )?;
                // A scale of about −1 is a sign, not a sensitivity: say what flips it.
                if (-max..=-min).contains(&value) {
                    let why = match triad {
                        Triad::Gyroscope => "the turns or rate steps were made the other way from the plan (imucal's sections: --turn-deg 360 for counter-clockwise turns), or the axis is mirrored",
                        Triad::Accelerometer => "the poses were labelled the other way up, or the axis is mirrored",
                    };
                    write!(f, ": it reads reversed — {why}")?;
                }
                Ok(())
            }
            LimitBreak::Misalignment {
                triad,
                param,
                value,
                max,
            } => write!(
                f,
                "{}: misalignment {} = {value:.4}, |m| must stay under {max}",
                triad.name(),
                PARAM_NAMES[param]
            ),
            LimitBreak::NotFinite { triad } => {
                write!(f, "{}: the solution is not finite", triad.name())
            }
            LimitBreak::Singular { triad } => {
                write!(f, "{}: the correction matrix is singular", triad.name())
            }
            LimitBreak::Bias {
                triad,
                axis,
                value,
                max,
                unit,
            } => write!(
                f,
                "{}: bias b_{} = {value:.4} {unit}, |b| must stay under {max} {unit}",
                triad.name(),
                crate::calib::core::axis::AXIS_NAMES[axis]
            ),
        }
    }
}

/// Every sanity limit the estimate breaks, with its value.
pub fn check_limits(est: &Estimate, triad: Triad, limits: &Limits, g: f64) -> Vec<LimitBreak> {
    let mut out = Vec::new();
    let p = est.cal.params();
    if est.scope == ModelScope::Full {
        for i in 0..3 {
            if !(limits.scale_min..=limits.scale_max).contains(&p[i]) {
                out.push(LimitBreak::Scale {
                    triad,
                    param: i,
                    value: p[i],
                    min: limits.scale_min,
                    max: limits.scale_max,
                });
            }
        }
        for i in 3..9 {
            if p[i].abs() >= limits.misalignment_max {
                out.push(LimitBreak::Misalignment {
                    triad,
                    param: i,
                    value: p[i],
                    max: limits.misalignment_max,
                });
            }
        }
    }
    if p.iter().any(|v| !v.is_finite()) {
        out.push(LimitBreak::NotFinite { triad });
        return out;
    }
    let Some(bias) = est.cal.bias() else {
        out.push(LimitBreak::Singular { triad });
        return out;
    };
    let (max, unit, scale) = match triad {
        Triad::Accelerometer => (limits.accel_bias_max_g, "g", 1.0 / g),
        Triad::Gyroscope => (
            limits.gyro_bias_max_dps,
            "°/s",
            180.0 / std::f64::consts::PI,
        ),
    };
    for i in 0..3 {
        let b = bias[i] * scale;
        if b.abs() >= max {
            out.push(LimitBreak::Bias {
                triad,
                axis: i,
                value: b,
                max,
                unit,
            });
        }
    }
    out
}
