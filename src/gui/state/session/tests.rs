//! The session's own tests: its mode, rejections, ports.

use super::*;

#[test]
fn the_mode_follows_the_plan_and_the_verification() {
    let mut s = Session::new(1.0);
    assert_eq!(s.mode(), Mode::Fixture);
    s.restart_capture(Plan::free());
    assert_eq!(s.mode(), Mode::Free);
    s.verify = Some(crate::gui::state::verify::VerifyState {
        correction: crate::calib::core::correction::Correction::new(
            crate::calib::core::model::TriadCalibration::identity(),
            crate::calib::core::model::TriadCalibration::identity(),
        ),
        source: "x.json".into(),
        path: "x.json".into(),
        binding: Default::default(),
        tolerances: Default::default(),
        result: None,
        saved: None,
        calibration_plan: None,
        on_unit: false,
        file: None,
    });
    // A verification is one whatever the plan: its capture leads to Verify.
    assert_eq!(s.mode(), Mode::Verification);
    assert!(s.verifying());
}

fn too_short(pose: &str) -> Unusable {
    Unusable::TooShort {
        kind: SegmentKind::Pose {
            pose: pose.parse().unwrap(),
        },
        held_s: 5.2,
        needed_s: 10.0,
    }
}

fn captured(pose: &str) -> ProgressEvent {
    ProgressEvent::Captured {
        kind: SegmentKind::Pose {
            pose: pose.parse().unwrap(),
        },
        held_s: 20.0,
        again: false,
    }
}

#[test]
fn a_rejection_clears_when_its_pose_is_captured_and_not_before() {
    let mut s = Session::new(1.0);
    s.on_progress(&ProgressEvent::Rejected {
        reason: too_short("+x"),
    });
    // Another pose captured: the +x rejection still stands.
    s.on_progress(&captured("-y"));
    assert_eq!(s.rejection, Some(too_short("+x")));
    s.on_progress(&captured("+x"));
    assert_eq!(s.rejection, None);
    // A new capture starts clean, rejection and all.
    s.rejection = Some(too_short("+z"));
    s.restart_capture(Plan::quick());
    assert_eq!(s.rejection, None);
}

#[test]
fn a_path_that_is_no_port_is_said_in_one_sentence_before_any_reader_starts() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("rec.csv");
    std::fs::write(&file, "t,ax\n").unwrap();
    let mut s = Session::new(1.0);
    let st = Settings {
        use_sim: false,
        port: file.display().to_string(),
        ..Settings::default()
    };
    let e = s.open(&st).unwrap_err().to_string();
    assert!(e.contains("is a file, not a serial port"), "{e}");
    assert!(s.source.is_none() && s.log.is_empty(), "{:?}", s.log);
    let st = Settings {
        port: dir.path().join("ttyUSB9").display().to_string(),
        ..st
    };
    let e = s.open(&st).unwrap_err().to_string();
    assert!(
        e.contains("ttyUSB9: no such device: plug the unit in"),
        "{e}"
    );
    assert!(s.source.is_none());
    // Nothing was captured: a disconnection does not speak of discarded captures.
    s.close(false);
    assert_eq!(s.log.last().map(String::as_str), Some("disconnected"));
}

#[test]
fn a_silent_port_is_named_after_the_silence_only() {
    let mut s = Session::new(1.0);
    s.silence = Duration::from_millis(50);
    s.link = Some(Link {
        name: "/dev/ttyUSB0".into(),
        opened: Instant::now(),
        status: None,
        start: 0,
        shift_s: None,
    });
    assert_eq!(s.silent(), None, "too soon to say");
    std::thread::sleep(Duration::from_millis(80));
    assert_eq!(
        s.silent().as_deref(),
        Some("no bytes from /dev/ttyUSB0 in 0 s: check the cable and the baud rate")
    );
}
