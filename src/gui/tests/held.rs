//! A unit that already corrects itself is not undone: before a capture the wizard reads what
//! the unit holds and asks; calibrated on top of it, the write into the unit combines the two,
//! and reset first, the capture is of its raw output.

use super::*;
use crate::calib::core::correction::Correction;
use crate::gui::state::device::DeviceStage;
use crate::gui::state::settings::Preset;
use crate::io::device::{session, Firmware, Patience};

fn settings(dir: &std::path::Path) -> Settings {
    let mut st = Settings::default();
    st.choose_preset(Preset::Poses);
    st.unit_serial = "SN-HELD".into();
    st.export_dir = dir.display().to_string();
    st.history_db = dir.join("h.sqlite").display().to_string();
    st
}

/// Capture the six poses, fit, write the files and put the calibration into the unit; the
/// correction the unit then holds.
fn calibrate_and_write(h: &mut Harness<'static, App>) -> Correction {
    capture_and_fit(h);
    export_and_write(h)
}

/// Capture the six poses and fit them: on Results.
fn capture_and_fit(h: &mut Harness<'static, App>) {
    capture_poses(h, &SignedAxis::ALL);
    click(h, "Next: results");
    fit(h);
    assert!(
        h.state().session.fit_accepted(),
        "{:?}",
        h.state().session.log
    );
}

/// From Results: write the files and put the calibration into the unit; what it then holds.
fn export_and_write(h: &mut Harness<'static, App>) -> Correction {
    click(h, "Next: export");
    click(h, "Write the files");
    assert_eq!(
        h.state().session.exported.len(),
        4,
        "{:?}",
        h.state().session.error
    );
    click(h, "Write to the unit…");
    assert!(
        matches!(h.state().session.device, Some(DeviceStage::Preview(_))),
        "{:?}",
        h.state().session.error
    );
    click(h, "Write these values into the unit");
    assert!(matches!(
        h.state().session.device,
        Some(DeviceStage::Written(_))
    ));
    held(h)
}

fn held(h: &Harness<'static, App>) -> Correction {
    let link = h
        .state()
        .session
        .source
        .as_ref()
        .unwrap()
        .firmware()
        .unwrap();
    let mut dev = session::open(Firmware::Memscal, Box::new(link), Patience::default()).unwrap();
    let opts = crate::gui::state::device::options(Firmware::Memscal);
    session::read_held(dev.as_mut(), &opts).unwrap().correction
}

/// The same unit again, on a new capture: Cancel, then the poses started again.
fn again(h: &mut Harness<'static, App>) {
    click(h, "Cancel");
    click(h, "Yes, discard");
    assert_eq!(h.state().step(), Step::Plan);
    click(h, "Start the poses");
    assert_eq!(h.state().step(), Step::Poses);
}

#[test]
fn a_unit_calibrated_after_a_write_is_asked_about_and_calibrated_on_top_keeps_its_correction() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness_sized(settings(dir.path()), 40.0, 1600.0);
    connect_and_plan(&mut h);
    // A unit as it left the factory: no question.
    assert!(h.state().session.held.is_none());
    let first = calibrate_and_write(&mut h);
    assert!(
        (first.accel.corrected_from_raw[(0, 0)] - 1.0).abs() > 1e-3,
        "{first:?}"
    );
    again(&mut h);
    // The question, and no capture until it is answered.
    h.get_by_label_contains("This unit already corrects its output");
    let kx = format!(
        "{:+.0}",
        (first.accel.corrected_from_raw[(0, 0)] - 1.0) * 1e6
    );
    h.get_by_label_contains(&format!("scale errors x, y, z {kx},"));
    assert!(h.query_by_label("Place +x up").is_none());
    click(&mut h, "Calibrate on top of it");
    capture_and_fit(&mut h);
    // Results say what the near-zero parameters are: what is left after the unit's own.
    h.get_by_label_contains("Calibrated on top of the correction the unit holds");
    let second = export_and_write(&mut h);
    // The unit still corrects as the first calibration did: the new one, fitted on its
    // corrected output, only adds what is left (a few ppm and µg of noise), never undoes it.
    let d = (second.accel.params() - first.accel.params()).amax();
    let dg = (second.gyro.params() - first.gyro.params()).amax();
    assert!(
        d < 2e-3 && dg < 2e-3,
        "accel {d}, gyro {dg}: the first correction undone"
    );
    let file =
        crate::io::formats::load::from_file(std::path::Path::new(&h.state().session.exported[0]))
            .unwrap();
    let notes = file.memscal.unwrap().metadata.notes;
    assert!(
        notes.contains("on top of the correction the unit held"),
        "{notes}"
    );
}

#[test]
fn a_unit_reset_first_is_calibrated_on_its_raw_output() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness_sized(settings(dir.path()), 40.0, 1600.0);
    connect_and_plan(&mut h);
    let first = calibrate_and_write(&mut h);
    again(&mut h);
    click(&mut h, "Reset the unit's correction first");
    // The unit holds nothing now, and its values before are saved.
    let reset = held(&h);
    assert!(crate::gui::state::held::is_identity(&reset.accel));
    assert!(std::fs::read_dir(dir.path()).unwrap().any(|e| e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .contains("backup")));
    h.step();
    h.get_by_label("Place +x up");
    let second = calibrate_and_write(&mut h);
    // Fitted on the raw output again: the same calibration as the first, within its noise.
    let d = (second.accel.params() - first.accel.params()).amax();
    assert!(d < 2e-3, "{d}");
}

#[test]
fn a_copy_of_the_calibration_in_the_unit_is_verified_on_its_own_output_not_applied_twice() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness_sized(settings(dir.path()), 40.0, 1600.0);
    connect_and_plan(&mut h);
    calibrate_and_write(&mut h);
    // The same calibration under another name (copied to a USB stick and back).
    let copy = dir.path().join("copy-of-the-calibration.json");
    std::fs::copy(&h.state().session.exported[0], &copy).unwrap();
    h.state_mut().apply(Action::StartVerify {
        calibration: copy.display().to_string(),
        tolerance: String::new(),
        poses_only: true,
    });
    h.step();
    assert_eq!(h.state().step(), Step::Poses);
    let v = h.state().session.verify.as_ref().unwrap();
    assert!(
        v.on_unit,
        "the file would be applied over the unit's own correction"
    );
    capture_poses(&mut h, &SignedAxis::ALL);
    click(&mut h, "Next: verification");
    let result = h
        .state()
        .session
        .verify
        .as_ref()
        .and_then(|v| v.result.clone())
        .unwrap();
    assert!(result.passed(), "{:#?}", result.failures());
}
