//! The oscillating table's step driven like a technician would (egui_kittest, no window), on the
//! live simulated unit (seeded, white noise and quantisation on, 1000 Hz): the poses, the rate
//! steps, each oscillation by the page's own button, Results' Bode plot, the export, and the
//! exported frequency response against the simulated gyro's known dynamics, worked out here by
//! hand from its delay, natural frequency and damping.
//!
//! For time the live plan has four frequencies (2, 10, 40 and 80 Hz) of 4 s each per mounting,
//! not the eight of 8 s; the two ends of the band are among them.

use crate::calib::core::axis::SignedAxis;
use crate::calib::dynamic::freqresp::LowPassModel;
use crate::calib::plan::segments::SegmentKind;
use crate::calib::plan::DynamicPlan;
use crate::calib::sim::dynamic::tests::truth_response;
use crate::calib::sim::Truth;
use crate::gui::app::App;
use crate::gui::state::session::FitState;
use crate::gui::state::settings::{Preset, Settings};
use crate::gui::state::wizard::Step;
use crate::gui::tests::{click, until};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;

fn settings(rate_hz: f64) -> Settings {
    Settings {
        sim_rate_hz: rate_hz,
        preset: Preset::Custom,
        pose_hold_s: 4.0,
        rate_hold_s: 3.0,
        rates_dps: "-200 -50 50 200".into(),
        dynamic: Some(Box::new(DynamicPlan {
            frequencies_hz: vec![2.0, 10.0, 40.0, 80.0],
            amplitude_dps: 100.0,
            hold_s: 4.0,
            ..DynamicPlan::example()
        })),
        ..Settings::default()
    }
}

fn harness(st: Settings, speed: f64) -> Harness<'static, App> {
    crate::gui::tests::harness_with(st, speed)
}

fn pose_captured(app: &App, pose: SignedAxis) -> bool {
    let kind = SegmentKind::Pose { pose };
    app.session.tracker.captured.iter().any(|s| s.kind == kind)
}

/// The −3 dB frequency of a simulated gyro axis, by bisection on its true gain.
fn truth_bandwidth(m: &LowPassModel) -> f64 {
    let (mut lo, mut hi) = (1e-3, 50.0 * m.natural_hz);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if truth_response(m, mid).norm() > 0.5f64.sqrt() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Connect, start, every pose and every rate step, on to the oscillating table.
fn to_the_table(h: &mut Harness<'static, App>) {
    click(h, "Connect");
    assert_eq!(h.state().step(), Step::Plan);
    h.get_by_label_contains("Oscillating table: +x, +y, +z up; 2, 10, 40, 80 Hz");
    click(h, "Start the poses");
    assert_eq!(h.state().step(), Step::Poses);
    assert!(h.state().session.plan.dynamic.is_some());
    for p in SignedAxis::ALL {
        click(h, &format!("Place {p} up"));
        until(h, 30.0, &format!("pose {p}"), |a| pose_captured(a, p));
    }
    click(h, "Next: gyroscope");
    click(h, "Run the remaining steps");
    until(h, 90.0, "every rate step", |a| a.session.rates_complete());
    until(h, 20.0, "the table stopped", |a| !a.session.table_turning());
    h.step();
    click(h, "Next: oscillating table");
    assert_eq!(h.state().step(), Step::Dynamic);
}

#[test]
fn the_oscillating_table_on_the_live_unit_exports_the_simulated_response() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(settings(1000.0), 40.0);
    to_the_table(&mut h);
    h.get_by_label("4b Dynamic (oscillating table)");
    h.get_by_label_contains("0 of 12 oscillations captured");
    h.get_by_label_contains("Mount the unit with +x up, oscillate at 2 Hz, ±100 °/s, for ");
    h.get_by_label_contains("4 s of whole cycles kept after the settling");
    // Each oscillation by the page's button, one at a time, in the plan's order.
    let mut saw_under_way = false;
    for k in 1..=12 {
        click(&mut h, "Oscillate the simulated table");
        until(&mut h, 60.0, &format!("oscillation {k}"), |a| {
            saw_under_way |= a.session.dynstep.under_way.is_some();
            a.session.dynstep.captured.len() >= k
        });
        let last = h.state().session.dynstep.captured[k - 1];
        let d = h.state().session.plan.dynamic.clone().unwrap();
        let (m, f) = (d.mountings[(k - 1) / 4], d.frequencies_hz[(k - 1) % 4]);
        assert_eq!((last.mounting, last.planned_hz), (m, f), "oscillation {k}");
        // Whole cycles, at least the planned hold.
        assert!(last.cycles as f64 >= 4.0 * f - 1e-9, "{last:?}");
    }
    assert!(
        saw_under_way,
        "the page never showed an oscillation under way"
    );
    h.get_by_label_contains("12 of 12 oscillations captured");
    h.get_by_label("All oscillations captured.");
    until(&mut h, 20.0, "the table at rest", |a| {
        !a.session.table_oscillating()
    });
    click(&mut h, "Next: results");
    assert_eq!(h.state().step(), Step::Results);
    until(&mut h, 60.0, "the fit", |a| {
        !matches!(a.session.fit, FitState::Running(_) | FitState::Idle)
    });
    h.step();
    h.step();
    assert!(
        h.state().session.fit_accepted(),
        "{:?}",
        h.state().session.log
    );
    h.get_by_label_contains("Frequency response (oscillating table)");
    h.get_by_label_contains("gain and phase against the table's recorded rate");
    for axis in ["x", "y", "z"] {
        h.get_by_label_contains(&format!("gyro {axis}: −3 dB at"));
    }
    click(&mut h, "Next: export");
    h.state_mut().settings.export_dir = dir.path().display().to_string();
    h.step();
    click(&mut h, "Write the files");
    let exported = h.state().session.exported.clone();
    assert_eq!(exported.len(), 4, "{:?}", h.state().session.error);
    let cal: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&exported[0]).unwrap()).unwrap();
    check_response(&cal);
    check_static(&cal);
    // The recording carries the table's column, so `memscal fit` can measure the phase again.
    let rec =
        crate::io::recording::read_csv_file(std::path::Path::new(&exported[1]), None).unwrap();
    assert!(rec
        .table_dps
        .is_some_and(|t| t.iter().any(|v| v.abs() > 90.0)));
}

/// The exported `gyroscope.frequency_response` against the simulated gyro's dynamics, with the
/// issue's tolerances: gain 0.5 %, phase 0.5°, delay 0.1 ms, bandwidth 3 %.
fn check_response(cal: &serde_json::Value) {
    let fr = &cal["gyroscope"]["frequency_response"];
    assert_eq!(fr["reference"], "table_dps");
    let freqs: Vec<f64> = fr["frequency_hz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(freqs, vec![2.0, 10.0, 40.0, 80.0]);
    let truth = crate::gui::state::dynamic::sim_dynamics();
    // Worst |error| of gain (relative), phase (°), delay (ms), bandwidth (relative).
    let mut worst = [0.0f64; 4];
    for (i, m) in truth.axes.iter().enumerate() {
        for (k, f) in freqs.iter().enumerate() {
            let gain = fr["gain"][i][k].as_f64().unwrap();
            let h = truth_response(m, *f);
            let want = h.norm();
            worst[0] = worst[0].max((gain / want - 1.0).abs());
            assert!(
                (gain / want - 1.0).abs() < 0.005,
                "axis {i} {f} Hz: gain {gain} vs {want}"
            );
            let phase = fr["phase_deg"][i][k].as_f64().unwrap();
            // Continuous from 0: the low-pass's own phase lies in (−180°, 0], the delay's adds on.
            let lag = LowPassModel { delay_s: 0.0, ..*m };
            let want = truth_response(&lag, *f).arg().to_degrees() - 360.0 * f * m.delay_s;
            worst[1] = worst[1].max((phase - want).abs());
            assert!(
                (phase - want).abs() < 0.5,
                "axis {i} {f} Hz: phase {phase}° vs {want}°"
            );
        }
        let delay = fr["delay_ms"][i].as_f64().unwrap();
        worst[2] = worst[2].max((delay - m.delay_s * 1e3).abs());
        assert!(
            (delay - m.delay_s * 1e3).abs() < 0.1,
            "axis {i}: delay {delay} ms vs {m:?}"
        );
        let bw = fr["bandwidth_hz"][i].as_f64().unwrap();
        let want = truth_bandwidth(m);
        worst[3] = worst[3].max((bw / want - 1.0).abs());
        assert!(
            (bw / want - 1.0).abs() < 0.03,
            "axis {i}: bandwidth {bw} Hz vs {want}"
        );
    }
    eprintln!(
        "live table, worst: gain {:.2e}, phase {:.3}°, delay {:.4} ms, bandwidth {:.2e}",
        worst[0], worst[1], worst[2], worst[3]
    );
}

/// The rate steps' gyroscope against the unit's truth: the oscillations take nothing from it.
fn check_static(cal: &serde_json::Value) {
    let g = &cal["gyroscope"];
    let t = nalgebra::Matrix3::from_fn(|i, j| g["correction_matrix"][i][j].as_f64().unwrap());
    let c = nalgebra::Vector3::from_fn(|i, _| g["offset"][i].as_f64().unwrap());
    let truth = Truth::random(1).gyro;
    assert!(
        (t - truth.corrected_from_raw).amax() < 1e-3,
        "{t} vs {truth:?}"
    );
    assert!((c - truth.offset).amax() < 2e-3, "{c} vs {truth:?}");
    assert_eq!(g["scope"], "full");
}

#[test]
fn a_plan_faster_than_the_unit_samples_is_refused_on_the_plan_page() {
    let mut h = harness(settings(200.0), 20.0);
    click(&mut h, "Connect");
    assert_eq!(h.state().step(), Step::Plan);
    until(&mut h, 10.0, "samples", |a| a.session.samples.len() > 100);
    h.step();
    h.get_by_label_contains("80 Hz needs at least 640 Hz samples (8 per cycle)");
    h.get_by_label_contains("plan frequencies up to 25.0 Hz");
    h.get_by_label_contains("faster simulated sample rate on the Connect page");
    click(&mut h, "Start the poses");
    assert_eq!(
        h.state().step(),
        Step::Plan,
        "a refused plan starts nothing"
    );
    // The tab follows the plan chosen on the Plan page, refused or not;
    // dropping the table drops it.
    assert!(h.query_by_label("4b Dynamic (oscillating table)").is_some());
    click(&mut h, "Drop the oscillating table");
    assert!(h.query_by_label("4b Dynamic (oscillating table)").is_none());
    click(&mut h, "Start the poses");
    assert_eq!(h.state().step(), Step::Poses);
    assert!(h.state().session.plan.dynamic.is_none());
}

#[test]
fn the_oscillating_table_comes_after_the_rates_and_before_the_results() {
    use crate::gui::state::session::Session;
    use crate::gui::state::wizard::{next, Action, Effect};
    let mut s = Session::new(1.0);
    let mut plan = settings(1000.0).plan().unwrap();
    s.restart_capture(plan.clone());
    assert!(Step::Dynamic.shown(&s));
    assert_eq!(next(Step::Rates, &s, &Action::RatesDone).to, Step::Dynamic);
    assert_eq!(
        next(Step::Dynamic, &s, &Action::Oscillate).to,
        Step::Dynamic
    );
    assert_eq!(
        next(Step::Dynamic, &s, &Action::DynamicDone).to,
        Step::Results
    );
    // Each way out of a capture step carries its work: the table's own run stops, the capture
    // is finished (the fit starts), and Results fits on arrival if it still has none.
    assert_eq!(
        next(Step::Rates, &s, &Action::RatesDone).effects,
        [Effect::StopTableAuto]
    );
    assert_eq!(
        next(Step::Dynamic, &s, &Action::DynamicDone).effects,
        [
            Effect::StopOscillationsAuto,
            Effect::FinishCapture,
            Effect::FitOnArrival
        ]
    );
    assert!(next(Step::Dynamic, &s, &Action::Oscillate)
        .effects
        .is_empty());
    assert_eq!(next(Step::Results, &s, &Action::Back).to, Step::Dynamic);
    assert_eq!(next(Step::Dynamic, &s, &Action::Back).to, Step::Rates);
    // Without rate steps the poses lead to the table.
    plan.gyroscope = None;
    s.restart_capture(plan.clone());
    assert_eq!(next(Step::Dynamic, &s, &Action::Back).to, Step::Poses);
    // Without [dynamic]: no tab, and the rate steps lead to the fit as before.
    plan = settings(1000.0).plan().unwrap();
    plan.dynamic = None;
    s.restart_capture(plan);
    assert!(!Step::Dynamic.shown(&s));
    assert_eq!(next(Step::Rates, &s, &Action::RatesDone).to, Step::Results);
    assert_eq!(next(Step::Results, &s, &Action::Back).to, Step::Rates);
}

#[test]
fn the_table_column_stays_beside_the_samples() {
    let mut run = crate::gui::state::dynamic::DynamicRun::default();
    // 3 samples with a table value each, then 2 without, then 2 of which only the first has one.
    run.sync_table(0, &[1.0, 2.0, 3.0], 3);
    run.sync_table(3, &[], 5);
    run.sync_table(5, &[7.0], 7);
    let t = &run.table_dps;
    assert_eq!(t.len(), 7);
    assert_eq!(&t[..3], &[1.0, 2.0, 3.0]);
    assert!(t[3].is_nan() && t[4].is_nan() && t[6].is_nan());
    assert_eq!(t[5], 7.0);
    // The samples were replaced (a new capture): the column follows.
    run.sync_table(0, &[], 2);
    assert_eq!(run.table_dps.len(), 2);
    assert!(run.table_dps.iter().all(|v| v.is_nan()));
}

/// Feed `seconds` of the unit into the session as the stream would, with its table column or
/// without, and let the Dynamic page's background work see it pass by pass (every 0.1 s).
fn feed(
    s: &mut crate::gui::state::session::Session,
    imu: &mut crate::calib::sim::SimImu,
    seconds: f64,
    table: bool,
) {
    let per_pass = (0.1 * imu.config.rate_hz) as usize;
    for _ in 0..(seconds / 0.1).round() as usize {
        let samples: crate::calib::core::samples::Samples =
            (0..per_pass).map(|_| imu.next_sample()).collect();
        let column: Vec<f64> = samples.iter().map(|x| imu.table_dps_at(x.t_s)).collect();
        let before = s.samples.len();
        s.push_samples(&samples);
        let column = if table { &column[..] } else { &[] };
        s.dynstep.sync_table(before, column, s.samples.len());
        s.dynamic_background();
    }
}

fn oscillate(imu: &mut crate::calib::sim::SimImu, freq_hz: f64, cycles: u32) {
    imu.command(crate::calib::sim::Command::Oscillate {
        freq_hz,
        amplitude_dps: 100.0,
        cycles,
    });
}

/// A short oscillation is not captured and the page says why; whole ones are, each a whole
/// number of cycles after the settling; with the table's column the phase is measured, without
/// it the gain alone, and the result says which.
fn live_capture(table: bool) {
    use crate::calib::sim::dynamic::GyroDynamics;
    use crate::calib::sim::{SimConfig, SimImu};
    let mut plan = settings(500.0).plan().unwrap();
    plan.dynamic = Some(Box::new(DynamicPlan {
        mountings: vec!["+z".parse().unwrap()],
        frequencies_hz: vec![5.0, 20.0],
        amplitude_dps: 100.0,
        hold_s: 2.0,
    }));
    let mut s = crate::gui::state::session::Session::new(1.0);
    s.restart_capture(plan);
    let config = SimConfig {
        rate_hz: 500.0,
        ..SimConfig::default()
    };
    let mut imu = SimImu::new(config, Truth::random(3), 3).with_dynamics(GyroDynamics::random(3));
    feed(&mut s, &mut imu, 1.0, table);
    // 1.2 s of cycles: 0.2 s after trimming 0.5 s at each end, 2 s planned.
    oscillate(&mut imu, 5.0, 6);
    feed(&mut s, &mut imu, 3.5, table);
    assert!(s.dynstep.captured.is_empty(), "{:?}", s.dynstep.captured);
    let why = s.dynstep.rejection.clone().expect("a reason");
    assert!(why.contains("5 Hz"), "{why}");
    assert!(!s.table_oscillating());
    for (f, cycles) in [(5.0, 16), (20.0, 61)] {
        oscillate(&mut imu, f, cycles);
        feed(&mut s, &mut imu, 1.2 + f64::from(cycles) / f + 1.0, table);
    }
    let got = &s.dynstep.captured;
    assert_eq!(got.len(), 2, "{:?} {:?}", got, s.dynstep.rejection);
    for (seg, f) in got.iter().zip([5.0, 20.0]) {
        assert_eq!((seg.planned_hz, seg.mounting.to_string()), (f, "+z".into()));
        assert!((seg.freq_hz / f - 1.0).abs() < 1e-4, "{seg:?}");
        // Whole cycles: the segment spans its cycle count at the measured frequency.
        let span = (seg.end - seg.start) as f64 / 500.0;
        assert!(
            (span * seg.freq_hz - seg.cycles as f64).abs() < 0.05,
            "{seg:?}"
        );
        assert!(seg.cycles as f64 >= 2.0 * f, "{seg:?}");
    }
    let result = s.dynamic_estimate().expect("an estimate");
    assert_eq!(result.with_reference, table);
    let z = result.axes[2].as_ref().unwrap();
    assert_eq!(z.samples.len(), 2);
    assert_eq!(z.samples[0].phase_deg.is_some(), table);
}

#[test]
fn each_oscillation_is_captured_live_with_the_table_column() {
    live_capture(true);
}

#[test]
fn without_the_table_column_the_live_capture_measures_the_gain_only() {
    live_capture(false);
}

#[test]
fn a_tiny_1_sigma_is_printed_to_its_own_digits_not_as_zero() {
    use crate::gui::pages::bode::with_std;
    assert_eq!(with_std(72.123_456, 0.001_23, 2), "72.1235 ± 0.0012");
    assert_eq!(with_std(2.0, 0.5, 3), "2.000 ± 0.500");
    assert_eq!(with_std(1.0, f64::NAN, 2), "1.00 ± NaN");
    assert_eq!(with_std(1.0, 1e-12, 2), "1.000000 ± 0.000000");
}
