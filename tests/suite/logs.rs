//! Flight logs and bags against independent readers and writers: PX4's own test logs
//! (tests/data/ulog, from pyulog's repository) read by pyulog, every sample; ROS 2 bags written
//! by rosbags (PyPI) from a simulated session, fitted and characterised as the session's CSV.
//!
//! pyulog and rosbags come from `.ci/imucal-venv` (`target/imucal-venv`); without them these tests
//! say so and pass, unless MEMSCAL_REQUIRE_IMUCAL is set (as CI sets it).

use crate::bin::{memscal, p, python_with, text};
use memscal::io::recording::{read_csv_file, Recording};
use std::path::Path;
use std::process::Command;

const ULOG: &str = "tests/data/ulog";

/// pyulog's reading of `topic` instance `inst`: (time µs, values) per message, in log order.
fn pyulog(py: &Path, log: &str, topic: &str, inst: u32) -> Vec<(i64, Vec<f64>)> {
    let o = Command::new(py)
        .args(["tests/logs/pyulog_dump.py", log, topic, &inst.to_string()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            let mut f = l.split(' ');
            let t = f.next().unwrap().parse().unwrap();
            (t, f.map(|x| x.parse().unwrap()).collect())
        })
        .collect()
}

fn import(log: &str, args: &[&str], dir: &tempfile::TempDir, name: &str) -> Recording {
    let out = p(dir, name);
    let mut all = vec!["import", log, "--out", &out];
    all.extend_from_slice(args);
    let o = memscal(&all);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    read_csv_file(Path::new(&out), None).unwrap()
}

/// Equal within float32 rounding (the log holds float32).
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= b.abs() * f64::from(f32::EPSILON) + 1e-30
}

fn same_times(rec: &Recording, want: &[(i64, Vec<f64>)], what: &str) {
    let t0 = want[0].0;
    for (k, (s, (t, _))) in rec.samples.iter().zip(want).enumerate() {
        let t_s = (t - t0) as f64 * 1e-6;
        assert!(
            (s.t_s - t_s).abs() < 1e-9,
            "{what} sample {k}: t {} s, pyulog {t_s} s",
            s.t_s
        );
    }
}

#[test]
fn sensor_combined_is_every_sample_pyulog_reads() {
    let Some(py) = python_with("pyulog") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    for file in [
        "sample_log_small.ulg",
        "sample_appended_multiple.ulg",
        "sample_px4_events.ulg",
    ] {
        let log = format!("{ULOG}/{file}");
        let rec = import(
            &log,
            &["--topic", "sensor_combined"],
            &dir,
            &format!("{file}.csv"),
        );
        let want = pyulog(&py, &log, "sensor_combined", 0);
        assert_eq!(rec.samples.len(), want.len(), "{file}");
        same_times(&rec, &want, file);
        for (k, (s, (_, v))) in rec.samples.iter().zip(&want).enumerate() {
            for i in 0..3 {
                assert!(
                    close(s.accel[i], v[i]),
                    "{file} sample {k} accel[{i}]: {} vs {}",
                    s.accel[i],
                    v[i]
                );
                assert!(
                    close(s.gyro[i], v[3 + i]),
                    "{file} sample {k} gyro[{i}]: {} vs {}",
                    s.gyro[i],
                    v[3 + i]
                );
            }
        }
    }
}

/// The gyroscope reading pyulog has nearest `t` (the earlier one on a tie).
fn nearest(g: &[(i64, Vec<f64>)], t: i64) -> &Vec<f64> {
    let mut sorted: Vec<&(i64, Vec<f64>)> = g.iter().collect();
    sorted.sort_by_key(|x| x.0);
    let best = sorted
        .iter()
        .min_by_key(|x| ((x.0 - t).abs(), x.0 > t))
        .unwrap();
    &best.1
}

#[test]
fn sensor_accel_and_gyro_of_each_instance_are_pyulogs_with_temperature_and_field() {
    let Some(py) = python_with("pyulog") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let log = format!("{ULOG}/sample_log_small.ulg");
    for inst in 0..3u32 {
        let i = inst.to_string();
        let mut args = vec!["--topic", "sensor_accel", "--instance", &i];
        let with_mag = inst < 2;
        let mag = format!("sensor_mag:{inst}");
        if with_mag {
            args.extend(["--mag-topic", &mag]);
        }
        let rec = import(&log, &args, &dir, &format!("accel{inst}.csv"));
        let accel = pyulog(&py, &log, "sensor_accel", inst);
        let gyro = pyulog(&py, &log, "sensor_gyro", inst);
        assert_eq!(rec.samples.len(), accel.len(), "instance {inst}");
        same_times(&rec, &accel, "sensor_accel");
        assert!(rec.has_temperature);
        for (k, (s, (t, v))) in rec.samples.readings().zip(&accel).enumerate() {
            let g = nearest(&gyro, *t);
            for a in 0..3 {
                assert!(
                    close(s.accel[a], v[a]),
                    "instance {inst} sample {k} accel {a}"
                );
                assert!(
                    close(s.gyro[a], g[a]),
                    "instance {inst} sample {k} gyro {a}"
                );
            }
            assert!(
                close(f64::from(s.temp_c), v[3]),
                "instance {inst} sample {k} temperature"
            );
        }
        if with_mag {
            // Each field reading (gauss → µT) on one sample.
            let want: Vec<[f32; 3]> = pyulog(&py, &log, "sensor_mag", inst)
                .iter()
                .map(|(_, v)| [0, 1, 2].map(|a| (v[a] * 100.0) as f32))
                .collect();
            let got: Vec<[f32; 3]> = rec
                .samples
                .readings()
                .filter_map(|s| s.mag.axes())
                .collect();
            assert!(!got.is_empty());
            for m in &got {
                assert!(
                    want.contains(m),
                    "instance {inst}: {m:?} is no reading of pyulog's {want:?}"
                );
            }
        }
    }
}

#[test]
fn list_names_every_instance_with_counts_and_the_corrected_output() {
    let o = memscal(&["import", &format!("{ULOG}/sample_log_small.ulg"), "--list"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let t = text(&o);
    for want in [
        "sensor_accel:0 [sensor_accel] accelerometer: 6 messages",
        "sensor_accel:2",
        "sensor_gyro:1",
        "sensor_mag:1",
        "sensor_combined:0 [sensor_combined] accelerometer + gyroscope: 1298 messages",
        "calibrated, rotated output",
        "device_id",
    ] {
        assert!(t.contains(want), "{want} not in:\n{t}");
    }
}

#[test]
fn a_log_cut_short_is_read_to_the_cut_and_the_cut_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(format!("{ULOG}/sample_appended_multiple.ulg")).unwrap();
    let whole = import(
        &format!("{ULOG}/sample_appended_multiple.ulg"),
        &[],
        &dir,
        "whole.csv",
    );
    let cut = p(&dir, "cut.ulg");
    std::fs::write(&cut, &bytes[..bytes.len() / 3 + 7]).unwrap();
    let out = p(&dir, "cut.csv");
    let o = memscal(&["import", &cut, "--out", &out]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        text(&o).contains("ends inside a message at byte"),
        "{}",
        text(&o)
    );
    let part = read_csv_file(Path::new(&out), None).unwrap();
    assert!(!part.samples.is_empty() && part.samples.len() < whole.samples.len());
    // What was read is what the whole log holds, sample for sample (the last few may take a
    // field reading the cut log has no later sample for).
    let n = part.samples.len() - 2;
    for (a, b) in part
        .samples
        .readings()
        .take(n)
        .zip(whole.samples.readings())
    {
        // (No temperature: NaN, which equals nothing, so the fields one by one.)
        assert_eq!(
            (a.t_s, a.accel, a.gyro, a.mag),
            (b.t_s, b.accel, b.gyro, b.mag)
        );
    }
}

#[test]
fn a_missing_topic_names_the_ones_there_and_a_non_log_is_no_log() {
    let dir = tempfile::tempdir().unwrap();
    let log = format!("{ULOG}/sample_log_small.ulg");
    let o = memscal(&[
        "import",
        &log,
        "--topic",
        "vehicle_imu",
        "--out",
        &p(&dir, "x.csv"),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let t = text(&o);
    assert!(
        t.contains("no IMU topic 'vehicle_imu'") && t.contains("sensor_combined:0 (1298 messages)"),
        "{t}"
    );
    let o = memscal(&[
        "import",
        &log,
        "--topic",
        "sensor_mag",
        "--out",
        &p(&dir, "x.csv"),
    ]);
    assert!(text(&o).contains("not an IMU topic"), "{}", text(&o));
    let not = p(&dir, "not.ulg");
    std::fs::write(&not, b"t_s,ax,ay,az,gx,gy,gz\n").unwrap();
    let o = memscal(&["import", &not, "--list"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).contains("not a log memscal reads"), "{}", text(&o));
}

#[test]
fn a_corrupt_format_message_costs_its_topic_and_says_where() {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = std::fs::read(format!("{ULOG}/sample_log_small.ulg")).unwrap();
    // The format of sensor_combined: its first field's type made unreadable.
    let at = bytes
        .windows(16)
        .position(|w| w == b"sensor_combined:")
        .unwrap();
    bytes[at + 16..at + 24].copy_from_slice(b"uint64_x");
    let bad = p(&dir, "bad.ulg");
    std::fs::write(&bad, &bytes).unwrap();
    let o = memscal(&[
        "import",
        &bad,
        "--topic",
        "sensor_combined",
        "--out",
        &p(&dir, "x.csv"),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    // The others are still read.
    let rec = import(&bad, &["--topic", "sensor_accel:1"], &dir, "y.csv");
    assert_eq!(rec.samples.len(), 6);
    let o = memscal(&["import", &bad, "--list"]);
    assert!(!text(&o).contains("sensor_combined"), "{}", text(&o));
}

/// A simulated hand session with a magnetometer, as memscal's CSV.
fn hand_session(dir: &tempfile::TempDir) -> String {
    let csv = p(dir, "hand.csv");
    let o = memscal(&[
        "simulate", "--plan", "free", "--mag", "--seed", "11", "--out", &csv,
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    csv
}

fn write_bag(py: &Path, csv: &str, out: &str, storage: &str, extra: bool) {
    let mut args = vec!["tests/logs/write_bags.py", csv, out, storage];
    if extra {
        args.push("--extra");
    }
    let o = Command::new(py).args(&args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Every number of two calibration files, outside their metadata, equal to `rel`.
fn same_numbers(a: &serde_json::Value, b: &serde_json::Value, path: &str, rel: f64) {
    use serde_json::Value::*;
    match (a, b) {
        (Object(x), Object(y)) => {
            for (k, v) in x {
                if k != "metadata" {
                    same_numbers(v, &y[k], &format!("{path}.{k}"), rel);
                }
            }
        }
        (Array(x), Array(y)) => {
            assert_eq!(x.len(), y.len(), "{path}");
            for (k, (v, w)) in x.iter().zip(y).enumerate() {
                same_numbers(v, w, &format!("{path}[{k}]"), rel);
            }
        }
        (Number(x), Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= rel * y.abs() + 1e-12, "{path}: {x} vs {y}");
        }
        _ => {}
    }
}

#[test]
fn a_free_fit_of_a_ros2_bag_is_the_sessions_csv_fit_in_mcap_and_sqlite() {
    let Some(py) = python_with("rosbags") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let csv = hand_session(&dir);
    let fit = |rec: &str, out: &str, extra: &[&str]| {
        let mut args = vec!["fit", rec, "--plan", "free", "--no-history", "--out", out];
        args.extend_from_slice(extra);
        let o = memscal(&args);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
        (crate::bin::json(out), text(&o))
    };
    let (want, _) = fit(&csv, &p(&dir, "csv.json"), &[]);
    assert!(
        want["magnetometer"].is_object(),
        "the session's fit has a magnetometer block"
    );
    for storage in ["mcap", "sqlite3"] {
        let bag = p(&dir, &format!("bag_{storage}"));
        write_bag(&py, &csv, &bag, storage, false);
        // The folder, as ros2 bag record leaves it: no topic needs naming.
        let (got, said) = fit(&bag, &p(&dir, &format!("{storage}.json")), &[]);
        assert!(
            said.contains("rosbag2 log: read /imu/data + /imu/mag"),
            "{said}"
        );
        same_numbers(&got, &want, storage, 1e-6);
    }
}

/// `TᵀT` of the accelerometer and `T_a⁻¹ T_g` of a calibration file: what a free plan fixes
/// whatever its frame.
fn frame_free(v: &serde_json::Value) -> (nalgebra::Matrix3<f64>, nalgebra::Matrix3<f64>) {
    let mat = |v: &serde_json::Value| {
        nalgebra::Matrix3::from_fn(|i, j| v[i][j].as_f64().expect("a number"))
    };
    let ta = mat(&v["accelerometer"]["correction_matrix"]);
    let tg = mat(&v["gyroscope"]["correction_matrix"]);
    let inv = ta
        .try_inverse()
        .expect("an invertible accelerometer matrix");
    (ta.transpose() * ta, inv * tg)
}

#[test]
fn a_ros1_bag_from_rosbags_fits_as_its_session_and_its_truth_plain_bz2_and_lz4() {
    let Some(py) = python_with("rosbags") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (csv, truth) = (p(&dir, "hand.csv"), p(&dir, "truth.json"));
    let o = memscal(&[
        "simulate", "--plan", "free", "--mag", "--seed", "11", "--out", &csv, "--truth", &truth,
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let truth = crate::bin::json(&truth);
    let fit = |rec: &str, out: &str| {
        let o = memscal(&["fit", rec, "--plan", "free", "--no-history", "--out", out]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
        (crate::bin::json(out), text(&o))
    };
    let (want, _) = fit(&csv, &p(&dir, "csv.json"));
    for kind in ["rosbag1", "rosbag1-bz2", "rosbag1-lz4"] {
        let bag = p(&dir, &format!("{kind}.bag"));
        write_bag(&py, &csv, &bag, kind, false);
        let (got, said) = fit(&bag, &p(&dir, &format!("{kind}.json")));
        assert!(
            said.contains("rosbag1 log: read /imu/data + /imu/mag"),
            "{kind}: {said}"
        );
        assert!(
            got["magnetometer"].is_object(),
            "{kind}: the field was read"
        );
        same_numbers(&got, &want, kind, 1e-6);
        // And the simulated unit's own parameters, as far as a free plan fixes them.
        let ((a, g), (ta, tg)) = (frame_free(&got), frame_free(&truth));
        assert!(
            (a - ta).amax() < 5e-4,
            "{kind}: TᵀT {a} vs the truth's {ta}"
        );
        assert!(
            (g - tg).amax() < 3e-3,
            "{kind}: Ta⁻¹Tg {g} vs the truth's {tg}"
        );
    }
    // Listed as what it is, the types as ROS 1 names them.
    let bag = p(&dir, "rosbag1-lz4.bag");
    let o = memscal(&["import", &bag, "--list"]);
    let t = text(&o);
    assert!(
        t.contains("/imu/data [sensor_msgs/Imu] accelerometer + gyroscope")
            && t.contains("/imu/mag [sensor_msgs/MagneticField] magnetometer"),
        "{t}"
    );
    // Every sample and field reading is the session's (tesla back to µT).
    let rec = import(&bag, &[], &dir, "lz4.csv");
    let session = read_csv_file(Path::new(&csv), None).unwrap();
    assert_eq!(rec.samples.len(), session.samples.len());
    for (a, b) in rec.samples.readings().zip(session.samples.readings()) {
        assert!((a.t_s - b.t_s).abs() < 1e-9 && a.accel == b.accel && a.gyro == b.gyro);
        match (a.mag.axes(), b.mag.axes()) {
            (Some(x), Some(y)) => {
                for (u, v) in x.iter().zip(&y) {
                    assert!((u - v).abs() <= 1e-6 * v.abs(), "field {x:?} vs {y:?}");
                }
            }
            (x, y) => assert_eq!(x.is_some(), y.is_some()),
        }
    }
}

#[test]
fn a_ros1_bag_cut_short_reads_to_the_cut_and_names_its_byte() {
    let Some(py) = python_with("rosbags") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let csv = p(&dir, "short.csv");
    let o = memscal(&["simulate", "--plan", "quick", "--out", &csv]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let session = read_csv_file(Path::new(&csv), None).unwrap();
    for kind in ["rosbag1", "rosbag1-bz2"] {
        let bag = p(&dir, &format!("{kind}.bag"));
        write_bag(&py, &csv, &bag, kind, false);
        let bytes = std::fs::read(&bag).unwrap();
        let cut = p(&dir, &format!("{kind}-cut.bag"));
        std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
        let out = p(&dir, &format!("{kind}-cut.csv"));
        let o = memscal(&["import", &cut, "--out", &out]);
        assert_eq!(o.status.code(), Some(0), "{kind}: {}", text(&o));
        assert!(
            text(&o).contains("(a bag cut short): what came before is read"),
            "{kind}: {}",
            text(&o)
        );
        let part = read_csv_file(Path::new(&out), None).unwrap();
        assert!(
            !part.samples.is_empty() && part.samples.len() < session.samples.len(),
            "{kind}: {} of {}",
            part.samples.len(),
            session.samples.len()
        );
        for (a, b) in part.samples.iter().zip(&session.samples) {
            assert!((a.t_s - b.t_s).abs() < 1e-9 && a.accel == b.accel && a.gyro == b.gyro);
        }
    }
}

#[test]
fn bags_name_a_wrong_type_a_missing_topic_and_several_imus() {
    let Some(py) = python_with("rosbags") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let csv = p(&dir, "short.csv");
    let o = memscal(&["simulate", "--plan", "quick", "--out", &csv]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let bag = p(&dir, "bag");
    write_bag(&py, &csv, &bag, "mcap", true);
    let out = p(&dir, "x.csv");
    let o = memscal(&["import", &bag, "--out", &out]);
    assert!(
        text(&o).contains("2 IMU topics: choose one with --topic (/imu/data, /imu/other)"),
        "{}",
        text(&o)
    );
    let o = memscal(&["import", &bag, "--topic", "/status", "--out", &out]);
    let t = text(&o);
    assert!(
        t.contains("'/status' is a std_msgs/msg/String")
            && t.contains("/imu/data [sensor_msgs/msg/Imu]"),
        "{t}"
    );
    let o = memscal(&["import", &bag, "--topic", "/imu", "--out", &out]);
    assert!(
        text(&o).contains("no IMU topic '/imu' (it has: "),
        "{}",
        text(&o)
    );
    let o = memscal(&["import", &bag, "--list"]);
    let t = text(&o);
    assert!(
        t.contains("/imu/data [sensor_msgs/msg/Imu] accelerometer + gyroscope")
            && t.contains("/imu/other")
            && !t.contains("/status"),
        "{t}"
    );
    // The same samples as the CSV, times from the first.
    let rec = import(&bag, &["--topic", "/imu/data"], &dir, "y.csv");
    let want = read_csv_file(Path::new(&csv), None).unwrap();
    assert_eq!(rec.samples.len(), want.samples.len());
    for (a, b) in rec.samples.iter().zip(&want.samples) {
        assert!((a.t_s - b.t_s).abs() < 1e-9 && a.accel == b.accel && a.gyro == b.gyro);
    }
}

#[test]
fn noise_of_a_still_bag_is_the_csvs() {
    let Some(py) = python_with("rosbags") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let csv = p(&dir, "still.csv");
    let mut imu = memscal::calib::sim::SimImu::new(
        memscal::calib::sim::SimConfig {
            rate_hz: 100.0,
            ..Default::default()
        },
        memscal::calib::sim::Truth::random(4),
        4,
    );
    let mut w = memscal::io::recording::CsvWriter::new(std::fs::File::create(&csv).unwrap(), false)
        .unwrap();
    for s in imu.still(900.0).readings() {
        w.write(&s).unwrap();
    }
    w.flush().unwrap();
    let bag = p(&dir, "still.db3dir");
    write_bag(&py, &csv, &bag, "sqlite3", false);
    let figures = |rec: &str, out: &str| {
        let o = memscal(&["noise", rec, "--out", out]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
        crate::bin::json(out)
    };
    let want = figures(&csv, &p(&dir, "csv.json"));
    let got = figures(&bag, &p(&dir, "bag.json"));
    for triad in ["accelerometer", "gyroscope"] {
        for key in ["noise_density", "bias_instability"] {
            let (a, b) = (&got[triad][key], &want[triad][key]);
            for k in 0..3 {
                let (x, y) = (a[k].as_f64().unwrap(), b[k].as_f64().unwrap());
                assert!(
                    (x - y).abs() <= 0.03 * y.abs(),
                    "{triad}.{key}[{k}]: bag {x}, CSV {y}"
                );
            }
        }
    }
}

fn write_dataflash(csv: &str, out: &str) {
    let o = Command::new("python3")
        .args(["tests/logs/write_dataflash.py", csv, out])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_dataflash_log_from_the_documented_layout_is_its_session_sample_for_sample() {
    let dir = tempfile::tempdir().unwrap();
    let csv = hand_session(&dir);
    let bin = p(&dir, "hand.bin");
    write_dataflash(&csv, &bin);
    let out = p(&dir, "back.csv");
    let o = memscal(&["import", &bin, "--out", &out]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let said = text(&o);
    assert!(said.contains("dataflash log: read IMU:0 + MAG:0"), "{said}");
    assert!(
        said.contains("INS_ACCOFFS (0.010000, -0.020000, 0.030000)"),
        "{said}"
    );
    let got = read_csv_file(Path::new(&out), None).unwrap();
    let want = read_csv_file(Path::new(&csv), None).unwrap();
    assert_eq!(got.samples.len(), want.samples.len());
    let f32s = |v: nalgebra::Vector3<f64>| v.map(|x| x as f32 as f64);
    for (k, (a, b)) in got
        .samples
        .readings()
        .zip(want.samples.readings())
        .enumerate()
    {
        assert!(
            (a.t_s - b.t_s).abs() <= 0.5e-6 + 1e-12,
            "sample {k}: t {} vs {}",
            a.t_s,
            b.t_s
        );
        assert_eq!(
            (a.accel, a.gyro),
            (f32s(b.accel), f32s(b.gyro)),
            "sample {k}"
        );
        match (a.mag.get(), b.mag.get()) {
            (Some(m), Some(w)) => assert!(
                (m - w).amax() <= 0.05 + 1e-4,
                "sample {k}: field {m:?} vs {w:?}"
            ),
            (m, w) => assert_eq!(m.is_some(), w.is_some(), "sample {k}: {m:?} vs {w:?}"),
        }
    }
    // Cut short, with bytes that start no message in the middle: what is whole is read, the rest said.
    let mut bytes = std::fs::read(&bin).unwrap();
    let mid = bytes.len() / 2;
    bytes.splice(mid..mid, [0u8, 1, 2, 3, 4]);
    bytes.truncate(bytes.len() * 3 / 4);
    let bad = p(&dir, "bad.bin");
    std::fs::write(&bad, &bytes).unwrap();
    let o = memscal(&["import", &bad, "--out", &p(&dir, "bad.csv")]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let said = text(&o);
    assert!(
        said.contains("ends inside a message at byte")
            && said.contains("that make no whole message were skipped"),
        "{said}"
    );
    let part = read_csv_file(Path::new(&p(&dir, "bad.csv")), None).unwrap();
    let n = part.samples.len();
    assert!(
        n > want.samples.len() / 2 && n < want.samples.len() * 3 / 4,
        "{n}"
    );
}
