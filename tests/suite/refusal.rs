//! Every degenerate plan is refused, naming what is missing and what it leaves undetermined.

use memscal::calib::core::axis::SignedAxis;
use memscal::calib::core::samples::{Sample, Samples};
use memscal::calib::estimate::fit::{fit, FitError, FitReport, FitSettings};
use memscal::calib::estimate::ls::ModelScope;
use memscal::calib::plan::coverage::Coverage;
use memscal::calib::plan::detect::detect;
use memscal::calib::plan::Plan;
use memscal::calib::sim::{simulate_plan, SimConfig, Truth};

fn session(plan: &Plan) -> Samples {
    simulate_plan(plan, &SimConfig::default(), Truth::random(5), 5, None)
}

fn fit_with(samples: &[Sample], plan: &Plan, coverage: Coverage) -> Result<FitReport, FitError> {
    let det = detect(samples, 200.0, plan);
    let settings = FitSettings {
        coverage,
        ..Default::default()
    };
    fit(samples, 200.0, &det.segments, plan, &settings)
}

fn refusal(r: Result<FitReport, FitError>) -> String {
    match r {
        Err(e) => e.to_string(),
        Ok(_) => panic!("a degenerate session was accepted"),
    }
}

fn short_plan() -> Plan {
    let mut p = Plan::quick();
    p.accelerometer.hold_s = 8.0;
    let g = p.gyroscope.as_mut().unwrap();
    g.hold_s = 4.0;
    g.rates_dps = vec![-200.0, -50.0, 100.0, 300.0];
    p
}

#[test]
fn each_missing_pose_is_refused_and_named() {
    let full = short_plan();
    for missing in SignedAxis::ALL {
        let mut recorded = full.clone();
        recorded.accelerometer.poses.retain(|p| *p != missing);
        let samples = session(&recorded);
        let msg = refusal(fit_with(&samples, &full, Coverage::Strict));
        let have = missing.opposite();
        let col = ["x", "y", "z"][missing.index];
        let others: Vec<String> = (0..3)
            .filter(|&i| i != missing.index)
            .map(|i| format!("m_{}{col}", ["x", "y", "z"][i]))
            .collect();
        let expect = format!(
            "pose {missing} missing: k_{col}, {}, {} rest on pose {have} alone",
            others[0], others[1]
        );
        assert!(msg.contains(&expect), "missing {missing}: {msg}");
        // With --allow-partial the same data is fitted, with the warning.
        let report = fit_with(&samples, &full, Coverage::Partial).unwrap();
        assert!(
            report.warnings.iter().any(|w| w.contains(&expect)),
            "{:?}",
            report.warnings
        );
    }
}

#[test]
fn a_missing_axis_pair_leaves_its_column_undetermined() {
    let full = short_plan();
    let mut recorded = full.clone();
    recorded.accelerometer.poses.retain(|p| p.index != 2);
    let samples = session(&recorded);
    for coverage in [Coverage::Strict, Coverage::Partial] {
        let msg = refusal(fit_with(&samples, &full, coverage));
        assert!(
            msg.contains("poses +z and -z missing: k_z, m_xz, m_yz are not determined"),
            "{msg}"
        );
    }
}

#[test]
fn three_poses_cannot_separate_offsets() {
    let mut plan = short_plan();
    plan.accelerometer.poses = vec![
        "+x".parse().unwrap(),
        "+y".parse().unwrap(),
        "+z".parse().unwrap(),
    ];
    plan.gyroscope = None;
    let samples = session(&plan);
    let msg = refusal(fit_with(&samples, &plan, Coverage::Partial));
    assert!(msg.contains("do not separate the offsets"), "{msg}");
}

#[test]
fn a_missing_mounting_is_refused_and_named() {
    let full = short_plan();
    let mut recorded = full.clone();
    recorded
        .gyroscope
        .as_mut()
        .unwrap()
        .mountings
        .retain(|m| m.index != 1);
    let samples = session(&recorded);
    for coverage in [Coverage::Strict, Coverage::Partial] {
        let msg = refusal(fit_with(&samples, &full, coverage));
        assert!(
            msg.contains("no rate step turns about the y axis: k_y, m_xy, m_zy are not determined"),
            "{msg}"
        );
    }
    let msg = refusal(fit_with(&samples, &full, Coverage::Strict));
    assert!(
        msg.contains("planned rate steps missing: +y -200 °/s"),
        "{msg}"
    );
}

#[test]
fn a_plan_without_rate_steps_estimates_the_gyro_bias_only() {
    let mut plan = short_plan();
    plan.gyroscope = None;
    let truth = Truth::random(5);
    let samples = session(&plan);
    let report = fit_with(&samples, &plan, Coverage::Strict).unwrap();
    assert_eq!(report.gyro.ls.scope, ModelScope::OffsetOnly);
    assert!(report.warnings.iter().any(|w| w.contains("only the bias")));
    // With T = I assumed, the offset is −(true T·b)… mapped through I: compare the bias.
    let b_true = truth.gyro.bias().unwrap();
    let b_fit = report.gyro.ls.cal.bias().unwrap();
    // Bias is the reading at rest: the fit sees it directly, to the noise level.
    assert!((b_fit - b_true).amax() < 5e-4, "{b_fit} vs {b_true}");
}

#[test]
fn a_mislabelled_segment_in_a_file_is_refused() {
    let plan = short_plan();
    let samples = session(&plan);
    let mut segs = detect(&samples, 200.0, &plan).segments;
    let k = segs
        .iter()
        .position(|s| s.kind.up().to_string() == "+y")
        .unwrap();
    segs[k].kind = memscal::calib::plan::segments::SegmentKind::Pose {
        pose: "-y".parse().unwrap(),
    };
    let msg = refusal(fit(&samples, 200.0, &segs, &plan, &FitSettings::default()));
    assert!(
        msg.contains(&format!(
            "segment {} (pose -y) reads +y up, expected -y up",
            k + 1
        )),
        "{msg}"
    );
}

#[test]
fn a_result_outside_the_sanity_limits_is_rejected_with_the_value() {
    let plan = short_plan();
    let mut truth = Truth::random(5);
    // A scale this far off is already caught by the detector (the pose reads 0.77 g);
    // a misalignment of 0.12 tilts the poses by only 7° and reaches the fit.
    truth.accel.corrected_from_raw[(0, 1)] = 0.12;
    let samples = simulate_plan(&plan, &SimConfig::default(), truth, 5, None);
    let det = detect(&samples, 200.0, &plan);
    let report = fit(
        &samples,
        200.0,
        &det.segments,
        &plan,
        &FitSettings::default(),
    )
    .unwrap();
    let rej: Vec<String> = report.rejections().iter().map(|r| r.to_string()).collect();
    assert!(!report.accepted());
    assert!(
        rej.iter().any(
            |r| r.contains("accelerometer: misalignment m_xy = 0.1") && r.contains("under 0.1")
        ),
        "{rej:?}"
    );
}
