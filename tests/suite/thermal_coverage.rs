//! A thermal coefficient's 1σ is a promise: over 200 simulated chamber units with
//! white noise, quantisation, bias random walk, tilt of every placement and mounting, and
//! saturation in the moves, `|error| / 1σ` of each coefficient class must be ≤ 1 for 60–76 %
//! and ≤ 2 for 93–97 % (the bands of `coverage.rs`).
//!
//! The truth of a scale, misalignment or slope is the simulator's. A random-walking bias has no
//! single true value: the truth of an offset's constant term is the unit's with the walk
//! averaged over the samples that row of the fit used (as in `coverage.rs`); its higher terms
//! are the simulator's (a walk that bends them is an error the 1σ must include).
//!
//! Each unit's noise record is a 40-minute still record of its own at room temperature
//! (`memscal noise`'s job); the chamber session is 20 Hz with short holds, to stay cheap.

use memscal::calib::core::model::{Triad, MISALIGNMENT_CELLS};
use memscal::calib::core::samples::Samples;
use memscal::calib::estimate::fit::FitSettings;
use memscal::calib::estimate::uncertainty::{AllanCurve, NoiseRecord};
use memscal::calib::noise::allan::allan_deviation;
use memscal::calib::plan::segments::Segment;
use memscal::calib::plan::Plan;
use memscal::calib::sim::thermal::{
    chamber_script, Chamber, ChamberSpec, ThermalTruth, CHAMBER_ACCEL_WALK, CHAMBER_GYRO_WALK,
    DRIFT_REFERENCE_C,
};
use memscal::calib::sim::{Session, SimConfig, SimImu, Truth};
use memscal::calib::thermal::{calibrate, ThermalReport, ThermalTriad};
use nalgebra::{Matrix3, Vector3};

const RATE_HZ: f64 = 20.0;

const PLAN: &str = r#"name = "chamber coverage"
[accelerometer]
poses = ["+x", "-x", "+y", "-y", "+z", "-z"]
hold_s = 3.0
[gyroscope]
mountings = ["+x", "+y", "+z"]
rates_dps = [-300.0, -100.0, 100.0, 300.0]
hold_s = 2.0
[thermal]
temperatures_c = [-10.0, 10.0, 25.0, 40.0, 60.0]
"#;

/// Every effect of a chamber session on: white noise, 16-bit quantisation, the chamber's bias
/// random walk, a 0.2° tilt of each placement and mounting, and a gyroscope that clips in the
/// half turns between poses.
fn config() -> SimConfig {
    let mut c = SimConfig {
        rate_hz: RATE_HZ,
        tilt_deg: 0.2,
        transition_s: 1.0,
        table_accel_dps2: 400.0,
        ..SimConfig::default()
    };
    c.accel.bias_walk = CHAMBER_ACCEL_WALK;
    c.gyro.bias_walk = CHAMBER_GYRO_WALK;
    c.gyro.full_scale = 350f64.to_radians();
    c
}

/// A chamber session, the simulator's own holds as segments, and each sample's bias drift.
fn session(plan: &Plan, truth: Truth, drift: ThermalTruth, seed: u64) -> ChamberRun {
    let imu = SimImu::new(config(), truth, seed)
        .with_thermal(Chamber::new(ChamberSpec::default(), 25.0), drift);
    let tp = plan.thermal.as_ref().unwrap();
    let mut s = Session::new(
        imu,
        chamber_script(plan, &tp.temperatures_c, 2.0, Some(seed)),
    );
    let mut samples = Samples::new();
    let mut walk = Vec::new();
    while let Some(x) = s.next() {
        samples.push(x);
        walk.push(s.imu().last_drift());
    }
    let segments = memscal::calib::sim::hold_segments(s.holds());
    ChamberRun {
        samples,
        segments,
        walk,
    }
}

struct ChamberRun {
    samples: Samples,
    segments: Vec<Segment>,
    /// Per sample, the accelerometer's and the gyroscope's bias walk (reading units).
    walk: Vec<(Vector3<f64>, Vector3<f64>)>,
}

/// The unit's Allan curves from a 40-minute still record of its own at 25 °C.
fn noise_record(truth: Truth, seed: u64) -> NoiseRecord {
    let still = SimImu::new(config(), truth, seed).still(2400.0);
    let curve = |triad: Triad| {
        let axes = std::array::from_fn(|j| {
            let y: Vec<f64> = still.iter().map(|s| s.reading(triad)[j]).collect();
            allan_deviation(&y, RATE_HZ).unwrap()
        });
        AllanCurve::from_points(&axes)
    };
    NoiseRecord {
        accelerometer: curve(Triad::Accelerometer),
        gyroscope: curve(Triad::Gyroscope),
    }
}

/// Classes: per triad, [scale, scale slope, misalignment, misalignment slope, offset,
/// offset's higher terms].
const CLASSES: [&str; 6] = [
    "scale",
    "scale slope",
    "misalignment",
    "misalignment slope",
    "offset",
    "offset ΔT..ΔT³",
];

/// `[accelerometer, gyroscope][class]`: |error| / 1σ.
type Ratios = [[Vec<f64>; 6]; 2];

/// The samples row `i` of `triad` used: the plateau segments, and the ramp windows (the
/// accelerometer's only along gravity).
fn used_samples(r: &ThermalReport, triad: Triad, i: usize) -> Vec<(usize, usize)> {
    let a = &r.assignment;
    let plateau = a
        .plateaus
        .iter()
        .flat_map(|p| p.segments.iter().map(|s| s.1))
        .filter(|s| s.used_for(triad));
    let ramp = a
        .ramp
        .iter()
        .copied()
        .filter(|s| triad == Triad::Gyroscope || s.kind.up().index == i);
    plateau.chain(ramp).map(|s| (s.start, s.end)).collect()
}

fn ratios_of(
    out: &mut [Vec<f64>; 6],
    fitted: &ThermalTriad,
    t0: &Matrix3<f64>,
    drift: &memscal::calib::sim::thermal::TriadDrift,
    offset0: Vector3<f64>,
) {
    let z = |v: f64, want: f64, s: f64| (v - want).abs() / s;
    for i in 0..3 {
        out[0].push(z(fitted.t0[(i, i)], t0[(i, i)], fitted.std_t0[(i, i)]));
        out[1].push(z(fitted.t1[(i, i)], drift.scale[i], fitted.std_t1[(i, i)]));
        out[4].push(z(fitted.offset[0][i], offset0[i], fitted.std_offset[0][i]));
        for k in 1..=3 {
            out[5].push(z(
                fitted.offset[k][i],
                drift.offset[k - 1][i],
                fitted.std_offset[k][i],
            ));
        }
    }
    for (n, &(i, j)) in MISALIGNMENT_CELLS.iter().enumerate() {
        out[2].push(z(fitted.t0[(i, j)], t0[(i, j)], fitted.std_t0[(i, j)]));
        out[3].push(z(
            fitted.t1[(i, j)],
            drift.misalignment[n],
            fitted.std_t1[(i, j)],
        ));
    }
}

fn unit(index: u64, plan: &Plan, with_record: bool, out: &mut Ratios) {
    let (truth, drift) = (
        Truth::random(4000 + index),
        ThermalTruth::random(4000 + index),
    );
    let run = session(plan, truth, drift, 5000 + index);
    let settings = FitSettings {
        noise: with_record.then(|| noise_record(truth, 6000 + index)),
        ..FitSettings::default()
    };
    let tp = plan.thermal.as_ref().unwrap();
    let report = calibrate(&run.samples, RATE_HZ, &run.segments, plan, tp, &settings)
        .unwrap_or_else(|e| panic!("unit {index}: {e}"));
    assert_eq!(tp.reference(), DRIFT_REFERENCE_C);
    for (t, triad, fitted, cal, d) in [
        (
            0,
            Triad::Accelerometer,
            &report.model.accel,
            truth.accel,
            &drift.accel,
        ),
        (
            1,
            Triad::Gyroscope,
            &report.model.gyro,
            truth.gyro,
            &drift.gyro,
        ),
    ] {
        // Row i's constant term: the true offset with the walk over its samples folded in.
        let mut offset0 = Vector3::zeros();
        for i in 0..3 {
            let spans = used_samples(&report, triad, i);
            let (sum, n) = spans.iter().flat_map(|&(a, b)| a..b).fold(
                (Vector3::zeros(), 0usize),
                |(s, n), k| {
                    let w = if t == 0 { run.walk[k].0 } else { run.walk[k].1 };
                    (s + w, n + 1)
                },
            );
            let mean = sum / n as f64;
            offset0[i] = cal.offset[i] - (cal.corrected_from_raw * mean)[i];
        }
        ratios_of(&mut out[t], fitted, &cal.corrected_from_raw, d, offset0);
    }
}

fn run(units: std::ops::Range<u64>, with_record: bool) -> Ratios {
    let plan = Plan::from_toml(PLAN).unwrap();
    let parts: Vec<Ratios> = std::thread::scope(|s| {
        let jobs: Vec<_> = (0..2u64)
            .map(|h| {
                let (plan, units) = (&plan, units.clone());
                s.spawn(move || {
                    let mut r: Ratios = Default::default();
                    for i in units.skip(h as usize).step_by(2) {
                        unit(i, plan, with_record, &mut r);
                    }
                    r
                })
            })
            .collect();
        jobs.into_iter().map(|j| j.join().unwrap()).collect()
    });
    let mut all: Ratios = Default::default();
    for part in parts {
        for (a, b) in all.iter_mut().zip(part) {
            for (x, y) in a.iter_mut().zip(b) {
                x.extend(y);
            }
        }
    }
    all
}

/// The bands of `coverage.rs` for a class: ≤ 1σ for 60–76 %, ≤ 2σ for 93–97 %.
const BANDS: [(f64, f64); 2] = [(0.60, 0.76), (0.93, 0.97)];
/// Looser bands for each order on its own (a third to a sixth of a class's draws).
const ORDER_BANDS: [(f64, f64); 2] = [(0.57, 0.79), (0.91, 0.985)];

/// Fractions of `v` within 1σ and 2σ, printed; a message when outside `bands`.
fn band(what: String, v: &[f64], bands: [(f64, f64); 2]) -> Option<String> {
    let f = |k: f64| v.iter().filter(|x| **x <= k).count() as f64 / v.len() as f64;
    let (one, two) = (f(1.0), f(2.0));
    println!(
        "{what:<40} n = {:>5}: ≤1σ {:5.1} %, ≤2σ {:5.1} %",
        v.len(),
        100.0 * one,
        100.0 * two
    );
    let inside = |x: f64, (lo, hi): (f64, f64)| (lo..=hi).contains(&x);
    (!inside(one, bands[0]) || !inside(two, bands[1])).then(|| {
        format!(
            "{what}: {:.1} % within 1σ, {:.1} % within 2σ",
            100.0 * one,
            100.0 * two
        )
    })
}

/// Per triad, the classes of `coverage.rs` (scale, misalignment, offset, every order of each
/// together) in its bands, and each order on its own in looser ones; the failures named.
fn check(r: &Ratios) -> Vec<String> {
    let mut bad = Vec::new();
    for (triad, classes) in ["accelerometer", "gyroscope"].iter().zip(r) {
        for (c, name) in ["scale", "misalignment", "offset"].iter().enumerate() {
            let all = [&classes[2 * c][..], &classes[2 * c + 1][..]].concat();
            bad.extend(band(format!("{triad} {name}"), &all, BANDS));
        }
        for (name, v) in CLASSES.iter().zip(classes) {
            bad.extend(band(format!("  {triad} {name}"), v, ORDER_BANDS));
        }
    }
    bad
}

#[test]
fn thermal_one_sigma_covers_over_200_chamber_units() {
    let bad = check(&run(0..200, true));
    assert!(bad.is_empty(), "{bad:#?}");
}

/// The same over 1000 other units, and (printed, not asserted) the 1σ without the noise record:
/// white segment means cannot see the random walk that follows the plateaus in time.
#[test]
#[ignore = "1000 units: cargo test --test suite -- --ignored --nocapture thermal_one_sigma"]
fn thermal_one_sigma_covers_over_1000_chamber_units() {
    let bad = check(&run(1000..2000, true));
    println!("without a noise record:");
    check(&run(1000..1200, false));
    assert!(bad.is_empty(), "{bad:#?}");
}
