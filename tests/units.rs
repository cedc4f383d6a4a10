//! A batch of units on one fixture, end to end on pseudo-terminals: `simulate --pty --units N`
//! streams N different simulated units moved together, `calibrate` with one `--port` each
//! captures, fits and writes each, and every file is held against its own unit's truth.

mod units_common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};
use units_common::{bin, history_rows, json, matches_truth, text};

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

/// Three units bolted to one simulated table (`simulate --pty --units 3 --table`), the third
/// unplugged during the rate steps: the table's steps commanded once for all, each unit's holds
/// its own; the technician remounts when the console asks (once every unit holds the new
/// mounting's gravity the table turns again); the two others calibrated against their own
/// truths, the third named with its recording kept, the table stopped at the end, exit 8.
#[test]
fn three_units_on_one_table_and_one_that_dies_is_its_own_trouble() {
    use std::io::{BufRead, BufReader, Write};
    use std::os::unix::fs::OpenOptionsExt;
    use std::sync::{Arc, Mutex};
    let dir = tempfile::tempdir().unwrap();
    let plan = dir.path().join("plan.toml");
    std::fs::write(
        &plan,
        "name = 'table'\n[accelerometer]\nposes = ['+x','-x','+y','-y','+z','-z']\nhold_s = 20.0\n\
         [gyroscope]\nmountings = ['+x','+y','+z']\nrates_dps = [-300.0, -100.0, 100.0, 300.0]\nhold_s = 10.0\n",
    )
    .unwrap();
    let (link, truth, tlink) = (
        dir.path().join("imu"),
        dir.path().join("truth.json"),
        dir.path().join("table"),
    );
    // The third unit unplugged at 420 s of its time: after the poses, during the rate steps.
    let mut sim = Command::new(bin())
        .args(["simulate", "--pty", "--plan", plan.to_str().unwrap()])
        .args([
            "--speed",
            "40",
            "--seed",
            "31",
            "--units",
            "3",
            "--start-after-s",
            "1.5",
        ])
        .args([
            "--link",
            link.to_str().unwrap(),
            "--truth",
            truth.to_str().unwrap(),
        ])
        .args([
            "--table-link",
            tlink.to_str().unwrap(),
            "--fault",
            "3:unplug:420",
        ])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let links: Vec<PathBuf> = (1..=3)
        .map(|k| dir.path().join(format!("imu{k}")))
        .collect();
    let deadline = Instant::now() + Duration::from_secs(10);
    while !(links.iter().all(|l| l.exists()) && tlink.exists()) && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut hands = std::fs::OpenOptions::new()
        .write(true)
        .custom_flags(libc::O_NOCTTY)
        .open(&links[0])
        .unwrap();
    let out_dir = dir.path().join("cals");
    // An earlier batch's summary in the folder: kept as it is.
    std::fs::create_dir_all(&out_dir).unwrap();
    std::fs::write(out_dir.join("batch.csv"), "an earlier batch\n").unwrap();
    let mut c = Command::new(bin());
    c.args([
        "calibrate",
        "--plan",
        plan.to_str().unwrap(),
        "--timeout-s",
        "200",
    ]);
    for l in &links {
        c.args(["--port", l.to_str().unwrap()]);
    }
    let mut child = c
        .args(["--table", tlink.to_str().unwrap(), "--table-accel", "500"])
        .args(["--out-dir", out_dir.to_str().unwrap(), "--no-history"])
        .args(["--reconnect-s", "4"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let said = Arc::new(Mutex::new(String::new()));
    for pipe in [
        Box::new(child.stdout.take().unwrap()) as Box<dyn std::io::Read + Send>,
        Box::new(child.stderr.take().unwrap()),
    ] {
        let t = said.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                let mut t = t.lock().unwrap();
                t.push_str(&line);
                t.push('\n');
            }
        });
    }
    let heard = |words: &str| said.lock().unwrap().contains(words);
    let wait_for = |words: &str, secs: u64| {
        let end = Instant::now() + Duration::from_secs(secs);
        while !heard(words) && Instant::now() < end {
            std::thread::sleep(Duration::from_millis(20));
        }
    };
    // The technician: the six poses (52 s of the units' time each), then each mounting when
    // the console asks for it.
    wait_for("waiting on 3 units", 20);
    for p in ["+x", "-x", "+y", "-y", "+z", "-z"] {
        writeln!(hands, "POSE {p}").unwrap();
        std::thread::sleep(Duration::from_millis(1300));
    }
    for (m, words) in [
        ("+x", "mount the unit on the table with +x up"),
        ("+y", "remount the unit with +y up"),
        ("+z", "remount the unit with +z up"),
    ] {
        wait_for(words, 90);
        writeln!(hands, "MOUNT {m}").unwrap();
    }
    let end = Instant::now() + Duration::from_secs(120);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if Instant::now() > end {
            let _ = child.kill();
            break None;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    std::thread::sleep(Duration::from_millis(200));
    let _ = sim.kill();
    let _ = sim.wait();
    let said = said.lock().unwrap().clone();
    assert_eq!(status.and_then(|s| s.code()), Some(8), "{said}");
    // The table's steps once, for all: one command per rate and mounting.
    let commanded = said
        .matches("table: mounting +y: table to +100 °/s")
        .count();
    assert_eq!(commanded, 1, "{said}");
    for k in 1..=2 {
        let serial = format!("SIM-{}", 30 + k);
        let cal = out_dir.join(format!("{serial}.json"));
        let truth = dir.path().join(format!("truth{k}.json"));
        matches_truth(&cal, &truth).unwrap_or_else(|e| panic!("{serial}: {e}\n{said}"));
        let rec = out_dir.join(format!("{serial}.csv"));
        let header = std::fs::read_to_string(&rec).unwrap();
        assert!(
            header.lines().next().unwrap().ends_with(",table_dps"),
            "{serial}"
        );
    }
    assert!(!out_dir.join("SIM-33.json").exists(), "{said}");
    assert!(out_dir.join("SIM-33.csv").exists(), "{said}");
    assert!(said.contains("unit SIM-33 on"), "{said}");
    assert!(said.contains("unplugged"), "{said}");
    assert!(said.contains(": stopped"), "{said}");
    // The summary: one row per unit, the earlier one kept.
    let old = std::fs::read_to_string(out_dir.join("batch.csv")).unwrap();
    assert_eq!(old, "an earlier batch\n");
    let summary = std::fs::read_to_string(out_dir.join("batch-2.csv")).unwrap();
    let rows: Vec<Vec<String>> = summary.lines().skip(1).map(split_csv).collect();
    assert_eq!(rows.len(), 3, "{summary}");
    for k in 1..=3 {
        let serial = format!("SIM-{}", 30 + k);
        let row = rows
            .iter()
            .find(|r| r[0] == serial)
            .unwrap_or_else(|| panic!("{summary}"));
        if k == 3 {
            assert_eq!(row[2], "failed", "{summary}");
            assert!(row[3].contains("unplugged"), "{summary}");
            continue;
        }
        assert_eq!(row[2], "PASS", "{summary}");
        // The worst parameter against its limit, from the unit's own truth (method.md §5's
        // limits: k within 0.8–1.2, |m| under 0.1, biases under 0.5 g and 30 °/s).
        let t = json(&dir.path().join(format!("truth{k}.json")));
        let mut most: f64 = 0.0;
        for (triad, bias_max) in [
            ("accelerometer", 0.5 * 9.80665),
            ("gyroscope", 30f64.to_radians()),
        ] {
            let tt = &t[triad]["correction_matrix"];
            for i in 0..3 {
                for j in 0..3 {
                    let v = tt[i][j].as_f64().unwrap();
                    most = most.max(if i == j {
                        (v - 1.0).abs() / 0.2
                    } else {
                        v.abs() / 0.1
                    });
                }
                let c = json(&out_dir.join(format!("{serial}.json")))[triad]["bias"][i]
                    .as_f64()
                    .unwrap();
                most = most.max(c.abs() / bias_max);
            }
        }
        let got: f64 = row[5].parse().unwrap();
        assert!(
            (got - most).abs() < 5e-3,
            "{serial}: {got} vs {most}: {summary}"
        );
        assert!(row[8].ends_with(&format!("{serial}.json")) && row[9].ends_with(".csv"));
    }
}

/// A line of a CSV file, its quoted fields unquoted.
fn split_csv(line: &str) -> Vec<String> {
    let (mut out, mut cur, mut quoted) = (Vec::new(), String::new(), false);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// A pose held for ten minutes after its capture: the tracker looks at a bounded window (not
/// the ten minutes), captures it once, and the next pose after it as usual — what keeps a
/// batch's long holds out of memory (the samples are in each unit's recording).
#[test]
fn a_long_hold_keeps_a_bounded_window_and_the_next_pose_is_captured() {
    use memscal::calib::plan::progress::Tracker;
    use memscal::calib::plan::Plan;
    use memscal::calib::sim::{Command, SimConfig, SimImu, Truth};
    let plan = Plan::quick();
    let mut imu = SimImu::new(SimConfig::default(), Truth::random(9), 9);
    let mut t = Tracker::new(&plan);
    let (mut kept, mut base, mut most, mut found) = (Vec::new(), 0usize, 0usize, Vec::new());
    for (up, secs) in [("+x", 600), ("-y", 40)] {
        imu.command(Command::Pose(up.parse().unwrap()));
        for _ in 0..(secs * 4) {
            kept.extend((0..50).map(|_| imu.next_sample().sample()));
            let known = t.captured.len();
            t.update(&kept);
            found.extend(
                t.captured[known..]
                    .iter()
                    .map(|s| (s.kind.label(), s.start + base)),
            );
            let drop = t.needed_from();
            kept.drain(..drop);
            t.forget(drop);
            base += drop;
            most = most.max(kept.len());
        }
    }
    let kinds: Vec<&str> = found.iter().map(|(k, _)| k.as_str()).collect();
    assert_eq!(kinds, ["pose +x", "pose -y"], "{found:?}");
    // The -y hold starts after the ten minutes of +x (200 Hz).
    assert!(found[1].1 > 600 * 200, "{found:?}");
    // Never much more than the window looked at, a hold and the move (not ten minutes).
    assert!(most <= 70 * 200, "kept {most} samples");
}
