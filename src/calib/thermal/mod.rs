//! Thermal calibration (method.md §6 "Temperature"): the plan repeated at chamber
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

mod assign;
mod model;
pub mod noise;
mod solve;
#[cfg(test)]
mod tests;
pub mod verify;

pub use crate::calib::plan::thermal::*;
pub use assign::*;
pub use model::*;
pub use solve::*;

use crate::calib::core::model::{Triad, TriadCalibration};
use crate::calib::core::samples::Samples;
use crate::calib::estimate::fit::{self, FitError, FitReport, FitSettings};
use crate::calib::estimate::uncertainty::DriftModel;
use crate::calib::plan::coverage::{self, Coverage};
use crate::calib::plan::segments::Segment;
use crate::calib::plan::Plan;
use nalgebra::Vector3;

/// Why a thermal calibration is refused: the thermal rules, or the fit at the reference plateau.
#[derive(Debug, thiserror::Error)]
pub enum ThermalRefusal {
    /// The plateaus cannot give a model: every reason found (none listed when no plateau holds a
    /// segment to fit at the reference).
    #[error("calibration refused:\n  {}", .0.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("\n  "))]
    Thermal(Vec<ThermalError>),
    /// The ordinary fit at the plateau nearest the reference refuses.
    #[error(transparent)]
    Fit(#[from] FitError),
}

/// Coverage of every plateau: each refusal names its plateau; warnings likewise.
fn plateau_coverage(
    a: &Assignment,
    tp: &ThermalPlan,
    plan: &Plan,
    mode: Coverage,
    samples: &Samples,
) -> (Vec<ThermalError>, Vec<String>) {
    let mut errors = Vec::new();
    let mut warnings = Vec::new();
    for p in &a.plateaus {
        if p.segments.is_empty() {
            let nearest_c =
                a.off_plateau
                    .iter()
                    .map(|o| o.2)
                    .chain(a.ramp.iter().filter_map(|s| {
                        temperature_span(samples.temps(s.start..s.end)).map(|t| t.0)
                    }))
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
    samples: &Samples,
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
            ..ThermalObs::of(samples, s.start..s.end, triad, t_ref)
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
    samples: &Samples,
    a: &Assignment,
    plan: &Plan,
) -> Vec<PlateauResidual> {
    let t_ref = model.reference_c;
    let both = |s: &Segment| {
        let g = ThermalObs {
            kind: s.kind,
            reference: s.reference(Triad::Gyroscope, plan),
            ..ThermalObs::of(samples, s.start..s.end, Triad::Gyroscope, t_ref)
        };
        let acc = ThermalObs {
            kind: s.kind,
            reference: s.reference(Triad::Accelerometer, plan),
            ..ThermalObs::of(samples, s.start..s.end, Triad::Accelerometer, t_ref)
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
    samples: &Samples,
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
    warnings.extend(assignment_warnings(&a, rate_hz, t_ref, ref_plateau));
    Ok(ThermalReport {
        model,
        reference,
        assignment: a,
        warnings,
    })
}

/// What the assignment set aside or cut, and which plateau the top-level blocks are, in words.
fn assignment_warnings(a: &Assignment, rate_hz: f64, t_ref: f64, ref_plateau: f64) -> Vec<String> {
    let mut warnings = Vec::new();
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
    warnings
}

/// The ordinary fit of the plateau nearest `t_ref`: what a calibration without temperature
/// would be, for the file's top-level blocks and every reader that knows no thermal block.
fn reference_fit(
    samples: &Samples,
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
    /// The accelerometer's correction fitted on this plateau's segments alone.
    pub accel: TriadCalibration,
    /// The gyroscope's, likewise (its offset alone when the plateau has no rate step).
    pub gyro: TriadCalibration,
}

/// Each plateau's own ordinary LS fit (where its segments determine one).
pub fn plateau_points(samples: &Samples, a: &Assignment, plan: &Plan) -> Vec<PlateauPoint> {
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
