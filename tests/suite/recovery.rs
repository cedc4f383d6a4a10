//! Parameter recovery against the simulator's known truth (the independent oracle).

use memscal::calib::core::model::Triad;
use memscal::calib::core::model::PARAM_NAMES;
use memscal::calib::estimate::fit::{fit, FitSettings};
use memscal::calib::estimate::ls::Observation;
use memscal::calib::estimate::rls::{self, RlsNoise};
use memscal::calib::plan::detect::detect;
use memscal::calib::plan::segments::SegmentStats;
use memscal::calib::plan::Plan;
use memscal::calib::sim::{simulate_plan, SimConfig, Truth};

#[test]
fn noise_free_recovery_is_exact_for_every_method() {
    let plan = Plan::quick();
    let truth = Truth::random(7);
    let samples = simulate_plan(&plan, &SimConfig::noise_free(200.0), truth, 1, None);
    let det = detect(&samples, 200.0, &plan);
    assert_eq!(det.segments.len(), 6 + 24, "{:#?}", det.rejected);
    let report = fit(
        &samples,
        200.0,
        &det.segments,
        &plan,
        &FitSettings::default(),
    )
    .unwrap();
    for (fitted, truth) in [(&report.accel, truth.accel), (&report.gyro, truth.gyro)] {
        let want = truth.params();
        for (name, est) in [
            ("ls", &fitted.ls),
            ("rls", &fitted.rls.estimate),
            ("ft", &fitted.ft.refined),
        ] {
            let got = est.cal.params();
            for k in 0..12 {
                assert!(
                    (got[k] - want[k]).abs() < 1e-9,
                    "{} {name} {}: {} vs truth {}",
                    fitted.triad.name(),
                    PARAM_NAMES[k],
                    got[k],
                    want[k]
                );
            }
        }
    }
    assert!(report.accepted(), "{:?}", report.rejections());
}

#[test]
fn noisy_quick_plan_recovers_within_4_sigma_and_tolerances() {
    let plan = Plan::quick();
    for seed in [1u64, 2, 3] {
        let truth = Truth::random(seed);
        let samples = simulate_plan(&plan, &SimConfig::default(), truth, seed, Some(seed));
        let det = detect(&samples, 200.0, &plan);
        assert_eq!(det.segments.len(), 30, "seed {seed}: {:#?}", det.rejected);
        let report = fit(
            &samples,
            200.0,
            &det.segments,
            &plan,
            &FitSettings::default(),
        )
        .unwrap();
        for (fitted, truth) in [(&report.accel, truth.accel), (&report.gyro, truth.gyro)] {
            let want = truth.params();
            let got = fitted.ls.cal.params();
            for k in 0..12 {
                let err = (got[k] - want[k]).abs();
                let sigma = fitted.ls.std[k];
                let what = format!(
                    "seed {seed} {} {}: err {err:.3e}, σ {sigma:.3e}",
                    fitted.triad.name(),
                    PARAM_NAMES[k]
                );
                assert!(err < 4.0 * sigma, "{what}");
                let tol = match (fitted.triad, k) {
                    (_, 0..=8) => 1e-4,
                    (Triad::Accelerometer, _) => 1e-3,
                    (Triad::Gyroscope, _) => 1e-4,
                };
                assert!(err < tol, "{what} over {tol}");
            }
        }
    }
}

#[test]
fn rls_equals_regularised_batch() {
    let plan = Plan::quick();
    let truth = Truth::random(11);
    let samples = simulate_plan(&plan, &SimConfig::default(), truth, 11, None);
    let det = detect(&samples, 200.0, &plan);
    for triad in [Triad::Accelerometer, Triad::Gyroscope] {
        let segs: Vec<_> = det.segments.iter().filter(|s| s.used_for(triad)).collect();
        let obs: Vec<Observation> = segs
            .iter()
            .map(|s| Observation {
                stats: SegmentStats::of(&samples[s.start..s.end], triad),
                reference: s.reference(triad, &plan),
            })
            .collect();
        let spans: Vec<rls::Span> = segs
            .iter()
            .map(|s| rls::Span {
                range: s.start..s.end,
                reference: s.reference(triad, &plan),
            })
            .collect();
        // A small p0 and a large σ² make the prior matter, so the test sees it.
        for (p0, var) in [(1e6, 1.0), (1e-4, 0.5), (1e6, rls::static_noise_var(&obs))] {
            let settings = rls::RlsSettings {
                p0,
                noise: RlsNoise::Fixed(var),
                ..Default::default()
            };
            let r = rls::run(
                &samples,
                triad,
                &spans,
                var,
                memscal::calib::estimate::ls::ModelScope::Full,
                &settings,
            );
            let batch = rls::regularised_batch(&obs, var, p0).unwrap().params();
            let got = r.estimate.cal.params();
            let rel = (got - batch).amax() / batch.amax();
            assert!(
                rel < 1e-9,
                "{triad:?} p0 {p0} σ² {var}: relative difference {rel:e}"
            );
        }
    }
}

#[test]
fn rls_stays_exact_over_millions_of_epochs() {
    // The seed plan's shape at 1 kHz with shorter holds: about 1.6 M epochs per triad.
    let mut plan = Plan::seed();
    plan.accelerometer.hold_s = 150.0;
    plan.gyroscope.as_mut().unwrap().hold_s = 30.0;
    let config = SimConfig {
        rate_hz: 1000.0,
        ..SimConfig::default()
    };
    let samples = simulate_plan(&plan, &config, Truth::random(21), 21, None);
    let det = detect(&samples, 1000.0, &plan);
    assert_eq!(det.segments.len(), 30);
    let triad = Triad::Gyroscope;
    let obs: Vec<Observation> = det
        .segments
        .iter()
        .map(|s| Observation {
            stats: SegmentStats::of(&samples[s.start..s.end], triad),
            reference: s.reference(triad, &plan),
        })
        .collect();
    let spans: Vec<rls::Span> = det
        .segments
        .iter()
        .map(|s| rls::Span {
            range: s.start..s.end,
            reference: s.reference(triad, &plan),
        })
        .collect();
    assert!(spans.iter().map(|s| s.range.len()).sum::<usize>() > 1_500_000);
    let var = rls::static_noise_var(&obs);
    let settings = rls::RlsSettings {
        noise: RlsNoise::Fixed(var),
        ..Default::default()
    };
    let r = rls::run(
        &samples,
        triad,
        &spans,
        var,
        memscal::calib::estimate::ls::ModelScope::Full,
        &settings,
    );
    let batch = rls::regularised_batch(&obs, var, settings.p0)
        .unwrap()
        .params();
    let rel = (r.estimate.cal.params() - batch).amax() / batch.amax();
    assert!(rel < 1e-9, "relative difference {rel:e}");
}
