//! Tests of `calib::uncertainty` (apart, to keep the module under 1,000 lines).

use super::*;
use crate::calib::core::axis::SignedAxis;
use nalgebra::{DMatrix, Matrix3};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

#[test]
fn quantised_readings_are_told_from_float_ones() {
    let q = 0.01;
    let grid = (0..500).map(|k| 9.81 + ((k * 7919) % 13) as f64 * q - 6.0 * q);
    let found = quantisation_step(grid).unwrap();
    assert!((found - q).abs() < 1e-9, "{found}");
    let float = (0..500).map(|k| 9.81 + (k as f64 * 0.7).sin() * 0.013);
    assert_eq!(quantisation_step(float), None);
}

#[test]
fn quantisation_floor_is_q2_over_12_without_noise_and_vanishes_with_it() {
    let q = 0.02;
    assert!((quantisation_floor(q, 0.0) / (q * q / 12.0) - 1.0).abs() < 1e-3);
    assert!(quantisation_floor(q, q) < 1e-12 * q * q);
}

#[test]
fn quantisation_floor_matches_a_monte_carlo_of_rounded_means() {
    // True values uniform within a step, 4000 noisy readings each, rounded: the mean square
    // error of their means against the formula, at noise a fifth of the step.
    let (q, sigma) = (1.0, 0.2);
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
    let trials = 400;
    let mut ms = 0.0;
    for _ in 0..trials {
        let x: f64 = rng.random_range(0.0..q);
        let n = 4000;
        let mean: f64 = (0..n)
            .map(|_| {
                let v = x + sigma * rng.sample::<f64, _>(StandardNormal);
                (v / q).round() * q
            })
            .sum::<f64>()
            / n as f64;
        // Less the white part that does average away (σ² + q²/12)/n.
        ms += (mean - x).powi(2) - (sigma * sigma + q * q / 12.0) / n as f64;
    }
    let got = ms / trials as f64;
    let want = quantisation_floor(q, sigma);
    assert!((got / want - 1.0).abs() < 0.25, "{got:e} vs {want:e}");
}

fn white_plus_markov(white: f64, s2: f64, tc: f64) -> AllanCurve {
    let tau_s: Vec<f64> = (0..40)
        .map(|k| 0.05 * 10f64.powf(k as f64 / 10.0))
        .collect();
    let adev = |_| {
        tau_s
            .iter()
            .map(|t| (white / t + s2 * gm_allan(*t, tc)).sqrt())
            .collect()
    };
    AllanCurve {
        adev: [adev(0), adev(1), adev(2)],
        tau_s,
    }
}

#[test]
fn the_drift_model_reproduces_its_curve_and_adjacent_means_differ_by_twice_allan() {
    let (white, s2, tc) = (1e-4, 1e-6, 10.0);
    let curve = white_plus_markov(white, s2, tc);
    let model = DriftModel::from_curve(&curve).unwrap();
    for (t, a) in curve.tau_s.iter().zip(&curve.adev[0]) {
        let rel = model.allan(0, *t) / (a * a) - 1.0;
        assert!(rel.abs() < 0.05, "τ {t}: {rel}");
    }
    // Two adjacent means of length T differ by 2σ²_A(T) (the Allan variance's definition):
    // the structure-function arithmetic against the closed form, one Gauss–Markov term.
    let one = DriftModel {
        white: [0.0; 3],
        markov: [vec![(tc, s2)], vec![], vec![]],
    };
    for t in [0.3, 4.0, 50.0] {
        let d = one.between(0, (0.0, t), (t, 2.0 * t));
        let want = 2.0 * s2 * gm_allan(t, tc);
        assert!((d / want - 1.0).abs() < 1e-6, "T {t}: {d:e} vs {want:e}");
    }
}

fn six_poses(g: f64) -> Vec<Observation> {
    SignedAxis::ALL
        .iter()
        .map(|a| Observation {
            stats: SegmentStats {
                n: 100,
                mean: a.unit() * g,
                scatter: Matrix3::zeros(),
            },
            reference: a.unit() * g,
        })
        .collect()
}

#[test]
fn sigma_of_six_poses_is_hand_derived() {
    // k_x = (ū₊ − ū₋)/2g and c_x the mean of the six: var v/(2g²) and v/6.
    let (g, v) = (9.8, 4e-6);
    let obs = six_poses(g);
    let errors = vec![
        MeanError {
            reading_var: Vector3::repeat(v),
            reference_var: Vector3::zeros(),
        };
        6
    ];
    let est = ls::fit_with_errors(&obs, &errors, ModelScope::Full, Weighting::Counts).unwrap();
    assert!((est.std[0] - (v / (2.0 * g * g)).sqrt()).abs() < 1e-15);
    assert!((est.std[9] - (v / 6.0).sqrt()).abs() < 1e-15);
    // A drift alone, D between the ±x poses: k_x has var D/(4g²); the offset, against the
    // bias averaged over the same samples, none.
    let d = 9e-6;
    let mut dm = DMatrix::zeros(6, 6);
    dm[(0, 1)] = d;
    dm[(1, 0)] = d;
    let none = vec![MeanError::default(); 6];
    let drift: ls::Variogram = [dm, DMatrix::zeros(6, 6), DMatrix::zeros(6, 6)];
    let est = ls::fit_with_drift(
        &obs,
        &none,
        Some(&drift),
        ModelScope::Full,
        Weighting::Counts,
    )
    .unwrap();
    assert!((est.std[0] - (d / (4.0 * g * g)).sqrt()).abs() < 1e-15);
    assert!(est.std[9] < 1e-15);
}
