//! `calibrate --table` on a pretend bench: the simulated unit on one pseudo-terminal, a pretend
//! Aerosmith table (tests/table/pretend.rs, written from the public command set) on another, and
//! a scripted technician who puts the unit through its poses and remounts it whenever the table
//! stands still. The calibration is held against the simulator's truth.

#[path = "table/pretend.rs"]
mod pretend;

use pretend::{Mode, Pretend};
use std::io::{BufRead, BufReader, Write};
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// One bench at a time: the machine is small and the simulations run in real time.
static BENCH: Mutex<()> = Mutex::new(());

const PLAN: &str = r#"name = "table test"
gravity_mps2 = 9.80665
[accelerometer]
poses = ["+x", "-x", "+y", "-y", "+z", "-z"]
hold_s = 20.0
[gyroscope]
mountings = ["+x", "+y", "+z"]
rates_dps = [-300.0, -100.0, 100.0, 300.0]
hold_s = 10.0
"#;
const MOUNTINGS: [&str; 3] = ["+x", "+y", "+z"];
const RATES: [f64; 4] = [-300.0, -100.0, 100.0, 300.0];

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_memscal")
}

struct Bench {
    dir: tempfile::TempDir,
    sim: Child,
    unit: std::fs::File,
    plan: PathBuf,
}

impl Drop for Bench {
    fn drop(&mut self) {
        let _ = self.sim.kill();
        let _ = self.sim.wait();
    }
}

impl Bench {
    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }
}

/// The simulated unit (seed 8, 40× real time, waiting for commands) and its command terminal.
fn bench() -> Bench {
    bench_with(PLAN, &[])
}

/// The simulated unit's time over the wall's.
const SPEED: f64 = 40.0;

/// [`bench`] with another plan and more of `simulate`'s options.
fn bench_with(plan_text: &str, extra: &[&str]) -> Bench {
    let dir = tempfile::tempdir().unwrap();
    let plan = dir.path().join("plan.toml");
    std::fs::write(&plan, plan_text).unwrap();
    let link = dir.path().join("imu");
    let truth = dir.path().join("truth.json");
    let sim = Command::new(bin())
        .args(["simulate", "--pty", "--plan", plan.to_str().unwrap()])
        .args(["--speed", "40", "--seed", "8", "--start-after-s", "1"])
        .args(["--link", link.to_str().unwrap()])
        .args(["--truth", truth.to_str().unwrap()])
        .args(extra)
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(5);
    while !link.exists() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    // Opened before calibrate (which opens it exclusively): the technician's hands.
    let unit = std::fs::OpenOptions::new()
        .write(true)
        .custom_flags(libc::O_NOCTTY)
        .open(&link)
        .unwrap();
    Bench {
        dir,
        sim,
        unit,
        plan,
    }
}

/// `calibrate --table` on the bench's unit and `table`, its output collected as it comes.
fn calibrate(b: &Bench, table: &str, extra: &[&str]) -> (Child, Arc<Mutex<String>>) {
    let mut child = Command::new(bin())
        .args(["calibrate", "--port", b.path("imu").to_str().unwrap()])
        .args(["--table", table, "--table-protocol", "aerosmith"])
        .args(["--table-accel", "500", "--plan", b.plan.to_str().unwrap()])
        .args(["--out", b.path("cal.json").to_str().unwrap()])
        .args(["--record", b.path("rec.csv").to_str().unwrap()])
        .args(if extra.contains(&"--timeout-s") {
            &[][..]
        } else {
            &["--timeout-s", "150"][..]
        })
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let text = Arc::new(Mutex::new(String::new()));
    for pipe in [
        Box::new(child.stdout.take().unwrap()) as Box<dyn std::io::Read + Send>,
        Box::new(child.stderr.take().unwrap()),
    ] {
        let t = text.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                let mut t = t.lock().unwrap();
                t.push_str(&line);
                t.push('\n');
            }
        });
    }
    (child, text)
}

fn say(unit: &mut std::fs::File, command: &str) {
    unit.write_all(format!("{command}\n").as_bytes()).unwrap();
}

/// The technician: the six poses, 1.3 s each (52 s of the unit's time at 40×), then each
/// mounting in turn, put on only while the table stands still.
fn technician(b: &mut Bench, table: &Pretend, until: Instant) {
    std::thread::sleep(Duration::from_millis(1500));
    for p in ["+x", "-x", "+y", "-y", "+z", "-z"] {
        say(&mut b.unit, &format!("POSE {p}"));
        std::thread::sleep(Duration::from_millis(1300));
    }
    for m in MOUNTINGS {
        while !table.log.lock().unwrap().still() && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(20));
        }
        let jogs_before = table.log.lock().unwrap().jogs().len();
        assert!(
            table.log.lock().unwrap().still(),
            "the table never stood still"
        );
        say(&mut b.unit, &format!("MOUNT {m}"));
        // It turns, and then stands still again.
        while table.log.lock().unwrap().jogs().len() == jogs_before && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(20));
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

fn wait(child: &mut Child, seconds: f64) -> Option<std::process::ExitStatus> {
    let end = Instant::now() + Duration::from_secs_f64(seconds);
    while Instant::now() < end {
        if let Some(s) = child.try_wait().unwrap() {
            return Some(s);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    None
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The table's column of the recording and the gyro about `axis`, during steady holds.
fn table_column(rec: &Path) -> Vec<(f64, [f64; 3])> {
    let text = std::fs::read_to_string(rec).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (t, g) = (col("table_dps"), [col("gx"), col("gy"), col("gz")]);
    lines
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let v = f[t].parse().ok()?;
            let gyro = g.map(|k| f[k].parse::<f64>().unwrap().to_degrees());
            Some((v, gyro))
        })
        .collect()
}

#[test]
fn every_planned_rate_at_every_mounting_calibrates_as_by_hand() {
    let _one = BENCH.lock().unwrap_or_else(|p| p.into_inner());
    let mut b = bench();
    // The table ramps in the unit's time: at 40× a ramp in wall time would still be on its
    // way when a burst of the unit's samples (a loaded machine) had the hold captured.
    let table = pretend::start_at(Mode::Normal, Some(b.unit.try_clone().unwrap()), SPEED);
    let (mut child, text) = calibrate(&b, &table.path, &[]);
    technician(&mut b, &table, Instant::now() + Duration::from_secs(120));
    let status = wait(&mut child, 60.0);
    let text = text.lock().unwrap().clone();
    assert!(status.is_some_and(|s| s.success()), "{status:?}\n{text}");
    // Every planned rate, at every mounting, in turn; the table left stopped.
    let log = table.log.lock().unwrap();
    let jogs = log.jogs();
    let want: Vec<f64> = MOUNTINGS.iter().flat_map(|_| RATES).collect();
    assert_eq!(jogs, want, "{text}");
    let last = log
        .commands
        .iter()
        .rev()
        .find(|(_, c)| c.starts_with("JOG") || c == "STO");
    assert_eq!(last.map(|(_, c)| c.as_str()), Some("STO"), "{text}");
    for m in MOUNTINGS {
        for r in RATES {
            let label = format!("rate {m} {r:+} °/s captured");
            assert!(text.contains(&label), "{label}:\n{text}");
        }
    }
    assert!(text.contains("remount the unit with +y up"), "{text}");
    // Within the hand-run session's tolerances (tests/serial.rs) of the unit's truth.
    let (t, c) = (json(&b.path("truth.json")), json(&b.path("cal.json")));
    for triad in ["accelerometer", "gyroscope"] {
        for i in 0..3 {
            for j in 0..3 {
                let got = c[triad]["correction_matrix"][i][j].as_f64().unwrap();
                let want = t[triad]["correction_matrix"][i][j].as_f64().unwrap();
                assert!(
                    (got - want).abs() < 2e-4,
                    "{triad} T[{i}][{j}]: {got} vs {want}"
                );
            }
            let got = c[triad]["offset"][i].as_f64().unwrap();
            let want = t[triad]["offset"][i].as_f64().unwrap();
            assert!((got - want).abs() < 2e-3, "{triad} c[{i}]: {got} vs {want}");
        }
    }
    // table_dps is the table's reported rate: at each planned rate while the gyro holds it.
    let column = table_column(&b.path("rec.csv"));
    for r in RATES {
        let at: Vec<&(f64, [f64; 3])> = column.iter().filter(|(v, _)| *v == r).collect();
        assert!(at.len() > 100, "{r}: {} samples", at.len());
    }
    assert!(column.iter().all(|(v, _)| v.abs() <= 300.0 + 1e-9));
}

/// The oscillating table driven by `calibrate --table`: the unit (with a known delay and
/// low-pass per axis, its stream carrying the table's rate as an acquisition would) on the
/// pretend table through docs/plans/dynamic.toml. Every planned oscillation is run from rest
/// at every mounting; the gyro's response in the calibration is the truth's within the
/// tolerances of `simulate` + `fit` (tests/suite/dynamic.rs), and the same as `memscal fit`
/// of the session's recording gives.
#[test]
fn the_oscillations_on_the_table_give_the_response_that_fit_gives() {
    let _one = BENCH.lock().unwrap_or_else(|p| p.into_inner());
    let plan = std::fs::read_to_string("docs/plans/dynamic.toml").unwrap();
    let mut b = bench_with(&plan, &["--gyro-dynamics", "--table-column"]);
    let table = pretend::start_at(Mode::Normal, Some(b.unit.try_clone().unwrap()), SPEED);
    let columns = [
        "--columns",
        "t,ax,ay,az,gx,gy,gz,table",
        "--timeout-s",
        "400",
    ];
    let (mut child, text) = calibrate(&b, &table.path, &columns);
    technician(&mut b, &table, Instant::now() + Duration::from_secs(300));
    let status = wait(&mut child, 120.0);
    let text = text.lock().unwrap().clone();
    assert!(status.is_some_and(|s| s.success()), "{status:?}\n{text}");
    // Each mounting's oscillations, whole cycles covering the hold and the trims.
    let sines = table.log.lock().unwrap().sines();
    let freqs: Vec<f64> = sines.iter().map(|s| s.1).collect();
    assert_eq!(freqs, [1.0, 5.0, 20.0].repeat(3), "{text}");
    assert!(sines
        .iter()
        .all(|s| s.0 == 100.0 && f64::from(s.2) >= 4.0 * s.1));
    let (t, c) = (json(&b.path("truth.json")), json(&b.path("cal.json")));
    let fr = &c["gyroscope"]["frequency_response"];
    assert_eq!(fr["reference"], "table_dps", "{text}");
    for i in 0..3 {
        let d = &t["gyroscope_dynamics"]["axes"][i];
        let (tau, fn_hz, zeta) = (
            d["delay_s"].as_f64().unwrap(),
            d["natural_hz"].as_f64().unwrap(),
            d["damping"].as_f64().unwrap(),
        );
        for (k, f) in [1.0, 5.0, 20.0].iter().enumerate() {
            let phase = fr["phase_deg"][i][k].as_f64().unwrap();
            let want = truth_phase_deg(tau, fn_hz, zeta, *f);
            assert!(
                (phase - want).abs() < 0.5,
                "axis {i} at {f} Hz: {phase}° vs {want}°"
            );
        }
    }
    // `memscal fit` of the recording finds the same response.
    let refit = b.path("refit.json");
    let o = Command::new(bin())
        .args(["fit", b.path("rec.csv").to_str().unwrap(), "--plan"])
        .args([b.plan.to_str().unwrap(), "--out", refit.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let again = &json(&refit)["gyroscope"]["frequency_response"];
    assert_eq!(again, fr);
}

/// The phase of a delay and a second-order low-pass at `f`, degrees (negative: lagging).
fn truth_phase_deg(tau: f64, fn_hz: f64, zeta: f64, f: f64) -> f64 {
    let r = f / fn_hz;
    let lowpass = (2.0 * zeta * r).atan2(1.0 - r * r);
    -(2.0 * std::f64::consts::PI * f * tau + lowpass).to_degrees()
}

#[test]
fn sigterm_while_turning_stops_the_table_within_a_second_and_keeps_the_recording() {
    let _one = BENCH.lock().unwrap_or_else(|p| p.into_inner());
    let mut b = bench();
    let table = pretend::start(Mode::Normal, Some(b.unit.try_clone().unwrap()));
    let (mut child, text) = calibrate(&b, &table.path, &[]);
    std::thread::sleep(Duration::from_millis(1500));
    for p in ["+x", "-x", "+y", "-y", "+z", "-z"] {
        say(&mut b.unit, &format!("POSE {p}"));
        std::thread::sleep(Duration::from_millis(1300));
    }
    say(&mut b.unit, "MOUNT +x");
    let end = Instant::now() + Duration::from_secs(30);
    while table.log.lock().unwrap().jogs().is_empty() && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(
        !table.log.lock().unwrap().jogs().is_empty(),
        "{}",
        text.lock().unwrap()
    );
    std::thread::sleep(Duration::from_millis(300));
    let sent = Instant::now();
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let status = wait(&mut child, 10.0);
    let text = text.lock().unwrap().clone();
    let log = table.log.lock().unwrap();
    let sto = log.commands.iter().find(|(t, c)| *t >= sent && c == "STO");
    let after = sto.map(|(t, _)| (*t - sent).as_secs_f64());
    assert!(
        after.is_some_and(|s| s < 1.0),
        "STO after {after:?} s\n{text}"
    );
    assert_eq!(status.and_then(|s| s.code()), Some(130), "{text}");
    assert!(
        b.path("rec.csv").exists() && !b.path("cal.json").exists(),
        "{text}"
    );
    assert!(text.contains("rec.csv is kept"), "{text}");
}

#[test]
fn a_table_that_falls_silent_stops_the_run_named_within_ten_seconds() {
    let _one = BENCH.lock().unwrap_or_else(|p| p.into_inner());
    let mut b = bench();
    let table = pretend::start(Mode::SilentAfterJog, Some(b.unit.try_clone().unwrap()));
    let (mut child, text) = calibrate(&b, &table.path, &[]);
    std::thread::sleep(Duration::from_millis(1500));
    for p in ["+x", "-x", "+y", "-y", "+z", "-z"] {
        say(&mut b.unit, &format!("POSE {p}"));
        std::thread::sleep(Duration::from_millis(1300));
    }
    say(&mut b.unit, "MOUNT +x");
    let end = Instant::now() + Duration::from_secs(30);
    while table.log.lock().unwrap().jogs().is_empty() && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(10));
    }
    let silent_from = Instant::now();
    let status = wait(&mut child, 30.0);
    let took = silent_from.elapsed().as_secs_f64();
    let text = text.lock().unwrap().clone();
    assert_eq!(status.and_then(|s| s.code()), Some(7), "{text}");
    assert!(
        took < 10.0,
        "stopped {took:.1} s after the table fell silent\n{text}"
    );
    assert!(text.contains(&format!("table on {}", table.path)), "{text}");
    assert!(text.contains("no answer"), "{text}");
    assert!(
        b.path("rec.csv").exists() && !b.path("cal.json").exists(),
        "{text}"
    );
    assert!(text.contains("rec.csv is kept"), "{text}");
}

/// Bad input, each refused before any motion, named.
#[test]
fn a_port_that_is_no_table_or_a_plan_beyond_the_table_is_refused_before_motion() {
    let _one = BENCH.lock().unwrap_or_else(|p| p.into_inner());
    let b = bench();
    let cases: [(Mode, &[&str], i32, &str); 4] = [
        (Mode::Refuses, &[], 7, "`STA` refused (answer '?')"),
        (
            Mode::Mute,
            &["--table-reply-s", "0.5"],
            7,
            "no answer to `STA` within 500 ms",
        ),
        (
            Mode::Garbage,
            &[],
            7,
            "which is no Aerosmith table's answer",
        ),
        (
            Mode::Normal,
            &["--table-max-rate", "60"],
            1,
            "the plan's rate -300 °/s (mounting +x) is beyond the table's fastest, 60 °/s",
        ),
    ];
    for (mode, extra, code, words) in cases {
        let table = pretend::start(mode, None);
        let (mut child, text) = calibrate(&b, &table.path, extra);
        let status = wait(&mut child, 20.0);
        std::thread::sleep(Duration::from_millis(100));
        let text = text.lock().unwrap().clone();
        assert_eq!(
            status.and_then(|s| s.code()),
            Some(code),
            "{mode:?}: {text}"
        );
        assert!(text.contains(words), "{mode:?}: {text}");
        assert!(text.contains(&table.path), "{mode:?}: {text}");
        assert!(text.contains("nothing was moved"), "{mode:?}: {text}");
        let log = table.log.lock().unwrap();
        assert!(log.jogs().is_empty(), "{mode:?}: moved: {:?}", log.commands);
        assert!(
            !b.path("rec.csv").exists(),
            "{mode:?}: a recording was started"
        );
    }
}

/// `simulate --pty --table`: the simulated table answers the Aerosmith set on its own terminal
/// and turns the simulated unit, whose gyro then reads the table's rate.
#[test]
fn the_simulated_table_turns_the_simulated_unit() {
    use memscal::io::reader::{Reader, ReaderConfig};
    use memscal::io::table::{Options, Protocol};
    let _one = BENCH.lock().unwrap_or_else(|p| p.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let (link, tlink) = (dir.path().join("imu"), dir.path().join("table"));
    let mut sim = Command::new(bin())
        .args(["simulate", "--pty", "--plan", "quick", "--speed", "10"])
        .args(["--link", link.to_str().unwrap()])
        .args(["--table-link", tlink.to_str().unwrap()])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(5);
    while !(link.exists() && tlink.exists()) && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    let options = Options {
        port: tlink.to_str().unwrap().into(),
        baud: 9600,
        protocol: Protocol::Aerosmith,
        reply_bound: Duration::from_secs(2),
        max_rate_dps: None,
        axis: "A".into(),
    };
    let (mut table, id) = memscal::io::table::open(&options).unwrap();
    assert!(id.about.contains("SIMULATED RATE TABLE"), "{id:?}");
    let p = memscal::io::protocol::Protocol::from_name("text").unwrap();
    let reader = Reader::spawn(ReaderConfig::new(link.to_str().unwrap(), 115_200, p)).unwrap();
    table.set_rate(120.0, 500.0).unwrap();
    let end = Instant::now() + Duration::from_secs(5);
    while !table.settled(1.0).unwrap() && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(table.read().unwrap().rate_dps, 120.0);
    std::thread::sleep(Duration::from_millis(300));
    while reader.batches.try_recv().is_ok() {}
    std::thread::sleep(Duration::from_millis(300));
    let mut gz = Vec::new();
    while let Ok(b) = reader.batches.try_recv() {
        gz.extend(b.samples.iter().map(|s| s.gyro.z.to_degrees()));
    }
    let mean = gz.iter().sum::<f64>() / gz.len().max(1) as f64;
    // The unit lies +z up: its gyro z reads the table's 120 °/s, give or take its scale error.
    assert!(
        gz.len() > 50 && (mean - 120.0).abs() < 6.0,
        "{} samples, {mean}",
        gz.len()
    );
    table.stop().unwrap();
    let end = Instant::now() + Duration::from_secs(5);
    while !table.settled(0.01).unwrap() && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(table.read().unwrap().rate_dps, 0.0);
    reader.stop();
    let _ = sim.kill();
    let _ = sim.wait();
}
