//! "Open a recording" on Verify and on the hand-held session, against the command line on the
//! same file: a simulated session written as an ArduPilot DataFlash log by an independent
//! writer of the documented layout (`tests/logs/write_dataflash.py`), and PX4's own test log
//! (pyulog's, `tests/data/ulog/`) with its topic chooser. The wizard's checks are
//! `memscal verify`'s on the file, check by check; its hand-held fit is `memscal fit LOG --plan
//! free`'s, number by number.

use crate::gui::state::free::FreeFit;
use crate::gui::state::session::FitState;
use crate::gui::state::settings::Preset;
use crate::gui::state::wizard::Step;
use crate::gui::tests::{click, frame, harness, until};
use egui_kittest::kittest::Queryable;
use std::path::Path;

const ULOG: &str = "tests/data/ulog/sample_log_small.ulg";

fn cli(args: &[&str]) -> Result<(), crate::cmd::Failure> {
    crate::cmd::args::run_in_process(args)
}

fn p(dir: &tempfile::TempDir, name: &str) -> String {
    dir.path().join(name).display().to_string()
}

/// `csv` written as a DataFlash log by the independent writer.
fn dataflash(csv: &str, bin: &str) {
    let o = std::process::Command::new("python3")
        .args(["tests/logs/write_dataflash.py", csv, bin])
        .output()
        .expect("python3 runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn json(path: &str) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The checks of a verification file: (name, value, pass), in order.
fn checks(v: &serde_json::Value) -> Vec<(String, Option<f64>, bool)> {
    v["checks"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|c| {
                    (
                        c["name"].as_str().unwrap_or_default().to_string(),
                        c["value"].as_f64(),
                        c["pass"].as_bool().unwrap_or(false),
                    )
                })
                .collect()
        })
        .unwrap_or_default()
}

/// A simulated session on the quick plan, its calibration (fitted by the command line), and the
/// session as a DataFlash log; the plan the wizard checks on, saved for the command line.
struct Fixture {
    dir: tempfile::TempDir,
    cal: String,
    bin: String,
    plan: String,
}

fn fixture() -> Fixture {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let (csv, cal, bin) = (p(&dir, "q.csv"), p(&dir, "q.json"), p(&dir, "q.bin"));
    cli(&["simulate", "--plan", "quick", "--seed", "7", "--out", &csv]).expect("simulated");
    cli(&[
        "fit",
        &csv,
        "--plan",
        "quick",
        "--no-history",
        "--out",
        &cal,
    ])
    .expect("fitted");
    dataflash(&csv, &bin);
    let plan = p(&dir, "plan.toml");
    Fixture {
        dir,
        cal,
        bin,
        plan,
    }
}

/// The Verify page with `cal` under test and `rec` typed as its recording, checked, with the
/// Plan page's quick plan (saved to `plan` for the command line).
fn verify_page(f: &Fixture, rec: &str) -> egui_kittest::Harness<'static, crate::gui::app::App> {
    let mut h = harness(1.0);
    h.state_mut().settings.choose_preset(Preset::Quick);
    let plan = h.state().settings.plan().expect("the quick plan");
    std::fs::write(&f.plan, plan.to_toml()).expect("the plan written");
    click(&mut h, "7 Verify");
    assert_eq!(
        h.state().step(),
        Step::Verify,
        "Verify opens without a unit"
    );
    h.state_mut().settings.verify_path = f.cal.clone();
    h.state_mut().forms.verify.recording_path = rec.into();
    click(&mut h, "Check it");
    h
}

#[test]
fn verify_checks_a_dataflash_log_as_memscal_verify_checks_it() {
    let f = fixture();
    let mut h = verify_page(&f, &f.bin);
    frame(&mut h);
    let got = h.state().forms.verify.checked.as_ref().map(|c| {
        let v = c.state.result.as_ref().expect("checked");
        (v.verdict(), c.segments)
    });
    let (verdict, segments) = got.unwrap_or_else(|| {
        panic!(
            "no check: {:?} {:?}",
            h.state().forms.verify.error,
            h.state().forms.verify.told
        )
    });
    assert!(segments >= 6, "the six poses found in the log ({segments})");
    h.get_by_label_contains("dataflash log: read IMU:0");
    h.get_by_label_contains(&verdict);
    // The command line on the same file, the same plan.
    let out = p(&f.dir, "cli.verify.json");
    let _ = cli(&[
        "verify",
        &f.cal,
        &f.bin,
        "--plan",
        &f.plan,
        "--no-history",
        "--out",
        &out,
    ]);
    let want = checks(&json(&out));
    let saved = crate::gui::state::verify::result_path(Path::new(&f.cal));
    let have = checks(&json(&saved.display().to_string()));
    assert!(!want.is_empty());
    assert_eq!(have.len(), want.len(), "{have:?}\n{want:?}");
    for (a, b) in have.iter().zip(&want) {
        assert_eq!(a.0, b.0);
        assert_eq!(a.2, b.2, "{}", a.0);
        match (a.1, b.1) {
            (Some(x), Some(y)) => assert!(
                (x - y).abs() <= 1e-9 * y.abs().max(1e-9),
                "{}: {x} vs {y}",
                a.0
            ),
            (x, y) => assert_eq!(x.is_some(), y.is_some(), "{}", a.0),
        }
    }
    // The calibration checked on its own session: the poses pass.
    assert!(verdict.starts_with("PASS"), "{verdict}");
}

#[test]
fn verify_opens_a_px4_log_on_its_busiest_topic_with_the_readers_warning() {
    let f = fixture();
    let mut h = verify_page(&f, ULOG);
    // Several IMU topics: listed, and the chooser on the busiest (the command line's own).
    assert!(h.state().forms.verify.checked.is_none());
    h.get_by_label_contains("more than one IMU topic");
    h.get_by_label_contains(
        "sensor_combined:0 [sensor_combined] accelerometer + gyroscope: 1298 messages",
    );
    assert_eq!(
        h.state().forms.verify.opener.topic.as_deref(),
        Some("sensor_combined:0")
    );
    click(&mut h, "Check it");
    frame(&mut h);
    assert!(
        h.state().forms.verify.checked.is_some(),
        "{:?}",
        h.state().forms.verify.error
    );
    h.get_by_label_contains("ulog log: read sensor_combined:0");
    h.get_by_label_contains("warning: sensor_combined is the board's output");
    let have = checks(&json(
        &crate::gui::state::verify::result_path(Path::new(&f.cal))
            .display()
            .to_string(),
    ));
    let out = p(&f.dir, "cli.verify.json");
    let _ = cli(&[
        "verify",
        &f.cal,
        ULOG,
        "--plan",
        &f.plan,
        "--topic",
        "sensor_combined:0",
        "--mag-topic",
        "sensor_mag:0",
        "--no-history",
        "--out",
        &out,
    ]);
    assert_eq!(have, checks(&json(&out)));
}

#[test]
fn a_hand_held_session_from_a_log_fits_as_memscal_fit_plan_free() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let (csv, bin) = (p(&dir, "hand.csv"), p(&dir, "hand.bin"));
    cli(&[
        "simulate", "--plan", "free", "--mag", "--seed", "11", "--out", &csv,
    ])
    .expect("simulated");
    dataflash(&csv, &bin);
    let mut h = harness(1.0);
    click(&mut h, "Connect");
    h.state_mut().settings.choose_preset(Preset::Free);
    frame(&mut h);
    let plan = h.state().settings.plan().expect("the free plan");
    // The wizard's hand-held plan is the command line's preset.
    let preset = crate::cmd::load_plan("free").expect("the preset");
    assert_eq!(plan.free, preset.free);
    h.state_mut().forms.plan.hand_held.path = bin.clone();
    click(&mut h, "Fit the recording");
    assert_eq!(h.state().step(), Step::Results);
    until(&mut h, 120.0, "the free fit", |a| {
        matches!(&a.session.fit, FitState::Free(FreeFit::Done(_)))
    });
    frame(&mut h);
    assert!(
        h.state()
            .session
            .log
            .iter()
            .any(|l| l.contains("samples fitted as a hand-held session")),
        "{:?}",
        h.state().session.log
    );
    // The simulated unit is connected, but what is fitted is the log's: neither the page nor
    // the file says the figures are the simulator's.
    assert!(!h.state().session.data_simulated());
    assert!(h
        .query_by_label_contains("these figures are the built-in simulator's")
        .is_none());
    let read = crate::io::logs::read(Path::new(&bin), &Default::default()).expect("read");
    let FitState::Free(fit) = &h.state().session.fit else {
        panic!("a free fit")
    };
    let file = fit
        .file(&plan, &read.recording.samples, Default::default())
        .expect("an accepted fit");
    let have = serde_json::to_value(&file).expect("serialised");
    let out = p(&dir, "cli.json");
    cli(&["fit", &bin, "--plan", "free", "--no-history", "--out", &out]).expect("fitted");
    let want = json(&out);
    assert!(have["magnetometer"].is_object(), "the field fitted too");
    same_numbers(&have, &want, "", 1e-9);
}

/// Every number of two calibration files, outside their metadata and plan, equal to `rel`.
fn same_numbers(a: &serde_json::Value, b: &serde_json::Value, path: &str, rel: f64) {
    use serde_json::Value::*;
    match (a, b) {
        (Object(x), Object(y)) => {
            for (k, v) in x {
                match y.get(k) {
                    // What the file says of itself and of the site (the wizard's latitude and
                    // height; the preset has none), not the calibration.
                    _ if k == "metadata" || k == "plan" => {}
                    Some(w) => same_numbers(v, w, &format!("{path}.{k}"), rel),
                    None => assert!(v.is_null(), "{path}.{k}: not in the command line's file"),
                }
            }
        }
        (Array(x), Array(y)) => {
            assert_eq!(x.len(), y.len(), "{path}");
            for (k, (v, w)) in x.iter().zip(y).enumerate() {
                same_numbers(v, w, &format!("{path}[{k}]"), rel);
            }
        }
        (Number(x), Number(y)) => {
            let (x, y) = (
                x.as_f64().unwrap_or(f64::NAN),
                y.as_f64().unwrap_or(f64::NAN),
            );
            assert!((x - y).abs() <= rel * y.abs() + 1e-12, "{path}: {x} vs {y}");
        }
        (Null, Null) | (Bool(_), Bool(_)) | (String(_), String(_)) => {}
        (x, y) => panic!("{path}: {x} vs {y}"),
    }
}
