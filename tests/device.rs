//! `memscal device write|read` against pretend units on pseudo-terminals: an
//! ArduPilot-like and a PX4-like MAVLink parameter service that lose requests and replies, a
//! WitMotion module, and memscal's own firmware in the simulated unit. Each written value is
//! held against what the calibration file implies (the mapping of docs/device.md): accelerometer
//! offset = the file's sensor-form `bias` within 5e-3 m/s², scale = its `scale_factors` within
//! 2e-3, gyroscope offset = its `bias` within 1e-4 rad/s; the other IMU and every device ID
//! untouched.

#[path = "device/mavboard.rs"]
mod mavboard;
#[path = "device/witboard.rs"]
mod witboard;

use mavboard::{Board, BOOT_GYRO_ESTIMATE};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_memscal")
}

fn run(args: &[&str]) -> Output {
    Command::new(bin()).args(args).output().unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// One calibration of simulated unit 11 (quick plan), its recording, made once.
fn calibration() -> &'static (PathBuf, PathBuf) {
    static CAL: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    CAL.get_or_init(|| {
        let dir = Box::leak(Box::new(tempfile::tempdir().unwrap()));
        let rec = dir.path().join("rec.csv");
        let cal = dir.path().join("cal.json");
        let o = run(&[
            "simulate",
            "--plan",
            "quick",
            "--seed",
            "11",
            "--out",
            rec.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        let o = run(&[
            "fit",
            rec.to_str().unwrap(),
            "--plan",
            "quick",
            "--out",
            cal.to_str().unwrap(),
            "--no-history",
            "--serial",
            "SN-11",
        ]);
        assert!(o.status.success(), "{}", text(&o));
        (cal, rec)
    })
}

/// A copy of the calibration in a folder of its own (the backup is written beside it).
fn cal_copy(dir: &tempfile::TempDir) -> PathBuf {
    let p = dir.path().join("cal.json");
    std::fs::copy(&calibration().0, &p).unwrap();
    p
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn v3(v: &serde_json::Value) -> [f64; 3] {
    [0, 1, 2].map(|i| v[i].as_f64().unwrap())
}

/// What the file implies: accel bias, accel scale factors, gyro bias.
fn implied(cal: &Path) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let j = json(cal);
    (
        v3(&j["accelerometer"]["bias"]),
        v3(&j["accelerometer"]["scale_factors"]),
        v3(&j["gyroscope"]["bias"]),
    )
}

fn write_args<'a>(cal: &'a str, link: &'a str, fw: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec![
        "device",
        "write",
        cal,
        "--port",
        link,
        "--firmware",
        fw,
        "--no-history",
        "--reply-ms",
        "150",
        "--tries",
        "12",
    ];
    a.extend_from_slice(extra);
    a
}

fn backup_named(out: &str) -> PathBuf {
    let line = out
        .lines()
        .find(|l| l.starts_with("backup: "))
        .expect("the backup is named");
    PathBuf::from(line["backup: ".len()..].split(" (").next().unwrap())
}

fn check_within(name: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol,
        "{name} = {got}, the calibration implies {want} (±{tol})"
    );
}

#[test]
fn ardupilot_second_imu_written_through_lost_replies_kept_across_a_restart_and_restored() {
    let served = mavboard::serve(Board::ardupilot((0.1, 0.3)));
    let before = served.board.lock().unwrap().params.clone();
    let dir = tempfile::tempdir().unwrap();
    let cal = cal_copy(&dir);
    let (link, cal_s) = (served.link.to_str().unwrap(), cal.to_str().unwrap());
    let o = run(&write_args(cal_s, link, "ardupilot", &["--imu", "1"]));
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("left out, accelerometer: the six misalignments: worst"),
        "{out}"
    );
    assert!(out.contains("°/s at the plan's rates"), "{out}");
    let (ab, asc, gb) = implied(&cal);
    let mut b = served.board.lock().unwrap();
    assert!(
        b.lost_replies > 0,
        "the board lost no reply: the retries went untested"
    );
    for (i, a) in ["X", "Y", "Z"].iter().enumerate() {
        check_within(
            &format!("INS_ACC2OFFS_{a}"),
            b.value(&format!("INS_ACC2OFFS_{a}")),
            ab[i],
            5e-3,
        );
        check_within(
            &format!("INS_ACC2SCAL_{a}"),
            b.value(&format!("INS_ACC2SCAL_{a}")),
            asc[i],
            2e-3,
        );
        check_within(
            &format!("INS_GYR2OFFS_{a}"),
            b.value(&format!("INS_GYR2OFFS_{a}")),
            gb[i],
            1e-4,
        );
    }
    assert_eq!(b.value("INS_GYR_CAL"), 0.0);
    for (name, (_, v)) in &before {
        let untouched = !name.contains("ACC2OFFS")
            && !name.contains("ACC2SCAL")
            && !name.contains("GYR2OFFS")
            && name != "INS_GYR_CAL";
        if untouched {
            assert_eq!(b.value(name), *v, "{name} changed");
        }
    }
    // A power cycle: the values stay, and with INS_GYR_CAL = 0 the gyro offsets are not re-estimated.
    b.restart();
    check_within(
        "INS_GYR2OFFS_X after a restart",
        b.value("INS_GYR2OFFS_X"),
        gb[0],
        1e-4,
    );
    assert_ne!(b.value("INS_GYR2OFFS_X"), BOOT_GYRO_ESTIMATE);
    drop(b);
    // The backup puts every value back.
    let backup = backup_named(&out);
    assert!(backup.exists(), "{}", backup.display());
    let o = run(&[
        "device",
        "write",
        "--restore",
        backup.to_str().unwrap(),
        "--port",
        link,
        "--firmware",
        "ardupilot",
        "--no-history",
        "--reply-ms",
        "150",
        "--tries",
        "12",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let b = served.board.lock().unwrap();
    for (name, (_, v)) in &before {
        assert!(
            (b.value(name) - v).abs() < 1e-6,
            "{name}: {} after the restore, {v} before",
            b.value(name)
        );
    }
}

#[test]
fn px4_slot_found_by_device_id_integers_bytewise_ids_never_written() {
    // Slot 0 of the accelerometers is empty; the gyro's second ID is above 2^24 (exact only byte-wise).
    let ids = [(0, 2_490_378), (1_310_988, 20_000_009), (1_310_996, 0)];
    let served = mavboard::serve(Board::px4((0.1, 0.3), ids));
    let before = served.board.lock().unwrap().params.clone();
    let dir = tempfile::tempdir().unwrap();
    let cal = cal_copy(&dir);
    let (link, cal_s) = (served.link.to_str().unwrap(), cal.to_str().unwrap());
    // --imu 1: the second accelerometer (slot 2, ID 1310996) and the second gyro (slot 1).
    let o = run(&write_args(cal_s, link, "px4", &["--imu", "1"]));
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(out.contains("CAL_ACC2_*, CAL_GYRO1_*"), "{out}");
    let (ab, asc, gb) = implied(&cal);
    let b = served.board.lock().unwrap();
    for (i, a) in ["X", "Y", "Z"].iter().enumerate() {
        check_within(
            &format!("CAL_ACC2_{a}OFF"),
            b.value(&format!("CAL_ACC2_{a}OFF")),
            ab[i],
            5e-3,
        );
        check_within(
            &format!("CAL_ACC2_{a}SCALE"),
            b.value(&format!("CAL_ACC2_{a}SCALE")),
            asc[i],
            2e-3,
        );
        check_within(
            &format!("CAL_GYRO1_{a}OFF"),
            b.value(&format!("CAL_GYRO1_{a}OFF")),
            gb[i],
            1e-4,
        );
    }
    for (name, (_, v)) in &before {
        let written =
            name.starts_with("CAL_ACC2_") && !name.ends_with("_ID") && !name.ends_with("PRIO")
                || name.starts_with("CAL_GYRO1_") && name.ends_with("OFF");
        if !written {
            assert_eq!(b.value(name), *v, "{name} changed");
        }
    }
    assert!(
        b.sets.iter().all(|n| !n.ends_with("_ID")),
        "an ID was written: {:?}",
        b.sets
    );
    drop(b);
    // By ID: the accelerometer whose CAL_ACCk_ID is 1310988 is slot 1.
    let o = run(&write_args(
        cal_s,
        link,
        "px4",
        &[
            "--accel-id",
            "1310988",
            "--gyro-id",
            "20000009",
            "--backup",
            dir.path().join("b2.json").to_str().unwrap(),
        ],
    ));
    assert!(o.status.success(), "{}", text(&o));
    let b = served.board.lock().unwrap();
    check_within("CAL_ACC1_XSCALE", b.value("CAL_ACC1_XSCALE"), asc[0], 2e-3);
    assert_eq!(b.value("CAL_GYRO1_ID"), 20_000_009.0);
}

#[test]
fn a_write_that_fails_half_way_puts_back_what_it_changed_and_says_each_state() {
    let mut board = Board::ardupilot((0.0, 0.2));
    // The board keeps its old value for this one (as it would for a value it rejects).
    board.refuse.push("INS_ACCSCAL_Y".into());
    let served = mavboard::serve(board);
    let before = served.board.lock().unwrap().params.clone();
    let dir = tempfile::tempdir().unwrap();
    let cal = cal_copy(&dir);
    let (cal_s, link) = (cal.to_str().unwrap(), served.link.to_str().unwrap());
    let o = run(&[
        "device",
        "write",
        cal_s,
        "--port",
        link,
        "--firmware",
        "ardupilot",
        "--no-history",
        "--reply-ms",
        "150",
        "--tries",
        "3",
    ]);
    let out = text(&o);
    assert_eq!(o.status.code(), Some(6), "{out}");
    assert!(out.contains("INS_ACCSCAL_Y"), "{out}");
    assert!(out.contains("INS_ACCOFFS_X restored to"), "{out}");
    assert!(out.contains("INS_GYROFFS_Z untouched"), "{out}");
    let b = served.board.lock().unwrap();
    for (name, (_, v)) in &before {
        assert!(
            (b.value(name) - v).abs() < 1e-6,
            "{name}: {} after the failed write, {v} before",
            b.value(name)
        );
    }
}

#[test]
fn a_value_the_firmware_cannot_take_is_refused_before_any_write() {
    let served = mavboard::serve(Board::ardupilot((0.0, 0.0)));
    let dir = tempfile::tempdir().unwrap();
    let cal = dir.path().join("cal.json");
    let mut j = json(&calibration().0);
    // An accelerometer offset of 4 m/s² on x: inside memscal's limits, outside ArduPilot's ±3.5.
    let k = j["accelerometer"]["correction_matrix"][0][0]
        .as_f64()
        .unwrap();
    j["accelerometer"]["offset"][0] = serde_json::json!(-4.3 * k);
    std::fs::write(&cal, j.to_string()).unwrap();
    let o = run(&write_args(
        cal.to_str().unwrap(),
        served.link.to_str().unwrap(),
        "ardupilot",
        &[],
    ));
    let out = text(&o);
    assert_eq!(o.status.code(), Some(2), "{out}");
    assert!(
        out.contains("INS_ACCOFFS_X = 4.")
            && out.contains("outside -3.5 … 3.5 (ArduPilot's @Range): nothing is written"),
        "{out}"
    );
    assert!(
        served.board.lock().unwrap().sets.is_empty(),
        "something was written"
    );
}

#[test]
fn device_read_gives_what_the_board_holds() {
    let served = mavboard::serve(Board::ardupilot((0.1, 0.2)));
    let dir = tempfile::tempdir().unwrap();
    let out_json = dir.path().join("held.json");
    let o = run(&[
        "device",
        "read",
        "--port",
        served.link.to_str().unwrap(),
        "--firmware",
        "ardupilot",
        "--imu",
        "1",
        "--reply-ms",
        "150",
        "--out",
        out_json.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let j = json(&out_json);
    // INS_ACC2OFFS = 0.02, INS_ACC2SCAL = 1.02: c = −s ⊙ o.
    assert!(
        (j["accelerometer"]["scale_factors"][0].as_f64().unwrap() - 1.02).abs() < 1e-6,
        "{j}"
    );
    assert!(
        (j["accelerometer"]["bias"][1].as_f64().unwrap() - 0.02).abs() < 1e-6,
        "{j}"
    );
    assert_eq!(j["ids"][0]["name"], "INS_ACC2_ID");
    // The wrong firmware is named from the board's heartbeat.
    let o = run(&[
        "device",
        "read",
        "--port",
        served.link.to_str().unwrap(),
        "--firmware",
        "px4",
    ]);
    assert!(
        text(&o).contains("give --firmware ardupilot"),
        "{}",
        text(&o)
    );
}

#[test]
fn witmotion_offsets_unlocked_written_read_back_and_saved() {
    let served = witboard::serve(witboard::Module::new(0.3));
    let dir = tempfile::tempdir().unwrap();
    let cal = cal_copy(&dir);
    let o = run(&write_args(
        cal.to_str().unwrap(),
        served.link.to_str().unwrap(),
        "witmotion",
        &[],
    ));
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("the three scale factors and the six misalignments"),
        "{out}"
    );
    let (ab, _, gb) = implied(&cal);
    let mut m = served.module.lock().unwrap();
    let a_lsb = 16.0 * 9.80665 / 32768.0;
    let g_lsb = 2000f64.to_radians() / 32768.0;
    for i in 0..3 {
        check_within(
            "accel offset (counts → m/s²)",
            m.regs[5 + i] as f64 * a_lsb,
            ab[i],
            0.5 * a_lsb + 1e-9,
        );
        check_within(
            "gyro offset (counts → rad/s)",
            m.regs[8 + i] as f64 * g_lsb,
            gb[i],
            0.5 * g_lsb + 1e-9,
        );
    }
    m.restart();
    assert!(
        (m.regs[5] as f64 * a_lsb - ab[0]).abs() <= 0.5 * a_lsb + 1e-9,
        "not saved"
    );
}

#[test]
fn the_simulated_unit_takes_the_whole_calibration_and_streams_within_accuracy() {
    use memscal::calib::core::correction::Correction;
    use memscal::calib::sim::{Command as Sim, SimConfig, SimImu, Truth};
    use memscal::io::device::{engine, session, Firmware, Patience};
    use memscal::io::livesim::LiveSim;
    // Unit 11 is the one calibrated; the wizard's simulated IMU runs it.
    let loaded = memscal::io::formats::load::from_file(&calibration().0).unwrap();
    let config = SimConfig::noise_free(200.0);
    // Stepped by the test (half a second of the unit's time a poll), not by the wall clock.
    let mut sim = LiveSim::stepped(SimImu::new(config, Truth::random(11), 11), 0.5);
    let opts = session::Options {
        firmware: Firmware::Memscal,
        instance: 0,
        compass: 0,
        accel_id: None,
        gyro_id: None,
        patience: Patience::default(),
    };
    let mut dev =
        session::open(Firmware::Memscal, Box::new(sim.firmware()), opts.patience).unwrap();
    let target = session::Target {
        accel: memscal::calib::device::Reduced::identity(),
        gyro: memscal::calib::device::Reduced::identity(),
        full: loaded.correction,
        mag: None,
    };
    let plan = session::plan(dev.as_mut(), &opts, &target).unwrap();
    assert!(engine::refusals(&plan).is_empty());
    let dir = tempfile::tempdir().unwrap();
    session::write_with_backup(dev.as_mut(), &plan, &dir.path().join("b.json"), &mut |_| {})
        .unwrap();
    let held = session::read_held(dev.as_mut(), &opts).unwrap();
    let _: Correction = held.correction;
    // The six poses, each averaged once still: corrected specific force against g along the axis.
    for pose in ["+x", "-x", "+y", "-y", "+z", "-z"] {
        assert!(sim.command(Sim::Pose(pose.parse().unwrap())));
        // 8 s to turn and settle, then 6 s averaged.
        for _ in 0..16 {
            sim.poll();
        }
        while sim.batches.try_recv().is_ok() {}
        for _ in 0..12 {
            sim.poll();
        }
        let mut sum = nalgebra::Vector3::zeros();
        let mut gsum = nalgebra::Vector3::zeros();
        let mut n = 0.0;
        while let Ok(b) = sim.batches.try_recv() {
            for s in b.samples.rows {
                sum += s.accel;
                gsum += s.gyro;
                n += 1.0;
            }
        }
        assert!(n > 10.0, "{pose}: {n} samples");
        let a = sum / n;
        let up: memscal::calib::core::axis::SignedAxis = pose.parse().unwrap();
        let err = (a - up.unit() * 9.80665).norm();
        // The calibration's own accuracy at a 20 s pose: well under 2 mg.
        assert!(err < 0.02, "{pose}: corrected {a:?}, error {err} m/s²");
        assert!(
            (gsum / n).norm() < 2e-4,
            "{pose}: gyro at rest {:?} rad/s",
            gsum / n
        );
    }
}

#[test]
fn on_top_composes_with_what_the_board_holds_and_the_certificate_shows_the_write() {
    // The board holds offsets 0.01 m/s², scales 1.01 and gyro offsets −0.001 rad/s (instance 0):
    // a calibration fitted on its corrected output goes on top of them.
    let served = mavboard::serve(Board::ardupilot((0.1, 0.2)));
    let dir = tempfile::tempdir().unwrap();
    let cal = cal_copy(&dir);
    let db = dir.path().join("h.sqlite");
    let (link, cal_s) = (served.link.to_str().unwrap(), cal.to_str().unwrap());
    let o = run(&[
        "device",
        "write",
        cal_s,
        "--port",
        link,
        "--firmware",
        "ardupilot",
        "--on-top",
        "--db",
        db.to_str().unwrap(),
        "--reply-ms",
        "150",
        "--tries",
        "12",
    ]);
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("--on-top: the calibration is composed"),
        "{out}"
    );
    let (ab, asc, gb) = implied(&cal);
    let b = served.board.lock().unwrap();
    for (i, a) in ["X", "Y", "Z"].iter().enumerate() {
        // (raw − o_h) s_h, then (· − o_f) s_f: o = o_h + o_f / s_h, s = s_h s_f.
        let offs = b.value(&format!("INS_ACCOFFS_{a}"));
        check_within(&format!("INS_ACCOFFS_{a}"), offs, 0.01 + ab[i] / 1.01, 5e-3);
        let scal = b.value(&format!("INS_ACCSCAL_{a}"));
        check_within(&format!("INS_ACCSCAL_{a}"), scal, 1.01 * asc[i], 2e-3);
        let g = b.value(&format!("INS_GYROFFS_{a}"));
        check_within(&format!("INS_GYROFFS_{a}"), g, -0.001 + gb[i], 1e-4);
    }
    drop(b);
    // The certificate of this file shows the write; one of another file of the same unit not.
    let html = dir.path().join("c.html");
    let o = run(&[
        "report",
        cal_s,
        "--db",
        db.to_str().unwrap(),
        "--out",
        html.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(
        page.contains("Written into the unit") && page.contains("INS_ACCOFFS_X"),
        "{page}"
    );
    let other = dir.path().join("other.json");
    let mut j = json(&cal);
    j["metadata"]["notes"] = serde_json::json!("another calibration of the same unit");
    std::fs::write(&other, j.to_string()).unwrap();
    let html2 = dir.path().join("c2.html");
    let o = run(&[
        "report",
        other.to_str().unwrap(),
        "--db",
        db.to_str().unwrap(),
        "--out",
        html2.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(!std::fs::read_to_string(&html2)
        .unwrap()
        .contains("Written into the unit"));
}

#[test]
fn a_backup_of_another_board_is_refused_before_anything_is_written() {
    let served = mavboard::serve(Board::px4(
        (0.0, 0.0),
        [(1_310_988, 2_359_306), (0, 0), (0, 0)],
    ));
    let dir = tempfile::tempdir().unwrap();
    let backup = dir.path().join("b.json");
    let other = serde_json::json!({
        "format": "memscal-device-backup", "version": 1, "firmware": "px4", "instance": 0,
        "slots": "CAL_ACC0, CAL_GYRO0", "device": "another board", "created_utc": "2026-12-01T00:00:00Z",
        "params": [{"name": "CAL_ACC0_XOFF", "value": 0.5}],
        "ids": [{"name": "CAL_ACC0_ID", "value": 999.0}]
    });
    std::fs::write(&backup, other.to_string()).unwrap();
    let o = run(&[
        "device",
        "write",
        "--restore",
        backup.to_str().unwrap(),
        "--port",
        served.link.to_str().unwrap(),
        "--firmware",
        "px4",
        "--no-history",
    ]);
    let out = text(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    assert!(
        out.contains("CAL_ACC0_ID is 1310988 on the unit, 999 in the backup"),
        "{out}"
    );
    assert!(
        served.board.lock().unwrap().sets.is_empty(),
        "something was written"
    );
}

/// The quick calibration with the magnetometer block of a free 9-axis session (chip turned
/// against the accelerometer) added, in `dir`.
fn cal_with_mag(dir: &tempfile::TempDir) -> (PathBuf, serde_json::Value) {
    let rec = dir.path().join("m.csv");
    let free = dir.path().join("free.json");
    let o = run(&[
        "simulate",
        "--plan",
        "free",
        "--mag",
        "--rate-hz",
        "100",
        "--seed",
        "4",
        "--out",
        rec.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = run(&[
        "fit",
        rec.to_str().unwrap(),
        "--plan",
        "free",
        "--segments",
        "auto",
        "--out",
        free.to_str().unwrap(),
        "--no-history",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let block = json(&free)["magnetometer"].clone();
    assert!(block.is_object(), "no magnetometer block");
    let mut j = json(&calibration().0);
    j["magnetometer"] = block.clone();
    let cal = dir.path().join("cal9.json");
    std::fs::write(&cal, j.to_string()).unwrap();
    (cal, block)
}

/// `M (raw + o)` (ArduPilot) or `M (raw − o)` (PX4) against the block's `W (raw − b)`: the board
/// holds the soft iron without the turn, so the two agree in norm (a rotation keeps it), and `M`
/// is symmetric.
fn check_compass(
    m: [[f64; 3]; 3],
    raw_plus_or_minus: impl Fn([f64; 3]) -> [f64; 3],
    block: &serde_json::Value,
) {
    let w: Vec<[f64; 3]> = (0..3).map(|i| v3(&block["soft_iron"][i])).collect();
    let b = v3(&block["hard_iron"]);
    for i in 0..3 {
        for j in 0..3 {
            assert!((m[i][j] - m[j][i]).abs() < 1e-9, "not symmetric: {m:?}");
        }
    }
    for raw in [[30.0, -12.0, 41.0], [-22.0, 35.0, -8.0], [5.0, 5.0, -50.0]] {
        let mul = |a: &[[f64; 3]], v: [f64; 3]| {
            [0, 1, 2].map(|i| (0..3).map(|k| a[i][k] * v[k]).sum::<f64>())
        };
        let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let want = norm(mul(&w, [0, 1, 2].map(|k| raw[k] - b[k])));
        let got = norm(mul(&m, raw_plus_or_minus(raw)));
        assert!(
            (got - want).abs() < 2e-3 * want,
            "|M(raw…)| {got} µT, |W(raw − b)| {want} µT"
        );
    }
}

#[test]
fn the_magnetometer_goes_into_ardupilots_compass_and_px4s_cal_mag() {
    let dir = tempfile::tempdir().unwrap();
    let (cal, block) = cal_with_mag(&dir);
    let cal_s = cal.to_str().unwrap();
    let served = mavboard::serve(Board::ardupilot((0.1, 0.2)));
    let link = served.link.to_str().unwrap();
    let o = run(&write_args(cal_s, link, "ardupilot", &[]));
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("magnetometer: hard iron and symmetric soft iron written; left out: its"),
        "{out}"
    );
    let b = served.board.lock().unwrap();
    let get = |n: &str| b.value(n);
    // mGauss, added: M (raw_mG + OFS) = 10 · M (raw_µT + OFS/10).
    let ofs = ["X", "Y", "Z"].map(|a| get(&format!("COMPASS_OFS_{a}")) / 10.0);
    let (dx, dy, dz) = (
        get("COMPASS_DIA_X"),
        get("COMPASS_DIA_Y"),
        get("COMPASS_DIA_Z"),
    );
    let (ox, oy, oz) = (
        get("COMPASS_ODI_X"),
        get("COMPASS_ODI_Y"),
        get("COMPASS_ODI_Z"),
    );
    let m = [[dx, ox, oy], [ox, dy, oz], [oy, oz, dz]];
    check_compass(m, |r| [0, 1, 2].map(|k| r[k] + ofs[k]), &block);
    assert_eq!(get("COMPASS_DEV_ID"), 97_539.0);
    drop(b);
    // A compass the board has not: said, and the rest written.
    let o = run(&write_args(
        cal_s,
        link,
        "ardupilot",
        &[
            "--compass",
            "1",
            "--backup",
            dir.path().join("b1.json").to_str().unwrap(),
        ],
    ));
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("not compass 1: the board has none to write"),
        "{out}"
    );
    // PX4: gauss, subtracted, the slot of CAL_MAG0_ID.
    let served = mavboard::serve(Board::px4(
        (0.1, 0.2),
        [(1_310_988, 2_490_378), (0, 0), (0, 0)],
    ));
    let o = run(&write_args(
        cal_s,
        served.link.to_str().unwrap(),
        "px4",
        &["--backup", dir.path().join("b2.json").to_str().unwrap()],
    ));
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    let b = served.board.lock().unwrap();
    let get = |n: &str| b.value(n);
    let off = ["X", "Y", "Z"].map(|a| get(&format!("CAL_MAG0_{a}OFF")) * 100.0);
    let s = ["X", "Y", "Z"].map(|a| get(&format!("CAL_MAG0_{a}SCALE")));
    let (x, y, z) = (
        get("CAL_MAG0_XODIAG"),
        get("CAL_MAG0_YODIAG"),
        get("CAL_MAG0_ZODIAG"),
    );
    let m = [[s[0], x, y], [x, s[1], z], [y, z, s[2]]];
    check_compass(m, |r| [0, 1, 2].map(|k| r[k] - off[k]), &block);
    assert_eq!(get("CAL_MAG0_ID"), 396_809.0);
}
