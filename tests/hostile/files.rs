//! Files are safe: atomic writes, outputs never replace inputs, recordings never truncated, the
//! simulator's link never replaces a file and never outlives it; exit codes as documented.

use super::bin::{memscal, p, text};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const EXE: &str = env!("CARGO_BIN_EXE_memscal");

/// A small simulated session (the quick plan at 50 Hz) in `dir`, and a calibration fitted from it.
fn session(dir: &tempfile::TempDir) -> (String, String) {
    let (rec, cal) = (p(dir, "rec.csv"), p(dir, "cal.json"));
    let o = memscal(&[
        "simulate",
        "--plan",
        "quick",
        "--rate-hz",
        "50",
        "--out",
        &rec,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = memscal(&["fit", &rec, "--plan", "quick", "--out", &cal]);
    assert!(o.status.success(), "{}", text(&o));
    (rec, cal)
}

/// The names in `dir`, sorted: to see that no temporary file was left.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The binary under a shell limit, e.g. `ulimit -f 20` (kilobytes a file may grow to).
fn limited(limit: &str, args: &[&str]) -> Output {
    let mut cmd = Command::new("bash");
    cmd.arg("-c")
        .arg(format!("{limit}; exec \"$0\" \"$@\""))
        .arg(EXE)
        .args(args);
    cmd.output().unwrap()
}

fn code(o: &Output) -> Option<i32> {
    o.status.code()
}

#[test]
fn a_failed_write_keeps_the_old_calibration_and_leaves_no_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, cal) = session(&dir);
    let before = std::fs::read(&cal).unwrap();
    assert!(
        before.len() > 40 * 1024,
        "the calibration outgrows the limit below"
    );
    let listed = names(dir.path());
    let o = limited(
        "ulimit -f 20",
        &[
            "fit", &rec, "--plan", "quick", "--serial", "B", "--out", &cal,
        ],
    );
    assert_eq!(code(&o), Some(1), "{}", text(&o));
    assert!(text(&o).contains("cal.json"), "{}", text(&o));
    assert_eq!(
        std::fs::read(&cal).unwrap(),
        before,
        "the old file is untouched"
    );
    assert_eq!(names(dir.path()), listed, "no temporary file is left");
}

#[test]
fn a_failed_simulation_leaves_no_partial_recording() {
    let dir = tempfile::tempdir().unwrap();
    let out = p(&dir, "big.csv");
    let o = limited(
        "ulimit -f 64",
        &["simulate", "--plan", "quick", "--out", &out],
    );
    assert_eq!(code(&o), Some(1), "{}", text(&o));
    assert!(names(dir.path()).is_empty(), "{:?}", names(dir.path()));
}

#[test]
fn an_output_never_replaces_an_input() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, cal) = session(&dir);
    let link = p(&dir, "link.csv");
    std::os::unix::fs::symlink(&rec, &link).unwrap();
    let dotted = format!("{}/./rec.csv", dir.path().display());
    let header = p(&dir, "cal.h");
    let cases: Vec<Vec<&str>> = vec![
        vec!["fit", &rec, "--plan", "quick", "--out", &rec],
        vec!["fit", &rec, "--plan", "quick", "--out", &link],
        vec![
            "fit",
            &rec,
            "--plan",
            "quick",
            "--out",
            &cal,
            "--save-segments",
            &dotted,
        ],
        vec![
            "fit",
            &rec,
            "--plan",
            "quick",
            "--out",
            &header,
            "--save-segments",
            &header,
        ],
        vec!["apply", &cal, &rec, "--out", &rec],
        vec!["apply", &cal, &rec, "--out", &cal],
        vec!["export", &cal, "--format", "c", "--out", &cal],
    ];
    let before = (std::fs::read(&rec).unwrap(), std::fs::read(&cal).unwrap());
    for args in cases {
        let o = memscal(&args);
        let said = text(&o);
        assert_eq!(code(&o), Some(1), "{args:?}: {said}");
        assert!(said.contains("is the same file as"), "{args:?}: {said}");
        assert!(!Path::new(&header).exists(), "{args:?} wrote {header}");
    }
    let after = (std::fs::read(&rec).unwrap(), std::fs::read(&cal).unwrap());
    assert!(before == after, "an input changed");
}

#[test]
fn a_recording_is_never_truncated_and_a_dead_port_fails_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let prev = p(&dir, "prev.csv");
    std::fs::write(&prev, "t_s,ax\n1,2\n").unwrap();
    let regular = p(&dir, "plain.txt");
    std::fs::write(&regular, "not a port").unwrap();
    let missing = p(&dir, "ttyUSB9");
    let cal = p(&dir, "cal.json");
    let cases = [
        (missing.as_str(), "no such port"),
        ("/dev/null", "not a serial port"),
        (regular.as_str(), "regular file"),
        (dir.path().to_str().unwrap(), "folder"),
    ];
    for (port, why) in cases {
        let t = Instant::now();
        let o = memscal(&[
            "calibrate",
            "--port",
            port,
            "--plan",
            "quick",
            "--record",
            &prev,
            "--out",
            &cal,
        ]);
        let said = text(&o);
        assert_eq!(code(&o), Some(1), "{port}: {said}");
        assert!(said.contains(why), "{port}: {said}");
        assert!(t.elapsed() < Duration::from_secs(5), "{port}: no retries");
    }
    assert_eq!(std::fs::read_to_string(&prev).unwrap(), "t_s,ax\n1,2\n");
    assert!(!Path::new(&cal).exists());
    // The port given again as the recording.
    let o = memscal(&[
        "calibrate",
        "--port",
        &prev,
        "--plan",
        "quick",
        "--record",
        &prev,
        "--out",
        &cal,
    ]);
    assert_eq!(code(&o), Some(1), "{}", text(&o));
    assert!(text(&o).contains("same file"), "{}", text(&o));
    assert_eq!(std::fs::read_to_string(&prev).unwrap(), "t_s,ax\n1,2\n");
}

/// The simulator on a pseudo-terminal with `--link`, until it ends by itself or by `end`.
fn pty_sim(link: &str, extra: &[&str]) -> std::process::Child {
    Command::new(EXE)
        .args(["simulate", "--pty", "--plan", "quick", "--link", link])
        .args(extra)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn wait_for(what: &str, mut f: impl FnMut() -> bool) {
    let t = Instant::now();
    while !f() {
        assert!(t.elapsed() < Duration::from_secs(10), "waited for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn the_simulator_link_replaces_no_file_and_goes_when_it_ends() {
    let dir = tempfile::tempdir().unwrap();
    let victim = p(&dir, "victim.csv");
    std::fs::write(&victim, "precious").unwrap();
    let o = pty_sim(&victim, &[]).wait_with_output().unwrap();
    assert_eq!(code(&o), Some(1), "{}", text(&o));
    assert!(text(&o).contains("not a link"), "{}", text(&o));
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");

    // A clean end (its simulated time runs out) removes the link.
    let link = p(&dir, "imu");
    let o = pty_sim(&link, &["--duration-s", "0.5", "--speed", "10"])
        .wait_with_output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        std::fs::symlink_metadata(&link).is_err(),
        "the link is gone"
    );

    // So does SIGTERM, and a stale link to a terminal from an earlier run is replaced.
    std::os::unix::fs::symlink("/dev/pts/999999", &link).unwrap();
    let child = pty_sim(&link, &[]);
    wait_for("the new link", || {
        std::fs::read_link(&link).is_ok_and(|t| t != Path::new("/dev/pts/999999"))
    });
    let pid = child.id().to_string();
    assert!(Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap()
        .success());
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        std::fs::symlink_metadata(&link).is_err(),
        "the link is gone"
    );
}

#[test]
fn bad_arguments_exit_1_with_the_reason_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = p(&dir, "x.csv");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["simulate", "--rate-hz", "1e9", "--out", &out],
            "100000",
        ),
        (
            vec![
                "simulate",
                "--plan",
                "seed",
                "--rate-hz",
                "50000",
                "--out",
                &out,
            ],
            "samples",
        ),
        (
            vec!["simulate", "--rate-hz", "nan", "--out", &out],
            "outside",
        ),
        (
            vec!["fit", "r.csv", "--gravity", "-1", "--out", &out],
            "9.7 to 9.9",
        ),
        (
            vec!["fit", "r.csv", "--no-such-flag", "--out", &out],
            "no-such-flag",
        ),
        (vec!["fit", "r.csv"], "--out"),
        (
            vec![
                "calibrate",
                "--port",
                "/dev/null",
                "--timeout-s",
                "nan",
                "--out",
                &out,
            ],
            "timeout",
        ),
        (vec!["bogus-command"], "bogus-command"),
    ];
    for (args, names) in cases {
        let t = Instant::now();
        let o = memscal(&args);
        let said = text(&o);
        assert_eq!(code(&o), Some(1), "{args:?}: {said}");
        assert!(said.contains(names), "{args:?}: {said}");
        assert!(t.elapsed() < Duration::from_secs(5), "{args:?}");
    }
    assert!(names(dir.path()).is_empty());
    let o = memscal(&["--help"]);
    assert_eq!(code(&o), Some(0), "{}", text(&o));
}
