//! The errors-in-variables bias of a per-sample LS fit, measured on a simulated seed session at
//! 1 kHz: each scale factor's error in its own 1σ, for the per-sample regressor (the method as
//! written) and the segment means (memscal's default). docs/estimators.md quotes its output:
//! `cargo run --release --example per_sample_bias`.

use memscal::calib::core::model::Triad;
use memscal::calib::estimate::ls::Observation;
use memscal::calib::plan::detect::detect;
use memscal::calib::plan::segments::SegmentStats;
use memscal::calib::plan::Plan;
use memscal::calib::sim::{simulate_plan, SimConfig, Truth};

fn main() {
    use memscal::calib::estimate::ls::{fit as ls_fit, LsSettings, ModelScope, Regressor};
    let plan = Plan::seed();
    let config = SimConfig {
        rate_hz: 1000.0,
        ..SimConfig::default()
    };
    let truth = Truth::random(1);
    let samples = simulate_plan(&plan, &config, truth, 1, None);
    let det = detect(&samples, 1000.0, &plan);
    for (triad, t) in [
        (Triad::Accelerometer, truth.accel),
        (Triad::Gyroscope, truth.gyro),
    ] {
        let obs: Vec<Observation> = det
            .segments
            .iter()
            .filter(|s| s.used_for(triad))
            .map(|s| Observation {
                stats: SegmentStats::of(&samples[s.start..s.end], triad),
                reference: s.reference(triad, &plan),
            })
            .collect();
        for regressor in [Regressor::Samples, Regressor::SegmentMeans] {
            let est = ls_fit(
                &obs,
                ModelScope::Full,
                LsSettings {
                    regressor,
                    ..Default::default()
                },
            )
            .unwrap();
            let z: Vec<String> = (0..3)
                .map(|k| format!("{:+.1}", (est.cal.params()[k] - t.params()[k]) / est.std[k]))
                .collect();
            println!(
                "{triad:?} {regressor:?}: scale errors in σ: {}",
                z.join(" ")
            );
        }
    }
}
