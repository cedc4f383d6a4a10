//! The wizard driven like a technician would, on the simulated IMU (egui_kittest, no window).

use crate::calib::core::axis::SignedAxis;
use crate::calib::plan::segments::SegmentKind;
use crate::calib::sim::{Command, Truth};
use crate::gui::app::App;
use crate::gui::state::session::FitState;
use crate::gui::state::settings::Settings;
use crate::gui::state::wizard::{Action, Step};
use crate::io::livesim::Pacing;
use egui_kittest::kittest::{NodeT, Queryable};
use egui_kittest::Harness;
use std::time::Duration;

/// Frames a second the tests stand for: the simulated unit moves on by `speed / FPS` seconds a
/// frame, and [`until`]'s `secs` are `secs × FPS` frames.
pub(super) const FPS: f64 = 60.0;

/// The one harness of the UI tests: the window at its default size on `App::new(settings,
/// speed)`, each frame as eframe runs it, the simulated unit stepped by the frames.
pub(super) fn harness_with(settings: Settings, speed: f64) -> Harness<'static, App> {
    harness_sized(settings, speed, 900.0)
}

/// [`harness_with`] a window `height` points tall.
pub(super) fn harness_sized(settings: Settings, speed: f64, height: f32) -> Harness<'static, App> {
    harness_of(App::new(settings, speed), speed, height)
}

/// The harness on `app` (made with `speed`), a window `height` points tall.
pub(super) fn harness_of(mut app: App, speed: f64, height: f32) -> Harness<'static, App> {
    app.session.pacing = Pacing::PerPoll(speed / FPS);
    Harness::builder()
        .with_size([1280.0, height])
        .build_ui_state(
            |ui, app: &mut App| {
                // As eframe does: the background work, then the page.
                app.background(ui.ctx());
                app.show(ui)
            },
            app,
        )
}

/// [`harness_with`] the default settings.
pub(super) fn harness(speed: f64) -> Harness<'static, App> {
    harness_with(Settings::default(), speed)
}

/// Step the UI until `done` holds, or fail after `secs × FPS` frames. After each frame the
/// background work catches up ([`App::settle`]), so what a test sees depends on the frames it
/// stepped, not on the machine's speed.
pub(super) fn until(
    h: &mut Harness<'static, App>,
    secs: f64,
    what: &str,
    mut done: impl FnMut(&App) -> bool,
) {
    let frames = (secs * FPS).ceil() as u64;
    let mut stepped = 0;
    while !done(h.state()) {
        assert!(
            stepped < frames,
            "no {what} after {frames} frames; log: {:#?}",
            h.state().session.log
        );
        frame(h);
        stepped += 1;
    }
}

/// One frame, then the background work caught up with it. A short pause too: the Noise page
/// computes at most every few seconds of wall time.
pub(super) fn frame(h: &mut Harness<'static, App>) {
    h.step();
    h.state_mut().settle();
    std::thread::sleep(Duration::from_millis(2));
}

/// Click the widget labelled `label`, and two frames.
pub(super) fn click(h: &mut Harness<'static, App>, label: &str) {
    h.get_by_label(label).click();
    frame(h);
    frame(h);
}

pub(super) fn count(app: &App, kind: SegmentKind) -> usize {
    app.session
        .tracker
        .captured
        .iter()
        .filter(|s| s.kind == kind)
        .count()
}

pub(super) fn captured(app: &App, kind: SegmentKind) -> bool {
    count(app, kind) > 0
}

pub(super) fn pose(name: &str) -> SignedAxis {
    name.parse().expect("a pose name")
}

pub(super) fn sim(h: &Harness<'static, App>, c: Command) {
    h.state().session.command(c);
}

pub(super) fn connect_and_plan(h: &mut Harness<'static, App>) {
    click(h, "Connect");
    assert_eq!(h.state().step(), Step::Plan);
    click(h, "Start the poses");
    assert_eq!(h.state().step(), Step::Poses);
}

/// Place the simulated unit in each pose and wait until it is captured.
pub(super) fn capture_poses(h: &mut Harness<'static, App>, poses: &[SignedAxis]) {
    for &p in poses {
        click(h, &format!("Place {p} up"));
        until(h, 20.0, &format!("pose {p}"), |a| {
            captured(a, SegmentKind::Pose { pose: p })
        });
    }
}

/// Every pose, then every rate step by the simulated table on its own.
pub(super) fn capture_plan(h: &mut Harness<'static, App>) {
    capture_poses(h, &SignedAxis::ALL);
    click(h, "Next: gyroscope");
    assert_eq!(h.state().step(), Step::Rates);
    click(h, "Run the remaining steps");
    until(h, 90.0, "every rate step", |a| a.session.rates_complete());
    // The runner stops the table after the last step; the way on opens once it is still.
    until(h, 20.0, "the table stopped", |a| !a.session.table_turning());
    h.step();
}

pub(super) fn fit(h: &mut Harness<'static, App>) {
    until(h, 60.0, "the fit", |a| {
        !matches!(a.session.fit, FitState::Running(_) | FitState::Idle)
    });
    h.step();
    h.step();
}

#[test]
fn whole_wizard_on_the_simulated_imu_exports_the_truth_and_verifies() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(60.0);
    connect_and_plan(&mut h);
    capture_plan(&mut h);
    click(&mut h, "Next: results");
    fit(&mut h);
    assert!(
        h.state().session.fit_accepted(),
        "{:?}",
        h.state().session.log
    );
    // The card comes first: the defaults suit the simulated unit, in-sample.
    h.get_by_label_contains("PASS: all");
    h.get_by_label_contains("Simulated unit");
    let exported = export_and_check_the_truth(&mut h, dir.path());
    verify_quick_check_and_next_unit(&mut h, &exported);
}

/// Export (after a refusal without a serial number) into a folder made for it, and check the
/// files against the simulated unit's truth; the files written, in the order Export lists them.
fn export_and_check_the_truth(h: &mut Harness<'static, App>, dir: &std::path::Path) -> Vec<String> {
    click(h, "Next: export");
    assert_eq!(h.state().step(), Step::Export);
    // A folder that does not exist yet is created.
    let out = dir.join("new").join("folder");
    h.state_mut().settings.export_dir = out.display().to_string();
    // Without a serial nothing is written, the button says why, and so does a direct action.
    h.state_mut().settings.unit_serial = "  ".into();
    h.step();
    assert!(h
        .get_by_label("Write the files")
        .accesskit_node()
        .is_disabled());
    h.state_mut().apply(Action::Write);
    assert!(h.state().session.exported.is_empty());
    assert!(!out.exists(), "a folder made for files never written");
    let said = h.state().session.export_error.clone().unwrap_or_default();
    assert!(said.contains("serial number is empty"), "{said}");
    h.state_mut().settings.unit_serial = "SN 7/A".into();
    h.step();
    click(h, "Write the files");
    let exported = h.state().session.exported.clone();
    assert_eq!(exported.len(), 4, "{:?}", h.state().session.error);
    assert!(exported[0].contains("SN_7_A_"), "{exported:?}");
    h.get_by_label(&format!("written: {}", exported[0]));
    let cal: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&exported[0]).unwrap()).unwrap();
    let truth = Truth::random(1);
    for (name, t) in [("accelerometer", truth.accel), ("gyroscope", truth.gyro)] {
        for i in 0..3 {
            for j in 0..3 {
                let got = cal[name]["correction_matrix"][i][j].as_f64().unwrap();
                let want = t.corrected_from_raw[(i, j)];
                assert!(
                    (got - want).abs() < 3e-4,
                    "{name} T[{i}][{j}] {got} vs {want}"
                );
            }
            let got = cal[name]["offset"][i].as_f64().unwrap();
            assert!(
                (got - t.offset[i]).abs() < 3e-3,
                "{name} c[{i}] {got} vs {}",
                t.offset[i]
            );
        }
    }
    assert_eq!(cal["metadata"]["unit_serial"], "SN 7/A");
    assert!(cal["metadata"]["notes"]
        .as_str()
        .is_some_and(|n| n.starts_with("Simulated unit")));
    let rec =
        crate::io::recording::read_csv_file(std::path::Path::new(&exported[1]), None).unwrap();
    assert!(rec.samples.len() > 50_000 && rec.samples.len() <= h.state().session.samples.len());
    assert!(exported[2].ends_with(".h") && exported[3].ends_with(".imucal.json"));
    exported
}

/// Verify with the calibration just written (the plan, then the six poses only), then start
/// the next unit on the whole plan under no serial.
fn verify_quick_check_and_next_unit(h: &mut Harness<'static, App>, exported: &[String]) {
    // Verify: a fresh capture of the plan with the calibration just written passes.
    click(h, "Verify this unit");
    assert_eq!(h.state().step(), Step::Poses);
    // While the verification captures, the calibration's Results can still be read, and
    // visiting them starts no fit on the new capture.
    click(h, "5 Results");
    assert_eq!(h.state().step(), Step::Results);
    h.get_by_label_contains("The calibration under verification");
    h.get_by_label_contains("PASS: all");
    assert!(matches!(h.state().session.fit, FitState::Idle));
    // A tab click right after a page change is now and then lost in the harness (seen once in
    // CI, as with Back after a capture): settle the frame first, and ask at most three times.
    // During a verification the capture tabs say so.
    for _ in 0..3 {
        h.step();
        click(h, "3 Accelerometer poses (verification)");
        if h.state().step() == Step::Poses {
            break;
        }
    }
    assert_eq!(h.state().step(), Step::Poses);
    capture_plan(h);
    click(h, "Next: verification");
    assert_eq!(h.state().step(), Step::Verify);
    let v = h.state().session.verify.as_ref().unwrap();
    let result = v.result.clone().unwrap();
    assert!(result.passed(), "{:#?}", result.failures());
    assert!(result.checks.len() >= 6 + 24 + 6, "{}", result.checks.len());
    h.get_by_label_contains("PASS: all");
    // Saved beside the calibration, and it reads back.
    let saved = crate::gui::state::verify::result_path(std::path::Path::new(&exported[0]));
    let back: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&saved).unwrap()).unwrap();
    assert_eq!(
        back["checks"].as_array().map(|c| c.len()),
        Some(result.checks.len())
    );
    // The quick check: the poses alone, no rate table.
    click(h, "Quick check: the six poses only");
    assert_eq!(h.state().step(), Step::Poses);
    assert!(h.state().session.plan.gyroscope.is_none());
    capture_poses(h, &SignedAxis::ALL);
    click(h, "Next: verification");
    assert_eq!(h.state().step(), Step::Verify);
    let quick = h
        .state()
        .session
        .verify
        .as_ref()
        .and_then(|v| v.result.clone())
        .unwrap();
    assert!(quick.passed(), "{:#?}", quick.failures());
    assert!(quick.checks.iter().all(|c| !c.name.contains("rate error")));
    // The next unit is calibrated on the whole plan again, and not under the last serial.
    click(h, "Calibrate the next unit");
    assert_eq!(h.state().step(), Step::Poses);
    assert!(h.state().session.tracker.captured.is_empty());
    assert!(h.state().session.plan.gyroscope.is_some());
    assert_eq!(h.state().settings.unit_serial, "");
    assert!(
        h.state()
            .session
            .log
            .iter()
            .any(|l| l.contains("the last unit was SN 7/A")),
        "{:?}",
        h.state().session.log
    );
}

#[test]
fn the_card_says_fail_when_the_unit_misses_its_tolerance() {
    let dir = tempfile::tempdir().unwrap();
    // Limits far below the simulated unit's noise: no fit can meet them.
    let tight = dir.path().join("tight.toml");
    std::fs::write(
        &tight,
        "gravity_norm_mps2 = 1e-9\nrate_abs_dps = 1e-9\nrate_rel = 0.0\naccel_bias_mps2 = 1e-9\ngyro_bias_dps = 1e-9\n",
    )
    .unwrap();
    let mut h = harness(60.0);
    h.state_mut().settings.tolerance_path = tight.display().to_string();
    connect_and_plan(&mut h);
    capture_plan(&mut h);
    click(&mut h, "Next: results");
    fit(&mut h);
    assert!(h.state().session.fit_accepted());
    h.get_by_label_contains("FAIL:");
    h.get_by_label_contains("checks out of tolerance");
    h.get_by_label_contains("In-sample");
    // The default tolerances pass the same fit.
    h.state_mut().settings.tolerance_path.clear();
    h.step();
    h.step();
    h.get_by_label_contains("PASS: all");
}

#[test]
fn the_card_gives_the_worst_of_each_check_and_rate_errors_in_ppm_of_full_scale() {
    // The worst rate check by hand, from the certificate's list (the file the fit gives).
    let (mut h, rows) = card::fitted_with_checks();
    let v = crate::calib::verify::Verification {
        checks: rows.iter().map(|r| r.check()).collect(),
    };
    let worst = v
        .checks
        .iter()
        .filter(|c| matches!(c.kind, crate::calib::verify::CheckKind::RateError { .. }))
        .max_by(|a, b| {
            (a.value / a.limit)
                .abs()
                .total_cmp(&(b.value / b.limit).abs())
        })
        .unwrap();
    let ppm = worst.value / 2000.0 * 1e6;
    h.get_by_label(&format!("{ppm:+.1} ppm of full scale"));
    h.get_by_label("|g| error per pose");
    // A 250 °/s gyroscope: the same error is 8× as many ppm of its range.
    h.state_mut().settings.gyro_full_scale_dps = 250.0;
    h.step();
    h.step();
    h.get_by_label(&format!("{:+.1} ppm of full scale", ppm * 8.0));
    // The handedness verdict is on the page too.
    let FitState::Done(report) = &h.state().session.fit else {
        panic!("no fit")
    };
    let words = crate::gui::widgets::words::handedness(&report.handedness);
    assert!(
        words.contains("every gyroscope axis turns the way")
            || words.contains("Axis signs: gyroscope x"),
        "{words}"
    );
    h.get_by_label(&words);
}

#[test]
fn a_pose_left_lying_during_the_plan_step_is_not_captured_on_return() {
    let mut h = harness(60.0);
    connect_and_plan(&mut h);
    capture_poses(&mut h, &[pose("+x")]);
    click(&mut h, "2 Plan");
    assert_eq!(h.state().step(), Step::Plan);
    sim(&h, Command::Pose(pose("+z")));
    // Far longer than the 20 s hold, on the Plan page.
    let t0 = h.state().session.samples.last().map_or(0.0, |s| s.t_s);
    until(&mut h, 20.0, "40 s on the plan step", |a| {
        a.session.samples.last().is_some_and(|s| s.t_s > t0 + 40.0)
    });
    click(&mut h, "3 Accelerometer poses");
    assert_eq!(h.state().step(), Step::Poses);
    let plus_z = SegmentKind::Pose { pose: pose("+z") };
    let back = h.state().session.samples.last().map_or(0.0, |s| s.t_s);
    until(&mut h, 30.0, "pose +z", |a| captured(a, plus_z));
    let when = h.state().session.samples.last().map_or(0.0, |s| s.t_s);
    let hold = h.state().session.plan.accelerometer.hold_s;
    assert!(
        when - back >= 0.9 * hold,
        "captured {:.1} s after the poses opened; the hold is {hold} s",
        when - back
    );
    assert!(captured(h.state(), SegmentKind::Pose { pose: pose("+x") }));
}

#[test]
fn a_pose_redone_can_be_undone() {
    let mut h = harness(60.0);
    connect_and_plan(&mut h);
    let kind = SegmentKind::Pose { pose: pose("-y") };
    capture_poses(&mut h, &[pose("-y")]);
    click(&mut h, "Redo -y");
    assert!(!captured(h.state(), kind));
    click(&mut h, "Undo: bring back pose -y");
    assert_eq!(count(h.state(), kind), 1);
    // What the worker holds agrees: the next snapshot does not drop it again.
    click(&mut h, "Place +z up");
    until(&mut h, 20.0, "pose +z", |a| {
        captured(a, SegmentKind::Pose { pose: pose("+z") })
    });
    assert_eq!(count(h.state(), kind), 1);
}

#[test]
fn a_finished_pose_held_again_asks_first() {
    let mut h = harness(60.0);
    connect_and_plan(&mut h);
    let plus_x = SegmentKind::Pose { pose: pose("+x") };
    capture_poses(&mut h, &[pose("+x")]);
    // Right after the capture, still in +x: a neutral word on what is next, no alarm.
    until(&mut h, 20.0, "the next-pose hint", |a| {
        matches!(
            crate::gui::pages::poses::pose_hint(&a.session),
            Some(crate::gui::pages::poses::Hint::Next(_))
        )
    });
    h.step();
    h.get_by_label("Done: next -x, +y, -y, +z or -z");
    capture_poses(&mut h, &[pose("+z")]);
    click(&mut h, "Place +x up");
    until(&mut h, 20.0, "the question", |a| {
        a.session.held_again == Some(plus_x)
    });
    h.get_by_label("pose +x is captured already: capture it again?");
    // Held well past its 20 s (at 60× real time), it is not captured a second time unasked.
    let t0 = h.state().session.samples.last().map_or(0.0, |s| s.t_s);
    until(&mut h, 20.0, "40 s more in +x", |a| {
        a.session.samples.last().is_some_and(|s| s.t_s > t0 + 40.0)
    });
    assert_eq!(count(h.state(), plus_x), 1);
    click(&mut h, "Capture +x again");
    until(&mut h, 30.0, "the second capture of +x", |a| {
        count(a, plus_x) == 2
    });
}

#[test]
fn the_stillness_meter_on_a_rate_step_speaks_of_the_steady_rate() {
    let mut h = harness(30.0);
    connect_and_plan(&mut h);
    capture_poses(&mut h, &[pose("+x")]);
    sim(&h, Command::Mount(pose("+z")));
    sim(&h, Command::Rate(300.0));
    until(&mut h, 30.0, "a steady 300 °/s", |a| {
        a.session.stillness().is_some_and(|s| {
            s.ratio < 1.0 && s.turning_dps.is_some_and(|w| (w - 300.0).abs() < 10.0)
        })
    });
    h.step();
    // The simulated gyroscope's own scale error shows in the raw rate (a few °/s off 300).
    let shown = h.get_by_label_contains("turning steadily: the gyro reads +");
    let label = shown.accesskit_node().label().unwrap_or_default();
    let rate: f64 = label
        .trim_start_matches("turning steadily: the gyro reads +")
        .trim_end_matches(" °/s (uncalibrated)")
        .parse()
        .unwrap();
    assert!((rate - 300.0).abs() < 10.0, "{label}");
    // Bounded and formatted, always: never the raw ratio.
    for _ in 0..100 {
        if let Some(s) = h.state().session.stillness() {
            assert!(s.ratio.is_finite() && s.ratio <= crate::gui::state::session::Stillness::MAX);
            let (text, _) = crate::gui::pages::poses::stillness_text(&s);
            assert!(text.len() < 80, "{text}");
        }
        h.step();
    }
}

#[test]
fn the_table_is_stopped_before_leaving_the_rate_steps() {
    let mut h = harness(60.0);
    connect_and_plan(&mut h);
    capture_poses(&mut h, &SignedAxis::ALL);
    click(&mut h, "Next: gyroscope");
    sim(&h, Command::Mount(pose("+x")));
    sim(&h, Command::Rate(200.0));
    // Past the remount (itself a turn): the table at its rate.
    until(&mut h, 20.0, "the table turning", |a| {
        a.session
            .recent_rate_dps()
            .is_some_and(|r| (r - 200.0).abs() < 20.0)
    });
    h.step();
    h.get_by_label_contains("The table still turns");
    click(&mut h, "Fit with what is captured");
    assert_eq!(h.state().step(), Step::Rates, "left with the table turning");
    click(&mut h, "Stop the table");
    until(&mut h, 20.0, "the table stopped", |a| {
        !a.session.table_turning()
    });
    h.step();
    click(&mut h, "Fit with what is captured");
    assert_eq!(
        h.state().step(),
        Step::Results,
        "{:?} {:?}",
        h.state().session.recent_rate_dps(),
        h.state().session.log
    );
}

#[test]
fn finished_steps_tabs_go_back_and_captures_stay() {
    let mut h = harness(60.0);
    connect_and_plan(&mut h);
    let kind = SegmentKind::Pose { pose: pose("-z") };
    capture_poses(&mut h, &[pose("-z")]);
    // Results is not reached: its tab does nothing.
    click(&mut h, "5 Results");
    assert_eq!(h.state().step(), Step::Poses);
    click(&mut h, "2 Plan");
    assert_eq!(h.state().step(), Step::Plan);
    click(&mut h, "1 Connect");
    assert_eq!(h.state().step(), Step::Connect);
    click(&mut h, "3 Accelerometer poses");
    assert_eq!(h.state().step(), Step::Poses);
    assert!(captured(h.state(), kind));
    click(&mut h, "Back");
    assert_eq!(h.state().step(), Step::Plan);
    // Cancel asks, then drops the captures.
    click(&mut h, "3 Accelerometer poses");
    click(&mut h, "Cancel");
    click(&mut h, "No, go on");
    assert!(captured(h.state(), kind));
    click(&mut h, "Cancel");
    click(&mut h, "Yes, discard");
    assert_eq!(h.state().step(), Step::Plan);
    assert!(h.state().session.tracker.captured.is_empty());
}

#[test]
fn disconnect_asks_whether_to_keep_what_was_captured() {
    let mut h = harness(60.0);
    connect_and_plan(&mut h);
    let kind = SegmentKind::Pose { pose: pose("+y") };
    capture_poses(&mut h, &[pose("+y")]);
    click(&mut h, "Disconnect");
    h.get_by_label_contains("keep or discard the calibration capture");
    click(&mut h, "Keep and disconnect");
    assert_eq!(h.state().step(), Step::Connect);
    assert!(h.state().session.source.is_none());
    assert!(captured(h.state(), kind), "kept");
    click(&mut h, "Connect");
    // The tabs past Connect open once the new connection decodes samples.
    until(&mut h, 5.0, "samples again", |a| a.session.decoding());
    h.step();
    click(&mut h, "3 Accelerometer poses");
    assert_eq!(h.state().step(), Step::Poses);
    assert!(captured(h.state(), kind));
    click(&mut h, "Disconnect");
    click(&mut h, "Discard and disconnect");
    assert!(h.state().session.tracker.captured.is_empty());
}

#[test]
fn a_dead_port_says_so_and_continue_waits_for_samples() {
    use serialport::SerialPort;
    use std::io::Write;
    let (mut master, slave) = serialport::TTYPort::pair().unwrap();
    let name = slave.name().unwrap();
    let mut h = harness(1.0);
    h.state_mut().session.silence = Duration::from_secs(1);
    h.state_mut().settings.use_sim = false;
    h.state_mut().settings.port = name.clone();
    h.step();
    click(&mut h, "Open and preview");
    // The port's silence is the wall clock's (1 s): 1200 frames of at least 2 ms each outlast it
    // on any machine.
    until(&mut h, 20.0, "the silence", |a| {
        a.session.silent().is_some()
    });
    h.step();
    h.get_by_label(&format!(
        "no bytes from {name} in 1 s: check the cable and the baud rate"
    ));
    click(&mut h, "Continue to the plan");
    assert_eq!(h.state().step(), Step::Connect, "went on without a sample");
    click(&mut h, "2 Plan");
    assert_eq!(
        h.state().step(),
        Step::Connect,
        "the plan's tab led past a silent port"
    );
    for k in 0..50 {
        master
            .write_all(format!("{},0.0,0.0,9.81,0.0,0.0,0.0\n", k as f64 * 0.01).as_bytes())
            .unwrap();
    }
    until(&mut h, 5.0, "samples", |a| a.session.samples.len() >= 50);
    h.step();
    click(&mut h, "Continue to the plan");
    assert_eq!(h.state().step(), Step::Plan);
    drop(slave);
}

#[test]
fn a_hidden_window_keeps_draining_and_tracking() {
    let mut h = harness(60.0);
    connect_and_plan(&mut h);
    sim(&h, Command::Pose(pose("-x")));
    // No ui pass from here: only what eframe's `logic` does while the window is minimised.
    let ctx = h.ctx.clone();
    let before = h.state().session.samples.len();
    let kind = SegmentKind::Pose { pose: pose("-x") };
    for _ in 0..(20.0 * FPS) as usize {
        if captured(h.state(), kind) {
            break;
        }
        h.state_mut().background(&ctx);
        h.state_mut().settle();
    }
    assert!(captured(h.state(), kind), "{:#?}", h.state().session.log);
    assert!(h.state().session.samples.len() > before + 20 * 200 / 2);
}

#[test]
fn a_wrong_rate_is_rejected_in_words() {
    let mut h = harness(60.0);
    connect_and_plan(&mut h);
    sim(&h, Command::Mount(pose("+x")));
    sim(&h, Command::Rate(150.0));
    until(&mut h, 20.0, "a rejection", |a| {
        matches!(
            a.session.rejection,
            Some(crate::calib::plan::detect::Unusable::UnplannedRate { .. })
        )
    });
    h.step();
    h.get_by_label_contains("last rejected: turning at +");
}

#[test]
fn every_input_widget_is_labelled() {
    let mut h = harness(1.0);
    h.state_mut().settings.use_sim = false;
    h.step();
    for label in [
        "Port path",
        "Baud",
        "Protocol",
        "Unit serial number",
        "Operator",
        "Column map (text)",
        "Accelerometer unit",
        "Gyroscope unit",
    ] {
        h.get_by_label(label);
    }
    h.state_mut().settings.use_sim = true;
    h.step();
    click(&mut h, "Connect");
    for label in [
        "Hold per pose, s",
        "Hold per rate step, s",
        "Rates, °/s",
        "Local gravity, m/s²",
    ] {
        h.get_by_label(label);
    }
    h.state_mut().show_page(Step::Verify);
    h.step();
    h.step();
    for label in [
        "Calibration file",
        "Tolerance file (TOML, empty for the defaults)",
    ] {
        h.get_by_label(label);
    }
}

#[test]
fn a_bad_column_map_shows_in_the_preview_before_any_capture() {
    use serialport::SerialPort;
    use std::io::Write;
    let (mut master, slave) = serialport::TTYPort::pair().unwrap();
    let mut h = harness(1.0);
    h.state_mut().settings.use_sim = false;
    h.state_mut().settings.port = slave.name().unwrap();
    // The unit sends g, the settings say m/s².
    h.state_mut().settings.accel_unit = crate::gui::state::settings::AccelChoice::Mps2;
    h.step();
    click(&mut h, "Open and preview");
    std::thread::sleep(Duration::from_millis(300));
    for k in 0..50 {
        master
            .write_all(format!("{},0.0,0.0,1.0,0.0,0.0,0.0\n", k as f64 * 0.01).as_bytes())
            .unwrap();
    }
    master.write_all(b"garbage line\n").unwrap();
    until(&mut h, 5.0, "the preview", |a| {
        a.session.samples.len() >= 50
            && a.session
                .link
                .as_ref()
                .and_then(|l| l.status.as_ref())
                .is_some_and(|s| s.malformed >= 1)
    });
    h.step();
    h.get_by_label(
        "|accel| reads 0.102 g at rest, not 1 g: check the accelerometer unit and the column map",
    );
    assert_eq!(
        h.state().step(),
        Step::Connect,
        "nothing is captured before the operator goes on"
    );
    drop(slave);
}

#[test]
fn a_missing_port_is_said_not_crashed() {
    let mut h = harness(1.0);
    h.state_mut().settings.use_sim = false;
    h.state_mut().settings.port = "/dev/nonexistent-imu".into();
    h.step();
    click(&mut h, "Open and preview");
    until(&mut h, 5.0, "the port error", |a| {
        a.session
            .log
            .iter()
            .any(|l| l.contains("/dev/nonexistent-imu"))
            || a.session
                .error
                .as_deref()
                .is_some_and(|e| e.contains("/dev/nonexistent-imu"))
    });
}

#[test]
fn engine_messages_render_with_the_built_in_fonts() {
    // Every message the engine can send is shown as it is: its symbols must be in the fonts
    // (egui draws a placeholder box for a missing glyph, so rendering alone proves nothing).
    let text = crate::gui::plain("σ²/|u|² T⁻¹c → Hᵀ ≥ ≤ ≈ χ² √ ± ° µ … − ×");
    let shown = text.clone();
    let mut h = Harness::new_ui(move |ui| {
        ui.label(shown.clone());
    });
    h.run();
    let ctx = h.ctx.clone();
    let missing = |family: egui::FontId| -> Vec<char> {
        ctx.fonts_mut(|f| {
            text.chars()
                .filter(|c| !c.is_whitespace() && !f.has_glyph(&family, *c))
                .collect()
        })
    };
    for family in [
        egui::FontId::proportional(14.0),
        egui::FontId::monospace(14.0),
    ] {
        assert_eq!(missing(family.clone()), Vec::<char>::new(), "{family:?}");
    }
    // The check itself can fail: a letter no built-in font has is reported missing.
    let has = ctx.fonts_mut(|f| f.has_glyph(&egui::FontId::proportional(14.0), '𝔸'));
    assert!(!has, "the fonts claim a glyph they do not have");
}

#[test]
fn a_plan_saved_and_loaded_keeps_its_values() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bench.toml");
    let mut h = harness(1.0);
    click(&mut h, "Connect");
    h.state_mut().settings.plan_path = path.display().to_string();
    h.state_mut().settings.pose_hold_s = 42.0;
    h.state_mut().settings.rates_dps = "-90 90".into();
    h.step();
    click(&mut h, "Save plan");
    let plan =
        crate::calib::plan::Plan::from_toml(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(plan.accelerometer.hold_s, 42.0);
    assert_eq!(
        plan.gyroscope.as_ref().unwrap().rates_dps,
        vec![-90.0, 90.0]
    );
    h.state_mut().settings.pose_hold_s = 5.0;
    h.step();
    click(&mut h, "Load plan");
    assert_eq!(h.state().settings.pose_hold_s, 42.0);
    // A broken file says what is wrong and keeps the fields.
    std::fs::write(&path, "name = 1").unwrap();
    click(&mut h, "Load plan");
    // Typed: a parse error of that file (the words are its Display's, checked where it is made).
    let error = &h.state().forms.plan.error;
    assert!(
        matches!(
            error,
            Some(crate::gui::state::errors::PlanFormError::Parse { path, .. }) if path.ends_with("bench.toml")
        ),
        "{error:?}"
    );
    assert!(error
        .as_ref()
        .is_some_and(|e| e.to_string().contains("bench.toml")));
    assert_eq!(h.state().settings.pose_hold_s, 42.0);
}

#[test]
fn a_refused_fit_says_why_and_leads_back_to_the_step_to_redo() {
    let mut h = harness(60.0);
    connect_and_plan(&mut h);
    capture_poses(&mut h, &SignedAxis::ALL);
    click(&mut h, "Next: gyroscope");
    // No rate table today: fit with the poses alone. The gyroscope's scale cannot be known.
    click(&mut h, "Fit with what is captured");
    fit(&mut h);
    let FitState::Refused(why) = &h.state().session.fit else {
        panic!("expected a refusal, got {:?}", h.state().session.log)
    };
    assert!(why.iter().any(|r| matches!(
        r,
        crate::calib::estimate::fit::Refusal::Coverage(
            crate::calib::plan::coverage::Gap::GyroAxisMissing { axis: 0 }
        )
    )));
    h.get_by_label_contains("Calibration refused");
    h.get_by_label_contains("no rate step turns about the x axis");
    click(&mut h, "Back to the rate steps");
    assert_eq!(h.state().step(), Step::Rates);
    assert_eq!(h.state().session.tracker.captured.len(), 6);
}

#[test]
fn an_accelerometer_refusal_does_not_offer_the_rate_steps() {
    // "separate" contains "rate": a reason matched by text would offer the rate steps here.
    let gap =
        crate::calib::plan::coverage::Gap::TooFewPoses(vec![pose("+x"), pose("-x"), pose("+y")]);
    assert!(gap.to_string().contains("separate"));
    assert!(!crate::calib::estimate::fit::Refusal::Coverage(gap).needs_rate_steps());
}

#[test]
fn an_unplug_mid_pose_interrupts_the_hold_keeps_the_data_and_it_starts_again() {
    let mut h = harness(20.0);
    connect_and_plan(&mut h);
    let p = pose("+y");
    let kind = SegmentKind::Pose { pose: p };
    click(&mut h, "Place +y up");
    until(&mut h, 20.0, "the +y hold under way", |a| {
        a.session
            .holding
            .is_some_and(|x| x.kind == kind && x.fraction > 0.2)
    });
    let kept = h.state().session.samples.len();
    h.state_mut()
        .session
        .on_event(crate::io::reader::Event::Disconnected {
            error: "No such device".into(),
        });
    h.step();
    let s = &h.state().session;
    assert!(
        s.connection.contains("interrupted")
            && s.connection.contains(&format!("{kept} samples kept")),
        "{}",
        s.connection
    );
    assert_eq!(s.interrupted, Some(kind));
    assert!(s.samples.len() >= kept, "recorded data lost");
    h.get_by_label_contains("interrupted (port lost)");
    until(&mut h, 30.0, "pose +y after the gap", |a| captured(a, kind));
    let seg = h.state().session.tracker.captured[0];
    assert!(
        seg.start >= kept,
        "the capture {}..{} reaches back before the gap at {kept}",
        seg.start,
        seg.end
    );
}

#[test]
fn the_folder_dialog_without_a_desktop_answers_and_the_typed_path_stays() {
    // With a desktop bus a real dialog would open and wait for a person: skipped with a word
    // then, but never in CI, which runs without one and sets MEMSCAL_REQUIRE_NO_DESKTOP.
    if std::env::var_os("DBUS_SESSION_BUS_ADDRESS").is_some() {
        assert!(
            std::env::var_os("MEMSCAL_REQUIRE_NO_DESKTOP").is_none(),
            "MEMSCAL_REQUIRE_NO_DESKTOP is set but DBUS_SESSION_BUS_ADDRESS is too: unset it"
        );
        eprintln!("skipped: this session has a desktop bus, a real dialog would open");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(60.0);
    connect_and_plan(&mut h);
    capture_plan(&mut h);
    click(&mut h, "Next: results");
    fit(&mut h);
    click(&mut h, "Next: export");
    h.state_mut().settings.export_dir = dir.path().display().to_string();
    h.step();
    click(&mut h, "Choose…");
    until(&mut h, 20.0, "the dialog's answer", |a| {
        !a.forms.export.dialog_open()
    });
    assert_eq!(
        h.state().settings.export_dir,
        dir.path().display().to_string()
    );
    h.step();
    h.get_by_label_contains("type the folder");
}

#[test]
fn a_poses_only_result_says_the_gyro_scale_and_misalignment_were_not_estimated() {
    let mut h = harness(40.0);
    h.state_mut()
        .settings
        .choose_preset(crate::gui::state::settings::Preset::Poses);
    h.step();
    connect_and_plan(&mut h);
    capture_poses(&mut h, &SignedAxis::ALL);
    click(&mut h, "Next: results");
    fit(&mut h);
    assert_eq!(h.state().step(), Step::Results);
    let FitState::Done(r) = &h.state().session.fit else {
        panic!("no fit: {:?}", h.state().session.log);
    };
    // The engine held them fixed: no 1σ, and the page must not show one.
    assert!(r.gyro.ls.std.iter().take(9).all(|s| *s == 0.0));
    h.get_by_label_contains("not estimated: no rate steps (scale factor 1 assumed)");
    h.get_by_label_contains("not estimated: no rate steps (no misalignment assumed)");
    assert!(
        h.query_all_by_label_contains("k_x +0.000 ± 0.000")
            .next()
            .is_none(),
        "the gyro's fixed scale shown as measured"
    );
    // The accelerometer's were estimated, with their 1σ.
    h.get_by_label_contains("k_x +");
    // The card's caveat names the checks it has, and no rate step.
    let node = h.get_by_label_contains("In-sample");
    let caveat = node
        .accesskit_node()
        .value()
        .or(node.accesskit_node().label());
    let caveat = caveat.unwrap_or_default();
    assert!(caveat.contains("|g| error per pose"), "{caveat}");
    assert!(!caveat.contains("rate error"), "{caveat}");
    // Back on the way: the steps before are open, the rate steps closed.
    for tab in ["2 Plan", "3 Accelerometer poses"] {
        assert!(!h.get_by_label(tab).accesskit_node().is_disabled(), "{tab}");
    }
    // A Redo sets the fit aside and closes Results; its Undo brings both back as they were.
    let fitted = r.accel.ls.cal;
    click(&mut h, "3 Accelerometer poses");
    click(&mut h, "Redo +x");
    assert!(h.get_by_label("5 Results").accesskit_node().is_disabled());
    click(&mut h, "Undo: bring back pose +x");
    assert!(!h.get_by_label("5 Results").accesskit_node().is_disabled());
    click(&mut h, "5 Results");
    assert_eq!(h.state().step(), Step::Results);
    let FitState::Done(again) = &h.state().session.fit else {
        panic!("the fit did not come back: {:?}", h.state().session.log);
    };
    assert_eq!(again.accel.ls.cal, fitted);
}

mod card;
mod closing;
mod device;
mod digits;
mod dynamic;
mod dynstep;
mod export;
mod free;
mod held;
mod layout;
mod mag;
mod mag_left;
mod mag_sphere;
mod memory;
mod noise;
mod open_log;
mod open_recording;
mod records;
mod stale;
mod status_log;
mod table;
mod table_leftovers;
mod thermal;
mod units;
mod units_device;
mod units_memory;
mod units_verify;
mod walk;
mod words;
