//! A record never says more than was measured: a verification of the calibration's own
//! recording is in-sample (never "a fresh capture"), an edited verification file is not
//! believed, and a write cut by two quick signals or an input nobody writes leaves nothing
//! behind and no process waiting for ever.

use super::bin::{json, memscal, p, text};
use super::records::session;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn a_verification_of_the_calibrations_own_recording_is_in_sample() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, cal, db) = session(&dir);
    let v = p(&dir, "v.json");
    let o = memscal(&[
        "verify", &cal, &rec, "--plan", "quick", "--out", &v, "--db", &db,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("the verification is in-sample"),
        "{}",
        text(&o)
    );
    let j = json(&v);
    assert_eq!(
        j["recording_sha256"],
        json(&cal)["metadata"]["recording_sha256"]
    );
    let html = p(&dir, "c.html");
    let o = memscal(&["report", &cal, "--verify", &v, "--out", &html]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("c.html: the certificate of") && t.contains("in-sample"),
        "{t}"
    );
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(!page.contains("fresh capture"), "called fresh: {page}");
    assert!(page.contains("in-sample"), "{page}");
    // A fresh capture (another recording of the unit) is called so.
    let rec2 = p(&dir, "rec2.csv");
    let o = memscal(&["simulate", "--rate-hz", "50", "--seed", "2", "--out", &rec2]);
    assert!(o.status.success(), "{}", text(&o));
    let v2 = p(&dir, "v2.json");
    let _ = memscal(&[
        "verify",
        &cal,
        &rec2,
        "--plan",
        "quick",
        "--out",
        &v2,
        "--no-history",
    ]);
    let o = memscal(&[
        "report",
        &cal,
        "--verify",
        &v2,
        "--out",
        &p(&dir, "c2.html"),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let page = std::fs::read_to_string(p(&dir, "c2.html")).unwrap();
    assert!(page.contains("fresh capture"), "{page}");
}

#[test]
fn an_edited_verification_is_not_believed() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, cal, db) = session(&dir);
    let v = p(&dir, "v.json");
    let o = memscal(&[
        "verify", &cal, &rec, "--plan", "quick", "--out", &v, "--db", &db,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let html = p(&dir, "c.html");
    // As verify wrote it: believed, and said so.
    let o = memscal(&["report", &cal, "--verify", &v, "--db", &db, "--out", &html]);
    assert!(o.status.success(), "{}", text(&o));
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(
        page.contains("as memscal verify recorded it in the history"),
        "{page}"
    );
    // Without the history: as the file states.
    let o = memscal(&["report", &cal, "--verify", &v, "--out", &html]);
    assert!(o.status.success(), "{}", text(&o));
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(
        page.contains("checks as the file states, not recomputed"),
        "{page}"
    );
    // A check's value and limit edited, its pass flag kept consistent.
    let mut j = json(&v);
    let k = j["checks"]
        .as_array()
        .unwrap()
        .iter()
        .position(|c| c["kind"] == "gravity_norm")
        .unwrap();
    j["checks"][k]["value"] = serde_json::json!(5.0);
    j["checks"][k]["limit"] = serde_json::json!(10.0);
    let edited = p(&dir, "edited.json");
    std::fs::write(&edited, serde_json::to_string_pretty(&j).unwrap()).unwrap();
    let o = memscal(&[
        "report", &cal, "--verify", &edited, "--db", &db, "--out", &html,
    ]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("is not a verification the history"), "{t}");
    // With a tolerance file, the limit is recomputed from it: the edited check fails.
    let tol = p(&dir, "tol.toml");
    std::fs::write(&tol, "").unwrap();
    let o = memscal(&[
        "report",
        &cal,
        "--verify",
        &edited,
        "--tolerance",
        &tol,
        "--out",
        &html,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("limits recomputed from"), "{page}");
    assert!(page.contains("FAIL"), "{page}");
    // 33 of 36 checks deleted: refused, whatever the flags say.
    let mut j = json(&v);
    j["checks"].as_array_mut().unwrap().truncate(3);
    let few = p(&dir, "few.json");
    std::fs::write(&few, j.to_string()).unwrap();
    let o = memscal(&["report", &cal, "--verify", &few, "--out", &html]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("checks were deleted"), "{t}");
}

const EXE: &str = env!("CARGO_BIN_EXE_memscal");

fn temporaries(dir: &std::path::Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

#[test]
fn two_quick_signals_during_a_long_write_leave_no_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = p(&dir, "big.csv");
    for round in 0..3 {
        let mut child = Command::new(EXE)
            .args([
                "simulate",
                "--plan",
                "poses",
                "--rate-hz",
                "2000",
                "--out",
                &out,
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let start = Instant::now();
        while temporaries(dir.path()).is_empty() {
            assert!(start.elapsed() < Duration::from_secs(60), "no write began");
            std::thread::sleep(Duration::from_millis(1));
        }
        let pid = child.id() as i32;
        // SAFETY: signalling the child this test started, by its id.
        unsafe {
            libc::kill(pid, libc::SIGTERM);
            if round == 1 {
                std::thread::sleep(Duration::from_micros(500));
            }
            libc::kill(pid, libc::SIGTERM);
        }
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(130), "round {round}");
        assert!(
            temporaries(dir.path()).is_empty(),
            "round {round}: left {:?}",
            temporaries(dir.path())
        );
        assert!(!std::path::Path::new(&out).exists(), "half a file");
    }
}

#[test]
fn an_input_fifo_nobody_writes_is_given_up_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = p(&dir, "f.csv");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let start = Instant::now();
    let mut child = Command::new(EXE)
        .args([
            "fit",
            &fifo,
            "--plan",
            "quick",
            "--out",
            &p(&dir, "c.json"),
            "--no-history",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let done = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if start.elapsed() > Duration::from_secs(10) {
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    if done.is_none() {
        let _ = child.kill();
    }
    let o = child.wait_with_output().unwrap();
    assert!(done.is_some(), "still waiting after 10 s");
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(
        t.contains("f.csv is a FIFO (named pipe) that no program writes"),
        "{t}"
    );
}
