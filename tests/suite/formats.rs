//! Calibration files in and out: round trips, golden files, the C header, imucal and imu_tk data,
//! imucal itself on our exports, and verification.
//!
//! Tests that run imucal need a Python with imucal (`.ci/imucal-venv` makes one under
//! `target/imucal-venv`); without it they say so and pass, unless MEMSCAL_REQUIRE_IMUCAL is set,
//! as `.ci/run` sets it.

use memscal::io::calfile::{CalfileError, CalibrationFile};
use memscal::io::formats::{cheader, imucal, load, schema};
use nalgebra::{Matrix3, Vector3};
use std::path::Path;
use std::process::Command;

const DATA: &str = "../shared/data";

use crate::bin::{json, memscal, p, text};

fn ok(args: &[&str]) -> String {
    let o = memscal(args);
    assert!(o.status.success(), "memscal {args:?} failed:\n{}", text(&o));
    text(&o)
}

fn golden() -> CalibrationFile {
    CalibrationFile::from_json(&std::fs::read_to_string("tests/golden/cal.json").unwrap()).unwrap()
}

fn matrix(v: &serde_json::Value) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| v[i][j].as_f64().unwrap())
}

fn vector(v: &serde_json::Value) -> Vector3<f64> {
    Vector3::from_fn(|i, _| v[i].as_f64().unwrap())
}

fn python(py: &Path, args: &[&str]) -> String {
    let o = Command::new(py)
        .arg("-W")
        .arg("ignore")
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "python {args:?}:\n{}", text(&o));
    text(&o)
}

/// Golden files: what the exporters write for a fixed calibration. MEMSCAL_BLESS=1 rewrites them
/// (then look at the diff).
fn check_golden(path: &str, got: &str) {
    if std::env::var_os("MEMSCAL_BLESS").is_some() {
        std::fs::write(path, got).unwrap();
    }
    let want = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        want == got,
        "{path} differs from what the exporter writes now (MEMSCAL_BLESS=1 to accept)"
    );
}

#[test]
fn golden_exports() {
    let file = golden();
    check_golden(
        "tests/golden/cal.imucal.json",
        &imucal::write(&file).unwrap(),
    );
    check_golden("tests/golden/cal.h", &cheader::write(&file));
}

#[test]
fn the_schema_in_docs_is_the_one_the_types_give() {
    check_golden("docs/calibration.schema.json", &schema::calibration_file());
}

#[test]
fn memscal_json_round_trips_and_is_read_strictly() {
    let file = golden();
    let again = CalibrationFile::from_json(&file.to_json().unwrap()).unwrap();
    assert_eq!(again, file);
    let mut v: serde_json::Value = serde_json::from_str(&file.to_json().unwrap()).unwrap();
    v["version"] = 2.into();
    let e = CalibrationFile::from_json(&v.to_string()).unwrap_err();
    assert!(matches!(e, CalfileError::Version(2)), "{e}");
    // The words a user reads.
    assert_eq!(
        e.to_string(),
        "calibration file: version 2 is not supported (this memscal reads version 1)"
    );
    v["version"] = 1.into();
    v["accelerometer"]["bias"][1] = serde_json::Value::Null; // a NaN as serde_json writes it
    let e = CalibrationFile::from_json(&v.to_string()).unwrap_err();
    assert!(
        matches!(&e, CalfileError::Key { path, .. } if path == "accelerometer.bias[1]"),
        "{e}"
    );
    v["accelerometer"]["bias"][1] = 0.0.into();
    v["gyroscope"].as_object_mut().unwrap().remove("offset");
    let e = CalibrationFile::from_json(&v.to_string()).unwrap_err();
    assert!(
        matches!(&e, CalfileError::Key { path, source } if path == "gyroscope" && source.to_string().contains("offset")),
        "{e}"
    );
}

#[test]
fn imucal_json_round_trip_keeps_the_correction() {
    let file = golden();
    let loaded = load::from_text(&imucal::write(&file).unwrap()).unwrap();
    assert_eq!(loaded.format, "imucal");
    assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
    let (a, g) = (
        file.accelerometer.calibration(),
        file.gyroscope.calibration(),
    );
    let c = loaded.correction;
    assert!((c.accel.corrected_from_raw - a.corrected_from_raw).amax() < 1e-12);
    assert!((c.accel.offset - a.offset).amax() < 1e-12);
    assert!((c.gyro.corrected_from_raw - g.corrected_from_raw).amax() < 1e-12);
    assert!((c.gyro.offset - g.offset).amax() < 1e-12);
    assert_eq!(c.gyro_from_accel, Matrix3::zeros());
    // imucal's decomposition: K positive diagonal, rows of R unit norm.
    let v: serde_json::Value = serde_json::from_str(&imucal::write(&file).unwrap()).unwrap();
    for t in ["a", "g"] {
        let (k, r) = (matrix(&v[format!("K_{t}")]), matrix(&v[format!("R_{t}")]));
        assert!(
            k.diagonal().iter().all(|&d| d > 0.0)
                && (k - Matrix3::from_diagonal(&k.diagonal())).amax() == 0.0
        );
        for i in 0..3 {
            assert!((r.row(i).norm() - 1.0).abs() < 1e-12);
        }
    }
}

#[test]
fn c_header_compiles_and_holds_the_correction() {
    let dir = tempfile::tempdir().unwrap();
    let file = golden();
    std::fs::write(dir.path().join("cal.h"), cheader::write(&file)).unwrap();
    let main = r#"#include <stdio.h>
#include "cal.h"
int main(void) {
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) printf("%.9g ", memscal_accel_correction[i][j]);
        printf("%.9g ", memscal_accel_offset[i]);
        for (int j = 0; j < 3; j++) printf("%.9g ", memscal_gyro_correction[i][j]);
        printf("%.9g\n", memscal_gyro_offset[i]);
    }
    return 0;
}
"#;
    std::fs::write(dir.path().join("main.c"), main).unwrap();
    let cc = |args: &[&str]| {
        let o = Command::new("cc")
            .current_dir(dir.path())
            .args(args)
            .output()
            .expect("cc runs");
        assert!(o.status.success(), "cc {args:?}:\n{}", text(&o));
    };
    cc(&[
        "-c",
        "-std=c99",
        "-Wall",
        "-Werror",
        "-Wno-unused-const-variable",
        "-x",
        "c",
        "cal.h",
        "-o",
        "cal.o",
    ]);
    cc(&["-std=c99", "-Wall", "-Werror", "main.c", "-o", "main"]);
    let o = Command::new(dir.path().join("main")).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    let (a, g) = (
        file.accelerometer.calibration(),
        file.gyroscope.calibration(),
    );
    for (i, line) in out.lines().enumerate() {
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|x| x.parse().unwrap())
            .collect();
        let want = [
            a.corrected_from_raw[(i, 0)],
            a.corrected_from_raw[(i, 1)],
            a.corrected_from_raw[(i, 2)],
            a.offset[i],
            g.corrected_from_raw[(i, 0)],
            g.corrected_from_raw[(i, 1)],
            g.corrected_from_raw[(i, 2)],
            g.offset[i],
        ];
        for (got, want) in v.iter().zip(want) {
            // float keeps 24 bits: 6e-8 relative.
            assert!(
                (got - want).abs() <= 1.2e-7 * want.abs().max(1e-30),
                "{got} vs {want}"
            );
        }
    }
    assert_eq!(out.lines().count(), 3);
}

#[test]
fn export_and_apply_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, cal, corrected) = (
        p(&dir, "rec.csv"),
        p(&dir, "cal.json"),
        p(&dir, "corrected.csv"),
    );
    ok(&[
        "simulate",
        "--plan",
        "quick",
        "--seed",
        "5",
        "--rate-hz",
        "100",
        "--out",
        &rec,
    ]);
    ok(&["fit", &rec, "--plan", "quick", "--out", &cal]);
    for (format, name) in [
        ("memscal", "again.json"),
        ("c", "cal.h"),
        ("imucal", "imucal.json"),
    ] {
        ok(&["export", &cal, "--format", format, "--out", &p(&dir, name)]);
    }
    assert_eq!(json(p(&dir, "again.json")), json(&cal));
    ok(&["apply", &cal, &rec, "--out", &corrected]);
    // The corrected recording of a calibrated unit reads |g| in every pose: fitting it again
    // gives the identity.
    let cal2 = p(&dir, "cal2.json");
    ok(&["fit", &corrected, "--plan", "quick", "--out", &cal2]);
    let c2 = json(&cal2);
    for t in ["accelerometer", "gyroscope"] {
        let t2 = matrix(&c2[t]["correction_matrix"]);
        assert!((t2 - Matrix3::identity()).amax() < 1e-9, "{t}: {t2}");
        assert!(vector(&c2[t]["offset"]).amax() < 1e-9);
    }
    // Applying the imucal export gives the same corrected data.
    let via_imucal = p(&dir, "via_imucal.csv");
    ok(&["apply", &p(&dir, "imucal.json"), &rec, "--out", &via_imucal]);
    let (x, y) = (
        std::fs::read_to_string(&corrected).unwrap(),
        std::fs::read_to_string(&via_imucal).unwrap(),
    );
    for (a, b) in x.lines().zip(y.lines()).skip(1).step_by(997) {
        let a: Vec<f64> = a.split(',').map(|v| v.parse().unwrap()).collect();
        let b: Vec<f64> = b.split(',').map(|v| v.parse().unwrap()).collect();
        assert!(
            a.iter().zip(&b).all(|(u, v)| (u - v).abs() < 1e-12),
            "{a:?} vs {b:?}"
        );
    }
}

fn fit_example(dir: &tempfile::TempDir, segments: &str, extra: &[&str]) -> serde_json::Value {
    let out = p(dir, "example.json");
    let session = format!("{DATA}/imucal/example_ferraris_session.csv");
    let mut args = vec![
        "fit",
        &session,
        "--format",
        "imucal",
        "--rate-hz",
        "102.4",
        "--segments",
        segments,
        "--gravity",
        "9.81",
        "--out",
        &out,
    ];
    args.extend_from_slice(extra);
    ok(&args);
    json(&out)
}

const NAMES: [[&str; 3]; 3] = [
    ["k_x", "m_xy", "m_xz"],
    ["m_yx", "k_y", "m_yz"],
    ["m_zx", "m_zy", "k_z"],
];

/// Our sensor form against imucal's `K R` and `b`, in units of our 1σ.
fn against_imucal(ours: &serde_json::Value, reference: &serde_json::Value, t: &str) -> (f64, f64) {
    let block = if t == "a" {
        &ours["accelerometer"]
    } else {
        &ours["gyroscope"]
    };
    let per = if t == "a" { 1.0 } else { 1f64.to_degrees() };
    let kr = matrix(&reference[format!("K_{t}")]) * matrix(&reference[format!("R_{t}")]);
    let m = matrix(&block["sensor_matrix"]);
    let sd = &block["std"];
    let mut worst_m: f64 = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            worst_m =
                worst_m.max((m[(i, j)] - kr[(i, j)]).abs() / sd[NAMES[i][j]].as_f64().unwrap());
        }
    }
    let b = vector(&block["bias"]) * per;
    let rb = vector(&reference[format!("b_{t}")]);
    let mut worst_b: f64 = 0.0;
    for (i, c) in ["c_x", "c_y", "c_z"].iter().enumerate() {
        worst_b = worst_b.max((b[i] - rb[i]).abs() / (sd[*c].as_f64().unwrap() * per));
    }
    (worst_m, worst_b)
}

#[test]
fn imucal_example_session_agrees_with_imucal_itself() {
    let Some(py) = crate::bin::python_with("imucal") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let reference = p(&dir, "imucal.json");
    let sections = format!("{DATA}/imucal/example_ferraris_session_list.json");
    let session = format!("{DATA}/imucal/example_ferraris_session.csv");
    python(
        &py,
        &[
            "tests/imucal/ferraris.py",
            &session,
            &sections,
            "102.4",
            "9.81",
            &reference,
        ],
    );
    let reference = json(&reference);
    let ours = fit_example(&dir, &sections, &[]);
    // Accelerometer: the same six means, two estimators. imucal solves the sensor form in closed
    // form and takes each bias from its own axis's ± pair only; LS uses all six poses for every
    // parameter. On this hand-held session the poses disagree by ~1e-2 m/s² (the fit's widened
    // 1σ says so), so the matrices agree to a fraction of 1σ and the biases to about 2σ.
    let (m, b) = against_imucal(&ours, &reference, "a");
    assert!(
        m < 0.5,
        "accelerometer matrix differs from imucal's by {m:.2}σ"
    );
    assert!(
        b < 3.0,
        "accelerometer bias differs from imucal's by {b:.2}σ"
    );
    // Gyroscope: exactly determined in both (the static mean, one turn per axis). The bias is
    // the same mean (to 1e-4σ); the matrices differ only by imucal's K_ga term, which it removes
    // from the turns (≈4e-4 °/s per m/s², some 5e-5 of the turn rate: under 1σ of the noise, now
    // that a turn's varying rate no longer counts as noise in the 1σ).
    let (m, b) = against_imucal(&ours, &reference, "g");
    assert!(
        m < 1.0 && b < 1e-3,
        "gyroscope differs from imucal's: {m:.2e}σ, {b:.2e}σ"
    );
    let kr = matrix(&reference["K_g"]) * matrix(&reference["R_g"]);
    let d = (matrix(&ours["gyroscope"]["sensor_matrix"]) - kr).amax();
    assert!(
        d < 1e-4,
        "gyroscope matrix differs from imucal's by {d:.2e}"
    );
    // Automatic segments on the same session (a plan of six poses; the turns are not steady).
    // Each pose the operator annotated is found, covering most of the annotated section …
    let saved = p(&dir, "auto-segments.json");
    let auto = fit_example(
        &dir,
        "auto",
        &["--plan", "poses", "--save-segments", &saved],
    );
    let found = json(&saved);
    let list = json(&sections);
    for (name, pose) in [
        ("x_p", "+x"),
        ("x_a", "-x"),
        ("y_p", "+y"),
        ("y_a", "-y"),
        ("z_p", "+z"),
        ("z_a", "-z"),
    ] {
        let (s, e) = (
            list[name]["start"].as_f64().unwrap(),
            list[name]["end"].as_f64().unwrap(),
        );
        let covered: f64 = found["segments"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|g| g["pose"] == pose)
            .map(|g| {
                let (a, b) = (g["start"].as_f64().unwrap(), g["end"].as_f64().unwrap());
                (b.min(e) - a.max(s)).max(0.0)
            })
            .sum();
        assert!(
            covered > 0.8 * (e - s),
            "{name}: auto segments cover {covered} of {} samples",
            e - s
        );
    }
    // … and, with the longer holds and the repeated poses it also finds, the accelerometer
    // stays within a few σ of imucal's.
    let (m, b) = against_imucal(&auto, &reference, "a");
    assert!(
        m < 2.0 && b < 4.0,
        "auto segments: {m:.2}σ, {b:.2}σ from imucal"
    );
}

#[test]
fn imucal_applies_our_export_and_we_apply_imucal_files_as_imucal_does() {
    let Some(py) = crate::bin::python_with("imucal") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let sections = format!("{DATA}/imucal/example_ferraris_session_list.json");
    let session = format!("{DATA}/imucal/example_ferraris_session.csv");
    fit_example(&dir, &sections, &[]);
    let exported = p(&dir, "ours.imucal.json");
    ok(&[
        "export",
        &p(&dir, "example.json"),
        "--format",
        "imucal",
        "--out",
        &exported,
    ]);
    let reference = p(&dir, "imucal.json");
    python(
        &py,
        &[
            "tests/imucal/ferraris.py",
            &session,
            &sections,
            "102.4",
            "9.81",
            &reference,
        ],
    );
    let legacy = format!("{DATA}/imucal/legacy_calibration_pre_2.0.json");
    // Our export, imucal's own 2.0.0 file (with a non-zero K_ga), and the form before 2.0.
    for cal in [&exported, &reference, &legacy] {
        let corrected = p(&dir, "corrected.csv");
        ok(&[
            "apply",
            cal,
            &session,
            "--format",
            "imucal",
            "--rate-hz",
            "102.4",
            "--out",
            &corrected,
        ]);
        let said = python(&py, &["tests/imucal/apply.py", cal, &session, &corrected]);
        assert!(said.contains("max |accel difference|"), "{said}");
    }
}

#[test]
fn imucal_precut_session_fits_from_its_parts() {
    let dir = tempfile::tempdir().unwrap();
    let out = p(&dir, "cal.json");
    let session = format!("{DATA}/imucal/annotated_session.csv");
    // Raw counts (±16 g at 2048 counts/g nominal, 16.4 counts per °/s); its turns were made
    // counter-clockwise.
    let said = ok(&[
        "fit",
        &session,
        "--format",
        "imucal",
        "--rate-hz",
        "204.8",
        "--segments",
        "parts",
        "--turn-deg",
        "360",
        "--accel-unit",
        "counts:2048",
        "--gyro-unit",
        "counts:16.4",
        "--gravity",
        "9.81",
        "--out",
        &out,
    ]);
    assert!(
        said.contains("pose -x") && said.contains("rate +z"),
        "{said}"
    );
    let c = json(&out);
    // Nominal factors are within a few percent of the truth: the fitted scales are near 1.
    for t in ["accelerometer", "gyroscope"] {
        let k = matrix(&c[t]["correction_matrix"]).diagonal();
        assert!(k.iter().all(|v| (v - 1.0).abs() < 0.05), "{t}: {k}");
    }
}

#[test]
fn imucal_section_list_errors_name_the_section() {
    let e = imucal::read_sections(r#"{"x_p": {"start": 10, "end": 5}}"#, 100, 100.0, -360.0)
        .unwrap_err();
    assert!(
        matches!(&e, imucal::ImucalError::SectionSpan { name, start: 10, end: 5, n_samples: 100 } if name == "x_p"),
        "{e}"
    );
    assert_eq!(
        e.to_string(),
        "imucal section list: 'x_p' spans samples 10..5, outside the recording's 100"
    );
    let e = imucal::read_sections(r#"{"w_p": {"start": 1, "end": 5}}"#, 100, 100.0, -360.0)
        .unwrap_err();
    assert!(
        matches!(&e, imucal::ImucalError::SectionName(s) if s.name == "w_p"),
        "{e}"
    );
}

#[test]
fn imu_tk_counts_read_with_a_fitted_accelerometer_scale() {
    let dir = tempfile::tempdir().unwrap();
    let (acc, gyr) = (
        format!("{DATA}/imu_tk/xsens_acc.mat"),
        format!("{DATA}/imu_tk/xsens_gyro.mat"),
    );
    let out = p(&dir, "cal.json");
    let o = memscal(&[
        "fit",
        "--format",
        "imu_tk",
        "--accel",
        &acc,
        "--gyro",
        &gyr,
        "--gyro-scale",
        "4778,4758,4766",
        "--gravity",
        "9.81744",
        "--plan",
        "poses",
        "--out",
        &out,
    ]);
    let said = text(&o);
    assert!(said.contains("51175 samples at 100.00 Hz"), "{said}");
    // The fitted counts per m/s² against the manufacturer's nominal 415, 413, 415 (within 1 %).
    let line = said
        .lines()
        .find(|l| l.contains("counts fitted"))
        .expect(&said);
    let per: Vec<f64> = line
        .split("zero ")
        .nth(1)
        .unwrap()
        .split_whitespace()
        .skip(3)
        .take(3)
        .map(|v| v.trim_end_matches(',').parse().unwrap())
        .collect();
    for (got, nominal) in per.iter().zip([415.0, 413.0, 415.0]) {
        assert!(
            (got / nominal - 1.0).abs() < 0.01,
            "{got} vs {nominal}: {line}"
        );
    }
    // Hand-held orientations never held +x or −z up within the detector's 10°: the six-pose
    // method is refused, naming what is missing.
    assert_eq!(o.status.code(), Some(2), "{said}");
    assert!(
        said.contains("pose +x missing") && said.contains("pose -z missing"),
        "{said}"
    );
    let o = memscal(&[
        "fit", "--format", "imu_tk", "--accel", &acc, "--gyro", &gyr, "--out", &out,
    ]);
    assert!(text(&o).contains("--gyro-scale"), "{}", text(&o));
}

#[test]
fn verify_passes_a_calibrated_unit_and_fails_a_perturbed_one_naming_the_check() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, cal, fresh) = (
        p(&dir, "rec.csv"),
        p(&dir, "cal.json"),
        p(&dir, "fresh.csv"),
    );
    ok(&[
        "simulate",
        "--plan",
        "quick",
        "--seed",
        "8",
        "--rate-hz",
        "100",
        "--out",
        &rec,
    ]);
    ok(&["fit", &rec, "--plan", "quick", "--out", &cal]);
    // A fresh capture of the same unit (same seed = same unit; a new noise draw by shuffling).
    ok(&[
        "simulate",
        "--plan",
        "quick",
        "--seed",
        "8",
        "--rate-hz",
        "100",
        "--shuffle",
        "--out",
        &fresh,
    ]);
    let said = ok(&["verify", &cal, &fresh, "--plan", "quick"]);
    assert!(said.contains("PASS"), "{said}");
    // k_x 0.5 % off: every pose with x vertical reads |g| 0.05 m/s² wrong.
    let mut v = json(&cal);
    let k = v["accelerometer"]["correction_matrix"][0][0]
        .as_f64()
        .unwrap();
    v["accelerometer"]["correction_matrix"][0][0] = (k * 1.005).into();
    let bad = p(&dir, "bad.json");
    std::fs::write(&bad, v.to_string()).unwrap();
    let o = memscal(&["verify", &bad, &fresh, "--plan", "quick"]);
    let said = text(&o);
    assert_eq!(o.status.code(), Some(5), "{said}");
    assert!(
        said.contains("FAIL  pose +x: gravity norm error")
            && said.contains("FAIL  pose -x: gravity norm error"),
        "{said}"
    );
    assert!(!said.contains("FAIL  pose +z"), "{said}");
    // A tolerance file loosens it.
    let tol = p(&dir, "tol.toml");
    std::fs::write(&tol, "gravity_norm_mps2 = 0.1\naccel_bias_mps2 = 0.1\n").unwrap();
    ok(&[
        "verify",
        &bad,
        &fresh,
        "--plan",
        "quick",
        "--tolerance",
        &tol,
    ]);
    std::fs::write(&tol, "gravity_norm = 0.1\n").unwrap();
    let o = memscal(&[
        "verify",
        &bad,
        &fresh,
        "--plan",
        "quick",
        "--tolerance",
        &tol,
    ]);
    assert!(text(&o).contains("gravity_norm"), "{}", text(&o));
}

#[test]
fn verify_reads_imucal_sessions_and_section_lists() {
    let dir = tempfile::tempdir().unwrap();
    let sections = format!("{DATA}/imucal/example_ferraris_session_list.json");
    let session = format!("{DATA}/imucal/example_ferraris_session.csv");
    fit_example(&dir, &sections, &[]);
    let cal = p(&dir, "example.json");
    let args = [
        "verify",
        &cal,
        &session,
        "--format",
        "imucal",
        "--rate-hz",
        "102.4",
        "--segments",
        &sections,
        "--plan",
        "poses",
        "--gravity",
        "9.81",
    ];
    let said = ok(&args);
    // The six poses and the three turns, each checked.
    assert!(
        said.contains("pose -z: gravity norm error") && said.contains("rate +x"),
        "{said}"
    );
    // Tightened below what the hand-held fit holds its poses to (~2e-5 m/s²; a fit that takes
    // the poses as exact leaves ~1e-2), the poses fail by name.
    let tol = p(&dir, "tol.toml");
    std::fs::write(&tol, "gravity_norm_mps2 = 0.000001\n").unwrap();
    let o = memscal(&[&args[..], &["--tolerance", &tol]].concat());
    assert_eq!(o.status.code(), Some(5), "{}", text(&o));
    assert!(
        text(&o).contains("FAIL  pose +x: gravity norm error"),
        "{}",
        text(&o)
    );
}

#[test]
fn bad_lines_of_foreign_recordings_are_named_and_the_rest_kept() {
    let dir = tempfile::tempdir().unwrap();
    let session = p(&dir, "session.csv");
    let mut csv = String::from("n_samples,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z\n");
    for k in 0..50 {
        csv += &format!("{k},0.1,0.2,0.3,0.0,0.0,9.8\n");
    }
    csv += "50,0.1,oops,0.3,0.0,0.0,9.8\n51,0.1,0.2\n";
    std::fs::write(&session, csv).unwrap();
    let (rec, _) = imucal::read_session(
        std::io::BufReader::new(std::fs::File::open(&session).unwrap()),
        100.0,
        imucal::SessionUnits::default(),
        -360.0,
    )
    .unwrap();
    assert_eq!(rec.samples.len(), 50);
    let summary = rec.skipped_summary().unwrap();
    assert!(
        summary.contains("line 52: gyr_y 'oops' is not a number")
            && summary.contains("line 53: 3 fields, header has 7"),
        "{summary}"
    );
    // deg/s in, rad/s inside; the index / rate is the time.
    assert!((rec.samples[10].gyro.x - 0.1f64.to_radians()).abs() < 1e-15);
    assert!((rec.samples[10].t_s - 0.1).abs() < 1e-12);
    // imu_tk files whose timestamps do not pair say where.
    let (a, g) = (p(&dir, "acc.txt"), p(&dir, "gyr.txt"));
    std::fs::write(&a, "0.01 1 2 3\n0.02 1 2 3\n").unwrap();
    std::fs::write(&g, "0.01 1 2 3\n0.03 1 2 3\n").unwrap();
    let o = memscal(&[
        "fit",
        "--format",
        "imu_tk",
        "--accel",
        &a,
        "--gyro",
        &g,
        "--accel-scale",
        "1,1,1",
        "--gyro-scale",
        "1,1,1",
        "--out",
        &p(&dir, "c.json"),
    ]);
    assert!(
        text(&o).contains("accelerometer line 2 says 0.02 s, gyroscope line 2 says 0.03 s"),
        "{}",
        text(&o)
    );
}
