//! Verification: a calibration applied to a fresh capture of the plan, each check against its
//! tolerance. Gravity-norm error per pose, rate error per step, residual bias of each triad.

pub mod checks;
#[cfg(test)]
mod tests_thermal;
pub mod unit;

pub use checks::*;
pub use unit::CheckUnit;

use crate::calib::core::correction::Correction;
use crate::calib::core::samples::Samples;
use crate::calib::plan::segments::Segment;
use crate::calib::plan::Plan;

/// What a calibrated unit must meet. Defaults suit a consumer MEMS unit on a fixture: about
/// Verify `correction` on `segments` of `samples` (raw readings) against the plan.
pub fn verify(
    samples: &Samples,
    segments: &[Segment],
    plan: &Plan,
    c: &Correction,
    tol: &Tolerances,
) -> Verification {
    if let Some(tp) = &plan.thermal {
        return crate::calib::thermal::verify::verify_plateaus(samples, segments, plan, tp, c, tol);
    }
    Verification {
        checks: checks_at(samples, segments, plan, c, tol, None),
    }
}

/// What a check on `plan` cannot see of a calibration, in words for its verdict: without rate
/// steps the unit is never turned, so the gyroscope's scales and misalignments are not checked
/// (its bias at rest is). `None` when the plan turns the unit.
pub fn not_checked(plan: &Plan) -> Option<&'static str> {
    let turned = plan
        .gyroscope
        .as_ref()
        .is_some_and(|g| !g.rates_dps.is_empty());
    (!turned && plan.free.is_none()).then_some(
        "the gyroscope's scales and misalignments (the poses hold the unit still; only the rate \
         table's steps turn it)",
    )
}

impl Verification {
    /// [`Verification::verdict`], and what the plan checked on could not see
    /// ([`not_checked`]): "PASS on 12 of 12 measured checks; not checked: the gyroscope's
    /// scales and misalignments (…)".
    pub fn verdict_on(&self, plan: &Plan) -> String {
        match not_checked(plan) {
            Some(what) => format!("{}; not checked: {what}", self.verdict()),
            None => self.verdict(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::core::axis::SignedAxis;
    use crate::calib::core::model::TriadCalibration;
    use crate::calib::core::samples::{Sample, Samples};
    use crate::calib::plan::segments::{planned, SegmentKind};
    use nalgebra::Vector3;

    /// The six poses of a perfect unit, each 50 samples of exactly g along its axis: every
    /// check of a pose passes by construction, and the quick plan's rate steps are absent.
    fn six_poses(plan: &Plan) -> (Samples, Vec<Segment>) {
        let mut samples = Samples::new();
        let mut segments = Vec::new();
        for pose in SignedAxis::ALL {
            let start = samples.len();
            for k in 0..50 {
                samples.push_sample(Sample {
                    t_s: (start + k) as f64 * 0.01,
                    accel: pose.unit() * plan.gravity(),
                    gyro: Vector3::zeros(),
                });
            }
            segments.push(Segment {
                kind: SegmentKind::Pose { pose },
                start,
                end: samples.len(),
            });
        }
        (samples, segments)
    }

    #[test]
    fn steps_not_captured_are_not_measured_and_the_verdict_says_so() {
        let plan = Plan::quick();
        let (samples, segments) = six_poses(&plan);
        let id = TriadCalibration::identity();
        let v = verify(
            &samples,
            &segments,
            &plan,
            &Correction::new(id, id),
            &Tolerances::default(),
        );
        let steps = planned(&plan).iter().filter(|k| !k.is_pose()).count();
        assert_eq!(v.not_measured().len(), steps);
        assert!(v.failures().is_empty(), "{:?}", v.failures());
        assert!(v.passed() && !v.complete());
        // 6 gravity norms, 3 accelerometer and 3 gyroscope biases.
        assert_eq!(
            v.verdict(),
            "PASS on 12 of 12 measured checks; rate steps not measured"
        );
        let missing = v.not_measured()[0].to_string();
        assert!(
            missing.contains("not measured") && !missing.contains("FAIL"),
            "{missing}"
        );
        // One pose gone too: counted against the poses planned.
        let (samples, mut segments) = six_poses(&plan);
        segments.pop();
        let v = verify(
            &samples,
            &segments,
            &plan,
            &Correction::new(id, id),
            &Tolerances::default(),
        );
        assert!(v
            .verdict()
            .ends_with("1 of 6 poses not measured, rate steps not measured"));
        let json = serde_json::to_value(&v).unwrap();
        let gone = json["checks"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["kind"] == "missing")
            .unwrap();
        assert_eq!(gone["of"], "pose");
        assert!(gone["value"].is_null() && gone["pass"] == false);
    }

    #[test]
    fn a_check_on_the_poses_alone_says_the_gyroscopes_scales_were_not_checked() {
        let quick = Plan::quick();
        let mut poses = quick.clone();
        poses.gyroscope = None;
        let (samples, segments) = six_poses(&poses);
        let id = TriadCalibration::identity();
        let v = verify(
            &samples,
            &segments,
            &poses,
            &Correction::new(id, id),
            &Tolerances::default(),
        );
        // Every check made passes, none is missing: the verdict alone would read as whole.
        assert_eq!(v.verdict(), "PASS: all 12 checks within tolerance");
        assert_eq!(
            v.verdict_on(&poses),
            "PASS: all 12 checks within tolerance; not checked: the gyroscope's scales and \
             misalignments (the poses hold the unit still; only the rate table's steps turn it)"
        );
        // A plan that turns the unit checks them (or says its steps were not measured).
        assert_eq!(not_checked(&quick), None);
        assert_eq!(v.verdict_on(&quick), v.verdict());
    }

    #[test]
    fn tally_words_by_hand() {
        let mut t = Tally::default();
        assert_eq!(t.text(), "NOT MEASURED: no check could be made");
        assert!(!t.passed());
        t.add(CheckKind::GravityNorm, Outcome::Pass);
        t.add(CheckKind::RateError { rate_dps: 50.0 }, Outcome::Fail);
        assert_eq!(t.text(), "FAIL: 1 of 2 checks out of tolerance");
        t.add(
            CheckKind::Missing {
                of: Planned::RateStep,
            },
            Outcome::NotMeasured,
        );
        assert_eq!(
            t.text(),
            "FAIL: 1 of 2 measured checks out of tolerance; 1 of 2 rate steps not measured"
        );
        assert_eq!(Outcome::of(Some(f64::NAN), 1.0), Outcome::Fail);
        assert_eq!(Outcome::of(Some(-1.0), 1.0), Outcome::Pass);
        assert_eq!(Outcome::of(None, 1.0), Outcome::NotMeasured);
    }
}
