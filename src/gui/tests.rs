//! The wizard driven like a technician would, on the simulated IMU (egui_kittest, no window).

use super::app::{App, FitState, Settings, Step};
use crate::calib::axis::SignedAxis;
use crate::calib::segments::SegmentKind;
use crate::calib::sim::Truth;
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use std::time::{Duration, Instant};

fn harness(speed: f64) -> Harness<'static, App> {
    let app = App::new(Settings::default(), speed);
    Harness::builder()
        .with_size([1280.0, 900.0])
        .build_ui_state(|ui, app: &mut App| app.show(ui), app)
}

/// Step the UI until `done` holds, or fail after `secs` of wall time.
fn until(h: &mut Harness<'static, App>, secs: f64, what: &str, done: impl Fn(&App) -> bool) {
    let end = Instant::now() + Duration::from_secs_f64(secs);
    while !done(h.state()) {
        assert!(
            Instant::now() < end,
            "timed out waiting for {what}; log: {:#?}",
            h.state().log
        );
        h.step();
        std::thread::sleep(Duration::from_millis(15));
    }
}

fn click(h: &mut Harness<'static, App>, label: &str) {
    h.get_by_label(label).click();
    h.step();
    h.step();
}

fn captured(app: &App, kind: SegmentKind) -> bool {
    app.tracker.captured.iter().any(|s| s.kind == kind)
}

fn connect_and_plan(h: &mut Harness<'static, App>) {
    click(h, "Connect");
    assert_eq!(h.state().step, Step::Plan);
    click(h, "Start the poses");
    assert_eq!(h.state().step, Step::Poses);
}

/// Place the simulated unit in each pose and wait until it is captured.
fn capture_poses(h: &mut Harness<'static, App>, poses: &[SignedAxis]) {
    for &pose in poses {
        click(h, &format!("Place {pose} up"));
        until(h, 20.0, &format!("pose {pose}"), |a| {
            captured(a, SegmentKind::Pose { pose })
        });
    }
}

/// Every pose and rate step of the plan, by the simulator's buttons.
fn capture_plan(h: &mut Harness<'static, App>) {
    capture_poses(h, &SignedAxis::ALL);
    click(h, "Next: gyroscope");
    assert_eq!(h.state().step, Step::Rates);
    while h.state().tracker.missing().iter().any(|k| !k.is_pose()) {
        let next = h
            .state()
            .tracker
            .missing()
            .into_iter()
            .find(|k| !k.is_pose())
            .unwrap();
        click(h, "Do it on the simulated table");
        until(h, 20.0, &next.label(), |a| captured(a, next));
    }
}

#[test]
fn whole_wizard_on_the_simulated_imu_exports_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(60.0);
    connect_and_plan(&mut h);
    capture_plan(&mut h);
    click(&mut h, "Next: results");
    until(&mut h, 60.0, "the fit", |a| {
        !matches!(a.fit, FitState::Running(_))
    });
    assert!(
        matches!(h.state().fit, FitState::Done(_)),
        "{:?}",
        h.state().log
    );
    click(&mut h, "Next: export");
    if let FitState::Done(r) = &h.state().fit {
        assert!(r.accepted(), "{:?}", r.rejections());
    }
    assert_eq!(h.state().step, Step::Export, "{:?}", h.state().log);
    h.state_mut().settings.export_dir = dir.path().display().to_string();
    h.state_mut().settings.unit_serial = "SN 7/A".into();
    h.step();
    click(&mut h, "Write the files");
    let exported = h.state().exported.clone();
    assert_eq!(exported.len(), 4, "{:?}", h.state().error);
    assert!(exported[0].contains("SN_7_A_"), "{exported:?}");
    let cal: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&exported[0]).unwrap()).unwrap();
    let truth = Truth::random(1);
    for (name, t) in [("accelerometer", truth.accel), ("gyroscope", truth.gyro)] {
        for i in 0..3 {
            for j in 0..3 {
                let got = cal[name]["correction_matrix"][i][j].as_f64().unwrap();
                assert!(
                    (got - t.corrected_from_raw[(i, j)]).abs() < 3e-4,
                    "{name} T[{i}][{j}] {got} vs {}",
                    t.corrected_from_raw[(i, j)]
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
    // The raw recording reads back.
    let rec =
        crate::io::recording::read_csv_file(std::path::Path::new(&exported[1]), None).unwrap();
    // Everything up to the export (the unit streams on after it).
    assert!(rec.samples.len() > 100_000 && rec.samples.len() <= h.state().samples.len());
    // The header and the imucal file are written beside it.
    assert!(exported[2].ends_with(".h") && exported[3].ends_with(".imucal.json"));
    // Verify: a fresh capture of the plan with the calibration just written passes every check.
    click(&mut h, "Verify this unit");
    assert_eq!(h.state().step, Step::Poses);
    capture_plan(&mut h);
    click(&mut h, "Next: verification");
    assert_eq!(h.state().step, Step::Verify);
    let v = h
        .state()
        .verify
        .as_ref()
        .and_then(|v| v.result.clone())
        .unwrap();
    assert!(v.passed(), "{:#?}", v.failures());
    assert!(v.checks.len() >= 6 + 24 + 6, "{}", v.checks.len());
    h.get_by_label_contains("PASS: all");
}

#[test]
fn a_pose_can_be_redone() {
    let mut h = harness(60.0);
    connect_and_plan(&mut h);
    let pose: SignedAxis = "-y".parse().unwrap();
    click(&mut h, "Place -y up");
    until(&mut h, 20.0, "pose -y", |a| {
        captured(a, SegmentKind::Pose { pose })
    });
    click(&mut h, "Redo -y");
    assert!(!captured(h.state(), SegmentKind::Pose { pose }));
    // The unit is still in −y: holding it again captures it again.
    click(&mut h, "Place +z up");
    click(&mut h, "Place -y up");
    until(&mut h, 20.0, "pose -y again", |a| {
        captured(a, SegmentKind::Pose { pose })
    });
}

#[test]
fn a_wrong_rate_is_rejected_in_words() {
    let mut h = harness(60.0);
    connect_and_plan(&mut h);
    if let Some(crate::gui::source::Source::Sim(s)) = &h.state().source {
        s.command(crate::calib::sim::Command::Mount("+x".parse().unwrap()));
        s.command(crate::calib::sim::Command::Rate(150.0));
    }
    until(&mut h, 20.0, "a rejection", |a| {
        a.last_rejection
            .as_deref()
            .is_some_and(|r| r.contains("no planned rate"))
    });
}

#[test]
fn every_input_widget_is_labelled() {
    let mut h = harness(1.0);
    h.state_mut().settings.use_sim = false;
    h.step();
    for label in [
        "Port path",
        "Baud",
        "Unit serial number",
        "Operator",
        "Column map (text)",
        "Accelerometer unit",
        "Gyroscope unit",
    ] {
        h.get_by_label(label);
    }
    h.state_mut().settings.use_sim = true;
    // Widgets above the button changed: let the tree catch up before clicking.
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
    h.state_mut().step = Step::Verify;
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
    h.state_mut().settings.accel_unit = "mps2".into();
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
        a.samples.len() >= 50 && a.status.as_ref().is_some_and(|s| s.malformed >= 1)
    });
    h.step();
    h.get_by_label(
        "|accel| reads 0.102 g at rest, not 1 g: check the accelerometer unit and the column map",
    );
    assert_eq!(
        h.state().step,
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
    // The reader reports the failure as an event; the wizard says it.
    until(&mut h, 5.0, "the port error", |a| {
        a.log.iter().any(|l| l.contains("/dev/nonexistent-imu"))
    });
}

#[test]
fn engine_messages_render_with_the_built_in_fonts() {
    // Every message the engine can send is shown as it is: its symbols must be drawable.
    let text = super::plain("σ²/|u|² T⁻¹c → Hᵀ ≥ ≤ ≈ χ² √ ± ° µ … −");
    let mut h = Harness::new_ui(move |ui| {
        ui.label(text.clone());
    });
    h.run();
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
    assert!(
        h.state()
            .error
            .as_deref()
            .is_some_and(|e| e.contains("bench.toml")),
        "{:?}",
        h.state().error
    );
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
    until(&mut h, 60.0, "the fit", |a| {
        !matches!(a.fit, FitState::Running(_))
    });
    let FitState::Refused(why) = &h.state().fit else {
        panic!("expected a refusal, got {:?}", h.state().log)
    };
    assert!(why.contains("no rate step turns about the x axis"), "{why}");
    h.get_by_label_contains("Calibration refused");
    click(&mut h, "Back to the rate steps");
    assert_eq!(h.state().step, Step::Rates);
    // What was captured is kept.
    assert_eq!(h.state().tracker.captured.len(), 6);
}

#[test]
fn an_unplug_mid_pose_interrupts_the_hold_keeps_the_data_and_it_starts_again() {
    let mut h = harness(20.0);
    connect_and_plan(&mut h);
    let pose: SignedAxis = "+y".parse().unwrap();
    click(&mut h, "Place +y up");
    until(&mut h, 20.0, "the +y hold under way", |a| {
        a.holding
            .as_ref()
            .is_some_and(|(l, f, _)| l == "pose +y" && *f > 0.2)
    });
    let kept = h.state().samples.len();
    h.state_mut()
        .on_event(crate::io::reader::Event::Disconnected {
            error: "No such device".into(),
        });
    h.step();
    let s = h.state();
    assert!(
        s.connection.contains("interrupted")
            && s.connection.contains(&format!("{kept} samples kept")),
        "{}",
        s.connection
    );
    assert_eq!(s.interrupted.as_deref(), Some("pose +y"));
    assert!(s.samples.len() >= kept, "recorded data lost");
    h.get_by_label_contains("interrupted (port lost)");
    // The unit comes back (the simulator streams on): the hold starts again from the gap and
    // is captured whole, after the interruption.
    until(&mut h, 30.0, "pose +y after the gap", |a| {
        captured(a, SegmentKind::Pose { pose })
    });
    let seg = h.state().tracker.captured[0];
    assert!(
        seg.start >= kept,
        "the capture {}..{} reaches back before the gap at {kept}",
        seg.start,
        seg.end
    );
}

#[test]
fn a_pose_already_done_is_named_with_the_one_expected() {
    let mut h = harness(60.0);
    connect_and_plan(&mut h);
    let done: Vec<SignedAxis> = ["+x", "-x", "+y", "+z", "-z"]
        .iter()
        .map(|p| p.parse().unwrap())
        .collect();
    capture_poses(&mut h, &done);
    // Still in -z, now done: already the sentence. Then back to +x, also done, while -y is
    // the one left.
    until(&mut h, 20.0, "the sentence on -z", |a| {
        super::poses::wrong_pose(a).is_some_and(|s| s.contains("-z up"))
    });
    click(&mut h, "Place +x up");
    until(&mut h, 20.0, "the sentence on +x", |a| {
        super::poses::wrong_pose(a).is_some_and(|s| s.contains("+x up"))
    });
    let s = super::poses::wrong_pose(h.state()).unwrap();
    assert_eq!(s, "This reads +x up (already done), expected -y up");
    h.get_by_label(&s);
}

#[test]
fn the_folder_dialog_without_a_desktop_answers_and_the_typed_path_stays() {
    if std::env::var_os("DBUS_SESSION_BUS_ADDRESS").is_some() {
        eprintln!("skipped: this session has a desktop bus, a real dialog would open");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(60.0);
    connect_and_plan(&mut h);
    capture_plan(&mut h);
    click(&mut h, "Next: results");
    until(&mut h, 60.0, "the fit", |a| {
        matches!(a.fit, FitState::Done(_))
    });
    click(&mut h, "Next: export");
    h.state_mut().settings.export_dir = dir.path().display().to_string();
    h.step();
    click(&mut h, "Choose…");
    until(&mut h, 20.0, "the dialog's answer", |a| {
        a.folder_dialog.is_none()
    });
    assert_eq!(
        h.state().settings.export_dir,
        dir.path().display().to_string()
    );
    assert!(
        h.state().log.iter().any(|l| l.contains("type the folder")),
        "{:?}",
        h.state().log
    );
}
