//! Six poses held by hand: the reference error model (item 5). Judged by imucal
//! itself applying our export to imucal's own hand-held session, and by simulated units whose
//! poses are tilted (and, on an exact fixture, by the plain LS result being kept).

use crate::bin::{json, memscal, p, text};
use memscal::calib::core::model::{Triad, PARAM_NAMES};
use memscal::calib::estimate::fit::{fit, FitSettings};
use memscal::calib::estimate::ls::{self, LsSettings, ModelScope, Observation};
use memscal::calib::plan::detect::detect;
use memscal::calib::plan::Plan;
use memscal::calib::sim::{simulate_plan, SimConfig, Truth};
use nalgebra::Matrix3;
use std::process::Command;

const DATA: &str = "../shared/data";

fn ok(args: &[&str]) -> String {
    let o = memscal(args);
    assert!(o.status.success(), "memscal {args:?} failed:\n{}", text(&o));
    text(&o)
}

fn python(py: &std::path::Path, args: &[&str]) -> String {
    let o = Command::new(py)
        .arg("-W")
        .arg("ignore")
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "python {args:?}:\n{}", text(&o));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// `NAME NORM_ERROR` lines of `tests/imucal/pose_norms.py`.
fn norms(said: &str) -> Vec<(String, f64)> {
    said.lines()
        .filter_map(|l| {
            let (name, v) = l.split_once(' ')?;
            Some((name.to_string(), v.trim().parse().ok()?))
        })
        .collect()
}

fn matrix(v: &serde_json::Value) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| v[i][j].as_f64().unwrap())
}

#[test]
fn imucal_applying_our_export_holds_every_handheld_pose_to_g() {
    let Some(py) = crate::bin::python_with("imucal") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let sections = format!("{DATA}/imucal/example_ferraris_session_list.json");
    let session = format!("{DATA}/imucal/example_ferraris_session.csv");
    let ours = p(&dir, "ours.json");
    let said = ok(&[
        "fit",
        &session,
        "--format",
        "imucal",
        "--rate-hz",
        "102.4",
        "--segments",
        &sections,
        "--gravity",
        "9.81",
        "--out",
        &ours,
    ]);
    assert!(said.contains("fitted as hand-held"), "{said}");
    let exported = p(&dir, "ours.imucal.json");
    ok(&["export", &ours, "--format", "imucal", "--out", &exported]);
    let theirs = p(&dir, "imucal.json");
    python(
        &py,
        &[
            "tests/imucal/ferraris.py",
            &session,
            &sections,
            "102.4",
            "9.81",
            &theirs,
        ],
    );
    let pose_norms = |cal: &str| {
        norms(&python(
            &py,
            &[
                "tests/imucal/pose_norms.py",
                cal,
                &session,
                &sections,
                "9.81",
            ],
        ))
    };
    let (with_ours, with_theirs) = (pose_norms(&exported), pose_norms(&theirs));
    assert_eq!(with_ours.len(), 6, "{with_ours:?}");
    for ((name, e), (_, e_imucal)) in with_ours.iter().zip(&with_theirs) {
        println!("{name}: |a| − g = {e:+.6} m/s² with ours, {e_imucal:+.6} with imucal's");
        assert!(e.abs() < 5e-4, "{name}: {e:+.6} m/s² off g");
    }
    // The matrix stays imucal's: T = (K_a R_a)⁻¹ against our correction matrix.
    let reference = json(&theirs);
    let kr = matrix(&reference["K_a"]) * matrix(&reference["R_a"]);
    let t = matrix(&json(&ours)["accelerometer"]["correction_matrix"]);
    let d = (t - kr.try_inverse().unwrap()).amax();
    assert!(d < 1e-3, "T differs from imucal's by {d:.2e}");
}

/// Simulated units on a fixture that is exact: the scatter test passes, and the result is the
/// plain count-weighted LS, to rounding.
#[test]
fn an_exact_fixture_keeps_the_plain_ls_result() {
    let plan = Plan::quick();
    for seed in [21u64, 22, 23] {
        let truth = Truth::random(seed);
        let samples = simulate_plan(&plan, &SimConfig::default(), truth, seed, Some(seed));
        let det = detect(&samples, 200.0, &plan);
        let report = fit(
            &samples,
            200.0,
            &det.segments,
            &plan,
            &FitSettings::default(),
        )
        .unwrap();
        assert!(
            !report
                .accel
                .warnings
                .iter()
                .any(|w| w.contains("hand-held")),
            "{:?}",
            report.accel.warnings
        );
        let obs: Vec<Observation> = report
            .accel
            .items
            .iter()
            .map(|(_, s, st)| Observation {
                stats: *st,
                reference: s.reference(Triad::Accelerometer, &plan),
            })
            .collect();
        let plain = ls::fit(&obs, ModelScope::Full, LsSettings::default()).unwrap();
        let (a, b) = (report.accel.ls.cal.params(), plain.cal.params());
        for k in 0..12 {
            let rel = (a[k] - b[k]).abs() / b[k].abs().max(1e-3);
            assert!(
                rel < 1e-12,
                "seed {seed} {}: {} vs {}",
                PARAM_NAMES[k],
                a[k],
                b[k]
            );
        }
    }
}

/// Tilted placements (1° 1σ, as by hand) with noise, quantisation, a drifting bias, saturation:
/// every pose's corrected norm is g to a fraction of what the tilt costs a fit that takes the
/// poses as exact, and the scales and offsets stay within 3σ of the truth.
#[test]
fn tilted_poses_keep_scales_offsets_and_norms() {
    let mut plan = Plan::poses();
    plan.accelerometer.hold_s = 10.0;
    let g = plan.gravity();
    for seed in [31u64, 32, 33, 34] {
        let truth = Truth::random(seed);
        let mut cfg = SimConfig {
            tilt_deg: 1.0,
            ..SimConfig::default()
        };
        cfg.accel.bias_walk = 1e-4;
        cfg.accel.bias_per_deg_c = 1e-4;
        let samples = simulate_plan(&plan, &cfg, truth, seed, Some(seed));
        let det = detect(&samples, 200.0, &plan);
        let report = fit(
            &samples,
            200.0,
            &det.segments,
            &plan,
            &FitSettings::default(),
        )
        .unwrap();
        let a = &report.accel;
        assert!(
            a.warnings.iter().any(|w| w.contains("hand-held")),
            "seed {seed}: {:?}",
            a.warnings
        );
        let obs: Vec<Observation> = a
            .items
            .iter()
            .map(|(_, s, st)| Observation {
                stats: *st,
                reference: s.reference(Triad::Accelerometer, &plan),
            })
            .collect();
        let plain = ls::fit(&obs, ModelScope::Full, LsSettings::default()).unwrap();
        let worst = |cal: &memscal::calib::core::model::TriadCalibration| {
            obs.iter()
                .map(|o| (cal.apply(&o.stats.mean).norm() - g).abs())
                .fold(0.0, f64::max)
        };
        let (ours, exact) = (worst(&a.ls.cal), worst(&plain.cal));
        assert!(
            ours < 0.1 * exact,
            "seed {seed}: poses off g by {ours:.2e} (plain LS {exact:.2e})"
        );
        let (got, want) = (a.ls.cal.params(), truth.accel.params());
        for k in [0, 1, 2, 9, 10, 11] {
            let z = (got[k] - want[k]).abs() / a.ls.std[k];
            assert!(z < 3.0, "seed {seed} {}: {z:.2}σ", PARAM_NAMES[k]);
        }
    }
}
