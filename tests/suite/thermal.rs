//! Thermal calibration through the binary: a simulated unit calibrated in a chamber
//! at −10, 10, 25, 40, 60 °C, then a separate session of the same unit at 0 and 50 °C corrected
//! by `memscal apply` from its temp_c column, judged against the truth of the simulation
//! (g along each pose's axis, the table's rate along each mounting). Noise, quantisation, bias
//! random walk, tilt of every placement and saturation are on; 50 Hz and short holds keep it
//! cheap.

use crate::bin::{json, memscal, p, text};
use memscal::calib::core::model::{MISALIGNMENT_CELLS, PARAM_NAMES};
use memscal::calib::core::samples::{Mag, Reading, Sample, Samples};
use memscal::calib::estimate::fit::FitSettings;
use memscal::calib::plan::detect::detect;
use memscal::calib::plan::segments::{Segment, SegmentKind};
use memscal::calib::plan::Plan;
use memscal::calib::sim::thermal::{chamber_script, Chamber, ChamberSpec, ThermalTruth};
use memscal::calib::sim::{Session, SimConfig, SimImu, Truth};
use memscal::calib::thermal::{calibrate, ThermalModel};
use memscal::io::calfile::CalibrationFile;
use memscal::io::recording::{read_csv_file, CsvWriter};
use std::path::Path;
use std::process::Command;
use tempfile::TempDir;

const PLAN: &str = r#"name = "chamber"
[accelerometer]
poses = ["+x", "-x", "+y", "-y", "+z", "-z"]
hold_s = 4.0
[gyroscope]
mountings = ["+x", "+y", "+z"]
rates_dps = [-300.0, -100.0, 100.0, 300.0]
hold_s = 3.0
[thermal]
"#;

const TRAIN_C: &str = "temperatures_c = [-10.0, 10.0, 25.0, 40.0, 60.0]\n";
const HELD_OUT_C: &str = "temperatures_c = [0.0, 50.0]\n";
const G: f64 = 9.80665;

fn ok(args: &[&str]) -> String {
    let o = memscal(args);
    assert!(o.status.success(), "memscal {args:?} failed:\n{}", text(&o));
    text(&o)
}

fn plan_file(dir: &TempDir, name: &str, extra: &str) -> String {
    let path = p(dir, name);
    std::fs::write(&path, format!("{PLAN}{extra}")).unwrap();
    path
}

/// A chamber session of unit `unit` (noise sequence `seed`) at the plateaus of `plan`.
fn simulate(dir: &TempDir, plan: &str, unit: u64, seed: u64, out: &str) -> String {
    let path = p(dir, out);
    let (unit, seed) = (unit.to_string(), seed.to_string());
    ok(&[
        "simulate",
        "--plan",
        plan,
        "--rate-hz",
        "50",
        "--seed",
        &seed,
        "--unit-seed",
        &unit,
        "--tilt-deg",
        "0.2",
        "--out",
        &path,
    ]);
    path
}

fn samples(path: &str) -> Samples {
    read_csv_file(Path::new(path), None).unwrap().samples
}

fn model(cal: &str) -> ThermalModel {
    let file = CalibrationFile::from_json(&std::fs::read_to_string(cal).unwrap()).unwrap();
    file.thermal.expect("a thermal block").model().unwrap()
}

/// Worst error along the axis of every pose (m/s²) and every rate step (°/s), and the count of
/// each, of `corrected` over the segments the detector finds in `raw`.
fn errors(raw: &[Sample], corrected: &[Sample], plan: &Plan) -> (f64, f64, usize, usize) {
    let segs: Vec<Segment> = detect(raw, 50.0, plan).segments;
    let (mut worst_a, mut worst_g, mut poses, mut rates) = (0.0f64, 0.0f64, 0, 0);
    for s in &segs {
        let part = &corrected[s.start..s.end];
        let n = part.len() as f64;
        let a = part.iter().map(|x| x.accel).sum::<nalgebra::Vector3<f64>>() / n;
        let w = part.iter().map(|x| x.gyro).sum::<nalgebra::Vector3<f64>>() / n;
        match s.kind {
            SegmentKind::Pose { pose } => {
                worst_a = worst_a.max((a.dot(&pose.unit()) - G).abs());
                poses += 1;
            }
            SegmentKind::Rate { mounting, rate_dps } => {
                worst_g = worst_g.max((w.dot(&mounting.unit()).to_degrees() - rate_dps).abs());
                rates += 1;
            }
        }
    }
    (worst_a, worst_g, poses, rates)
}

#[test]
fn a_held_out_session_at_other_temperatures_meets_the_criterion() {
    let dir = TempDir::new().unwrap();
    let train_plan = plan_file(&dir, "train.toml", TRAIN_C);
    let test_plan = plan_file(&dir, "test.toml", HELD_OUT_C);
    let plan = Plan::from_toml(&std::fs::read_to_string(&test_plan).unwrap()).unwrap();
    for unit in [7u64, 21, 42] {
        let train = simulate(&dir, &train_plan, unit, unit, "train.csv");
        let cal = p(&dir, "cal.json");
        ok(&["fit", &train, "--plan", &train_plan, "--out", &cal]);
        let warnings = json(&cal)["quality"]["warnings"].to_string();
        assert!(!warnings.contains("held twice"), "{warnings}");
        let test = simulate(&dir, &test_plan, unit, 1000 + unit, "test.csv");
        let out = p(&dir, "corrected.csv");
        let said = ok(&["apply", &cal, &test, "--out", &out]);
        assert!(!said.contains("warning"), "{said}");
        let raw = samples(&test);
        let (acc, gyr, poses, rates) = errors(&raw, &samples(&out), &plan);
        eprintln!("unit {unit}: worst pose {acc:.5} m/s², worst rate step {gyr:.4} °/s");
        assert_eq!(
            (poses, rates),
            (12, 24),
            "unit {unit}: every pose and step at 0 and 50 °C"
        );
        assert!(acc <= 0.005, "unit {unit}: a pose misses g by {acc} m/s²");
        assert!(gyr <= 0.05, "unit {unit}: a rate step misses by {gyr} °/s");
        // The same unit calibrated once, at 25 °C, misses by far more (the test can fail).
        let mut once: serde_json::Value = json(&cal);
        once.as_object_mut().unwrap().remove("thermal");
        let once_path = p(&dir, "once.json");
        std::fs::write(&once_path, once.to_string()).unwrap();
        ok(&["apply", &once_path, &test, "--out", &out]);
        let (acc1, gyr1, _, _) = errors(&raw, &samples(&out), &plan);
        eprintln!("unit {unit}, calibrated once: {acc1:.4} m/s², {gyr1:.3} °/s");
        assert!(acc1 > 0.05 && gyr1 > 0.1, "{acc1} {gyr1}");
    }
}

#[test]
fn verify_corrects_a_session_at_other_temperatures() {
    let dir = TempDir::new().unwrap();
    let train_plan = plan_file(&dir, "train.toml", TRAIN_C);
    let test_plan = plan_file(&dir, "test.toml", HELD_OUT_C);
    let train = simulate(&dir, &train_plan, 5, 5, "train.csv");
    let cal = p(&dir, "cal.json");
    ok(&["fit", &train, "--plan", &train_plan, "--out", &cal]);
    let test = simulate(&dir, &test_plan, 5, 99, "test.csv");
    let tol = p(&dir, "tol.toml");
    std::fs::write(
        &tol,
        "gravity_norm_mps2 = 0.005\nrate_abs_dps = 0.05\nrate_rel = 0.0\n",
    )
    .unwrap();
    let out = p(&dir, "verify.json");
    let said = ok(&[
        "verify",
        &cal,
        &test,
        "--plan",
        &test_plan,
        "--tolerance",
        &tol,
        "--out",
        &out,
    ]);
    // Per plateau: 6 poses, 12 rate steps, 3 + 3 residual biases.
    assert!(said.contains("PASS: all 48 checks"), "{said}");
    for name in [
        "pose +y at 50 °C: gravity norm error",
        "pose -x at 0 °C: gravity norm error",
        "rate +z -300 °/s at 50 °C: rate error",
        "accelerometer residual bias x at 0 °C",
        "gyroscope residual bias z at 50 °C",
    ] {
        assert!(said.contains(name), "{name}: {said}");
    }
    let v = json(&out);
    let checks = v["checks"].as_array().unwrap();
    for plateau in [0.0, 50.0] {
        let at: Vec<&serde_json::Value> = checks
            .iter()
            .filter(|c| c["at"]["plateau_c"] == plateau)
            .collect();
        assert_eq!(at.len(), 24, "{plateau} °C");
        for c in at {
            let t = c["at"]["temp_c"].as_f64().unwrap();
            assert!((t - plateau).abs() < 0.5, "{c}");
        }
    }
}

#[test]
fn too_few_plateaus_refuse_an_order_they_cannot_determine() {
    let dir = TempDir::new().unwrap();
    let two = plan_file(&dir, "two.toml", &format!("{HELD_OUT_C}offset_order = 3\n"));
    let rec = simulate(&dir, &two, 3, 3, "two.csv");
    let o = memscal(&["fit", &rec, "--plan", &two, "--out", &p(&dir, "c.json")]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let said = text(&o);
    assert!(
        said.contains(
            "thermal.offset_order = 3: 2 plateau(s) (0 °C, 50 °C) determine at most order 1"
        ),
        "{said}"
    );
    assert!(!Path::new(&p(&dir, "c.json")).exists());
    // Without the order asked for, two plateaus give a linear model.
    let plain = plan_file(&dir, "plain.toml", HELD_OUT_C);
    ok(&["fit", &rec, "--plan", &plain, "--out", &p(&dir, "c.json")]);
    let m = model(&p(&dir, "c.json"));
    assert_eq!(
        (
            m.accel.orders.offset,
            m.accel.orders.scale,
            m.accel.orders.misalignment
        ),
        (1, 1, 0)
    );
}

#[test]
fn coverage_is_checked_per_plateau_and_names_it() {
    let dir = TempDir::new().unwrap();
    let train_plan = plan_file(&dir, "train.toml", TRAIN_C);
    let rec = simulate(&dir, &train_plan, 9, 9, "train.csv");
    let raw = samples(&rec);
    let plan = Plan::from_toml(&std::fs::read_to_string(&train_plan).unwrap()).unwrap();
    // Every segment but the −y pose at 40 °C.
    let kept: Vec<Segment> = detect(&raw, 50.0, &plan)
        .segments
        .into_iter()
        .filter(|s| {
            let t = raw.temp((s.start + s.end) / 2);
            !(s.kind
                == SegmentKind::Pose {
                    pose: "-y".parse().unwrap(),
                }
                && (t - 40.0).abs() < 3.0)
        })
        .collect();
    let segs = p(&dir, "segs.json");
    std::fs::write(&segs, memscal::io::segfile::to_json(&kept, &raw)).unwrap();
    let o = memscal(&[
        "fit",
        &rec,
        "--plan",
        &train_plan,
        "--segments",
        &segs,
        "--out",
        &p(&dir, "c.json"),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let said = text(&o);
    assert!(
        said.contains("plateau 40 °C: accelerometer: pose -y missing"),
        "{said}"
    );
    assert!(
        !said.contains("plateau 10 °C"),
        "only the plateau that lacks it: {said}"
    );
    // A plateau never reached is named too.
    let more = plan_file(
        &dir,
        "more.toml",
        "temperatures_c = [-10.0, 10.0, 25.0, 40.0, 60.0, 85.0]\n",
    );
    let o = memscal(&["fit", &rec, "--plan", &more, "--out", &p(&dir, "c.json")]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("plateau 85 °C: nothing captured within 3 °C of it"),
        "{}",
        text(&o)
    );
}

/// A recording written again with its temperatures changed by `f` (`None`: no temp_c column).
fn rewrite(src: &str, dst: &str, f: Option<&dyn Fn(usize, f64) -> f64>) {
    let s = samples(src);
    let file = std::fs::File::create(dst).unwrap();
    let mut w = CsvWriter::new(file, f.is_some()).unwrap();
    for (k, x) in s.readings().enumerate() {
        let temp_c = f.map_or(f32::NAN, |f| f(k, f64::from(x.temp_c)) as f32);
        w.write(&Reading { temp_c, ..x }).unwrap();
    }
    w.flush().unwrap();
}

#[test]
fn a_missing_or_far_temperature_is_warned_and_the_nearest_valid_one_used() {
    let dir = TempDir::new().unwrap();
    let train_plan = plan_file(&dir, "train.toml", TRAIN_C);
    let rec = simulate(&dir, &train_plan, 11, 11, "train.csv");
    let cal = p(&dir, "cal.json");
    ok(&["fit", &rec, "--plan", &train_plan, "--out", &cal]);
    let m = model(&cal);
    let raw = samples(&rec);
    let (no_temp, out) = (p(&dir, "no_temp.csv"), p(&dir, "out.csv"));
    rewrite(&rec, &no_temp, None);
    let said = ok(&["apply", &cal, &no_temp, "--out", &out]);
    assert!(
        said.contains("has no temperature") && said.contains("reference temperature, 25 °C"),
        "{said}"
    );
    let k = raw.len() / 2;
    let got = samples(&out)[k];
    let want = m.correction_at(25.0).apply(&raw[k]);
    assert!((got.accel - want.accel).norm() < 1e-9 && (got.gyro - want.gyro).norm() < 1e-12);
    // Samples 100..200 at 90 °C: 25 °C past the calibrated top, corrected at 60 + 5 °C.
    let hot = p(&dir, "hot.csv");
    rewrite(
        &rec,
        &hot,
        Some(&|k, t| if (100..200).contains(&k) { 90.0 } else { t }),
    );
    let said = ok(&["apply", &cal, &hot, "--out", &out]);
    assert!(
        said.contains("100 sample(s) lie more than 5 °C outside the calibrated range")
            && said.contains("first at line 102"),
        "{said}"
    );
    let got = samples(&out)[150];
    let top = m.range_c[1] + 5.0;
    let want = m.correction_at(top).apply(&raw[150]);
    assert!(
        (got.accel - want.accel).norm() < 1e-9,
        "{} {}",
        got.accel,
        want.accel
    );
    assert!((top - 65.0).abs() < 0.2, "{top}");
}

#[test]
fn the_c_header_compiles_and_evaluates_as_memscal_does() {
    let dir = TempDir::new().unwrap();
    let train_plan = plan_file(&dir, "train.toml", TRAIN_C);
    let rec = simulate(&dir, &train_plan, 13, 13, "train.csv");
    let cal = p(&dir, "cal.json");
    ok(&["fit", &rec, "--plan", &train_plan, "--out", &cal]);
    ok(&["export", &cal, "--format", "c", "--out", &p(&dir, "cal.h")]);
    let temps = [-10.0, 0.0, 37.5, 60.0, 90.0, f64::NAN];
    let raw_a = [9.7, -0.2, 0.4];
    let raw_g = [0.5, -1.2, 0.03];
    let mut main = String::from(
        "#include <stdio.h>\n#include <math.h>\n#include \"cal.h\"\nint main(void) {\n",
    );
    main += &format!(
        "  const float ra[3] = {{ {}f, {}f, {}f }}, rg[3] = {{ {}f, {}f, {}f }};\n  float a[3], g[3];\n",
        raw_a[0], raw_a[1], raw_a[2], raw_g[0], raw_g[1], raw_g[2]
    );
    for t in temps {
        let lit = if t.is_nan() {
            "NAN".to_string()
        } else {
            format!("{t:?}f")
        };
        main += &format!(
            "  memscal_accel_correct_at({lit}, ra, a); memscal_gyro_correct_at({lit}, rg, g);\n  printf(\"%.9g %.9g %.9g %.9g %.9g %.9g\\n\", a[0], a[1], a[2], g[0], g[1], g[2]);\n"
        );
    }
    main += "  return 0;\n}\n";
    std::fs::write(dir.path().join("main.c"), main).unwrap();
    let cc = Command::new("cc")
        .current_dir(dir.path())
        .args([
            "-std=c99", "-Wall", "-Wextra", "-Werror", "main.c", "-o", "main", "-lm",
        ])
        .output()
        .unwrap();
    assert!(cc.status.success(), "{}", text(&cc));
    let run = Command::new(dir.path().join("main")).output().unwrap();
    let lines: Vec<Vec<f64>> = String::from_utf8_lossy(&run.stdout)
        .lines()
        .map(|l| l.split(' ').map(|v| v.parse().unwrap()).collect())
        .collect();
    let m = model(&cal);
    let sample = Sample {
        t_s: 0.0,
        accel: raw_a.into(),
        gyro: raw_g.into(),
    };
    assert_eq!(lines.len(), temps.len());
    for (t, line) in temps.iter().zip(&lines) {
        let want = m.apply(&Reading::with(sample, *t as f32, Mag::NONE));
        for i in 0..3 {
            // A float keeps about 7 digits.
            assert!(
                (line[i] - want.accel[i]).abs() < 2e-5,
                "{t} °C accel {i}: {} vs {}",
                line[i],
                want.accel[i]
            );
            assert!(
                (line[3 + i] - want.gyro[i]).abs() < 1e-6,
                "{t} °C gyro {i}: {} vs {}",
                line[3 + i],
                want.gyro[i]
            );
        }
    }
}

/// The true coefficients of a simulated unit, named as the file names them (reference 25 °C).
fn truth_coefficients(truth: &Truth, drift: &ThermalTruth, accel: bool) -> Vec<(String, Vec<f64>)> {
    let (t, d) = if accel {
        (&truth.accel, &drift.accel)
    } else {
        (&truth.gyro, &drift.gyro)
    };
    let m = &t.corrected_from_raw;
    let mut out = Vec::new();
    for i in 0..3 {
        out.push((PARAM_NAMES[i].to_string(), vec![m[(i, i)], d.scale[i]]));
    }
    for (n, &(i, j)) in MISALIGNMENT_CELLS.iter().enumerate() {
        out.push((
            PARAM_NAMES[3 + n].to_string(),
            vec![m[(i, j)], d.misalignment[n]],
        ));
    }
    for i in 0..3 {
        let mut v = vec![t.offset[i]];
        v.extend((0..3).map(|k| d.offset[k][i]));
        out.push((PARAM_NAMES[9 + i].to_string(), v));
    }
    out
}

/// The 1σ of every coefficient against the truth without a noise record: white noise,
/// quantisation and saturation on, no bias random walk and no placement tilt (a walk that
/// follows the plateaus in time needs the noise record to be seen; `thermal_coverage.rs` covers
/// walk and tilt with one, over 200 units).
#[test]
fn the_1_sigma_of_the_coefficients_covers_the_truth() {
    let plan = Plan::from_toml(&format!("{PLAN}{TRAIN_C}")).unwrap();
    let tp = plan.thermal.clone().unwrap();
    let mut z = Vec::new();
    for unit in [31u64, 32, 33, 34] {
        let config = SimConfig {
            rate_hz: 50.0,
            ..SimConfig::default()
        };
        let (truth, drift) = (Truth::random(unit), ThermalTruth::random(unit));
        let imu = SimImu::new(config, truth, unit + 500)
            .with_thermal(Chamber::new(ChamberSpec::default(), 25.0), drift);
        let steps = chamber_script(&plan, &tp.temperatures_c, 2.0, None);
        let samples: Samples = Session::new(imu, steps).collect();
        let segs = detect(&samples, 50.0, &plan).segments;
        let report = calibrate(&samples, 50.0, &segs, &plan, &tp, &FitSettings::default()).unwrap();
        for (accel, fitted) in [(true, &report.model.accel), (false, &report.model.gyro)] {
            let got = fitted.coefficients();
            for ((name, want), (_, v, s)) in
                truth_coefficients(&truth, &drift, accel).iter().zip(&got)
            {
                for k in 0..want.len() {
                    let zk = ((v[k] - want[k]) / s[k]).abs();
                    if zk > 3.0 {
                        eprintln!(
                            "unit {unit} {name}[{k}]: {:e} vs {:e}, {zk:.1}σ",
                            v[k], want[k]
                        );
                    }
                    z.push(zk);
                }
            }
        }
    }
    let within = |t: f64| z.iter().filter(|v| **v <= t).count() as f64 / z.len() as f64;
    eprintln!(
        "{} coefficients: {:.2} within 1σ, {:.3} within 3σ",
        z.len(),
        within(1.0),
        within(3.0)
    );
    // 68 % and 99.7 % for a true Gaussian 1σ; the bounds allow for 240 draws that share units.
    assert!((0.5..=0.85).contains(&within(1.0)), "{}", within(1.0));
    assert!(within(3.0) >= 0.97, "{}", within(3.0));
}

/// A chamber session as some chambers run it: after each plateau's last rate step the table
/// stops dead (within one sample) and the chamber ramps to the next plateau with the unit as it
/// is, on the table, for a ramp as long as a real chamber's (here 150 s of soak after it). The
/// stop is no move (a turn about the vertical, gravity turned only by the accelerometer's drift
/// over the ramp): no axis may be called reversed on it. The session is fitted and meets the
/// criterion at 0 and 50 °C on a held-out session of the same unit.
#[test]
fn a_dead_table_stop_before_the_ramp_is_no_move_and_the_session_fits() {
    use memscal::calib::sim::thermal::{
        chamber_script, CHAMBER_ACCEL_WALK, CHAMBER_GYRO_WALK, ROOM_C,
    };
    let train = Plan::from_toml(&format!("{PLAN}{TRAIN_C}")).unwrap();
    let held = Plan::from_toml(&format!("{PLAN}{HELD_OUT_C}")).unwrap();
    let rate = 50.0;
    let session = |plan: &Plan, unit: u64, seed: u64, dead_stop: bool, soak_s: f64| {
        let mut config = SimConfig {
            rate_hz: rate,
            tilt_deg: 0.2,
            ..SimConfig::default()
        };
        config.accel.bias_walk = CHAMBER_ACCEL_WALK;
        config.gyro.bias_walk = CHAMBER_GYRO_WALK;
        if dead_stop {
            config.table_accel_dps2 = 1e9;
        }
        let imu = SimImu::new(config, Truth::random(unit), seed).with_thermal(
            Chamber::new(ChamberSpec::default(), ROOM_C),
            ThermalTruth::random(unit),
        );
        let temps = plan.thermal.as_ref().unwrap().temperatures_c.clone();
        let steps = chamber_script(plan, &temps, soak_s, Some(seed));
        Session::new(imu, steps).collect::<Samples>()
    };
    for unit in [7u64, 21, 42] {
        let samples = session(&train, unit, unit, true, 150.0);
        let det = detect(&samples, rate, &train);
        let report = calibrate(
            &samples,
            rate,
            &det.segments,
            &train,
            train.thermal.as_ref().unwrap(),
            &FitSettings::default(),
        )
        .unwrap_or_else(|e| panic!("unit {unit}: {e}"));
        assert!(
            report.reference.handedness.reversed().is_empty(),
            "unit {unit}: {}",
            report.reference.handedness
        );
        let test = session(&held, unit, 1000 + unit, false, 2.0);
        let corrected: Samples = test.readings().map(|s| report.model.apply(&s)).collect();
        let (acc, gyr, poses, rates) = errors(&test, &corrected, &held);
        eprintln!("unit {unit}: worst pose {acc:.5} m/s², worst rate step {gyr:.4} °/s");
        assert_eq!((poses, rates), (12, 24), "unit {unit}");
        assert!(acc <= 0.005, "unit {unit}: a pose misses g by {acc} m/s²");
        assert!(gyr <= 0.05, "unit {unit}: a rate step misses by {gyr} °/s");
    }
}
