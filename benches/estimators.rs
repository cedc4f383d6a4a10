//! The estimators on the `seed` plan at 1 kHz (about 5 M samples): `cargo bench --bench estimators`.

use criterion::{criterion_group, criterion_main, Criterion};
use memscal::calib::core::model::Triad;
use memscal::calib::core::samples::Sample;
use memscal::calib::estimate::fit::{fit, FitSettings};
use memscal::calib::estimate::ft::{self, FtSettings};
use memscal::calib::estimate::ls::{self, LsSettings, ModelScope, Observation};
use memscal::calib::estimate::rls::{self, RlsSettings, Span};
use memscal::calib::plan::detect::detect;
use memscal::calib::plan::segments::{Segment, SegmentStats};
use memscal::calib::plan::Plan;
use memscal::calib::sim::{simulate_plan, SimConfig, Truth};
use std::hint::black_box;

const RATE: f64 = 1000.0;

fn setup() -> (Plan, Vec<Sample>, Vec<Segment>) {
    let plan = Plan::seed();
    let config = SimConfig {
        rate_hz: RATE,
        ..SimConfig::default()
    };
    let samples = simulate_plan(&plan, &config, Truth::random(1), 1, None);
    let segments = detect(&samples, RATE, &plan).segments;
    assert_eq!(segments.len(), 30);
    (plan, samples.rows, segments)
}

/// Both triads' observations: the one pass over the samples that LS needs.
fn observations(
    plan: &Plan,
    samples: &[Sample],
    segments: &[Segment],
    triad: Triad,
) -> Vec<Observation> {
    segments
        .iter()
        .filter(|s| s.used_for(triad))
        .map(|s| Observation {
            stats: SegmentStats::of(&samples[s.start..s.end], triad),
            reference: s.reference(triad, plan),
        })
        .collect()
}

fn spans(plan: &Plan, segments: &[Segment], triad: Triad) -> Vec<Span> {
    segments
        .iter()
        .filter(|s| s.used_for(triad))
        .map(|s| Span {
            range: s.start..s.end,
            reference: s.reference(triad, plan),
        })
        .collect()
}

fn benches(c: &mut Criterion) {
    let (plan, samples, segments) = setup();
    let used: usize = segments.iter().map(|s| s.len()).sum();
    eprintln!(
        "seed plan at 1 kHz: {} samples recorded, {used} in segments",
        samples.len()
    );
    let mut g = c.benchmark_group("seed_1khz");
    g.sample_size(10);
    g.bench_function("ls_both_triads", |b| {
        b.iter(|| {
            for triad in [Triad::Accelerometer, Triad::Gyroscope] {
                let obs = observations(&plan, &samples, &segments, triad);
                black_box(ls::fit(&obs, ModelScope::Full, LsSettings::default()).unwrap());
            }
        })
    });
    // Both triads in one pass, as `fit` runs them (the two filters overlap on the poses).
    g.bench_function("rls_both_triads", |b| {
        b.iter(|| {
            let jobs = [Triad::Accelerometer, Triad::Gyroscope].map(|triad| rls::Job {
                triad,
                spans: spans(&plan, &segments, triad),
                noise_var: 1e-3,
                scope: ModelScope::Full,
            });
            black_box(rls::run_many(&samples, &jobs, &RlsSettings::default()))
        })
    });
    g.bench_function("rls_gyroscope_alone", |b| {
        b.iter(|| {
            let sp = spans(&plan, &segments, Triad::Gyroscope);
            black_box(rls::run(
                &samples,
                Triad::Gyroscope,
                &sp,
                1e-3,
                ModelScope::Full,
                &RlsSettings::default(),
            ))
        })
    });
    g.bench_function("ft_both_triads", |b| {
        b.iter(|| {
            for triad in [Triad::Accelerometer, Triad::Gyroscope] {
                let sp = spans(&plan, &segments, triad);
                black_box(
                    ft::fit(
                        &samples,
                        triad,
                        &sp,
                        ModelScope::Full,
                        RATE,
                        &FtSettings::default(),
                    )
                    .unwrap(),
                );
            }
        })
    });
    g.bench_function("detect_segments", |b| {
        b.iter(|| black_box(detect(&samples, RATE, &plan)))
    });
    g.bench_function("fit_all_methods_and_quality", |b| {
        b.iter(|| {
            black_box(fit(&samples, RATE, &segments, &plan, &FitSettings::default()).unwrap())
        })
    });
    g.finish();
}

criterion_group!(estimators, benches);
criterion_main!(estimators);
