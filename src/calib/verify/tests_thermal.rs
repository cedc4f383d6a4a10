//! `verify` on a chamber plan: each check names its plateau (the per-plateau checks are
//! calib::thermal::verify's; tested here, through the entry every caller uses).

use crate::calib::core::axis::SignedAxis;
use crate::calib::core::correction::Correction;
use crate::calib::core::model::TriadCalibration;
use crate::calib::core::samples::{Mag, Reading, Samples};
use crate::calib::plan::segments::Segment;
use crate::calib::plan::segments::SegmentKind;
use crate::calib::plan::thermal::ThermalPlan;
use crate::calib::plan::Plan;
use crate::calib::verify::checks::Tolerances;
use crate::calib::verify::{verify, CheckKind};
use nalgebra::Vector3;

/// Exact readings of a perfect unit: poses `+z`, `-z` at 0 °C, `+z` only at 50 °C, and one
/// pose at 30 °C on no plateau.
#[test]
fn each_check_names_its_plateau_and_what_is_missing_there() {
    let mut plan = Plan::quick();
    plan.gyroscope = None;
    plan.accelerometer.poses = vec![SignedAxis::new(2, true), SignedAxis::new(2, false)];
    plan.thermal = Some(Box::new(ThermalPlan::new(vec![0.0, 50.0])));
    let g = plan.gravity();
    let mut samples = Samples::new();
    let mut segments = Vec::new();
    for (up, temp_c) in [(true, 0.0), (false, 0.2), (true, 50.0), (true, 30.0)] {
        let pose = SignedAxis::new(2, up);
        let start = samples.len();
        samples.extend((0..20).map(|k| Reading {
            t_s: (start + k) as f64 * 0.01,
            accel: pose.unit() * g,
            gyro: Vector3::zeros(),
            temp_c,
            mag: Mag::NONE,
        }));
        segments.push(Segment {
            kind: SegmentKind::Pose { pose },
            start,
            end: samples.len(),
        });
    }
    let id = TriadCalibration::identity();
    let v = verify(
        &samples,
        &segments,
        &plan,
        &Correction::new(id, id),
        &Tolerances::default(),
    );
    let named = |name: &str| v.checks.iter().find(|c| c.name == name);
    let hot = named("pose +z at 50 °C: gravity norm error").expect("named by plateau");
    assert_eq!(hot.at.and_then(|a| a.plateau_c), Some(50.0));
    assert!(hot.pass);
    let cold = named("pose -z at 0 °C: gravity norm error").unwrap();
    // The mean of 0 °C and 0.2 °C, each carried in single precision (0.2f32 is 3e-9 off).
    assert!((cold.at.unwrap().temp_c.unwrap() - 0.1).abs() < 1e-8);
    // -z was not held at 50 °C: missing there, and only there.
    let gone: Vec<_> = v
        .checks
        .iter()
        .filter(|c| matches!(c.kind, CheckKind::Missing { .. }))
        .map(|c| (c.name.as_str(), c.at.and_then(|a| a.plateau_c)))
        .collect();
    assert_eq!(gone, [("pose -z at 50 °C: not in the capture", Some(50.0))]);
    // The ± pair at 0 °C gives a bias check there; 50 °C has no pair.
    assert!(named("accelerometer residual bias z at 0 °C").is_some());
    assert!(named("accelerometer residual bias z at 50 °C").is_none());
    let off = named("pose +z at 30.0 °C: gravity norm error").expect("on no plateau");
    assert_eq!(off.at.unwrap().plateau_c, None);
    let json = serde_json::to_value(&v).unwrap();
    assert_eq!(json["checks"][0]["at"]["plateau_c"], 0.0);
    assert_eq!(json["checks"][0]["kind"], "gravity_norm");
}
