//! One unit through `calibrate --port P --out FILE`: its samples go to a recording (`--record`,
//! or a temporary one beside FILE) and the fit reads them back, as a batch's unit does. The
//! truths: the simulated unit's own parameters, and `memscal fit` of the same recording.

mod units_common;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};
use units_common::{bin, json, text};

/// The simulated unit `seed` on a new pseudo-terminal at `link`, with `args` (waited for).
fn spawn_unit(link: &Path, seed: &str, args: &[&str]) -> std::process::Child {
    let sim = Command::new(bin())
        .args(["simulate", "--pty", "--seed", seed, "--speed", "40"])
        .args(["--link", link.to_str().unwrap()])
        .args(args)
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(5);
    while !link.exists() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    sim
}

fn calibrate(link: &Path, extra: &[&str]) -> Output {
    Command::new(bin())
        .args([
            "calibrate",
            "--port",
            link.to_str().unwrap(),
            "--plan",
            "quick",
        ])
        .args(extra)
        .output()
        .unwrap()
}

/// The correction matrices and offsets of a calibration file.
fn params(cal: &Path) -> Vec<f64> {
    let c = json(cal);
    let mut out = Vec::new();
    for triad in ["accelerometer", "gyroscope"] {
        for i in 0..3 {
            for j in 0..3 {
                out.push(c[triad]["correction_matrix"][i][j].as_f64().unwrap());
            }
            out.push(c[triad]["offset"][i].as_f64().unwrap());
        }
    }
    out
}

/// Without `--record`, the session's samples go to a temporary recording beside the output,
/// said at the start: fitted from it (the calibration matches the unit's truth, and `memscal
/// fit` of that same recording gives the same calibration), and it is removed once the
/// calibration is written.
#[test]
fn one_unit_is_fitted_from_its_temporary_recording_then_removes_it() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("imu");
    let truth = dir.path().join("truth.json");
    let mut sim = spawn_unit(
        &link,
        "8",
        &[
            "--plan",
            "quick",
            "--auto",
            "--start-after-s",
            "1.5",
            "--truth",
            truth.to_str().unwrap(),
        ],
    );
    let cal = dir.path().join("cal.json");
    let temp = dir.path().join("cal.recording.csv");
    let o = calibrate(
        &link,
        &["--timeout-s", "60", "--out", cal.to_str().unwrap()],
    );
    let _ = sim.kill();
    let _ = sim.wait();
    let said = text(&o);
    assert!(o.status.success(), "{said}");
    assert!(
        said.contains(&format!("recording to {}", temp.display())),
        "{said}"
    );
    assert!(!temp.exists(), "the temporary recording is left: {said}");
    assert!(said.contains("the temporary recording"), "{said}");
    let (got, want) = (params(&cal), params(&truth));
    for (k, (g, w)) in got.iter().zip(&want).enumerate() {
        let tol = if k % 4 == 3 { 2e-3 } else { 2e-4 };
        assert!((g - w).abs() < tol, "parameter {k}: {g} vs {w}");
    }
}

/// With `--record`, the calibration is the fit of what the recording holds: `memscal fit` of
/// the recording gives the same parameters (to well within their uncertainty).
#[test]
fn one_unit_calibrated_is_the_fit_of_its_recording() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("imu");
    let mut sim = spawn_unit(
        &link,
        "9",
        &["--plan", "quick", "--auto", "--start-after-s", "1.5"],
    );
    let (cal, rec) = (dir.path().join("cal.json"), dir.path().join("rec.csv"));
    let o = calibrate(
        &link,
        &[
            "--timeout-s",
            "60",
            "--out",
            cal.to_str().unwrap(),
            "--record",
            rec.to_str().unwrap(),
        ],
    );
    let _ = sim.kill();
    let _ = sim.wait();
    assert!(o.status.success(), "{}", text(&o));
    assert!(rec.exists(), "a --record recording is kept");
    let again = dir.path().join("again.json");
    let o = Command::new(bin())
        .args(["fit", rec.to_str().unwrap(), "--plan", "quick", "--out"])
        .arg(&again)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    for (k, (a, b)) in params(&cal).iter().zip(params(&again)).enumerate() {
        assert!((a - b).abs() < 2e-5, "parameter {k}: {a} vs {b}");
    }
    assert_eq!(
        json(&cal)["metadata"]["recording_sha256"],
        json(&again)["metadata"]["recording_sha256"]
    );
}

/// A session that ends without a calibration (timed out: the unit lies still on one pose)
/// keeps its temporary recording, names it, and says how to fit it again.
#[test]
fn a_failed_session_keeps_its_temporary_recording_and_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("imu");
    // No --auto: the unit lies still and the plan is never complete.
    let mut sim = spawn_unit(&link, "10", &["--plan", "quick"]);
    let cal = dir.path().join("cal.json");
    // An earlier session's temporary recording is never replaced: the next name is taken.
    std::fs::write(dir.path().join("cal.recording.csv"), "not mine\n").unwrap();
    let temp = dir.path().join("cal.recording-2.csv");
    let o = calibrate(&link, &["--timeout-s", "4", "--out", cal.to_str().unwrap()]);
    let _ = sim.kill();
    let _ = sim.wait();
    let said = text(&o);
    assert_eq!(o.status.code(), Some(3), "{said}");
    assert!(temp.exists(), "{said}");
    assert_eq!(
        std::fs::read_to_string(dir.path().join("cal.recording.csv")).unwrap(),
        "not mine\n"
    );
    let lines = std::fs::read_to_string(&temp).unwrap().lines().count();
    assert!(lines > 100, "{lines} lines in {}", temp.display());
    assert!(
        said.contains(&format!("the recording {} is kept", temp.display()))
            && said.contains("memscal fit"),
        "{said}"
    );
    assert!(!cal.exists());
}
