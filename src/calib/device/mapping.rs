//! From a calibration to what a firmware can hold of it: the reduced models (fitted to the full
//! model at the plan's references, or re-fitted on the recording's segments) and the worst
//! error leaving the rest out costs at the plan's poses and rates.

use super::reduced::{cost, fit_pairs, from_full, plan_references, Cost, Holds, Pair, Reduced};
use crate::calib::core::correction::Correction;
use crate::calib::plan::Plan;

/// Where the written values come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// The full model is held whole.
    Full,
    /// Fitted by least squares to the full model at the plan's references.
    PlanReferences,
    /// Re-fitted by least squares on the recording's segments (the same the fit used).
    Recording,
}

/// What a firmware gets of one calibration, and what it costs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mapping {
    /// What the firmware keeps of the accelerometer and of the gyroscope.
    pub holds: (Holds, Holds),
    /// The accelerometer's reduced correction.
    pub accel: Reduced,
    /// The gyroscope's reduced correction.
    pub gyro: Reduced,
    /// The accelerometer's worst error at the plan's poses, m/s².
    pub accel_cost: Cost,
    /// The gyroscope's worst error at the plan's rates (and at rest), rad/s.
    pub gyro_cost: Cost,
    /// The plan has no rate steps: the gyroscope's cost is at ±100 °/s about each axis.
    pub nominal_rates: bool,
    /// Where the values come from.
    pub source: Source,
}

/// The mapping of `full` for a firmware holding `holds`, at `plan`'s references; with
/// `recording` (each triad's segment pairs) the reduced models are re-fitted on them, falling
/// back on the plan's references where the segments do not determine them.
pub fn map(
    full: &Correction,
    plan: &Plan,
    holds: (Holds, Holds),
    recording: Option<(&[Pair], &[Pair])>,
) -> Option<Mapping> {
    let refs = plan_references(plan);
    let accel_refs: Vec<_> = refs.accel.iter().map(|r| (*r, true)).collect();
    let reduce = |h: Holds, cal, refs: &[_], pairs: Option<&[Pair]>| -> Option<(Reduced, bool)> {
        if h == Holds::Full {
            return Some((super::reduced::Reduced::from_triad(cal), false));
        }
        if let Some(r) = pairs.and_then(|p| fit_pairs(p, h)) {
            return Some((r, true));
        }
        Some((from_full(cal, refs, h)?, false))
    };
    let (accel, a_rec) = reduce(holds.0, &full.accel, &accel_refs, recording.map(|r| r.0))?;
    let (gyro, g_rec) = reduce(holds.1, &full.gyro, &refs.gyro, recording.map(|r| r.1))?;
    let cost_of = |h: Holds, cal, red: &Reduced, r: Vec<_>| match h {
        Holds::Full => Cost {
            worst: 0.0,
            at: nalgebra::Vector3::zeros(),
        },
        _ => cost(cal, red, &r),
    };
    let accel_cost = cost_of(holds.0, &full.accel, &accel, refs.accel.clone());
    let gyro_cost = cost_of(
        holds.1,
        &full.gyro,
        &gyro,
        refs.gyro.iter().map(|r| r.0).collect(),
    );
    let source = match (holds.0, a_rec || g_rec) {
        (Holds::Full, _) => Source::Full,
        (_, true) => Source::Recording,
        (_, false) => Source::PlanReferences,
    };
    Some(Mapping {
        holds,
        accel,
        gyro,
        accel_cost,
        gyro_cost,
        nominal_rates: refs.nominal_rates,
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::sim::Truth;

    #[test]
    fn a_flight_stack_keeps_the_bias_and_pays_for_the_gyro_scale() {
        let t = Truth::random(5);
        let full = Correction::new(t.accel, t.gyro);
        let plan = Plan::preset("quick").unwrap();
        let m = map(&full, &plan, (Holds::OffsetScale, Holds::OffsetOnly), None).unwrap();
        assert_eq!(m.source, Source::PlanReferences);
        assert!((m.accel.offset - t.accel.bias().unwrap()).amax() < 1e-12);
        assert!((m.gyro.offset - t.gyro.bias().unwrap()).amax() < 1e-15);
        // Scale errors up to 3 % at 300 °/s: several °/s.
        assert!(m.gyro_cost.worst.to_degrees() > 1.0, "{:?}", m.gyro_cost);
        let whole = map(&full, &plan, (Holds::Full, Holds::Full), None).unwrap();
        assert_eq!((whole.accel_cost.worst, whole.source), (0.0, Source::Full));
    }
}
