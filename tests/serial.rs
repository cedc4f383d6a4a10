//! The serial path end to end on pseudo-terminals: the simulated unit streams, `calibrate`
//! listens, and the result is held against the simulator's truth.

use memscal::io::protocol::{encode, Protocol};
use memscal::io::reader::{Reader, ReaderConfig};
use serialport::{SerialPort, TTYPort};
use std::io::Write;

mod common;
use common::{collect, sample};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_memscal")
}

fn json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The simulated unit 8 on a new pseudo-terminal, running the quick plan by itself at 40× once
/// `link` exists (waited for here).
fn spawn_unit(link: &std::path::Path, extra: &[&str]) -> std::process::Child {
    spawn_unit_on(link, "quick", "8", extra)
}

/// The simulated unit `seed` on a new pseudo-terminal, running `plan` by itself at 40× once
/// `link` exists (waited for here).
fn spawn_unit_on(
    link: &std::path::Path,
    plan: &str,
    seed: &str,
    extra: &[&str],
) -> std::process::Child {
    let sim = Command::new(bin())
        .args([
            "simulate", "--pty", "--plan", plan, "--auto", "--speed", "40",
        ])
        .args([
            "--start-after-s",
            "1.5",
            "--seed",
            seed,
            "--link",
            link.to_str().unwrap(),
        ])
        .args(extra)
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(5);
    while !link.exists() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    sim
}

fn calibrate_over_pty(protocol: &str) {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("imu");
    let truth = dir.path().join("truth.json");
    let mut sim = spawn_unit(
        &link,
        &["--protocol", protocol, "--truth", truth.to_str().unwrap()],
    );
    let cal = dir.path().join("cal.json");
    let rec = dir.path().join("rec.csv");
    let out = Command::new(bin())
        .args([
            "calibrate",
            "--port",
            link.to_str().unwrap(),
            "--protocol",
            protocol,
            "--plan",
            "quick",
            "--timeout-s",
            "60",
        ])
        .args([
            "--out",
            cal.to_str().unwrap(),
            "--record",
            rec.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let _ = sim.kill();
    let _ = sim.wait();
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{protocol}: {text}");
    assert!(
        text.contains("pose -z captured") && text.contains("rate +y -50 °/s captured"),
        "{text}"
    );
    let (t, c) = (json(&truth), json(&cal));
    for triad in ["accelerometer", "gyroscope"] {
        for i in 0..3 {
            for j in 0..3 {
                let got = c[triad]["correction_matrix"][i][j].as_f64().unwrap();
                let want = t[triad]["correction_matrix"][i][j].as_f64().unwrap();
                assert!(
                    (got - want).abs() < 2e-4,
                    "{protocol} {triad} T[{i}][{j}]: {got} vs {want}"
                );
            }
            let (got, want) = (
                c[triad]["offset"][i].as_f64().unwrap(),
                t[triad]["offset"][i].as_f64().unwrap(),
            );
            assert!(
                (got - want).abs() < 2e-3,
                "{protocol} {triad} c[{i}]: {got} vs {want}"
            );
        }
    }
    // The recording holds everything and fits again on its own.
    let again = dir.path().join("again.json");
    let o = Command::new(bin())
        .args([
            "fit",
            rec.to_str().unwrap(),
            "--plan",
            "quick",
            "--out",
            again.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
}

#[test]
fn calibrate_over_a_pty_text() {
    calibrate_over_pty("text");
}

/// `calibrate --plan free` on the simulated unit turned by hand to one face after another
/// (`simulate --pty --plan free --auto`): the still windows found live, the fit against the
/// unit's truth in frame-free form, and the recording fitting again to the same calibration.
#[test]
fn calibrate_a_free_plan_over_a_pty() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("imu");
    let truth = dir.path().join("truth.json");
    let mut sim = spawn_unit_on(&link, "free", "9", &["--truth", truth.to_str().unwrap()]);
    let (cal, rec) = (dir.path().join("cal.json"), dir.path().join("rec.csv"));
    let out = Command::new(bin())
        .args([
            "calibrate",
            "--port",
            link.to_str().unwrap(),
            "--plan",
            "free",
        ])
        .args(["--timeout-s", "90", "--out", cal.to_str().unwrap()])
        .args(["--record", rec.to_str().unwrap()])
        .output()
        .unwrap();
    let _ = sim.kill();
    let _ = sim.wait();
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{text}");
    assert!(
        text.contains("turn it to a new face") && text.contains("(frame: accelerometer)"),
        "{text}"
    );
    let (t, c) = (json(&truth), json(&cal));
    assert_eq!(c["frame"], "accelerometer");
    let m = |v: &serde_json::Value| nalgebra::Matrix3::from_fn(|i, j| v[i][j].as_f64().unwrap());
    let v = |v: &serde_json::Value| nalgebra::Vector3::from_fn(|i, _| v[i].as_f64().unwrap());
    let block = |f: &serde_json::Value, triad: &str| {
        (m(&f[triad]["correction_matrix"]), v(&f[triad]["offset"]))
    };
    let ((ta, ca), (tg, cg)) = (block(&c, "accelerometer"), block(&c, "gyroscope"));
    let ((xa, xca), (xg, xcg)) = (block(&t, "accelerometer"), block(&t, "gyroscope"));
    let inv = |x: &nalgebra::Matrix3<f64>| x.try_inverse().unwrap();
    let metric = (ta.transpose() * ta - xa.transpose() * xa).amax();
    assert!(metric < 1e-3, "accel TᵀT off by {metric:.2e}");
    let db = (inv(&ta) * ca - inv(&xa) * xca).amax();
    assert!(db < 3e-3, "accel T⁻¹c off by {db:.2e} m/s²");
    let rel = (inv(&ta) * tg - inv(&xa) * xg).amax();
    assert!(rel < 5e-3, "gyro T_a⁻¹T_g off by {rel:.2e}");
    let dg = (inv(&tg) * cg - inv(&xg) * xcg).amax();
    assert!(dg < 3e-4, "gyro T⁻¹c off by {dg:.2e} rad/s");
    // The recording holds the whole capture and fits again on its own.
    let again = dir.path().join("again.json");
    let o = Command::new(bin())
        .args(["fit", rec.to_str().unwrap(), "--plan", "free"])
        .args(["--out", again.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    let (ta_again, _) = block(&json(&again), "accelerometer");
    assert!((ta_again - ta).amax() < 1e-9, "{ta_again} vs {ta}");
}

#[test]
fn calibrate_over_a_pty_mavlink() {
    calibrate_over_pty("mavlink");
}

#[test]
fn calibrate_over_a_pty_witmotion() {
    calibrate_over_pty("witmotion");
}

#[test]
fn garbage_bad_checksums_and_bursts_over_a_pty_keep_device_time() {
    for protocol in ["text", "mavlink", "witmotion"] {
        let (mut master, slave) = TTYPort::pair().unwrap();
        let path = slave.name().unwrap();
        let p = Protocol::from_name(protocol).unwrap();
        let reader = Reader::spawn(ReaderConfig::new(&path, 115_200, p.clone())).unwrap();
        let mut bytes = Vec::new();
        for k in 0..400 {
            bytes.extend(encode(&p, k as u64, &sample(k).into()));
            if k % 50 == 7 {
                bytes.extend_from_slice(b"\xff\x55\xfd\x00garbage\r\n,,1,2\n");
            }
            if k % 97 == 3 {
                // A frame with a wrong checksum (or, for text, a truncated line).
                let mut bad = encode(&p, k as u64, &sample(k).into());
                let last = bad.len() - 2;
                bad[last] ^= 0x40;
                bytes.extend(
                    &bad[..if protocol == "text" {
                        last / 2
                    } else {
                        bad.len()
                    }],
                );
                bytes.push(b'\n');
            }
        }
        // All of it in one burst: 4 s of data written in a moment.
        master.write_all(&bytes).unwrap();
        let (got, _) = collect(&reader, 400, 5.0);
        assert_eq!(got.len(), 400, "{protocol}");
        // Durations follow the device clock, not the burst's arrival.
        assert!(
            (got[399].t_s - got[0].t_s - 3.99).abs() < 1e-3,
            "{protocol}: {}",
            got[399].t_s
        );
        reader.stop();
        drop(slave);
    }
}

#[test]
fn verify_over_a_pty_passes_the_unit_its_own_calibration_came_from() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, cal) = (dir.path().join("rec.csv"), dir.path().join("cal.json"));
    let run = |args: &[&str]| {
        let o = Command::new(bin()).args(args).output().unwrap();
        let text =
            String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
        (o.status, text)
    };
    // Calibrate unit 8 from a recording, then verify the same unit live on a port.
    let (ok, text) = run(&[
        "simulate",
        "--plan",
        "quick",
        "--seed",
        "8",
        "--out",
        rec.to_str().unwrap(),
    ]);
    assert!(ok.success(), "{text}");
    let (ok, text) = run(&[
        "fit",
        rec.to_str().unwrap(),
        "--plan",
        "quick",
        "--out",
        cal.to_str().unwrap(),
    ]);
    assert!(ok.success(), "{text}");
    let link = dir.path().join("imu");
    let mut sim = spawn_unit(&link, &[]);
    let (ok, text) = run(&[
        "verify",
        cal.to_str().unwrap(),
        "--port",
        link.to_str().unwrap(),
        "--plan",
        "quick",
        "--timeout-s",
        "60",
    ]);
    let _ = sim.kill();
    let _ = sim.wait();
    assert!(ok.success(), "{text}");
    assert!(text.contains("PASS: all 36 checks"), "{text}");
}
