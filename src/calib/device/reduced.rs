//! The reduced model `corrected = (raw − o) ⊙ s` (ArduPilot's and PX4's form), fitted by least
//! squares, and its cost against the full model `corrected = T · raw + c`.

use crate::calib::core::model::TriadCalibration;
use crate::calib::plan::Plan;
use nalgebra::{Matrix3, Vector3};

/// What a firmware keeps of one triad's correction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Holds {
    /// The whole 12-parameter model (memscal's own command set).
    Full,
    /// Three offsets and three per-axis scales (ArduPilot's and PX4's accelerometer).
    OffsetScale,
    /// Three offsets only (the flight stacks' gyroscope, WitMotion's registers).
    OffsetOnly,
}

impl Holds {
    /// The parameters left out, in words, for the plan printed before a write.
    pub fn left_out(self) -> &'static str {
        match self {
            Holds::Full => "nothing",
            Holds::OffsetScale => "the six misalignments",
            Holds::OffsetOnly => "the three scale factors and the six misalignments",
        }
    }
}

/// One triad's reduced correction: `corrected = (raw − offset) ⊙ scale`, SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reduced {
    /// `o`, subtracted from the raw reading first (m/s² or rad/s): the raw reading at zero input.
    pub offset: Vector3<f64>,
    /// `s`, multiplied per axis after the offset (1 for a perfect axis).
    pub scale: Vector3<f64>,
}

impl Reduced {
    /// The correction that changes nothing.
    pub fn identity() -> Reduced {
        Reduced {
            offset: Vector3::zeros(),
            scale: Vector3::repeat(1.0),
        }
    }

    /// The corrected value of a raw reading.
    pub fn apply(&self, raw: &Vector3<f64>) -> Vector3<f64> {
        (raw - self.offset).component_mul(&self.scale)
    }

    /// The same correction in the file's form: `T = diag(s)`, `c = −s ⊙ o`.
    pub fn as_triad(&self) -> TriadCalibration {
        TriadCalibration {
            corrected_from_raw: Matrix3::from_diagonal(&self.scale),
            offset: -self.offset.component_mul(&self.scale),
        }
    }

    /// What a reduced correction read from a device means in the full form (for `device read`).
    pub fn from_triad(cal: &TriadCalibration) -> Reduced {
        let scale = cal.corrected_from_raw.diagonal();
        Reduced {
            offset: -cal.offset.component_div(&scale),
            scale,
        }
    }
}

/// A raw mean and what a perfect triad reads there (a segment, or a planned pose or rate).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pair {
    /// The raw reading's mean, SI.
    pub raw: Vector3<f64>,
    /// The reference, SI.
    pub reference: Vector3<f64>,
    /// How many samples it stands for (its weight; 1 for a planned reference).
    pub weight: f64,
    /// Whether the unit was still (a pose): the only pairs an offset-only gyro is fitted on.
    pub still: bool,
}

/// The least-squares reduced model on `pairs`, per axis: `r_i = s_i (u_i − o_i)` (both fitted,
/// [`Holds::OffsetScale`]) or `r_i = u_i − o_i` over the still pairs ([`Holds::OffsetOnly`]: the
/// reading at rest, so that the unit reads zero there, whatever its scale error). `None` when
/// the pairs do not determine it (an axis seen at one value only, or no still pair).
pub fn fit_pairs(pairs: &[Pair], holds: Holds) -> Option<Reduced> {
    let mut out = Reduced::identity();
    for i in 0..3 {
        let used: Vec<&Pair> = match holds {
            Holds::OffsetOnly => pairs.iter().filter(|p| p.still).collect(),
            _ => pairs.iter().collect(),
        };
        let w: f64 = used.iter().map(|p| p.weight).sum();
        if used.is_empty() || w <= 0.0 {
            return None;
        }
        let mu = used.iter().map(|p| p.weight * p.raw[i]).sum::<f64>() / w;
        let mr = used.iter().map(|p| p.weight * p.reference[i]).sum::<f64>() / w;
        if holds == Holds::OffsetOnly {
            out.offset[i] = mu - mr;
            continue;
        }
        let suu: f64 = used
            .iter()
            .map(|p| p.weight * (p.raw[i] - mu).powi(2))
            .sum();
        let sur: f64 = used
            .iter()
            .map(|p| p.weight * (p.raw[i] - mu) * (p.reference[i] - mr))
            .sum();
        if suu <= 1e-12 * w * (1.0 + mu * mu) {
            return None;
        }
        let a = sur / suu;
        if !(a.is_finite() && a.abs() > 1e-6) {
            return None;
        }
        // r = a u + d with d = mr − a mu; s = a, o = −d / a.
        out.scale[i] = a;
        out.offset[i] = mu - mr / a;
    }
    Some(out)
}

/// The references the plan puts the unit through: its poses (gravity up each planned axis) and
/// rate steps (each mounting at each rate, and zero rate in every pose), SI. A plan with no rate
/// steps is given ±100 °/s about each axis for the gyroscope's cost (`nominal_rates` true).
pub fn plan_references(plan: &Plan) -> PlanReferences {
    let g = plan.gravity();
    let accel: Vec<Vector3<f64>> = plan
        .accelerometer
        .poses
        .iter()
        .map(|p| p.unit() * g)
        .collect();
    let mut gyro: Vec<(Vector3<f64>, bool)> = vec![(Vector3::zeros(), true)];
    let mut nominal_rates = false;
    match &plan.gyroscope {
        Some(gp) => {
            for m in &gp.mountings {
                for r in &gp.rates_dps {
                    gyro.push((m.unit() * r.to_radians(), false));
                }
            }
        }
        None => {
            nominal_rates = true;
            for i in 0..3 {
                for sign in [-1.0, 1.0] {
                    let mut v = Vector3::zeros();
                    v[i] = sign * 100f64.to_radians();
                    gyro.push((v, false));
                }
            }
        }
    }
    PlanReferences {
        accel,
        gyro,
        nominal_rates,
    }
}

/// The references of [`plan_references`].
#[derive(Clone, Debug, PartialEq)]
pub struct PlanReferences {
    /// Specific force in each planned pose, m/s².
    pub accel: Vec<Vector3<f64>>,
    /// Angular rate of each rate step, rad/s, with whether it is still (zero rate in a pose).
    pub gyro: Vec<(Vector3<f64>, bool)>,
    /// The plan has no rate steps: the gyroscope's rates are a nominal ±100 °/s per axis.
    pub nominal_rates: bool,
}

/// The best reduced model for the full one `full` at `refs` (each reference `r` read as
/// `u = T⁻¹ (r − c)`): the least squares of [`fit_pairs`]. For the gyroscope (offsets only) that is
/// its bias, the raw reading at rest. `None` when `T` is singular or the references do not
/// determine it.
pub fn from_full(
    full: &TriadCalibration,
    refs: &[(Vector3<f64>, bool)],
    holds: Holds,
) -> Option<Reduced> {
    if holds == Holds::Full {
        return None;
    }
    let pairs: Option<Vec<Pair>> = refs
        .iter()
        .map(|(r, still)| {
            Some(Pair {
                raw: full.invert(r)?,
                reference: *r,
                weight: 1.0,
                still: *still,
            })
        })
        .collect();
    fit_pairs(&pairs?, holds)
}

/// The error a reduced model leaves at the references, against the full model's correction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cost {
    /// The largest `|reduced(u) − full(u)|` over the references, SI.
    pub worst: f64,
    /// The reference where it is largest, SI.
    pub at: Vector3<f64>,
}

/// The worst error of `reduced` against `full` over `refs` (each reference read through the full
/// model's sensor form). Zero for no reference.
pub fn cost(full: &TriadCalibration, reduced: &Reduced, refs: &[Vector3<f64>]) -> Cost {
    let mut worst = Cost {
        worst: 0.0,
        at: Vector3::zeros(),
    };
    for r in refs {
        let Some(u) = full.invert(r) else { continue };
        let e = (reduced.apply(&u) - full.apply(&u)).norm();
        if e > worst.worst {
            worst = Cost { worst: e, at: *r };
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::core::model::Params;

    fn full() -> TriadCalibration {
        let p = Params::from_column_slice(&[
            1.02, 0.99, 1.01, 0.004, -0.003, 0.002, 0.005, -0.006, 0.003, 0.12, -0.25, 0.08,
        ]);
        TriadCalibration::from_params(&p)
    }

    #[test]
    fn a_diagonal_model_is_held_exactly() {
        let mut cal = full();
        let d = cal.corrected_from_raw.diagonal();
        cal.corrected_from_raw = Matrix3::from_diagonal(&d);
        let plan = Plan::preset("quick").unwrap();
        let refs: Vec<_> = plan_references(&plan)
            .accel
            .into_iter()
            .map(|r| (r, true))
            .collect();
        let red = from_full(&cal, &refs, Holds::OffsetScale).unwrap();
        assert!((red.scale - d).amax() < 1e-12);
        // o = −c / s by hand.
        assert!((red.offset - (-cal.offset.component_div(&d))).amax() < 1e-12);
        let c = cost(&cal, &red, &refs.iter().map(|r| r.0).collect::<Vec<_>>());
        assert!(c.worst < 1e-12, "{c:?}");
    }

    #[test]
    fn six_poses_give_the_bias_as_offset_and_the_cost_of_the_misalignment() {
        let cal = full();
        let plan = Plan::preset("quick").unwrap();
        let refs: Vec<_> = plan_references(&plan)
            .accel
            .into_iter()
            .map(|r| (r, true))
            .collect();
        let red = from_full(&cal, &refs, Holds::OffsetScale).unwrap();
        // Over symmetric poses the LS offset is the mean raw reading: the bias −T⁻¹ c.
        let b = cal.bias().unwrap();
        assert!((red.offset - b).amax() < 1e-12, "{:?} {:?}", red.offset, b);
        assert!((red.scale - cal.scale_factors()).amax() < 1e-3);
        let c = cost(&cal, &red, &refs.iter().map(|r| r.0).collect::<Vec<_>>());
        // About g × the largest row of misalignment (0.006 + 0.003) ≈ 0.06 m/s².
        assert!(c.worst > 0.02 && c.worst < 0.12, "{c:?}");
    }

    #[test]
    fn the_gyro_offset_is_the_reading_at_rest() {
        let cal = full();
        let plan = Plan::preset("quick").unwrap();
        let refs = plan_references(&plan).gyro;
        let red = from_full(&cal, &refs, Holds::OffsetOnly).unwrap();
        assert!((red.offset - cal.bias().unwrap()).amax() < 1e-15);
        assert_eq!(red.scale, Vector3::repeat(1.0));
        assert_eq!(red.apply(&cal.bias().unwrap()), Vector3::zeros());
    }

    #[test]
    fn pairs_that_do_not_determine_the_scale_are_refused() {
        let p = Pair {
            raw: Vector3::new(0.1, 0.2, 9.8),
            reference: Vector3::new(0.0, 0.0, 9.8),
            weight: 10.0,
            still: true,
        };
        assert!(fit_pairs(&[p, p], Holds::OffsetScale).is_none());
        let o = fit_pairs(&[p], Holds::OffsetOnly).unwrap();
        assert!((o.offset - Vector3::new(0.1, 0.2, 0.0)).amax() < 1e-12);
    }

    #[test]
    fn the_file_form_round_trips() {
        let r = Reduced {
            offset: Vector3::new(0.1, -0.2, 0.3),
            scale: Vector3::new(1.01, 0.98, 1.0),
        };
        let back = Reduced::from_triad(&r.as_triad());
        assert!((back.offset - r.offset).amax() < 1e-15);
        let u = Vector3::new(1.0, 2.0, 3.0);
        assert!((r.as_triad().apply(&u) - r.apply(&u)).amax() < 1e-15);
    }
}
