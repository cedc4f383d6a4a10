//! `verify` on a chamber session: the checks of each plateau of the plan's
//! `[thermal]` section on their own — each pose and rate step named with the plateau it lies on,
//! the residual biases from that plateau's poses, what is missing there — and a segment on no
//! plateau checked alone, named with its measured temperature.

use crate::calib::core::correction::Correction;
use crate::calib::core::samples::Samples;
use crate::calib::plan::segments::Segment;
use crate::calib::plan::thermal::ThermalPlan;
use crate::calib::plan::Plan;
use crate::calib::verify::checks::{checks_at, segment_checks, At, Tolerances, Verification};

/// Mean finite temperature `temps` of a segment's samples.
fn mean_temperature(temps: impl Iterator<Item = f32>) -> Option<f64> {
    let (sum, n) = temps
        .filter(|t| t.is_finite())
        .fold((0.0, 0usize), |(s, n), t| (s + f64::from(t), n + 1));
    (n > 0).then(|| sum / n as f64)
}

/// The checks of every plateau in turn, then of the segments on none. A recording without
/// temperatures cannot be placed: it is checked as one group, as without `[thermal]`.
pub fn verify_plateaus(
    samples: &Samples,
    segments: &[Segment],
    plan: &Plan,
    tp: &ThermalPlan,
    c: &Correction,
    tol: &Tolerances,
) -> Verification {
    let placed: Vec<(Segment, Option<f64>)> = segments
        .iter()
        .map(|s| {
            let temps = samples
                .get(s.start..s.end)
                .map(|_| samples.temps(s.start..s.end));
            (*s, temps.and_then(mean_temperature))
        })
        .collect();
    if placed.iter().all(|(_, t)| t.is_none()) {
        return Verification {
            checks: checks_at(samples, segments, plan, c, tol, None),
        };
    }
    let plateau_of = |t: Option<f64>| {
        t.and_then(|t| tp.nearest(t))
            .filter(|(_, d)| *d <= tp.tolerance_c)
            .map(|(k, _)| k)
    };
    let mut checks = Vec::new();
    for (k, &plateau_c) in tp.temperatures_c.iter().enumerate() {
        let group: Vec<(Segment, Option<f64>)> = placed
            .iter()
            .filter(|(_, t)| plateau_of(*t) == Some(k))
            .copied()
            .collect();
        let segs: Vec<Segment> = group.iter().map(|g| g.0).collect();
        let temps: Vec<f64> = group.iter().filter_map(|g| g.1).collect();
        let temp_c = (!temps.is_empty()).then(|| temps.iter().sum::<f64>() / temps.len() as f64);
        let at = At {
            plateau_c: Some(plateau_c),
            temp_c,
        };
        checks.extend(checks_at(samples, &segs, plan, c, tol, Some(at)));
    }
    for (seg, t) in placed.iter().filter(|(_, t)| plateau_of(*t).is_none()) {
        let at = At {
            plateau_c: None,
            temp_c: *t,
        };
        checks.extend(segment_checks(samples, &[*seg], plan, c, tol, Some(at)).0);
    }
    Verification { checks }
}
