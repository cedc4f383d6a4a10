//! The free fit (plan kind `free`) on a 40-orientation, ~500 s, 100 Hz session: still-window
//! detection, the accelerometer's 9 and the gyroscope's 12 parameters, the figures.
//! `cargo bench --bench free`.

use criterion::{criterion_group, criterion_main, Criterion};
use memscal::calib::estimate::quality::Limits;
use memscal::calib::free::sim::{simulate_free, FreeSim};
use memscal::calib::free::still::still_windows;
use memscal::calib::free::{self};
use memscal::calib::plan::Detection;
use memscal::calib::sim::Truth;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let sim = FreeSim {
        poses: 40,
        init_s: 30.0,
        hold_s: 4.0,
        move_s: 5.0,
        ..FreeSim::default()
    };
    let session = simulate_free(&sim, Truth::random(1), 1);
    let rate = sim.config.rate_hz;
    let seconds = session.samples.len() as f64 / rate;
    assert!((450.0..=550.0).contains(&seconds), "{seconds} s");
    let plan = sim.plan();
    let g = sim.config.gravity;
    let run = || {
        let w = still_windows(&session.samples, rate, &plan, &Detection::default());
        free::fit(&session.samples, rate, &w, &plan, g, &Limits::default())
    };
    let report = run().unwrap();
    assert_eq!(report.windows.len(), 41);
    let mut group = c.benchmark_group("free");
    group.sample_size(10);
    group.bench_function(format!("fit_40_orientations_{seconds:.0}s_100Hz"), |b| {
        b.iter(|| black_box(run()))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
