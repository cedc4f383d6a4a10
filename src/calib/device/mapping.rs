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
    /// The attitudes the accelerometer's values are fitted and costed at.
    pub poses: Poses,
    /// Whether the file calibrated the accelerometer and the gyroscope: a triad it did not
    /// (`not_calibrated`) is mapped to nothing and never written.
    pub calibrated: (bool, bool),
}

/// The attitudes the accelerometer's reduced model is fitted and costed at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Poses {
    /// The plan's poses.
    Plan,
    /// The still windows' attitudes of a free session, from its recording.
    Windows,
    /// A plan with no poses (a free session without its recording): ±1 g along each axis.
    Nominal,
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
    map_parts(full, plan, holds, recording, (true, true))
}

/// [`map`] for a file that calibrated only some triads (`calibrated`: the accelerometer's and
/// the gyroscope's): a triad it did not is the identity at no cost, and never written. A plan
/// without poses (a free session) is fitted at its still windows' attitudes when `recording`
/// gives them, else at ±1 g along each axis ([`Poses`]).
pub fn map_parts(
    full: &Correction,
    plan: &Plan,
    holds: (Holds, Holds),
    recording: Option<(&[Pair], &[Pair])>,
    calibrated: (bool, bool),
) -> Option<Mapping> {
    let mut refs = plan_references(plan);
    let mut poses = Poses::Plan;
    if refs.accel.is_empty() {
        let windows: Vec<_> = recording
            .map(|r| r.0.iter().map(|p| p.reference).collect())
            .unwrap_or_default();
        poses = if windows.is_empty() {
            Poses::Nominal
        } else {
            Poses::Windows
        };
        refs.accel = if windows.is_empty() {
            let g = plan.gravity();
            (0..6)
                .map(|k| {
                    let mut v = nalgebra::Vector3::zeros();
                    v[k / 2] = if k % 2 == 0 { g } else { -g };
                    v
                })
                .collect()
        } else {
            windows
        };
    }
    let accel_refs: Vec<_> = refs.accel.iter().map(|r| (*r, true)).collect();
    let reduce = |h: Holds, cal, refs: &[_], pairs: Option<&[Pair]>, on: bool| {
        if !on {
            return Some((Reduced::identity(), false));
        }
        if h == Holds::Full {
            return Some((Reduced::from_triad(cal), false));
        }
        if let Some(r) = pairs.and_then(|p| fit_pairs(p, h)) {
            return Some((r, true));
        }
        Some((from_full(cal, refs, h)?, false))
    };
    let (accel, a_rec) = reduce(
        holds.0,
        &full.accel,
        &accel_refs,
        recording.map(|r| r.0),
        calibrated.0,
    )?;
    let (gyro, g_rec) = reduce(
        holds.1,
        &full.gyro,
        &refs.gyro,
        recording.map(|r| r.1),
        calibrated.1,
    )?;
    let none = Cost {
        worst: 0.0,
        at: nalgebra::Vector3::zeros(),
    };
    let cost_of = |h: Holds, cal, red: &Reduced, r: Vec<_>, on: bool| match h {
        _ if !on => none,
        Holds::Full => none,
        _ => cost(cal, red, &r),
    };
    let accel_cost = cost_of(
        holds.0,
        &full.accel,
        &accel,
        refs.accel.clone(),
        calibrated.0,
    );
    let gyro_cost = cost_of(
        holds.1,
        &full.gyro,
        &gyro,
        refs.gyro.iter().map(|r| r.0).collect(),
        calibrated.1,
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
        poses,
        calibrated,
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

    #[test]
    fn a_plan_without_poses_is_fitted_at_its_windows_or_along_the_axes() {
        let t = Truth::random(8);
        let full = Correction::new(t.accel, t.gyro);
        let plan = Plan::preset("free").unwrap();
        assert!(plan.accelerometer.poses.is_empty());
        let holds = (Holds::OffsetScale, Holds::OffsetOnly);
        let m = map(&full, &plan, holds, None).unwrap();
        assert_eq!(m.poses, Poses::Nominal);
        // Over ±g on each axis the LS offset is the bias, as for the six poses.
        assert!((m.accel.offset - t.accel.bias().unwrap()).amax() < 1e-12);
        // Windows in tilted attitudes: the pairs a recording gives, read through the full model.
        let g = plan.gravity();
        let dirs = [
            [0.3, 0.2, 0.93],
            [-0.7, 0.1, 0.7],
            [0.1, -0.9, 0.4],
            [0.5, 0.6, -0.6],
            [-0.2, -0.3, -0.93],
            [0.9, -0.3, 0.3],
        ];
        let pairs: Vec<Pair> = dirs
            .iter()
            .map(|d| {
                let r = nalgebra::Vector3::from(*d).normalize() * g;
                Pair {
                    raw: t.accel.invert(&r).unwrap(),
                    reference: r,
                    weight: 100.0,
                    still: true,
                }
            })
            .collect();
        let gp = [Pair {
            raw: t.gyro.bias().unwrap(),
            reference: nalgebra::Vector3::zeros(),
            weight: 100.0,
            still: true,
        }];
        let m = map(&full, &plan, holds, Some((&pairs, &gp))).unwrap();
        assert_eq!((m.poses, m.source), (Poses::Windows, Source::Recording));
        assert!((m.gyro.offset - t.gyro.bias().unwrap()).amax() < 1e-12);
        assert!(
            m.accel_cost.worst > 0.0 && m.accel_cost.worst < 0.2,
            "{:?}",
            m.accel_cost
        );
        // A triad the file did not calibrate is the identity, at no cost.
        let m = map_parts(&full, &plan, holds, None, (false, true)).unwrap();
        assert_eq!((m.accel, m.accel_cost.worst), (Reduced::identity(), 0.0));
    }
}
