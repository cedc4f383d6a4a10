//! The wizard's records, driven like a technician would on the simulated IMU: Export writes
//! the files and the history record, its Certificate button the certificate beside them;
//! the previous calibration of the same serial is shown beside the new one, a parameter moved
//! by more than 3σ marked.

use crate::calib::core::axis::SignedAxis;
use crate::calib::plan::segments::SegmentKind;
use crate::gui::app::App;
use crate::gui::state::session::FitState;
use crate::gui::state::settings::Settings;
use crate::gui::state::wizard::Step;
use crate::gui::tests::{click, until};
use crate::io::history::{CalibrationRecord, Filter, Store, Target};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;

fn harness(settings: Settings) -> Harness<'static, App> {
    crate::gui::tests::harness_with(settings, 60.0)
}

/// Connect the simulated unit, hold every pose and rate step, and fit.
fn to_results(h: &mut Harness<'static, App>) {
    click(h, "Connect");
    click(h, "Start the poses");
    for p in SignedAxis::ALL {
        click(h, &format!("Place {p} up"));
        until(h, 20.0, "a pose", |a| {
            a.session
                .tracker
                .captured
                .iter()
                .any(|s| s.kind == SegmentKind::Pose { pose: p })
        });
    }
    click(h, "Next: gyroscope");
    click(h, "Run the remaining steps");
    until(h, 90.0, "every rate step", |a| a.session.rates_complete());
    until(h, 20.0, "the table stopped", |a| !a.session.table_turning());
    h.step();
    click(h, "Next: results");
    until(h, 60.0, "the fit", |a| {
        !matches!(a.session.fit, FitState::Running(_) | FitState::Idle)
    });
    h.step();
    h.step();
    assert_eq!(h.state().step(), Step::Results);
}

#[test]
fn certificate_from_results_and_the_previous_calibration_with_a_moved_parameter() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("history.sqlite");
    let settings = Settings {
        export_dir: dir.path().display().to_string(),
        unit_serial: "SN-REC-1".into(),
        history_db: db.display().to_string(),
        bench: "table 3".into(),
        ..Settings::default()
    };
    let mut h = harness(settings);
    to_results(&mut h);
    h.get_by_label_contains("No earlier calibration of SN-REC-1");
    // Results' Certificate is a look at it: Export writes the files, the record and the
    // certificate beside them.
    click(&mut h, "Next: export");
    click(&mut h, "Write the files");
    click(&mut h, "Certificate");
    let s = &h.state().session;
    assert_eq!(s.exported.len(), 4, "{:?}", s.error);
    click(&mut h, "5 Results");
    assert_eq!(h.state().step(), Step::Results);
    // Results looks the history up again (as it does after "Verify this unit"): the record
    // just written is this calibration itself, never an earlier one to compare with.
    h.state_mut().forms.results = Default::default();
    h.step();
    h.step();
    h.get_by_label_contains("No earlier calibration of SN-REC-1");
    let s = &h.state().session;
    let cert = crate::gui::pages::records::certificate_path(std::path::Path::new(&s.exported[0]));
    let page = std::fs::read_to_string(&cert).unwrap();
    assert!(page.contains("SN-REC-1") && page.contains("SIMULATED UNIT"));
    assert!(page.contains("table 3"));
    // Recorded once; a copy of it, earlier and with the accelerometer's k_x 1 % higher (far
    // over its 1σ of some 20 ppm), stands in for an older calibration of this unit.
    let mut store = Store::open(&Target::Sqlite(db.clone())).unwrap();
    let all: Vec<CalibrationRecord> = store.calibrations(&Filter::default()).unwrap();
    assert_eq!(all.len(), 1);
    let mut old: serde_json::Value = serde_json::from_str(&all[0].entry.calibration_json).unwrap();
    let k = old["accelerometer"]["correction_matrix"][0][0]
        .as_f64()
        .unwrap();
    old["accelerometer"]["correction_matrix"][0][0] = serde_json::json!(k + 0.01);
    let mut entry = all[0].entry.clone();
    entry.calibration_json = old.to_string();
    entry.created_utc = "2099-01-01T00:00:00Z".into();
    store.add_calibration(&entry).unwrap();
    // The page looks the history up again (a new fit, here: its state forgotten).
    h.state_mut().forms.results = Default::default();
    h.step();
    h.step();
    h.get_by_label_contains("1 parameter(s) moved by more than 3 σ");
    assert_eq!(h.query_all_by_label("MOVED").count(), 1);
}

/// A memscal calibration file holding the simulated unit's true correction (the wizard's
/// simulator is `Truth::random(1)`), serial `serial`: every check on a fresh capture passes.
fn true_calibration(dir: &std::path::Path, serial: &str) -> std::path::PathBuf {
    use crate::calib::core::model::{Params, Triad};
    use crate::calib::estimate::ls::{Estimate, ModelScope};
    use crate::io::calfile::TriadBlock;
    let truth = crate::calib::sim::Truth::random(1);
    let mut cal: serde_json::Value =
        serde_json::from_str(include_str!("../../../tests/golden/cal.json")).unwrap();
    for (name, triad, t) in [
        ("accelerometer", Triad::Accelerometer, truth.accel),
        ("gyroscope", Triad::Gyroscope, truth.gyro),
    ] {
        let est = Estimate {
            cal: t,
            std: Params::from_element(1e-5),
            scope: ModelScope::Full,
            noise_var: nalgebra::Vector3::zeros(),
            misfit: nalgebra::Vector3::zeros(),
            n: 1000,
        };
        cal[name] = serde_json::to_value(TriadBlock::from_estimate(triad, &est, [0.0; 3])).unwrap();
    }
    cal["metadata"]["unit_serial"] = serde_json::json!(serial);
    let path = dir.join("unit.json");
    std::fs::write(&path, serde_json::to_string_pretty(&cal).unwrap()).unwrap();
    path
}

#[test]
fn verify_with_what_is_captured_counts_the_missing_rate_steps_as_not_measured() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("history.sqlite");
    let cal = true_calibration(dir.path(), "SN-VER-8");
    let settings = Settings {
        export_dir: dir.path().display().to_string(),
        history_db: db.display().to_string(),
        ..Settings::default()
    };
    let mut h = harness(settings);
    click(&mut h, "Connect");
    h.state_mut()
        .apply(crate::gui::state::wizard::Action::StartVerify {
            calibration: cal.display().to_string(),
            tolerance: String::new(),
            poses_only: false,
        });
    h.step();
    assert_eq!(
        h.state().step(),
        Step::Poses,
        "{:?}",
        h.state().session.error
    );
    for p in SignedAxis::ALL {
        click(&mut h, &format!("Place {p} up"));
        until(&mut h, 20.0, "a pose", |a| {
            a.session
                .tracker
                .captured
                .iter()
                .any(|s| s.kind == SegmentKind::Pose { pose: p })
        });
    }
    click(&mut h, "Next: gyroscope");
    assert_eq!(h.state().step(), Step::Rates);
    click(&mut h, "Verify with what is captured");
    assert_eq!(h.state().step(), Step::Verify);
    // 6 gravity norms and 3 + 3 residual biases measured; the 24 rate steps not.
    let said = "PASS on 12 of 12 measured checks; rate steps not measured";
    h.get_by_label(said);
    assert_eq!(h.query_all_by_label("not measured").count(), 24);
    assert_eq!(h.query_all_by_label("FAIL").count(), 0);
    assert!(h.query_by_label_contains("±0.0000").is_none());
    // The same in the file beside the calibration, bound to it …
    let saved = crate::gui::state::verify::result_path(&cal);
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&saved).unwrap()).unwrap();
    assert_eq!(file["verdict"], said);
    assert_eq!(file["passed"], true);
    assert_eq!(file["complete"], false);
    assert_eq!(file["serial"], "SN-VER-8");
    let bytes = std::fs::read(&cal).unwrap();
    assert_eq!(file["calibration_sha256"], crate::io::sha::of_bytes(&bytes));
    let missing: Vec<&serde_json::Value> = file["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["kind"] == "missing")
        .collect();
    assert_eq!(missing.len(), 24);
    assert!(missing
        .iter()
        .all(|c| c["of"] == "rate_step" && c["pass"] == false && c["value"].is_null()));
    // … in the history …
    let mut store = Store::open(&Target::Sqlite(db.clone())).unwrap();
    let v = store.verifications("SN-VER-8").unwrap();
    assert_eq!(v.len(), 1);
    assert!(v[0].entry.passed);
    assert_eq!((v[0].entry.checks, v[0].entry.failures), (12, 0));
    // … and on the certificate.
    click(&mut h, "Certificate");
    let page = std::fs::read_to_string(crate::gui::pages::records::certificate_path(&cal))
        .unwrap_or_default();
    assert!(page.contains(said), "{:?}", h.state().session.error);
    assert!(page.contains("class=\"verdict pass\""));
    assert_eq!(
        page.matches("<td class=\"nm\">not measured</td>").count(),
        24
    );
    assert!(!page.contains("<td class=\"fail\">"));
}
