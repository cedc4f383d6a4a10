//! The history database is an input and an output of every recording command, every
//! destination is checked before the first sample, a full disk stops a recording capture at
//! once, PostgreSQL never hangs, signals end in 130, and the messages name what to do.

use super::bin::{memscal, p, text};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const EXE: &str = env!("CARGO_BIN_EXE_memscal");

fn code(o: &Output) -> Option<i32> {
    o.status.code()
}

/// The binary with extra environment, in `cwd`.
fn run_env(cwd: &Path, env: &[(&str, &str)], args: &[&str]) -> Output {
    Command::new(EXE)
        .current_dir(cwd)
        .envs(env.iter().copied())
        .args(args)
        .output()
        .unwrap()
}

/// A quick-plan recording at 50 Hz and a history with one calibration in it (unit `A`):
/// the recording, the calibration and the history's paths.
pub(crate) fn session(dir: &tempfile::TempDir) -> (String, String, String) {
    let (rec, cal, db) = (p(dir, "rec.csv"), p(dir, "cal.json"), p(dir, "h.sqlite"));
    let o = memscal(&["simulate", "--rate-hz", "50", "--out", &rec]);
    assert!(o.status.success(), "{}", text(&o));
    let o = memscal(&[
        "fit", &rec, "--plan", "quick", "--serial", "A", "--out", &cal, "--db", &db,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    (rec, cal, db)
}

#[test]
fn an_output_naming_the_history_database_is_refused_and_the_history_kept() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, cal, db) = session(&dir);
    let link = p(&dir, "link.sqlite");
    std::os::unix::fs::symlink(&db, &link).unwrap();
    let journal = format!("{db}-journal");
    let fit = |extra: &[&str]| {
        let mut v = vec!["fit", rec.as_str(), "--plan", "quick"];
        v.extend_from_slice(extra);
        v.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let cases: Vec<Vec<String>> = vec![
        fit(&["--out", &db, "--db", &db]),
        fit(&["--out", &link, "--db", &db]),
        fit(&["--out", &db, "--db", &link]),
        fit(&[
            "--out",
            &p(&dir, "new.json"),
            "--save-segments",
            &db,
            "--db",
            &db,
        ]),
        fit(&["--out", &journal, "--db", &db]),
        [
            "verify", &cal, &rec, "--plan", "quick", "--out", &db, "--db", &db,
        ]
        .map(String::from)
        .to_vec(),
    ];
    let before = std::fs::read(&db).unwrap();
    for args in &cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = memscal(&args);
        assert_eq!(code(&o), Some(1), "{args:?}: {}", text(&o));
        assert!(
            text(&o).contains("is the same file as the history database"),
            "{args:?}: {}",
            text(&o)
        );
        assert_eq!(std::fs::read(&db).unwrap(), before, "{args:?}");
    }
    // Through $MEMSCAL_DB (no --db), and the database over the recording.
    let env = [("MEMSCAL_DB", db.as_str())];
    let o = run_env(
        dir.path(),
        &env,
        &["fit", &rec, "--plan", "quick", "--out", &db],
    );
    assert_eq!(code(&o), Some(1), "{}", text(&o));
    assert!(text(&o).contains("$MEMSCAL_DB"), "{}", text(&o));
    let rec_before = std::fs::read(&rec).unwrap();
    let o = memscal(&[
        "fit",
        &rec,
        "--plan",
        "quick",
        "--out",
        &p(&dir, "n.json"),
        "--db",
        &rec,
    ]);
    assert_eq!(code(&o), Some(1), "{}", text(&o));
    assert!(text(&o).contains("the recording"), "{}", text(&o));
    assert_eq!(std::fs::read(&rec).unwrap(), rec_before);
    assert_eq!(std::fs::read(&db).unwrap(), before);
    assert!(!dir.path().join("new.json").exists() && !dir.path().join("n.json").exists());
}

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| o.stdout == b"0\n")
}

/// `fit` with a read-only history (as an unprivileged user: root writes anything) writes
/// nothing; `calibrate` refuses every bad destination before it opens the port.
#[test]
fn every_destination_is_checked_before_anything_is_written_or_captured() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let (rec, _, db) = session(&dir);
    std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o777)).unwrap();
    std::fs::set_permissions(&rec, std::fs::Permissions::from_mode(0o644)).unwrap();
    std::fs::set_permissions(&db, std::fs::Permissions::from_mode(0o444)).unwrap();
    let out = p(&dir, "ro-cal.json");
    let mut c = Command::new("setpriv");
    if is_root() {
        c.args(["--reuid=nobody", "--regid=nogroup", "--clear-groups", "--"]);
    }
    let o = c
        .arg(EXE)
        .args(["fit", &rec, "--plan", "quick", "--out", &out, "--db", &db])
        .output()
        .unwrap();
    assert_eq!(code(&o), Some(1), "{}", text(&o));
    assert!(text(&o).contains("read-only"), "{}", text(&o));
    assert!(!Path::new(&out).exists(), "the calibration was written");

    // calibrate: each bad destination is named before the port is even looked at (/dev/null
    // is no serial port: that message would mean the check came too late).
    let missing = format!("{}/no/such/folder/cal.json", dir.path().display());
    let c_json = p(&dir, "c.json");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--out", &missing], "does not exist"),
        (vec!["--out", dir.path().to_str().unwrap()], "is a folder"),
        (vec!["--out", &c_json, "--record", &rec], "already exists"),
        (vec!["--out", &c_json, "--db", "mysql://me@db/cal"], "mysql"),
        (vec!["--out", &c_json, "--db", &rec], "not a database"),
    ];
    for (extra, why) in cases {
        let mut args = vec!["calibrate", "--port", "/dev/null", "--plan", "quick"];
        args.extend_from_slice(&extra);
        let o = run_env(dir.path(), &[], &args);
        assert_eq!(code(&o), Some(1), "{extra:?}: {}", text(&o));
        assert!(text(&o).contains(why), "{extra:?}: {}", text(&o));
        assert!(!text(&o).contains("serial port"), "{extra:?}: {}", text(&o));
    }
    assert!(
        !dir.path().join("mysql:").exists(),
        "no folder made for a URL"
    );
}

/// A server that takes the connection and says nothing; a port nobody listens on; a host that
/// does not exist: each a bounded failure that says which.
#[test]
fn postgresql_failures_are_bounded_and_name_their_cause() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, _, _) = session(&dir);
    let silent = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = silent.local_addr().unwrap().port();
    let held = std::thread::spawn(move || {
        let conns: Vec<_> = silent.incoming().take(1).collect();
        std::thread::sleep(Duration::from_secs(20));
        drop(conns);
    });
    let closed = {
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        l.local_addr().unwrap().port()
    };
    let cases = [
        (
            format!("postgres://me@127.0.0.1:{port}/cal"),
            "did not answer",
        ),
        (
            format!("postgres://me@127.0.0.1:{closed}/cal"),
            "connection refused",
        ),
        (
            "postgres://me@no-such-host.invalid/cal".to_string(),
            "host name not found",
        ),
        (
            "mysql://me@127.0.0.1/cal".to_string(),
            "not a database memscal speaks",
        ),
        ("POSTGRES://me@127.0.0.1/cal".to_string(), "lower case"),
    ];
    for (url, why) in cases {
        let out = p(&dir, "pg-cal.json");
        let t = Instant::now();
        let o = run_env(
            dir.path(),
            &[],
            &["fit", &rec, "--plan", "quick", "--out", &out, "--db", &url],
        );
        assert_eq!(code(&o), Some(1), "{url}: {}", text(&o));
        assert!(text(&o).contains(why), "{url}: {}", text(&o));
        assert!(
            t.elapsed() < Duration::from_secs(15),
            "{url}: {:?}",
            t.elapsed()
        );
        assert!(!Path::new(&out).exists(), "{url}");
    }
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(
        names.len(),
        3,
        "no SQLite file or folder made for a URL: {names:?}"
    );
    drop(held);
}

#[test]
fn an_unrelated_sqlite_file_is_refused_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, _, _) = session(&dir);
    let other = p(&dir, "crm.sqlite");
    {
        let c = rusqlite::Connection::open(&other).unwrap();
        c.execute_batch("CREATE TABLE customers (name TEXT); INSERT INTO customers VALUES ('x')")
            .unwrap();
    }
    let before = std::fs::read(&other).unwrap();
    let out = p(&dir, "x.json");
    let o = memscal(&[
        "fit", &rec, "--plan", "quick", "--out", &out, "--db", &other,
    ]);
    assert_eq!(code(&o), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("another program ('customers')"),
        "{}",
        text(&o)
    );
    assert_eq!(std::fs::read(&other).unwrap(), before);
    assert!(!Path::new(&out).exists());
    let o = memscal(&["history", "A", "--db", &other]);
    assert_eq!(code(&o), Some(1), "{}", text(&o));
    assert!(
        !text(&o).contains("--no-history"),
        "history has no --no-history: {}",
        text(&o)
    );
}

/// Another program holds the database's write lock for a few seconds: the command says what
/// it waits for, then records once the lock is free.
#[test]
fn a_locked_history_says_what_it_waits_for() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, _, db) = session(&dir);
    let c = rusqlite::Connection::open(&db).unwrap();
    c.execute_batch("BEGIN EXCLUSIVE").unwrap();
    let child = Command::new(EXE)
        .args([
            "fit",
            &rec,
            "--plan",
            "quick",
            "--out",
            &p(&dir, "l.json"),
            "--db",
            &db,
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(4));
    c.execute_batch("COMMIT").unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(
        said.contains("locked by another program") && said.contains("at most 60 s"),
        "{said}"
    );
}

#[test]
fn a_fifo_nobody_reads_does_not_hang_and_sigterm_exits_130() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, _, _) = session(&dir);
    let fifo = p(&dir, "pipe");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let t = Instant::now();
    let o = memscal(&[
        "fit",
        &rec,
        "--plan",
        "quick",
        "--out",
        &fifo,
        "--no-history",
    ]);
    assert_eq!(code(&o), Some(1), "{}", text(&o));
    assert!(text(&o).contains("no program reads"), "{}", text(&o));
    assert!(t.elapsed() < Duration::from_secs(10), "{:?}", t.elapsed());

    // SIGTERM while fitting (not writing): 130, as the exit table says. The recording comes
    // through a pipe that this test holds open, so the fit is surely under way when the
    // signal comes, however fast the machine.
    let input = p(&dir, "in.csv");
    assert!(Command::new("mkfifo")
        .arg(&input)
        .status()
        .unwrap()
        .success());
    let mut child = Command::new(EXE)
        .args([
            "fit",
            &input,
            "--plan",
            "quick",
            "--out",
            &p(&dir, "b.json"),
            "--no-history",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Opening blocks until the fit opens its end; the first lines then show it reading.
    let head: String = std::fs::read_to_string(&rec)
        .unwrap()
        .lines()
        .take(50)
        .map(|l| format!("{l}\n"))
        .collect();
    let mut writer = std::fs::OpenOptions::new()
        .write(true)
        .open(&input)
        .unwrap();
    std::io::Write::write_all(&mut writer, head.as_bytes()).unwrap();
    assert!(
        child.try_wait().unwrap().is_none(),
        "the fit ended on 50 lines of a held pipe"
    );
    let pid = child.id().to_string();
    assert!(Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap()
        .success());
    let o = child.wait_with_output().unwrap();
    drop(writer);
    assert_eq!(code(&o), Some(130), "{}", text(&o));
    assert!(!dir.path().join("b.json").exists());
}

/// Two SIGTERMs in quick succession still leave no link behind.
#[test]
fn the_simulator_link_goes_on_a_double_sigterm() {
    let dir = tempfile::tempdir().unwrap();
    for k in 0..5 {
        let link = p(&dir, &format!("imu{k}"));
        let child = Command::new(EXE)
            .args(["simulate", "--pty", "--plan", "quick", "--link", &link])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let t = Instant::now();
        while std::fs::symlink_metadata(&link).is_err() {
            assert!(t.elapsed() < Duration::from_secs(10), "no link");
            std::thread::sleep(Duration::from_millis(10));
        }
        let pid = child.id().to_string();
        for _ in 0..2 {
            assert!(Command::new("kill")
                .args(["-TERM", &pid])
                .status()
                .unwrap()
                .success());
        }
        let o = child.wait_with_output().unwrap();
        assert!(o.status.code().is_some(), "{o:?}");
        assert!(
            std::fs::symlink_metadata(&link).is_err(),
            "trial {k}: the link stayed"
        );
    }
}

/// The simulator on a pseudo-terminal, running the plan by itself, behind `link`.
fn simulator(link: &str) -> std::process::Child {
    let child = Command::new(EXE)
        .args([
            "simulate", "--pty", "--plan", "quick", "--auto", "--speed", "10",
        ])
        .args(["--link", link, "--start-after-s", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t = Instant::now();
    while !Path::new(link).exists() {
        assert!(t.elapsed() < Duration::from_secs(10), "no link");
        std::thread::sleep(Duration::from_millis(20));
    }
    child
}

/// Every line of a recording whole: as many fields as its header.
fn whole_lines(path: &str) -> usize {
    let body = std::fs::read_to_string(path).unwrap();
    assert!(body.ends_with('\n'), "a broken last line");
    let mut lines = body.lines();
    let fields = lines.next().unwrap().split(',').count();
    let mut n = 0;
    for l in lines {
        assert_eq!(l.split(',').count(), fields, "{l}");
        n += 1;
    }
    n
}

/// Disk full during `calibrate --record` (a 256 KiB tmpfs; needs root to mount, skipped
/// otherwise, saying so): the capture stops at once, the message names the file, what it
/// holds and how to go on, and the file's lines are whole.
#[test]
fn a_full_disk_stops_a_recording_capture_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let small = dir.path().join("small");
    std::fs::create_dir(&small).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=256k", "tmpfs"])
        .arg(&small)
        .output()
        .is_ok_and(|o| o.status.success());
    if !mounted {
        eprintln!("skipped: cannot mount a small tmpfs here (not root?)");
        return;
    }
    struct Unmount(std::path::PathBuf);
    impl Drop for Unmount {
        fn drop(&mut self) {
            let _ = Command::new("umount").arg(&self.0).status();
        }
    }
    let _unmount = Unmount(small.clone());
    let link = p(&dir, "imu");
    let mut sim = simulator(&link);
    let rec = small.join("rec.csv").display().to_string();
    let t = Instant::now();
    let o = memscal(&[
        "calibrate",
        "--port",
        &link,
        "--plan",
        "quick",
        "--record",
        &rec,
        "--out",
        &p(&dir, "cal.json"),
        "--no-history",
    ]);
    let _ = sim.kill();
    let _ = sim.wait();
    let said = text(&o);
    assert_eq!(code(&o), Some(1), "{said}");
    // The quick plan takes about 15 s at 10×: stopped long before.
    assert!(
        t.elapsed() < Duration::from_secs(12),
        "{:?}: {said}",
        t.elapsed()
    );
    assert!(
        said.contains(&rec) && said.contains("a write failed"),
        "{said}"
    );
    assert!(
        said.contains("samples (") && said.contains("memscal fit"),
        "{said}"
    );
    let n = whole_lines(&rec);
    assert!(n > 100, "{n} lines kept");
    assert!(said.contains(&format!("holds {n} samples")), "{n}: {said}");
    assert!(!dir.path().join("cal.json").exists());
}

/// A session that ends without a calibration says its recording is kept and how to fit it.
#[test]
fn a_failed_calibrate_says_the_recording_is_kept() {
    let dir = tempfile::tempdir().unwrap();
    let link = p(&dir, "imu");
    // Not --auto: the unit lies still, so the plan never completes.
    let mut sim = Command::new(EXE)
        .args(["simulate", "--pty", "--plan", "quick", "--link", &link])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t = Instant::now();
    while !Path::new(&link).exists() {
        assert!(t.elapsed() < Duration::from_secs(10), "no link");
        std::thread::sleep(Duration::from_millis(20));
    }
    let rec = p(&dir, "rec.csv");
    let o = memscal(&[
        "calibrate",
        "--port",
        &link,
        "--plan",
        "quick",
        "--record",
        &rec,
        "--out",
        &p(&dir, "cal.json"),
        "--timeout-s",
        "2",
        "--no-history",
    ]);
    let _ = sim.kill();
    let _ = sim.wait();
    let said = text(&o);
    assert_eq!(code(&o), Some(3), "{said}");
    assert!(
        said.contains(&format!("the recording {rec} is kept")),
        "{said}"
    );
    assert!(
        said.contains(&format!("memscal fit {rec} --plan quick")),
        "{said}"
    );
    assert!(whole_lines(&rec) > 10);
}
