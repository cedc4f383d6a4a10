//! Automatic segments against the simulator's ground truth of where each hold was.

use memscal::calib::core::axis::SignedAxis;
use memscal::calib::estimate::fit::{fit, FitSettings};
use memscal::calib::plan::detect::detect;
use memscal::calib::plan::segments::SegmentKind;
use memscal::calib::plan::Plan;
use memscal::calib::sim::{
    hold_segments, plan_script, simulate_steps, Command, SimConfig, Step, Truth,
};

#[test]
fn finds_every_hold_of_a_shuffled_moving_session_inside_its_true_interval() {
    let plan = Plan::quick();
    for seed in [3u64, 4] {
        let script = plan_script(&plan, Some(seed));
        let (samples, holds) = simulate_steps(
            &plan,
            &SimConfig::default(),
            Truth::random(seed),
            seed,
            script,
        );
        let det = detect(&samples, 200.0, &plan);
        let expected = hold_segments(&holds);
        assert_eq!(
            det.segments.len(),
            expected.len(),
            "seed {seed}: {:#?}",
            det.rejected
        );
        for (seg, hold) in det.segments.iter().zip(&expected) {
            assert_eq!(seg.kind, hold.kind, "seed {seed}");
            // Never motion or spin-up: every used sample lies inside the settled hold.
            assert!(
                seg.start >= hold.start && seg.end <= hold.end,
                "{seg:?} outside {hold:?}"
            );
            // And most of the hold is used (0.5 s trimmed at each end, a block at most more).
            assert!(
                seg.len() as f64 >= (hold.end - hold.start) as f64 - 1.6 * 200.0,
                "{seg:?} of {hold:?}"
            );
        }
        // The shuffled order is the order found.
        let poses: Vec<SignedAxis> = det
            .segments
            .iter()
            .filter_map(|s| {
                if let SegmentKind::Pose { pose } = s.kind {
                    Some(pose)
                } else {
                    None
                }
            })
            .collect();
        let planned: Vec<SignedAxis> = expected
            .iter()
            .filter_map(|h| {
                if let SegmentKind::Pose { pose } = h.kind {
                    Some(pose)
                } else {
                    None
                }
            })
            .collect();
        assert_eq!(poses, planned);
        assert_ne!(
            poses, plan.accelerometer.poses,
            "seed {seed} did not shuffle"
        );
    }
}

#[test]
fn a_pose_held_twice_is_kept_and_flagged_and_short_pauses_and_tilts_are_not_used() {
    let mut plan = Plan::quick();
    plan.gyroscope = None;
    let pose = |s: &str, hold_s: f64| Step {
        command: Command::Pose(s.parse().unwrap()),
        hold_s,
    };
    let mut script: Vec<Step> = plan_script(&plan, None);
    script.insert(2, pose("+z", 1.5)); // a short pause while handling: too short to count
    script.push(pose("+x", 20.0)); // held again
    let (samples, _) = simulate_steps(&plan, &SimConfig::default(), Truth::random(9), 9, script);
    let det = detect(&samples, 200.0, &plan);
    assert_eq!(det.segments.len(), 7, "{:#?}", det.rejected);
    let report = fit(
        &samples,
        200.0,
        &det.segments,
        &plan,
        &FitSettings::default(),
    )
    .unwrap();
    assert!(
        report
            .warnings
            .iter()
            .any(|w| w.contains("pose +x held twice (segments 1 and 7)")),
        "{:?}",
        report.warnings
    );
}

#[test]
fn a_tilted_still_interval_is_rejected_with_its_angle() {
    let mut plan = Plan::quick();
    plan.gyroscope = None;
    let config = SimConfig::default();
    // Put the unit still on an edge: +x and +z both 45° from up. The simulator has no such
    // command, so fake it by a pose on a unit whose accelerometer is rotated 45° about y.
    let mut truth = Truth::random(2);
    let c = std::f64::consts::FRAC_1_SQRT_2;
    truth.accel.corrected_from_raw = nalgebra::Matrix3::new(c, 0.0, c, 0.0, 1.0, 0.0, -c, 0.0, c);
    truth.accel.offset = nalgebra::Vector3::zeros();
    let (samples, _) = simulate_steps(
        &plan,
        &config,
        truth,
        2,
        vec![Step {
            command: Command::Pose("+z".parse().unwrap()),
            hold_s: 20.0,
        }],
    );
    let det = detect(&samples, 200.0, &plan);
    assert!(det.segments.is_empty());
    assert!(
        det.rejected
            .iter()
            .any(|r| r.reason.to_string().contains("tilted 45.0°")),
        "{:?}",
        det.rejected
    );
}

/// A chamber session whose table stops dead (within one sample) after the last rate
/// step of a plateau, the stop on a stillness window's block boundary, then 150 s still while
/// the chamber moves on. The step and the still are two holds, and the session is fitted.
#[test]
fn a_dead_stop_on_a_block_boundary_before_the_chamber_soak_keeps_the_step() {
    use memscal::calib::sim::thermal::{chamber_script, Chamber, ChamberSpec, ThermalTruth};
    use memscal::calib::sim::{Session, SimImu};
    use memscal::calib::thermal::calibrate;
    let plan = Plan::from_toml(
        "name = 'chamber'\n[accelerometer]\nposes = ['+x','-x','+y','-y','+z','-z']\nhold_s = 4.0\n\
         [gyroscope]\nmountings = ['+x','+y','+z']\nrates_dps = [-300.0, -100.0, 100.0, 300.0]\n\
         hold_s = 3.0\n[thermal]\ntemperatures_c = [-10.0, 10.0, 25.0, 40.0, 60.0]\n",
    )
    .unwrap();
    let tp = plan.thermal.clone().unwrap();
    let rate = 50.0;
    let config = SimConfig {
        rate_hz: rate,
        table_accel_dps2: 1e9,
        ..SimConfig::default()
    };
    let unit = 7u64;
    let imu = SimImu::new(config, Truth::random(unit), unit).with_thermal(
        Chamber::new(ChamberSpec::default(), 25.0),
        ThermalTruth::random(unit),
    );
    let steps = chamber_script(&plan, &tp.temperatures_c, 150.0, None);
    let all: memscal::calib::core::samples::Samples = Session::new(imu, steps).collect();
    // The stops: a sample still turning at 300 °/s, the next one still.
    let stops: Vec<usize> = (1..all.len())
        .filter(|&k| all[k - 1].gyro.norm().to_degrees() > 250.0 && all[k].gyro.norm() < 0.09)
        .collect();
    // The first plateau's last stop (+z up, before the second plateau's soak): on a block
    // boundary (a window of 1 s is 4 blocks of 12 samples at 50 Hz) once the lead is cut.
    let block = (plan.detection.window_s * rate) as usize / 4;
    let stop = *stops
        .iter()
        .find(|&&k| {
            all.get(k..k + (100.0 * rate) as usize)
                .is_some_and(|p| p.iter().all(|s| s.gyro.norm() < 0.09))
        })
        .expect("a stop before a soak");
    let samples = &all.range(stop % block..all.len());
    assert_eq!((stop - stop % block) % block, 0);
    let det = detect(samples, rate, &plan);
    let rates = det
        .segments
        .iter()
        .filter(|s| matches!(s.kind, SegmentKind::Rate { .. }))
        .count();
    assert_eq!(rates, 5 * 12, "{:#?}", det.rejected);
    // No hold with a rate step in it is refused as a drift (the chamber's ramps drift the bias
    // by under a °/s over a soak, and those soaks are rejected as before).
    assert!(
        !det.rejected.iter().any(|r| matches!(
            r.reason,
            memscal::calib::plan::detect::Unusable::Drifts { drift_dps } if drift_dps > 10.0
        )),
        "{:#?}",
        det.rejected
    );
    let report = calibrate(
        samples,
        rate,
        &det.segments,
        &plan,
        &tp,
        &FitSettings::default(),
    );
    assert!(report.is_ok(), "{:?}", report.err());
}
