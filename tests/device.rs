//! `memscal device write|read` against pretend units on pseudo-terminals (issue 24): an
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
    let sim = LiveSim::spawn(SimImu::new(config, Truth::random(11), 11), 20.0).unwrap();
    let opts = session::Options {
        firmware: Firmware::Memscal,
        instance: 0,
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
        std::thread::sleep(std::time::Duration::from_millis(400));
        while sim.batches.try_recv().is_ok() {}
        std::thread::sleep(std::time::Duration::from_millis(300));
        let mut sum = nalgebra::Vector3::zeros();
        let mut gsum = nalgebra::Vector3::zeros();
        let mut n = 0.0;
        while let Ok(b) = sim.batches.try_recv() {
            for s in b.samples {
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
