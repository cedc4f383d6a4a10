//! A batch of units on one fixture, end to end on pseudo-terminals: `simulate --pty --units N`
//! streams N different simulated units moved together, `calibrate` with one `--port` each
//! captures, fits and writes each, and every file is held against its own unit's truth.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_memscal")
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn text(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr)
}

/// The fixture: `n` simulated units from seed `seed` running the quick plan by themselves at
/// 40×, their links `dir/imu1` … and truths `dir/truth1.json` …, waited for here.
fn fixture(dir: &Path, n: usize, seed: u64, extra: &[&str]) -> (Child, Vec<PathBuf>) {
    let link = dir.join("imu");
    let truth = dir.join("truth.json");
    let sim = Command::new(bin())
        .args([
            "simulate", "--pty", "--plan", "quick", "--auto", "--speed", "40",
        ])
        .args(["--start-after-s", "1.5", "--units", &n.to_string()])
        .args(["--seed", &seed.to_string()])
        .args(["--link", link.to_str().unwrap()])
        .args(["--truth", truth.to_str().unwrap()])
        .args(extra)
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let links: Vec<PathBuf> = (1..=n).map(|k| dir.join(format!("imu{k}"))).collect();
    let deadline = Instant::now() + Duration::from_secs(10);
    while !links.iter().all(|l| l.exists()) && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    (sim, links)
}

fn calibrate(links: &[PathBuf], extra: &[&str]) -> (Output, f64) {
    let mut c = Command::new(bin());
    c.args(["calibrate", "--plan", "quick", "--timeout-s", "120"]);
    for l in links {
        c.args(["--port", l.to_str().unwrap()]);
    }
    let t0 = Instant::now();
    let out = c.args(extra).output().unwrap();
    (out, t0.elapsed().as_secs_f64())
}

/// The one-unit tolerances of `tests/serial.rs`: T within 2e-4, c within 2e-3.
fn matches_truth(cal: &Path, truth: &Path) -> Result<(), String> {
    if !cal.exists() {
        return Err(format!("{}: not written", cal.display()));
    }
    let (c, t) = (json(cal), json(truth));
    for triad in ["accelerometer", "gyroscope"] {
        for i in 0..3 {
            for j in 0..3 {
                let got = c[triad]["correction_matrix"][i][j].as_f64().unwrap();
                let want = t[triad]["correction_matrix"][i][j].as_f64().unwrap();
                if (got - want).abs() >= 2e-4 {
                    return Err(format!("{triad} T[{i}][{j}]: {got} vs {want}"));
                }
            }
            let got = c[triad]["offset"][i].as_f64().unwrap();
            let want = t[triad]["offset"][i].as_f64().unwrap();
            if (got - want).abs() >= 2e-3 {
                return Err(format!("{triad} c[{i}]: {got} vs {want}"));
            }
        }
    }
    Ok(())
}

fn history_rows(db: &Path, serial: &str) -> usize {
    let o = Command::new(bin())
        .args(["history", serial, "--csv", "--db", db.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .skip(1)
        .filter(|l| l.contains(serial))
        .count()
}

/// Four units with four error models under one schedule, and a fifth unplugged half-way: each
/// of the four written under its own serial and matching its own truth (not another's), each
/// recording and history record under its serial; the fifth named, its recording kept, no
/// calibration for it, exit 8.
#[test]
fn four_units_calibrated_together_and_a_fifth_that_dies_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let (mut sim, links) = fixture(dir.path(), 5, 21, &["--fault", "5:unplug:150"]);
    let (out_dir, db) = (dir.path().join("cals"), dir.path().join("history.sqlite"));
    let recs = dir.path().join("recs");
    let (o, _) = calibrate(
        &links,
        &[
            "--out-dir",
            out_dir.to_str().unwrap(),
            "--record-dir",
            recs.to_str().unwrap(),
            "--db",
            db.to_str().unwrap(),
            "--reconnect-s",
            "4",
        ],
    );
    let _ = sim.kill();
    let _ = sim.wait();
    let said = text(&o);
    assert_eq!(o.status.code(), Some(8), "{said}");
    for k in 1..=4 {
        let serial = format!("SIM-{}", 20 + k);
        let cal = out_dir.join(format!("{serial}.json"));
        let truth = dir.path().join(format!("truth{k}.json"));
        matches_truth(&cal, &truth).unwrap_or_else(|e| panic!("{serial}: {e}\n{said}"));
        // Its own truth, not a neighbour's: the units differ by more than the tolerance.
        let other = dir.path().join(format!("truth{}.json", k % 4 + 1));
        assert!(
            matches_truth(&cal, &other).is_err(),
            "{serial} matches unit {}",
            k % 4 + 1
        );
        let c = json(&cal);
        assert_eq!(c["metadata"]["unit_serial"], serial.as_str());
        let rec = recs.join(format!("{serial}.csv"));
        assert_eq!(
            c["metadata"]["recording"],
            rec.display().to_string().as_str()
        );
        assert!(rec.exists(), "{}", rec.display());
        assert_eq!(history_rows(&db, &serial), 1, "{serial}\n{said}");
    }
    // The fifth: named with what happened, its partial recording kept, nothing written.
    assert!(
        said.contains("batch not whole: 4 of 5 units calibrated")
            && said.contains("unit SIM-25 on")
            && said.contains("unplugged at"),
        "{said}"
    );
    assert!(!out_dir.join("SIM-25.json").exists());
    let partial = recs.join("SIM-25.csv");
    let lines = std::fs::read_to_string(&partial).unwrap().lines().count();
    assert!(lines > 1000, "{} holds {lines} lines", partial.display());
    assert_eq!(history_rows(&db, "SIM-25"), 0);
}

/// A unit that falls silent and one that streams garbage are each named for what they did; the
/// unit beside them is calibrated.
#[test]
fn a_silent_unit_and_a_garbage_unit_are_named_and_the_others_go_on() {
    let dir = tempfile::tempdir().unwrap();
    let faults = ["--fault", "2:silent:60", "--fault", "3:garbage:60"];
    let (mut sim, links) = fixture(dir.path(), 3, 31, &faults);
    let out_dir = dir.path().join("cals");
    let (o, _) = calibrate(
        &links,
        &[
            "--out-dir",
            out_dir.to_str().unwrap(),
            "--reconnect-s",
            "4",
            "--no-history",
        ],
    );
    let _ = sim.kill();
    let _ = sim.wait();
    let said = text(&o);
    assert_eq!(o.status.code(), Some(8), "{said}");
    matches_truth(
        &out_dir.join("SIM-31.json"),
        &dir.path().join("truth1.json"),
    )
    .unwrap();
    let line = |serial: &str| {
        said.lines()
            .find(|l| l.contains(&format!("unit {serial} on")))
            .unwrap_or_else(|| panic!("{serial} not named:\n{said}"))
            .to_string()
    };
    assert!(line("SIM-32").contains("silent"), "{said}");
    assert!(line("SIM-33").contains("streams garbage"), "{said}");
    for s in ["SIM-32", "SIM-33"] {
        assert!(!out_dir.join(format!("{s}.json")).exists());
        assert!(line(s).contains("is kept"), "{said}");
        assert!(out_dir.join(format!("{s}.csv")).exists());
    }
}

/// What a batch refuses before it opens a port: one file for several units, two units under
/// one serial, and a calibration already in the folder (never replaced).
#[test]
fn a_batch_refuses_one_out_file_equal_serials_and_an_existing_calibration() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| {
        let o = Command::new(bin()).args(args).output().unwrap();
        (o.status.code(), text(&o))
    };
    let cal = dir.path().join("cal.json");
    let (code, said) = run(&[
        "calibrate",
        "--port",
        "/dev/null",
        "--port",
        "/dev/zero",
        "--out",
        cal.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(1), "{said}");
    assert!(said.contains("2 --port with --out"), "{said}");
    let out_dir = dir.path().join("cals");
    let (code, said) = run(&[
        "calibrate",
        "--port",
        "/dev/null",
        "--port",
        "/dev/zero",
        "--serial",
        "A 1",
        "--serial",
        "A/1",
        "--out-dir",
        out_dir.to_str().unwrap(),
        "--no-history",
    ]);
    assert_eq!(code, Some(1), "{said}");
    assert!(said.contains("are both unit"), "{said}");
    std::fs::write(out_dir.join("B2.json"), "{}").unwrap();
    let (code, said) = run(&[
        "calibrate",
        "--port",
        "/dev/null",
        "--port",
        "/dev/zero",
        "--serial",
        "B1",
        "--serial",
        "B2",
        "--out-dir",
        out_dir.to_str().unwrap(),
        "--no-history",
    ]);
    assert_eq!(code, Some(1), "{said}");
    assert!(
        said.contains("B2.json") && said.contains("never replaced"),
        "{said}"
    );
    assert_eq!(
        std::fs::read_to_string(out_dir.join("B2.json")).unwrap(),
        "{}"
    );
    assert!(!out_dir.join("B1.csv").exists());
}
