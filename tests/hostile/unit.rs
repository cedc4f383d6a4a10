//! A wrong file or a wrong unit under `memscal device write`, against pretend boards written
//! from the protocols' public pages (`tests/device/mavboard.rs`: MAVLink's parameter service as
//! ArduPilot and PX4 run it; `tests/device/mcboard.rs`: memscal's own command set): a doctored
//! backup, a file that calibrated one triad only, another unit's file, the same file composed
//! twice, a calibration made by hand. Each refusal leaves the board as it was.

#[path = "../device/mavboard.rs"]
#[allow(dead_code)]
mod mavboard;
#[path = "../device/mcboard.rs"]
mod mcboard;

use super::bin::{json, memscal, p, text};
use mavboard::Board;
use std::collections::BTreeMap;
use std::sync::OnceLock;

/// A quick-plan calibration of simulated unit 11 (serial `U1`), made once, and its recording.
fn quick() -> &'static (String, String) {
    static CAL: OnceLock<(String, String)> = OnceLock::new();
    CAL.get_or_init(|| {
        let dir = Box::leak(Box::new(tempfile::tempdir().unwrap()));
        let (rec, cal) = (p(dir, "rec.csv"), p(dir, "cal.json"));
        let o = memscal(&["simulate", "--plan", "quick", "--seed", "11", "--out", &rec]);
        assert!(o.status.success(), "{}", text(&o));
        let o = memscal(&[
            "fit",
            &rec,
            "--plan",
            "quick",
            "--out",
            &cal,
            "--no-history",
            "--serial",
            "U1",
        ]);
        assert!(o.status.success(), "{}", text(&o));
        (cal, rec)
    })
}

/// The quick calibration, its JSON changed by `edit`, in `dir` as `name`.
fn edited(dir: &tempfile::TempDir, name: &str, edit: impl Fn(&mut serde_json::Value)) -> String {
    let mut j = json(&quick().0);
    edit(&mut j);
    let path = p(dir, name);
    std::fs::write(&path, j.to_string()).unwrap();
    path
}

fn write(cal: &str, link: &str, fw: &str, extra: &[&str]) -> std::process::Output {
    let mut a = vec![
        "device",
        "write",
        cal,
        "--port",
        link,
        "--firmware",
        fw,
        "--reply-ms",
        "150",
        "--tries",
        "8",
    ];
    a.extend_from_slice(extra);
    if !extra.contains(&"--db") {
        a.push("--no-history");
    }
    memscal(&a)
}

fn params(b: &mavboard::Served) -> BTreeMap<String, f64> {
    let b = b.board.lock().unwrap();
    b.params.iter().map(|(k, (_, v))| (k.clone(), *v)).collect()
}

fn backup_named(out: &str) -> String {
    let line = out.lines().find(|l| l.starts_with("backup: ")).expect(out);
    line["backup: ".len()..]
        .split(" (")
        .next()
        .unwrap()
        .to_string()
}

#[test]
fn a_doctored_restore_is_refused_and_the_board_left_as_it_was() {
    let served = mavboard::serve(Board::ardupilot((0.0, 0.0)));
    let link = served.link.to_str().unwrap().to_string();
    let dir = tempfile::tempdir().unwrap();
    let cal = p(&dir, "cal.json");
    std::fs::copy(&quick().0, &cal).unwrap();
    let o = write(&cal, &link, "ardupilot", &[]);
    assert!(o.status.success(), "{}", text(&o));
    let backup: serde_json::Value = json(backup_named(&text(&o)));
    let after_write = params(&served);
    let sets = served.board.lock().unwrap().sets.len();
    let set = |j: &mut serde_json::Value, name: &str, v: f64| {
        let list = j["params"].as_array_mut().unwrap();
        match list.iter_mut().find(|h| h["name"] == name) {
            Some(h) => h["value"] = serde_json::json!(v),
            None => list.push(serde_json::json!({"name": name, "value": v})),
        }
    };
    type Edit = Box<dyn Fn(&mut serde_json::Value)>;
    let cases: Vec<(&str, Edit, &[&str], &str)> = vec![
        (
            "offset 1e30",
            Box::new(move |j| set(j, "INS_ACCOFFS_X", 1e30)),
            &[],
            "INS_ACCOFFS_X = 1000000000000000000000000000000",
        ),
        (
            "scale 5",
            Box::new(move |j| set(j, "INS_ACCSCAL_X", 5.0)),
            &[],
            "INS_ACCSCAL_X = 5",
        ),
        (
            "INS_GYR_CAL 7",
            Box::new(move |j| set(j, "INS_GYR_CAL", 7.0)),
            &[],
            "INS_GYR_CAL = 7",
        ),
        (
            "SYSID_THISMAV",
            Box::new(move |j| set(j, "SYSID_THISMAV", 42.0)),
            &[],
            "SYSID_THISMAV: not a parameter",
        ),
        (
            "another IMU",
            Box::new(move |j| set(j, "INS_ACC2OFFS_X", 0.3)),
            &[],
            "INS_ACC2OFFS_X: not a parameter",
        ),
        (
            "no IDs",
            Box::new(|j| j["ids"] = serde_json::json!([])),
            &[],
            "\"ids\" is empty",
        ),
        (
            "--imu 1",
            Box::new(|_| {}),
            &["--imu", "1"],
            "the backup is of IMU 0, not --imu 1",
        ),
    ];
    for (what, edit, extra, said) in cases {
        let mut j = backup.clone();
        edit(&mut j);
        let path = p(&dir, "doctored.json");
        std::fs::write(&path, j.to_string()).unwrap();
        let mut a = vec![
            "device",
            "write",
            "--restore",
            &path,
            "--port",
            &link,
            "--firmware",
            "ardupilot",
            "--no-history",
            "--reply-ms",
            "150",
        ];
        a.extend_from_slice(extra);
        let o = memscal(&a);
        let t = text(&o);
        assert!(matches!(o.status.code(), Some(1 | 2)), "{what}: {t}");
        assert!(
            t.contains(said) && t.contains("nothing was written"),
            "{what}: {t}"
        );
        assert_eq!(params(&served), after_write, "{what}: the board changed");
        assert_eq!(
            served.board.lock().unwrap().sets.len(),
            sets,
            "{what}: a value was sent"
        );
    }
    // The backup as it was written is put back.
    let path = p(&dir, "good.json");
    std::fs::write(&path, backup.to_string()).unwrap();
    let o = memscal(&[
        "device",
        "write",
        "--restore",
        &path,
        "--port",
        &link,
        "--firmware",
        "ardupilot",
        "--no-history",
        "--reply-ms",
        "150",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(served.board.lock().unwrap().value("INS_GYR_CAL"), 1.0);
}

/// A calibration of the quick plan whose accelerometer block is the one a gyro-only
/// oscillating-table file has: the identity, marked not_calibrated.
fn gyro_only(dir: &tempfile::TempDir) -> String {
    edited(dir, "gyro-only.json", |j| {
        let a = &mut j["accelerometer"];
        a["scope"] = serde_json::json!("not_calibrated");
        a["correction_matrix"] =
            serde_json::json!([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        a["sensor_matrix"] = a["correction_matrix"].clone();
        a["offset"] = serde_json::json!([0.0, 0.0, 0.0]);
        a["bias"] = serde_json::json!([0.0, 0.0, 0.0]);
        a["scale_factors"] = serde_json::json!([1.0, 1.0, 1.0]);
        a["misalignment"] =
            serde_json::json!({"xy": 0.0, "xz": 0.0, "yx": 0.0, "yz": 0.0, "zx": 0.0, "zy": 0.0});
        a["std"] = serde_json::json!({});
        a["residual_rms"] = serde_json::json!([0.0, 0.0, 0.0]);
    })
}

/// A mag-only calibration (`fit --plan mag`), with serial U1.
fn mag_only(dir: &tempfile::TempDir) -> String {
    let (rec, cal) = (p(dir, "mag.csv"), p(dir, "mag.json"));
    let o = memscal(&[
        "simulate", "--plan", "mag", "--mag", "--seed", "3", "--out", &rec,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = memscal(&[
        "fit",
        &rec,
        "--plan",
        "mag",
        "--out",
        &cal,
        "--no-history",
        "--serial",
        "U1",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(json(&cal)["accelerometer"]["scope"], "not_calibrated");
    cal
}

#[test]
fn a_triad_the_file_did_not_calibrate_is_never_written() {
    let dir = tempfile::tempdir().unwrap();
    // memscal firmware holding a correction of its own in both triads.
    let unit = mcboard::serve("U1");
    let held_a = "MC SET A 1.01 0.99 1.02 0.001 0 0 0 0 0 0.05 -0.04 0.03";
    let held_g = "MC SET G 1.002 0.998 1.001 0 0 0 0 0 0 0.001 -0.002 0.003";
    for l in [held_a, held_g] {
        assert!(unit
            .unit
            .lock()
            .unwrap()
            .handle(l)
            .unwrap()
            .starts_with("MC CAL"));
    }
    let before = unit.unit.lock().unwrap().correction();
    let link = unit.link.to_str().unwrap().to_string();
    let mag = mag_only(&dir);
    let o = write(&mag, &link, "memscal", &[]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("accelerometer: not calibrated by this file"),
        "{t}"
    );
    assert!(t.contains("gyroscope: not calibrated by this file"), "{t}");
    assert_eq!(unit.unit.lock().unwrap().correction(), before, "{t}");
    // A gyro-only file: the gyroscope written whole, the accelerometer as it was.
    let gyro = gyro_only(&dir);
    let o = write(&gyro, &link, "memscal", &[]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("accelerometer: not calibrated by this file"),
        "{t}"
    );
    let now = unit.unit.lock().unwrap().correction();
    assert_eq!(
        now.accel, before.accel,
        "the accelerometer was written: {t}"
    );
    let file = json(&gyro);
    let k = file["gyroscope"]["correction_matrix"][0][0]
        .as_f64()
        .unwrap();
    assert!(
        (now.gyro.corrected_from_raw[(0, 0)] - k).abs() < 1e-9,
        "{t}"
    );
    drop(unit);

    // ArduPilot: the mag-only file writes the compass and nothing of INS_*; the gyro-only
    // file the gyro offsets (and INS_GYR_CAL) and nothing of the accelerometer.
    let served = mavboard::serve(Board::ardupilot((0.0, 0.0)));
    let link = served.link.to_str().unwrap().to_string();
    let before = params(&served);
    let o = write(&mag, &link, "ardupilot", &[]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    let after = params(&served);
    for (name, v) in &before {
        if name.starts_with("INS_") {
            assert_eq!(after[name], *v, "{name} written by a mag-only file: {t}");
        }
    }
    assert_ne!(after["COMPASS_OFS_X"], before["COMPASS_OFS_X"], "{t}");
    let o = write(
        &gyro,
        &link,
        "ardupilot",
        &["--backup", &p(&dir, "b2.json")],
    );
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    let now = params(&served);
    for (name, v) in &after {
        if name.starts_with("INS_ACC") {
            assert_eq!(now[name], *v, "{name} written by a gyro-only file: {t}");
        }
    }
    let bias = file["gyroscope"]["bias"][0].as_f64().unwrap();
    assert!((now["INS_GYROFFS_X"] - bias).abs() < 1e-4, "{t}");
}

#[test]
fn another_units_file_is_refused_naming_both_unless_forced() {
    let dir = tempfile::tempdir().unwrap();
    let unit = mcboard::serve("SIM-1");
    let link = unit.link.to_str().unwrap().to_string();
    let cal = p(&dir, "cal.json");
    std::fs::copy(&quick().0, &cal).unwrap();
    let before = unit.unit.lock().unwrap().correction();
    let o = write(&cal, &link, "memscal", &[]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(
        t.contains("unit U1") && t.contains("SIM-1") && t.contains("--force-unit"),
        "{t}"
    );
    assert_eq!(unit.unit.lock().unwrap().correction(), before);
    assert!(!t.contains("backup: "), "{t}");
    // On purpose: written, and the history says it was forced.
    let db = p(&dir, "h.sqlite");
    let o = write(&cal, &link, "memscal", &["--force-unit", "--db", &db]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert_ne!(unit.unit.lock().unwrap().correction(), before);
    let c = rusqlite::Connection::open(&db).unwrap();
    let outcome: String = c
        .query_row("SELECT outcome FROM device_writes", [], |r| r.get(0))
        .unwrap();
    assert!(
        outcome.contains("--force-unit") && outcome.contains("SIM-1"),
        "{outcome}"
    );
    drop(unit);

    // A flight controller's board UID (AUTOPILOT_VERSION.uid).
    let mut board = Board::ardupilot((0.0, 0.0));
    board.uid = 0x0012_3456_789A_BCDE;
    let served = mavboard::serve(board);
    let link = served.link.to_str().unwrap().to_string();
    let before = params(&served);
    let o = write(&cal, &link, "ardupilot", &[]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(
        t.contains("unit U1") && t.contains("00123456789ABCDE"),
        "{t}"
    );
    assert_eq!(params(&served), before);
    let theirs = edited(&dir, "fc.json", |j| {
        j["metadata"]["unit_serial"] = serde_json::json!("0x123456789abcde")
    });
    let o = write(&theirs, &link, "ardupilot", &[]);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn the_same_file_is_composed_on_top_once_and_a_repeated_write_is_a_no_op() {
    let served = mavboard::serve(Board::ardupilot((0.0, 0.0)));
    let link = served.link.to_str().unwrap().to_string();
    let dir = tempfile::tempdir().unwrap();
    let cal = p(&dir, "cal.json");
    std::fs::copy(&quick().0, &cal).unwrap();
    let db = p(&dir, "h.sqlite");
    let o = write(&cal, &link, "ardupilot", &["--db", &db, "--on-top"]);
    assert!(o.status.success(), "{}", text(&o));
    let once = params(&served);
    let o = write(&cal, &link, "ardupilot", &["--db", &db, "--on-top"]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("was already written into this unit"), "{t}");
    assert_eq!(params(&served), once, "composed twice");
    // A plain write replaces; the same again is a no-op, and says so.
    let o = write(&cal, &link, "ardupilot", &["--db", &db]);
    assert!(o.status.success(), "{}", text(&o));
    let sets = served.board.lock().unwrap().sets.len();
    let o = write(&cal, &link, "ardupilot", &["--db", &db]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("the unit holds these values already: nothing written"),
        "{t}"
    );
    assert_eq!(served.board.lock().unwrap().sets.len(), sets, "{t}");
}

#[test]
fn a_calibration_made_by_hand_reaches_a_flight_controller_with_its_compass() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, cal) = (p(&dir, "free.csv"), p(&dir, "free.json"));
    let o = memscal(&[
        "simulate",
        "--plan",
        "free",
        "--mag",
        "--rate-hz",
        "100",
        "--seed",
        "4",
        "--out",
        &rec,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = memscal(&[
        "fit",
        &rec,
        "--plan",
        "free",
        "--segments",
        "auto",
        "--out",
        &cal,
        "--no-history",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let served = mavboard::serve(Board::ardupilot((0.0, 0.0)));
    let link = served.link.to_str().unwrap().to_string();
    let f = json(&cal);
    let (b1, b2) = (p(&dir, "b1.json"), p(&dir, "b2.json"));
    // Along the axes the offset is the bias exactly; at the windows' attitudes the left-out
    // misalignments move it by up to g × their size.
    for (extra, said, tol) in [
        (
            vec!["--backup", b1.as_str()],
            "±1 g along each axis",
            (0.02, 5e-3),
        ),
        (
            vec!["--recording", rec.as_str(), "--backup", b2.as_str()],
            "the still windows' attitudes",
            (0.1, 0.02),
        ),
    ] {
        let o = write(&cal, &link, "ardupilot", &extra);
        let t = text(&o);
        assert!(o.status.success(), "{t}");
        assert!(t.contains(said) && t.contains("worst"), "{t}");
        assert!(
            t.contains("magnetometer: hard iron and symmetric soft iron written"),
            "{t}"
        );
        let b = params(&served);
        for (i, a) in ["X", "Y", "Z"].iter().enumerate() {
            let bias = f["accelerometer"]["bias"][i].as_f64().unwrap();
            let scale = f["accelerometer"]["scale_factors"][i].as_f64().unwrap();
            let g = f["gyroscope"]["bias"][i].as_f64().unwrap();
            let (o_, s_, g_) = (
                b[&format!("INS_ACCOFFS_{a}")],
                b[&format!("INS_ACCSCAL_{a}")],
                b[&format!("INS_GYROFFS_{a}")],
            );
            assert!(
                (o_ - bias).abs() < tol.0,
                "INS_ACCOFFS_{a} {o_}, bias {bias}: {t}"
            );
            assert!(
                (s_ - scale).abs() < tol.1,
                "INS_ACCSCAL_{a} {s_}, scale {scale}: {t}"
            );
            assert!((g_ - g).abs() < 2e-3, "INS_GYROFFS_{a} {g_}, bias {g}: {t}");
        }
        let hard = f["magnetometer"]["hard_iron"][0].as_f64().unwrap();
        assert!((b["COMPASS_OFS_X"] + 10.0 * hard).abs() < 1e-2, "{t}");
    }
}
