//! The magnetometer fit against the simulator's truth.

use super::*;
use crate::calib::core::samples::Mag;
use crate::calib::core::samples::{Reading, Samples};
use crate::calib::free::sim::{simulate_free, FreeSim};
use crate::calib::free::still::still_windows;
use crate::calib::plan::Detection;
use crate::calib::sim::mag::{MagSim, Magnet};
use crate::calib::sim::Truth;
use nalgebra::UnitQuaternion;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

/// A mag-only point cloud: `n` random attitudes of `mag`, one reading each at 50 Hz.
pub(super) fn cloud(mag: &MagSim, n: usize, seed: u64) -> Samples {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    (0..n)
        .map(|k| {
            let q = nalgebra::Quaternion::new(
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
            );
            let att = UnitQuaternion::from_quaternion(q);
            let t_s = k as f64 / 50.0;
            Reading {
                t_s,
                accel: Vector3::zeros(),
                gyro: Vector3::zeros(),
                temp_c: f32::NAN,
                mag: Mag::new(mag.reading(&att, t_s, &mut rng)),
            }
        })
        .collect()
}

/// `W` scaled to determinant 1.
fn unit_det(w: &Matrix3<f64>) -> Matrix3<f64> {
    w / w.determinant().cbrt()
}

#[test]
fn a_mag_only_cloud_gives_the_symmetric_truth() {
    let mag = MagSim::random(3, 0.0);
    let fit = fit(&cloud(&mag, 3000, 3), &[], &MagSettings::default()).unwrap();
    let (w, b) = mag.correction();
    assert_eq!(fit.frame, MagFrame::Magnetometer);
    // W·D = R ⇒ the symmetric fit's WᵀW matches the truth's, scale-free.
    let (a, t) = (unit_det(&fit.soft_iron), unit_det(&w));
    let d = (a.transpose() * a - t.transpose() * t).amax();
    assert!(d < 3e-3, "WᵀW off by {d:.2e}");
    assert!((fit.hard_iron - b).amax() < 0.1, "{} vs {b}", fit.hard_iron);
    // The sensor's own scale: the field it reads is 48 µT over det(D)^(1/3).
    let want = 48.0 * mag.distortion.determinant().cbrt();
    assert!(
        (fit.field_ut - want).abs() < 0.05,
        "{} vs {want}",
        fit.field_ut
    );
    assert!(fit.outliers.is_empty(), "{:?}", fit.outliers);
}

#[test]
fn a_given_field_sets_the_corrected_norm() {
    let mag = MagSim::random(4, 0.0);
    let s = MagSettings {
        field_ut: Some(50.0),
    };
    let fit = fit(&cloud(&mag, 2000, 4), &[], &s).unwrap();
    assert_eq!(fit.field_ut, 50.0);
    let (w, _) = mag.correction();
    // W = (50/48)·R·W_true: its singular values are the truth's times 50/48.
    let got = fit.soft_iron.singular_values();
    let mut want = (w * 50.0 / 48.0).singular_values();
    want.as_mut_slice().sort_by(|a, b| b.total_cmp(a));
    let mut got_sorted = got;
    got_sorted.as_mut_slice().sort_by(|a, b| b.total_cmp(a));
    assert!((got_sorted - want).amax() < 3e-3, "{got_sorted} vs {want}");
}

#[test]
fn heavy_soft_iron_the_norm_fit_beats_the_algebraic_one() {
    // 30 % and 15 % of soft iron, 1 µT of noise: the algebraic residual weighs the points by
    // their place on the ellipsoid, the norm fit does not.
    let mut mag = MagSim::random(5, 0.0);
    mag.distortion = Matrix3::new(1.3, 0.15, 0.0, 0.15, 0.85, -0.1, 0.0, -0.1, 1.0);
    mag.noise_ut = 1.0;
    let fit = fit(&cloud(&mag, 3000, 5), &[], &MagSettings::default()).unwrap();
    println!(
        "heavy soft iron: norm rms {:.4} µT, Li & Griffiths {:.4} µT",
        fit.norm_rms_ut, fit.algebraic_norm_rms_ut
    );
    assert!(
        fit.norm_rms_ut < fit.algebraic_norm_rms_ut,
        "norm fit {} µT, algebraic {} µT",
        fit.norm_rms_ut,
        fit.algebraic_norm_rms_ut
    );
}

#[test]
fn a_passing_magnet_is_left_out_and_named_with_its_time() {
    let mut mag = MagSim::random(6, 0.0);
    mag.magnets.push(Magnet {
        start_s: 20.0,
        duration_s: 1.5,
        peak_ut: Vector3::new(25.0, -10.0, 15.0),
    });
    let samples = cloud(&mag, 3000, 6);
    let fit = fit(&samples, &[], &MagSettings::default()).unwrap();
    assert_eq!(fit.outliers.len(), 1, "{:?}", fit.outliers);
    let o = fit.outliers[0];
    assert!(o.start_s >= 19.9 && o.end_s <= 21.6, "{o:?}");
    assert!(o.end_s - o.start_s > 1.0, "{o:?}");
    assert!(
        fit.warnings.iter().any(|w| w.contains("bent")),
        "{:?}",
        fit.warnings
    );
    let (_, b) = mag.correction();
    assert!((fit.hard_iron - b).amax() < 0.1, "{} vs {b}", fit.hard_iron);
}

/// A 9-axis hand-held session of the judged kind and its fit: the free fit's accelerometer,
/// its still windows, the magnetometer aligned to them.
pub(super) fn session(seed: u64) -> (MagSim, Truth, crate::calib::free::FreeReport, MagFit) {
    let mut sim = FreeSim::default();
    let mag = MagSim::random(seed, 2.0);
    sim.config.mag = Some(mag.clone());
    let truth = Truth::random(seed);
    let s = simulate_free(&sim, truth, seed);
    let free = sim.plan();
    let w = still_windows(&s.samples, sim.config.rate_hz, &free, &Detection::default());
    let limits = crate::calib::estimate::quality::Limits::default();
    let report =
        crate::calib::free::fit(&s.samples, sim.config.rate_hz, &w, &free, 9.80665, &limits)
            .unwrap();
    let mw = windows::from_still(&report.windows, &report.accel.cal);
    let fit = fit(&s.samples, &mw, &MagSettings::default()).unwrap();
    (mag, truth, report, fit)
}

#[test]
fn a_hand_session_aligns_the_magnetometer_to_the_accelerometer() {
    let (mag, truth, report, fit) = session(11);
    assert_eq!(fit.frame, MagFrame::Accelerometer);
    let (w, b) = mag.correction();
    // Raw magnetometer to raw accelerometer: frame-free, scale-free.
    let ta = report.accel.cal.corrected_from_raw;
    let got = unit_det(&(ta.try_inverse().unwrap() * fit.soft_iron));
    let want = unit_det(&(truth.accel.corrected_from_raw.try_inverse().unwrap() * w));
    let d = (got - want).amax();
    assert!(d < 3e-3, "T_a⁻¹ W off by {d:.2e}");
    assert!((fit.hard_iron - b).amax() < 0.3, "{} vs {b}", fit.hard_iron);
    let incl = fit.inclination_deg.unwrap();
    assert!((incl - 62.0).abs() < 0.2, "inclination {incl}");
    let worst = fit
        .window_dips_deg
        .iter()
        .map(|d| (d - 62.0).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.15, "worst window dip off by {worst}°");
    // The noise floor: 0.15 µT per axis through the fitted W.
    let k = fit.field_ut / 48.0;
    let floor = 0.15 * k * (w.norm_squared() / 3.0).sqrt();
    assert!(
        fit.norm_rms_ut < 1.15 * floor,
        "{} vs floor {floor}",
        fit.norm_rms_ut
    );
    assert!((fit.rotation_deg - 2.0).abs() < 1.5, "{}", fit.rotation_deg);
}

#[test]
fn an_ellipsoid_fit_alone_leaves_the_dip_scattered_by_the_chips_turn() {
    // The same session's magnetometer without its windows: the symmetric soft iron of the norm
    // fit, taken as if it were in the accelerometer's frame.
    let (mag, truth, report, aligned) = session(12);
    let mut sim = FreeSim::default();
    sim.config.mag = Some(mag.clone());
    let s = simulate_free(&sim, truth, 12);
    let alone = fit(&s.samples, &[], &MagSettings::default()).unwrap();
    let windows = windows::from_still(&report.windows, &report.accel.cal);
    let dips: Vec<f64> = windows
        .iter()
        .map(|w| {
            let n = (w.end - w.start) as f64;
            let m: Vector3<f64> = s
                .samples
                .mags(w.start..w.end)
                .filter_map(|x| x.get())
                .sum::<Vector3<f64>>()
                / n;
            (-w.up.dot(&alone.apply(&m).normalize()))
                .asin()
                .to_degrees()
        })
        .collect();
    let worst = dips.iter().map(|d| (d - 62.0).abs()).fold(0.0, f64::max);
    let aligned_worst = aligned
        .window_dips_deg
        .iter()
        .map(|d| (d - 62.0).abs())
        .fold(0.0, f64::max);
    println!("worst window dip error: ellipsoid alone {worst:.2}°, aligned {aligned_worst:.3}°");
    assert!(
        worst > 0.5 && aligned_worst < 0.15,
        "{worst} {aligned_worst}"
    );
}
