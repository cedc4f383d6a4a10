//! One frame of the capture step with 10 minutes of 1 kHz history and the spectrum shown,
//! headless (egui_kittest): `cargo bench --bench frame`. Prints the p50 and p95 of the frame's
//! CPU time, and runs criterion on the same frame.

use criterion::{criterion_group, criterion_main, Criterion};
use egui_kittest::Harness;
use memscal::calib::plan::Plan;
use memscal::calib::sim::{simulate_plan, SimConfig, Truth};
use memscal::gui::app::App;
use memscal::gui::state::settings::Settings;
use memscal::gui::state::wizard::Step;
use std::time::Instant;

fn app_with_history() -> App {
    let mut plan = Plan::quick();
    plan.accelerometer.hold_s = 90.0;
    let config = SimConfig {
        rate_hz: 1000.0,
        ..SimConfig::default()
    };
    let mut samples = simulate_plan(&plan, &config, Truth::random(2), 2, None);
    samples.truncate(600_000);
    let mut app = App::new(Settings::default(), 1.0);
    app.session.restart_capture(plan);
    app.session.push_samples(&samples);
    app.show_page(Step::Poses);
    app
}

fn frame(c: &mut Criterion) {
    let mut h = Harness::builder()
        .with_size([1280.0, 900.0])
        .build_ui_state(
            |ui, app: &mut App| {
                app.background(ui.ctx());
                app.show(ui)
            },
            app_with_history(),
        );
    h.step();
    let mut times: Vec<f64> = (0..200)
        .map(|_| {
            let t = Instant::now();
            h.step();
            // Frames come at 20 Hz; the tracker's thread runs its 4 Hz detection meanwhile, on
            // the other core.
            std::thread::sleep(std::time::Duration::from_millis(50));
            t.elapsed().as_secs_f64() * 1e3 - 50.0
        })
        .collect();
    times.sort_by(f64::total_cmp);
    println!(
        "capture-step frame, 600 000 samples of history: p50 {:.2} ms, p95 {:.2} ms, max {:.2} ms",
        times[100], times[190], times[199]
    );
    c.bench_function("capture_step_frame_600k_history", |b| b.iter(|| h.step()));
}

criterion_group!(benches, frame);
criterion_main!(benches);
