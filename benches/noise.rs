//! The overlapping Allan deviation and the noise fits on one channel of three hours at 200 Hz
//! (2.16 M samples, about 50 cluster times): `cargo bench --bench noise`.
//! The whole command against allantools is `bash benches/noise_vs_allantools.sh`.

use criterion::{criterion_group, criterion_main, Criterion};
use memscal::calib::noise::allan::allan_deviation;
use memscal::calib::noise::characterise;
use memscal::calib::sim::{GaussMarkov, SimConfig, SimImu, Truth};
use std::hint::black_box;

const RATE: f64 = 200.0;

fn channel() -> Vec<f64> {
    let mut c = SimConfig {
        rate_hz: RATE,
        ..SimConfig::default()
    };
    c.accel.bias_walk = 1e-4;
    c.accel.gauss_markov = Some(GaussMarkov {
        sigma: 1e-4,
        correlation_s: 30.0,
    });
    let mut imu = SimImu::new(c, Truth::random(1), 1);
    imu.still(3.0 * 3600.0).iter().map(|s| s.accel[2]).collect()
}

fn bench(c: &mut Criterion) {
    let y = channel();
    let mut g = c.benchmark_group("noise");
    g.sample_size(10);
    g.bench_function("allan_deviation 2.16 M samples", |b| {
        b.iter(|| allan_deviation(black_box(&y), RATE))
    });
    let curve = allan_deviation(&y, RATE).expect("a long record");
    g.bench_function("characterise", |b| {
        b.iter(|| characterise(black_box(&curve)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
