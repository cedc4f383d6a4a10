//! Export's "Write to the unit" on the simulated unit: the calibration goes into its
//! firmware (memscal's command set), reads back, and the unit's own output then passes the
//! plan again (its poses against g, its rate steps against the table's rates) with nothing
//! applied by memscal.

use crate::gui::state::device::{all_read_back, DeviceStage};
use crate::gui::state::settings::Settings;
use crate::gui::state::wizard::Step;
use crate::gui::tests::{capture_plan, click, connect_and_plan, fit, harness_sized};
use crate::io::device::{engine::Backup, session, Firmware, Patience};
use egui_kittest::kittest::Queryable;

#[test]
fn the_calibration_goes_into_the_simulated_unit_and_its_own_output_then_passes() {
    let dir = tempfile::tempdir().unwrap();
    let settings = Settings {
        export_dir: dir.path().display().to_string(),
        unit_serial: "SN-DEV-1".into(),
        history_db: dir.path().join("h.sqlite").display().to_string(),
        ..Settings::default()
    };
    // Tall enough for the Export page with the preview of 24 values.
    let mut h = harness_sized(settings, 60.0, 1600.0);
    connect_and_plan(&mut h);
    capture_plan(&mut h);
    click(&mut h, "Next: results");
    fit(&mut h);
    // The simulated unit has a magnetometer, which this plan does not calibrate: said.
    h.get_by_label_contains("the unit has a magnetometer, which the six poses");
    click(&mut h, "Next: export");
    assert_eq!(h.state().step(), Step::Export);
    click(&mut h, "Write the files");
    let cal = h.state().session.exported[0].clone();
    click(&mut h, "Write to the unit…");
    // The preview: the whole model, 24 values, the unit as it left the factory (identity).
    h.get_by_label_contains("memscal firmware holds the whole model");
    let Some(DeviceStage::Preview(p)) = &h.state().session.device else {
        panic!("no preview: {:?}", h.state().session.error);
    };
    assert_eq!(p.values.len(), 24);
    let identity = crate::calib::core::model::TriadCalibration::identity().params();
    for (k, (name, now, _)) in p.values.iter().enumerate() {
        assert_eq!(*now, identity[k % 12], "{name}");
    }
    preview_in_results_words(&h);
    click(&mut h, "Write these values into the unit");
    let Some(DeviceStage::Written(w)) = &h.state().session.device else {
        panic!("not written: {:?}", h.state().session.device);
    };
    assert!(all_read_back(&w.rows), "{:?}", w.rows);
    // The backup holds what the unit had: the identity.
    let b: Backup = serde_json::from_str(&std::fs::read_to_string(&w.backup).unwrap()).unwrap();
    assert_eq!(b.params.len(), 24);
    assert!(b
        .params
        .iter()
        .enumerate()
        .all(|(k, v)| v.value == identity[k % 12]));
    holds_the_file(&h, &cal);
    // The unit's own output, the plan again (its poses and rate steps), nothing applied: it
    // passes against g and the table's rates.
    click(&mut h, "Verify on the unit's own output");
    assert_eq!(h.state().step(), Step::Poses);
    let v = h.state().session.verify.as_ref().unwrap();
    assert!(v.on_unit && h.state().session.plan.gyroscope.is_some());
    assert_eq!(v.correction.accel.params(), identity);
    capture_plan(&mut h);
    click(&mut h, "Next: verification");
    assert_eq!(h.state().step(), Step::Verify);
    let result = h
        .state()
        .session
        .verify
        .as_ref()
        .and_then(|v| v.result.clone())
        .unwrap();
    assert!(result.passed(), "{:#?}", result.failures());
    // The gyroscope's scales and misalignments written are checked on the rate steps.
    let rates = result
        .checks
        .iter()
        .filter(|c| matches!(c.kind, crate::calib::verify::CheckKind::RateError { .. }))
        .filter(|c| c.outcome() == crate::calib::verify::Outcome::Pass)
        .count();
    assert!(rates > 0, "{:#?}", result.checks);
    assert!(h
        .query_by_label_contains("not checked: the gyroscope's scales")
        .is_none());
    // Checking the file on that output would correct it twice: the page says so.
    h.get_by_label_contains("applies it a second time");
    let saved = crate::gui::state::verify::on_unit_path(std::path::Path::new(&cal));
    assert!(saved.exists(), "{}", saved.display());
    // The file's own check, NAME.verify.json, is not this one.
    assert!(!crate::gui::state::verify::result_path(std::path::Path::new(&cal)).exists());
}

/// The unit holds the calibration file `cal`, read back over its own link.
fn holds_the_file(h: &egui_kittest::Harness<'static, crate::gui::app::App>, cal: &str) {
    let link = h
        .state()
        .session
        .source
        .as_ref()
        .unwrap()
        .firmware()
        .unwrap();
    let mut dev = session::open(Firmware::Memscal, Box::new(link), Patience::default()).unwrap();
    let opts = session::Options {
        firmware: Firmware::Memscal,
        instance: 0,
        compass: 0,
        accel_id: None,
        gyro_id: None,
        patience: Patience::default(),
    };
    let held = session::read_held(dev.as_mut(), &opts).unwrap();
    let file = crate::io::formats::load::from_file(std::path::Path::new(cal)).unwrap();
    let d = (held.correction.accel.params() - file.correction.accel.params()).amax();
    let dg = (held.correction.gyro.params() - file.correction.gyro.params()).amax();
    assert!(d < 1e-9 && dg < 1e-9, "{d} {dg}");
}

/// The preview's values in Results' words and units, the internal names behind a hover.
fn preview_in_results_words(h: &egui_kittest::Harness<'static, crate::gui::app::App>) {
    h.get_by_label("accelerometer x scale error");
    h.get_by_label("gyroscope misalignment y–z");
    h.get_by_label("gyroscope z offset");
    assert!(h.query_by_label("A.k_x").is_none());
    assert!(h.query_by_label_contains("T · raw").is_none());
    // The unit as it left the factory holds no scale error: 3 scales × 2 sensors.
    assert_eq!(h.query_all_by_label("+0.0 ppm").count(), 6);
    assert!(h.query_all_by_label_contains(" mg").count() >= 3);
    assert!(h.query_all_by_label_contains(" °/s").count() >= 3);
}
