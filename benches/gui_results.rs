//! What the wizard does between the last capture of a ten-minute 1 kHz fixture plan and its
//! Results page: the whole capture read back from its recording (the wizard's spill, a memscal
//! CSV) or copied from memory, then the fit it runs on its own thread (`fit::fit` on the
//! captured segments, as `gui::state::session::fits` does). Five rounds of each, wall time and
//! the machine's load beside each; the aim is under 1 s. The segments are the detected ones
//! (the tracker captures the same holds live; detecting them is not timed).
//! `cargo bench --bench gui_results`.

use memscal::calib::core::samples::{rate_from_time, Sample};
use memscal::calib::estimate::fit::{fit, FitSettings};
use memscal::calib::plan::detect::detect;
use memscal::calib::plan::Plan;
use memscal::calib::sim::{simulate_plan, SimConfig, Truth};
use memscal::io::recording::{read_csv_file, CsvWriter};
use std::time::Instant;

/// Six poses of 30 s and 24 rate steps of 15 s: about ten minutes (`benches/free_wall.sh`'s).
const PLAN: &str = r#"
name = "ten minutes"
gravity_mps2 = 9.80665
[accelerometer]
poses = ["+x", "-x", "+y", "-y", "+z", "-z"]
hold_s = 30.0
[gyroscope]
mountings = ["+x", "+y", "+z"]
rates_dps = [-300.0, -200.0, -100.0, -50.0, 50.0, 100.0, 200.0, 300.0]
hold_s = 15.0
"#;

fn load() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|l| l.split_whitespace().next().map(str::to_string))
        .unwrap_or_else(|| "?".into())
}

fn main() {
    let plan = Plan::from_toml(PLAN).expect("the bench's plan");
    let config = SimConfig {
        rate_hz: 1000.0,
        ..SimConfig::default()
    };
    let samples = simulate_plan(&plan, &config, Truth::random(1), 1, None);
    let dir = tempfile::tempdir().expect("a temporary folder");
    let path = dir.path().join("capture.csv");
    memscal::io::files::write_with(&path, |w| {
        let mut csv = CsvWriter::new(w, true)?;
        samples.readings().try_for_each(|s| csv.write(&s))?;
        csv.flush()
    })
    .expect("the capture written");
    let bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
    let segments = detect(&samples, 1000.0, &plan).segments;
    println!(
        "ten-minute plan at 1 kHz: {} samples ({:.1} s, {} MB), {} segments, {} cores",
        samples.len(),
        samples.len() as f64 / 1000.0,
        bytes / 1_000_000,
        segments.len(),
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    let settings = FitSettings::default();
    let fitted = |s: &[Sample]| {
        let rate = rate_from_time(s).unwrap_or(200.0);
        let report = fit(s, rate, &segments, &plan, &settings).expect("the plan fits");
        std::hint::black_box(report);
    };
    let mut best = [f64::INFINITY; 2];
    for round in 1..=5 {
        let t = Instant::now();
        let read = read_csv_file(&path, None).expect("the capture reads back");
        let read_s = t.elapsed().as_secs_f64();
        fitted(&read.samples);
        let from_file = t.elapsed().as_secs_f64();
        drop(read);
        let t = Instant::now();
        let copy = samples.clone();
        fitted(&copy);
        let from_memory = t.elapsed().as_secs_f64();
        println!(
            "round {round}: read back {read_s:.3} s + fit = {from_file:.3} s; from memory {from_memory:.3} s (load {})",
            load()
        );
        best = [best[0].min(from_file), best[1].min(from_memory)];
    }
    println!(
        "best of 5: read back and fit {:.3} s, copied from memory and fit {:.3} s (the aim: under 1 s)",
        best[0], best[1]
    );
}
