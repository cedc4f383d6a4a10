//! Calibration records: the history on SQLite and on a real PostgreSQL server (the
//! same tests on both), two writers at once, and the certificate rendered by headless Chromium
//! and read back from its PDF.
//!
//! PostgreSQL: `.ci/run` starts a server and sets `MEMSCAL_TEST_PG`; when it is set the tests
//! must reach it (they fail, never skip); unset, they say so and skip (a local `cargo test`).
//! Chromium: skipped with a message when absent, unless `MEMSCAL_REQUIRE_CHROMIUM` is set.

use crate::bin::{json, p, text};
use memscal::io::history::{CalibrationEntry, Filter, Store, Target};
use std::path::Path;
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The binary with the history in `db` (a SQLite file or a URL), never the user's own.
fn run(db: &str, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_memscal"))
        .args(args)
        .env("MEMSCAL_DB", db)
        .output()
        .expect("the binary runs")
}

/// A fresh, empty PostgreSQL database on the test server, or `None` (skipped) when
/// `MEMSCAL_TEST_PG` is unset.
fn fresh_pg() -> Option<String> {
    static N: AtomicUsize = AtomicUsize::new(0);
    let Some(base) = std::env::var("MEMSCAL_TEST_PG")
        .ok()
        .filter(|s| !s.is_empty())
    else {
        eprintln!("skipped: MEMSCAL_TEST_PG is not set (.ci/run starts a PostgreSQL server)");
        return None;
    };
    let mut admin = postgres::Client::connect(&base, postgres::NoTls).unwrap_or_else(|e| {
        panic!("MEMSCAL_TEST_PG={base} is set but the server cannot be reached: {e}")
    });
    let name = format!(
        "memscal_test_{}_{}",
        std::process::id(),
        N.fetch_add(1, Ordering::SeqCst)
    );
    admin
        .batch_execute(&format!("CREATE DATABASE {name}"))
        .expect("a test database can be created");
    let (head, _) = base.rsplit_once('/').expect("a URL ending in /dbname");
    Some(format!("{head}/{name}"))
}

/// The same test on a SQLite file in a temporary folder and on a fresh PostgreSQL database.
fn on_both(test: fn(&str, &tempfile::TempDir)) {
    let dir = tempfile::tempdir().unwrap();
    test(&p(&dir, "history.sqlite"), &dir);
    if let Some(url) = fresh_pg() {
        let dir = tempfile::tempdir().unwrap();
        test(&url, &dir);
    }
}

/// Simulate unit `seed` on the quick plan and fit it as `serial`; the calibration's path.
fn calibrate(db: &str, dir: &tempfile::TempDir, seed: u64, serial: &str, extra: &[&str]) -> String {
    let tag = format!("{serial}-{seed}");
    let (rec, truth, cal) = (
        p(dir, &format!("{tag}.csv")),
        p(dir, &format!("{tag}.truth.json")),
        p(dir, &format!("{tag}.json")),
    );
    let seed = seed.to_string();
    let o = run(
        db,
        &[
            "simulate", "--plan", "quick", "--seed", &seed, "--out", &rec, "--truth", &truth,
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let mut args = vec![
        "fit",
        &rec,
        "--plan",
        "quick",
        "--out",
        &cal,
        "--serial",
        serial,
        "--operator",
        "Ada",
        "--bench",
        "table 2",
    ];
    args.extend_from_slice(extra);
    let o = run(db, &args);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("recorded in the history"), "{}", text(&o));
    cal
}

/// A parameter's true value in people's units, from a simulator's truth file: k − 1 in ppm,
/// m in mrad, c in mg or °/s (the conversions written out here, independently of memscal's).
fn truth_param(truth: &serde_json::Value, triad: &str, k: usize) -> f64 {
    let t = &truth[triad]["correction_matrix"];
    let c = &truth[triad]["offset"];
    let cell = |i: usize, j: usize| t[i][j].as_f64().unwrap();
    let off = [(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)];
    match k {
        0..=2 => (cell(k, k) - 1.0) * 1e6,
        3..=8 => cell(off[k - 3].0, off[k - 3].1) * 1e3,
        _ if triad == "accelerometer" => c[k - 9].as_f64().unwrap() / 9.80665 * 1e3,
        _ => c[k - 9].as_f64().unwrap().to_degrees(),
    }
}

fn history_lists_a_units_calibrations_and_their_changes(db: &str, dir: &tempfile::TempDir) {
    // Two different simulated units under one serial: their true parameters differ, by known
    // amounts (the truth files), far beyond the 1σ of a quick-plan fit for most of them.
    let a = calibrate(db, dir, 11, "SN-H1", &[]);
    let b = calibrate(db, dir, 12, "SN-H1", &[]);
    calibrate(db, dir, 13, "SN-OTHER", &[]);
    let o = run(db, &["history", "SN-H1", "--csv"]);
    assert!(o.status.success(), "{}", text(&o));
    let csv = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines.len(),
        3,
        "a header and one row per calibration:\n{csv}"
    );
    let header: Vec<&str> = lines[0].split(',').collect();
    let rows: Vec<Vec<&str>> = lines[1..].iter().map(|l| l.split(',').collect()).collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    assert_eq!(rows[0][col("serial")], "SN-H1");
    assert_eq!(rows[0][col("operator")], "Ada");
    assert_eq!(rows[0][col("bench")], "table 2");
    // The hashes are those of the files on disk (sha256sum, not our code).
    for (row, path) in rows.iter().zip([&a, &b]) {
        assert_eq!(row[col("calibration_sha256")], sha256sum(path));
        let rec = path.replace(".json", ".csv");
        assert_eq!(row[col("recording_sha256")], sha256sum(&rec));
    }
    // Each parameter, against the truth of each unit, within 5σ of its fit.
    let names = [
        "k_x", "k_y", "k_z", "m_xy", "m_xz", "m_yx", "m_yz", "m_zx", "m_zy", "c_x", "c_y", "c_z",
    ];
    let units = |triad: &str, k: usize| match (k, triad) {
        (0..=2, _) => "ppm",
        (3..=8, _) => "mrad",
        (_, "acc") => "mg",
        _ => "dps",
    };
    let truths = [11, 12].map(|s| json(Path::new(&p(dir, &format!("SN-H1-{s}.truth.json")))));
    let mut moved_by_truth = Vec::new();
    for (triad, short) in [("accelerometer", "acc"), ("gyroscope", "gyr")] {
        for (k, name) in names.iter().enumerate() {
            let u = units(short, k);
            let v = |r: usize| {
                rows[r][col(&format!("{short}_{name}_{u}"))]
                    .parse::<f64>()
                    .unwrap()
            };
            let s = |r: usize| {
                rows[r][col(&format!("{short}_{name}_sigma_{u}"))]
                    .parse::<f64>()
                    .unwrap()
            };
            for (r, truth) in truths.iter().enumerate() {
                let want = truth_param(truth, triad, k);
                assert!(
                    (v(r) - want).abs() <= 5.0 * s(r) + 1e-9,
                    "{short} {name} row {r}: {} vs truth {want} (1σ {})",
                    v(r),
                    s(r)
                );
            }
            let true_change = truth_param(&truths[1], triad, k) - truth_param(&truths[0], triad, k);
            let sigma = s(0).hypot(s(1));
            if true_change.abs() > 10.0 * sigma {
                moved_by_truth.push(format!("{triad} {name} "));
            }
        }
    }
    assert!(
        moved_by_truth.len() > 6,
        "two random units differ: {moved_by_truth:?}"
    );
    // The table marks every parameter that truly moved far beyond its 1σ.
    let o = run(db, &["history", "SN-H1"]);
    assert!(o.status.success(), "{}", text(&o));
    let table = text(&o);
    assert!(
        table.contains("first calibration of SN-H1 recorded"),
        "{table}"
    );
    for m in &moved_by_truth {
        let line = table
            .lines()
            .find(|l| {
                l.split_whitespace()
                    .collect::<Vec<_>>()
                    .join(" ")
                    .contains(m.as_str())
            })
            .unwrap_or_else(|| panic!("no line for {m}:\n{table}"));
        assert!(line.contains("MOVED"), "{m} moved by truth: {line}");
    }
    assert!(!table.contains("SN-OTHER"), "{table}");
    // Every unit since a day: all three; since tomorrow: none.
    let o = run(db, &["history", "--since", "2020-01-01", "--csv"]);
    assert_eq!(String::from_utf8(o.stdout).unwrap().lines().count(), 4);
    let tomorrow = (chrono::Utc::now() + chrono::Duration::days(1))
        .format("%Y-%m-%d")
        .to_string();
    let o = run(db, &["history", "--since", &tomorrow, "--csv"]);
    assert_eq!(String::from_utf8(o.stdout).unwrap().lines().count(), 1);
    // Every unit listed together: SN-OTHER is compared with no calibration of SN-H1, only
    // SN-H1's second with its first.
    let o = run(db, &["history", "--since", "2020-01-01"]);
    let all = text(&o);
    assert!(
        all.contains("first calibration of SN-OTHER recorded"),
        "{all}"
    );
    assert_eq!(
        all.matches("change since the unit's previous calibration")
            .count(),
        1,
        "{all}"
    );
}

fn sha256sum(path: &str) -> String {
    let o = Command::new("sha256sum").arg(path).output().unwrap();
    String::from_utf8(o.stdout)
        .unwrap()
        .split_whitespace()
        .next()
        .unwrap()
        .to_string()
}

#[test]
fn history_lists_calibrations_and_changes_sqlite_and_postgres() {
    on_both(history_lists_a_units_calibrations_and_their_changes);
}

/// A record with a distinct serial and JSON, as a bench would write.
fn entry(writer: usize, k: usize) -> CalibrationEntry {
    CalibrationEntry {
        serial: format!("SN-W{writer}"),
        created_utc: format!("2026-03-01T10:{:02}:{:02}Z", writer, k % 60),
        operator: format!("writer {writer}"),
        bench: String::new(),
        site: String::new(),
        plan: "quick".into(),
        method: "ls".into(),
        software: "test".into(),
        simulated: true,
        calibration_json: format!("{{\"writer\": {writer}, \"k\": {k}}}"),
        calibration_sha256: format!("{writer}-{k}"),
        recording_sha256: String::new(),
        path: String::new(),
    }
}

fn two_writers_lose_nothing(db: &str, _dir: &tempfile::TempDir) {
    // Both open a database that does not exist yet (both migrate it), then write at once.
    let (writers, each) = (2, 60);
    let handles: Vec<_> = (0..writers)
        .map(|w| {
            let target = Target::parse(db);
            std::thread::spawn(move || {
                let mut store = Store::open(&target).expect("opens while another writer does");
                for k in 0..each {
                    store
                        .add_calibration(&entry(w, k))
                        .expect("a write succeeds");
                }
            })
        })
        .collect();
    for h in handles {
        h.join().unwrap();
    }
    let mut store = Store::open(&Target::parse(db)).unwrap();
    // Migration 2 added the device writes, 3 the verification file's SHA-256.
    assert_eq!(store.schema_version().unwrap(), 3);
    let all = store.calibrations(&Filter::default()).unwrap();
    assert_eq!(all.len(), writers * each);
    for w in 0..writers {
        let mut ks: Vec<String> = all
            .iter()
            .filter(|r| r.entry.serial == format!("SN-W{w}"))
            .map(|r| r.entry.calibration_sha256.clone())
            .collect();
        ks.sort();
        ks.dedup();
        assert_eq!(ks.len(), each, "writer {w}: every record, once");
    }
}

#[test]
fn two_writers_at_once_lose_no_record_sqlite_and_postgres() {
    on_both(two_writers_lose_nothing);
}

fn two_processes_fit_at_once(db: &str, dir: &tempfile::TempDir) {
    // Two `memscal fit` processes on one new database at the same moment.
    let mut children = Vec::new();
    for seed in [21, 22] {
        let (rec, cal) = (
            p(dir, &format!("p{seed}.csv")),
            p(dir, &format!("p{seed}.json")),
        );
        let s = seed.to_string();
        let o = run(
            db,
            &["simulate", "--plan", "quick", "--seed", &s, "--out", &rec],
        );
        assert!(o.status.success(), "{}", text(&o));
        children.push((rec, cal));
    }
    let procs: Vec<_> = children
        .iter()
        .map(|(rec, cal)| {
            Command::new(env!("CARGO_BIN_EXE_memscal"))
                .args([
                    "fit", rec, "--plan", "quick", "--out", cal, "--serial", "SN-PROC",
                ])
                .env("MEMSCAL_DB", db)
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for c in procs {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", text(&o));
    }
    let o = run(db, &["history", "SN-PROC", "--csv"]);
    assert_eq!(
        String::from_utf8(o.stdout).unwrap().lines().count(),
        3,
        "both recorded"
    );
}

#[test]
fn two_fit_processes_at_once_both_recorded_sqlite_and_postgres() {
    on_both(two_processes_fit_at_once);
}

#[test]
fn no_history_records_nothing_and_an_unreachable_server_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let db = p(&dir, "h.sqlite");
    let rec = p(&dir, "r.csv");
    assert!(run(&db, &["simulate", "--plan", "quick", "--out", &rec])
        .status
        .success());
    let cal = p(&dir, "c.json");
    let o = run(
        &db,
        &[
            "fit",
            &rec,
            "--plan",
            "quick",
            "--out",
            &cal,
            "--no-history",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(Path::new(&cal).exists());
    assert!(!Path::new(&db).exists(), "--no-history: no database made");
    // A server nobody listens on (port 1): exit 1, naming it, and no calibration written.
    let cal2 = p(&dir, "c2.json");
    let o = run(
        &db,
        &[
            "fit",
            &rec,
            "--plan",
            "quick",
            "--out",
            &cal2,
            "--db",
            "postgres://nobody@127.0.0.1:1/none?connect_timeout=5",
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("history database postgres://nobody@127.0.0.1:1"),
        "{}",
        text(&o)
    );
    assert!(
        !Path::new(&cal2).exists(),
        "nothing written when the history is unreachable"
    );
    // Reading a history that does not exist says so, and makes none.
    let o = run(&db, &["history", "SN-1"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).contains("no such file"), "{}", text(&o));
    assert!(!Path::new(&db).exists());
}

/// Fit unit 31, verify it on a fresh capture of itself (pass) and on another unit's (fail).
fn calibrated_and_verified(dir: &tempfile::TempDir, db: &str) -> (String, String, String) {
    let cal = calibrate(
        db,
        dir,
        31,
        "SN-CERT-7",
        &["--simulated", "--site", "Lab B"],
    );
    let again = p(dir, "again.csv");
    let o = run(
        db,
        &[
            "simulate", "--plan", "quick", "--seed", "31", "--out", &again,
        ],
    );
    assert!(o.status.success());
    let (pass, fail) = (p(dir, "pass.verify.json"), p(dir, "fail.verify.json"));
    let o = run(
        db,
        &["verify", &cal, &again, "--plan", "quick", "--out", &pass],
    );
    assert!(o.status.success(), "{}", text(&o));
    let other = p(dir, "other.csv");
    assert!(run(
        db,
        &["simulate", "--plan", "quick", "--seed", "32", "--out", &other]
    )
    .status
    .success());
    let o = run(
        db,
        &["verify", &cal, &other, "--plan", "quick", "--out", &fail],
    );
    assert_eq!(o.status.code(), Some(5), "{}", text(&o));
    (cal, pass, fail)
}

#[test]
fn a_certificate_names_the_unit_its_hashes_checks_and_verdict() {
    let dir = tempfile::tempdir().unwrap();
    let db = p(&dir, "h.sqlite");
    let (cal, pass, fail) = calibrated_and_verified(&dir, &db);
    let html = p(&dir, "unit.html");
    let o = run(&db, &["report", &cal, "--verify", &pass, "--out", &html]);
    assert!(o.status.success(), "{}", text(&o));
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("SN-CERT-7") && page.contains("Lab B") && page.contains("table 2"));
    assert!(page.contains("SIMULATED UNIT"));
    assert!(
        page.contains(&sha256sum(&cal)),
        "the calibration file's SHA-256"
    );
    assert!(
        page.contains(&sha256sum(&cal.replace(".json", ".csv"))),
        "the recording's"
    );
    assert!(page.contains("class=\"verdict pass\""));
    // Self-contained: nothing fetched, no script.
    for bad in ["http://", "https://", "<script", "@import", "url("] {
        let outside_svg_ns = page.replace("xmlns=\"http://www.w3.org/2000/svg\"", "");
        assert!(
            !outside_svg_ns.contains(bad),
            "the page must not hold {bad}"
        );
    }
    assert_eq!(page.matches("<svg").count(), 2, "a residual plot per triad");
    // The verification that failed makes a FAIL certificate; every failing check is named.
    let o = run(&db, &["report", &cal, "--verify", &fail, "--out", &html]);
    assert!(o.status.success(), "{}", text(&o));
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("class=\"verdict fail\""));
    let failed = json(Path::new(&fail))["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["pass"] == false)
        .count();
    assert!(failed > 0);
    assert_eq!(page.matches("<td class=\"fail\">FAIL</td>").count(), failed);
    // The verifications are in the history too.
    let mut store = Store::open(&Target::parse(&db)).unwrap();
    let v = store.verifications("SN-CERT-7").unwrap();
    assert_eq!(
        v.iter().map(|r| r.entry.passed).collect::<Vec<_>>(),
        [true, false]
    );
    assert_eq!(v[0].entry.calibration_sha256, sha256sum(&cal));
    // Never over an input.
    let o = run(&db, &["report", &cal, "--out", &cal]);
    assert_eq!(o.status.code(), Some(1));
}

/// Headless Chromium, or `None` after saying why (a failure under MEMSCAL_REQUIRE_CHROMIUM).
fn chromium() -> Option<&'static str> {
    let found = ["chromium", "chromium-browser", "google-chrome"]
        .into_iter()
        .find(|c| {
            Command::new(c)
                .arg("--version")
                .output()
                .is_ok_and(|o| o.status.success())
        });
    if found.is_none() {
        assert!(
            std::env::var_os("MEMSCAL_REQUIRE_CHROMIUM").is_none(),
            "MEMSCAL_REQUIRE_CHROMIUM is set but no chromium was found (bash .ci/setup)"
        );
        eprintln!("skipped: no chromium (bash .ci/setup installs it)");
    }
    found
}

fn headless(browser: &str, dir: &tempfile::TempDir, what: &str, page: &str) -> Output {
    let profile = tempfile::tempdir_in(dir.path()).unwrap();
    Command::new(browser)
        .args(what.split(' '))
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            "--no-pdf-header-footer",
            &format!("--user-data-dir={}", profile.path().display()),
            &format!("file://{page}"),
        ])
        .output()
        .expect("chromium runs")
}

#[test]
fn chromium_prints_the_certificate_and_its_pdf_reads_back() {
    let Some(browser) = chromium() else { return };
    let dir = tempfile::tempdir().unwrap();
    let db = p(&dir, "h.sqlite");
    let (cal, pass, _) = calibrated_and_verified(&dir, &db);
    let html = p(&dir, "unit.html");
    assert!(
        run(&db, &["report", &cal, "--verify", &pass, "--out", &html])
            .status
            .success()
    );
    let (pdf, png) = (p(&dir, "unit.pdf"), p(&dir, "unit.png"));
    let o = headless(browser, &dir, &format!("--print-to-pdf={pdf}"), &html);
    assert!(Path::new(&pdf).exists(), "no PDF: {}", text(&o));
    let o = Command::new("pdftotext")
        .args(["-layout", &pdf, "-"])
        .output()
        .expect("pdftotext runs (poppler-utils)");
    let words = String::from_utf8_lossy(&o.stdout);
    assert!(words.contains("SN-CERT-7"), "{words}");
    assert!(words.contains("PASS"), "{words}");
    assert!(words.contains("SIMULATED UNIT"), "{words}");
    assert!(!words.contains("FAIL"), "{words}");
    let pages = Command::new("pdfinfo").arg(&pdf).output().unwrap();
    let info = String::from_utf8_lossy(&pages.stdout);
    assert!(info.contains("(A4)"), "A4 pages: {info}");
    let o = headless(
        browser,
        &dir,
        &format!("--screenshot={png} --window-size=900,2600"),
        &html,
    );
    assert!(Path::new(&png).exists(), "no screenshot: {}", text(&o));
    if let Ok(keep) = std::env::var("MEMSCAL_KEEP_CERTIFICATE") {
        for f in [&html, &pdf, &png] {
            let name = Path::new(f).file_name().unwrap();
            std::fs::copy(f, Path::new(&keep).join(name)).unwrap();
        }
    }
}

/// `report` with a verification file; its output.
fn report(db: &str, cal: &str, verify: &str, out: &str) -> Output {
    run(db, &["report", cal, "--verify", verify, "--out", out])
}

#[test]
fn a_certificate_refuses_another_units_or_a_doctored_or_an_unbound_verification() {
    let dir = tempfile::tempdir().unwrap();
    let db = p(&dir, "h.sqlite");
    let (cal, pass, _) = calibrated_and_verified(&dir, &db);
    let html = p(&dir, "unit.html");
    // The verification names the calibration file it checked and its unit.
    let v = json(Path::new(&pass));
    assert_eq!(v["calibration_sha256"], sha256sum(&cal));
    assert_eq!(v["serial"], "SN-CERT-7");
    // Another unit, verified and passing, is not this unit's verification.
    let other = calibrate(&db, &dir, 33, "SN-CERT-8", &[]);
    let again = p(&dir, "again-33.csv");
    let o = run(
        &db,
        &[
            "simulate", "--plan", "quick", "--seed", "33", "--out", &again,
        ],
    );
    assert!(o.status.success());
    let other_v = p(&dir, "other.verify.json");
    let o = run(
        &db,
        &[
            "verify", &other, &again, "--plan", "quick", "--out", &other_v,
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = report(&db, &cal, &other_v, &html);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let said = text(&o);
    for part in [
        sha256sum(&cal),
        sha256sum(&other),
        "SN-CERT-7".into(),
        "SN-CERT-8".into(),
        other_v.clone(),
    ] {
        assert!(said.contains(&part), "{part} in: {said}");
    }
    assert!(!Path::new(&html).exists(), "no certificate written");
    // A check whose flag its numbers contradict: 1000 m/s² against 0.02, "pass": true.
    let mut doctored = v.clone();
    doctored["checks"][0]["value"] = serde_json::json!(1000.0);
    let name = doctored["checks"][0]["name"].as_str().unwrap().to_string();
    let bad = p(&dir, "doctored.verify.json");
    std::fs::write(&bad, doctored.to_string()).unwrap();
    let o = report(&db, &cal, &bad, &html);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains(&name) && text(&o).contains("\"pass\": true"),
        "{}",
        text(&o)
    );
    // The serial edited, the hash kept: refused too.
    let mut renamed = v.clone();
    renamed["serial"] = serde_json::json!("SN-CERT-9");
    std::fs::write(&bad, renamed.to_string()).unwrap();
    assert_eq!(report(&db, &cal, &bad, &html).status.code(), Some(1));
    // A verification file from before the binding: refused, saying how to verify again.
    let old = serde_json::json!({ "checks": v["checks"] });
    std::fs::write(&bad, old.to_string()).unwrap();
    let o = report(&db, &cal, &bad, &html);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o).contains(&format!("memscal verify {cal} REC --out")),
        "{}",
        text(&o)
    );
    assert!(!Path::new(&html).exists());
}

#[test]
fn a_verification_of_the_poses_alone_says_the_rate_steps_were_not_measured() {
    let dir = tempfile::tempdir().unwrap();
    let db = p(&dir, "h.sqlite");
    let cal = calibrate(&db, &dir, 41, "SN-POSES", &[]);
    let again = p(&dir, "again.csv");
    let o = run(
        &db,
        &[
            "simulate", "--plan", "quick", "--seed", "41", "--out", &again,
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    // A fresh capture cut to its six poses (the segments fit finds, the rate steps dropped).
    let (segs, scratch) = (p(&dir, "segs.json"), p(&dir, "scratch.json"));
    let o = run(
        &db,
        &[
            "fit",
            &again,
            "--plan",
            "quick",
            "--out",
            &scratch,
            "--save-segments",
            &segs,
            "--no-history",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let mut cut = json(Path::new(&segs));
    cut["segments"]
        .as_array_mut()
        .unwrap()
        .retain(|e| e.get("pose").is_some());
    assert_eq!(cut["segments"].as_array().unwrap().len(), 6, "{cut}");
    let poses = p(&dir, "poses.segments.json");
    std::fs::write(&poses, cut.to_string()).unwrap();
    // Checked against the quick plan: the rate steps are not in the capture.
    let out = p(&dir, "poses.verify.json");
    let o = run(
        &db,
        &[
            "verify",
            &cal,
            &again,
            "--plan",
            "quick",
            "--segments",
            &poses,
            "--out",
            &out,
        ],
    );
    assert_eq!(o.status.code(), Some(5), "not complete: {}", text(&o));
    let said = text(&o);
    assert!(
        said.contains("incomplete") && !said.contains("FAIL"),
        "{said}"
    );
    let v = json(Path::new(&out));
    let verdict = "PASS on 12 of 12 measured checks; rate steps not measured";
    assert_eq!(v["verdict"], verdict);
    let html = p(&dir, "unit.html");
    let o = report(&db, &cal, &out, &html);
    assert!(o.status.success(), "{}", text(&o));
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(
        page.contains(verdict),
        "the certificate says what it covers"
    );
    assert!(!page.contains("<td class=\"fail\">") && !page.contains("± 0.0000"));
    // The history counts the checks made, not the steps missing.
    let mut store = Store::open(&Target::parse(&db)).unwrap();
    let r = store.verifications("SN-POSES").unwrap();
    assert_eq!((r[0].entry.checks, r[0].entry.failures), (12, 0));
}

#[test]
fn a_poses_only_calibration_is_compared_only_on_what_it_estimated() {
    let dir = tempfile::tempdir().unwrap();
    let db = p(&dir, "h.sqlite");
    calibrate(&db, &dir, 51, "SN-P", &[]);
    let rec = p(&dir, "poses.csv");
    assert!(run(
        &db,
        &["simulate", "--plan", "poses", "--seed", "51", "--out", &rec]
    )
    .status
    .success());
    let cal = p(&dir, "poses.json");
    let o = run(
        &db,
        &[
            "fit", &rec, "--plan", "poses", "--out", &cal, "--serial", "SN-P",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = run(&db, &["history", "SN-P"]);
    let table = text(&o);
    assert!(o.status.success(), "{table}");
    // The gyroscope's scale and misalignment, held at T = I by the poses-only fit, are named as
    // not compared, never as a change (it was "MOVED … 4000 σ"): its offsets alone are.
    let gyro_rows: Vec<&str> = table
        .lines()
        .filter(|l| l.contains("gyroscope") && l.contains('Δ'))
        .collect();
    assert_eq!(gyro_rows.len(), 3, "the gyroscope's offsets only:\n{table}");
    assert!(gyro_rows.iter().all(|l| l.contains(" c_")), "{table}");
    assert!(
        table.contains("not compared") && table.contains("gyroscope k_x"),
        "{table}"
    );
}

#[test]
fn untrusted_text_is_shown_escaped_in_history_and_on_the_certificate() {
    let dir = tempfile::tempdir().unwrap();
    let db = p(&dir, "h.sqlite");
    let serial = "SN-\u{202e}A-7\x1b[2J";
    let operator = "=HYPERLINK(\"http://x\")\r";
    let cal = calibrate(&db, &dir, 61, serial, &["--site=-1+2"]);
    // calibrate() names the operator and the bench: a second calibration with hostile ones.
    let rec = cal.replace(".json", ".csv");
    let cal2 = p(&dir, "second.json");
    let o = run(
        &db,
        &[
            "fit",
            &rec,
            "--plan",
            "quick",
            "--out",
            &cal2,
            "--serial",
            serial,
            "--operator",
            operator,
            "--bench",
            "@SUM(A1)",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = run(&db, &["history", serial]);
    let out = String::from_utf8(o.stdout).unwrap();
    assert!(o.status.success(), "{out}");
    for raw in ['\x1b', '\r', '\u{202e}'] {
        assert!(!out.contains(raw), "raw {raw:?} in: {out:?}");
    }
    assert!(out.contains("SN-\\u{202e}A-7\\u{1b}[2J"), "{out}");
    let o = run(&db, &["history", serial, "--csv"]);
    let csv = String::from_utf8(o.stdout).unwrap();
    assert!(
        !csv.contains('\x1b') && !csv.contains('\u{202e}'),
        "{csv:?}"
    );
    let cells: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    let col = |name: &str| cells[0].iter().position(|h| *h == name).unwrap();
    assert_eq!(cells[1][col("site")], "'-1+2");
    assert_eq!(cells[2][col("bench")], "'@SUM(A1)");
    // The operator's cell, quoted for its quotes, starts with the neutralising quote.
    assert!(
        csv.contains("\"'=HYPERLINK(\"\"http://x\"\")\\u{d}\""),
        "{csv}"
    );
    // Numbers stay numbers: some parameter is negative, and reads as a number.
    let negative = cells[1][col("acc_m_xy_mrad")..]
        .iter()
        .filter(|c| c.starts_with('-'))
        .count();
    assert!(negative > 0, "{csv}");
    assert!(cells[1][col("acc_k_x_ppm")].parse::<f64>().is_ok());
    // The certificate shows the override, never applies it.
    let html = p(&dir, "unit.html");
    let o = run(&db, &["report", &cal, "--out", &html]);
    assert!(o.status.success(), "{}", text(&o));
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(!page.contains('\u{202e}') && !page.contains('\x1b'));
    assert!(page.contains("SN-\\u{202e}A-7\\u{1b}[2J"));
}

#[test]
fn a_free_calibrations_certificate_checks_its_two_figures_and_nothing_is_no_fail() {
    let dir = tempfile::tempdir().unwrap();
    let db = p(&dir, "h.sqlite");
    let (rec, cal) = (p(&dir, "free.csv"), p(&dir, "free.json"));
    let o = run(
        &db,
        &["simulate", "--plan", "free", "--seed", "71", "--out", &rec],
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = run(
        &db,
        &[
            "fit", &rec, "--plan", "free", "--out", &cal, "--serial", "SN-FREE",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let figures = json(Path::new(&cal))["quality"]["free"]["figures"].clone();
    let html = p(&dir, "free.html");
    let o = run(&db, &["report", &cal, "--out", &html]);
    assert!(o.status.success(), "{}", text(&o));
    let page = std::fs::read_to_string(&html).unwrap();
    let windows = figures["windows"].as_u64().unwrap();
    assert!(page.contains(&format!(
        "RMS gravity norm error over {windows} still windows"
    )));
    assert!(page.contains("RMS gravity direction error over"));
    assert!(
        page.contains("class=\"verdict pass\""),
        "the defaults suit the simulated unit"
    );
    assert!(
        page.contains("in-sample: 2 of 2 checks"),
        "two figures, two checks"
    );
    // Limits below the figures fail it, each limit from the tolerance file.
    let tight = p(&dir, "tight.toml");
    let norm = figures["norm_rms_mps2"].as_f64().unwrap();
    std::fs::write(&tight, format!("free_norm_rms_mps2 = {}\n", norm / 2.0)).unwrap();
    let o = run(
        &db,
        &["report", &cal, "--tolerance", &tight, "--out", &html],
    );
    assert!(o.status.success(), "{}", text(&o));
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("class=\"verdict fail\"") && page.contains("1 of 2 checks"));
    // A calibration file with nothing to check in-sample says so, never "FAIL 0 of 0".
    let mut bare = json(Path::new(&cal));
    bare["quality"].as_object_mut().unwrap().remove("free");
    let bare_path = p(&dir, "bare.json");
    std::fs::write(&bare_path, bare.to_string()).unwrap();
    let o = run(&db, &["report", &bare_path, "--out", &html]);
    assert!(o.status.success(), "{}", text(&o));
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("NO CHECKS") && page.contains("nothing to check"));
    assert!(!page.contains("class=\"verdict fail\"") && !page.contains("0 of 0"));
}
