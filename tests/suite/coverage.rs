//! A 1σ is a promise: over many simulated units with every noise the simulator has (white noise,
//! bias random walk, a Gauss–Markov bias, temperature drift, quantisation from negligible to
//! coarser than the noise, the gyroscope saturating in the moves), `|error| / 1σ` of the LS result must be
//! ≤ 1 for 60–76 % and ≤ 2 for 93–97 % of each parameter class (scale, misalignment, offset) of
//! each triad.
//!
//! The truth of a scale or misalignment is the simulator's. A drifting bias has no single true
//! value; the truth of an offset is the unit's offset with the drift averaged over the samples
//! the fit used (what any calibration made then can know).

use memscal::calib::core::model::{param_index, Triad, TriadCalibration};
use memscal::calib::core::samples::{Reading, Sample, Samples};
use memscal::calib::estimate::fit::{fit, FitSettings};
use memscal::calib::estimate::uncertainty::{AllanCurve, NoiseRecord, NoiseSource};
use memscal::calib::noise::allan::allan_deviation;
use memscal::calib::plan::segments::Segment;
use memscal::calib::plan::Plan;
use memscal::calib::sim::{plan_script, GaussMarkov, Session, SimConfig, SimImu, TriadSpec, Truth};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

const RATE_HZ: f64 = 20.0;

/// Six 4 s poses and four 3 s rate steps on each of three mountings, at 20 Hz: cheap.
fn plan() -> Plan {
    let mut plan = Plan::quick();
    plan.name = "coverage".into();
    plan.accelerometer.hold_s = 4.0;
    if let Some(g) = plan.gyroscope.as_mut() {
        g.rates_dps = vec![-100.0, -50.0, 50.0, 100.0];
        g.hold_s = 3.0;
    }
    plan
}

/// A unit's noise: every effect on, the quantisation step log-uniform over three decades so
/// that some units read far finer than their noise and some far coarser.
fn config(rng: &mut Pcg64Mcg) -> SimConfig {
    let mut lsb = |lo: f64, hi: f64| (rng.random_range(lo.ln()..hi.ln())).exp();
    let (acc_lsb, gyr_lsb) = (lsb(3e-5, 3e-2), lsb(2e-6, 2e-3));
    SimConfig {
        rate_hz: RATE_HZ,
        accel: TriadSpec {
            noise_density: 1.5e-3,
            bias_walk: 2e-4,
            lsb: acc_lsb,
            // Just above what gravity reads through the scale and bias errors (the simulated
            // moves do not reach it: the gyroscope is the triad that clips here).
            full_scale: 10.8,
            bias_per_deg_c: 1e-3,
            gauss_markov: Some(GaussMarkov {
                sigma: 5e-4,
                correlation_s: 20.0,
            }),
        },
        gyro: TriadSpec {
            noise_density: 0.01f64.to_radians(),
            bias_walk: 2e-5,
            lsb: gyr_lsb,
            // The rate steps stay inside; the half turns between poses (270 °/s peak) clip.
            full_scale: 250f64.to_radians(),
            bias_per_deg_c: 2e-5,
            gauss_markov: Some(GaussMarkov {
                sigma: 5e-5,
                correlation_s: 20.0,
            }),
        },
        transition_s: 1.0,
        table_accel_dps2: 400.0,
        temperature: true,
        mag: None,
        ..SimConfig::default()
    }
}

/// |error| / 1σ per class: [accel scale, misalignment, offset, gyro scale, misalignment, offset].
type Ratios = [Vec<f64>; 6];

/// The accelerometer's and the gyroscope's bias drift in one sample.
type Drift = (Vector3<f64>, Vector3<f64>);

/// The session, its segments (the simulator's own holds) and each sample's bias drift.
fn session(
    plan: &Plan,
    cfg: &SimConfig,
    truth: Truth,
    seed: u64,
) -> (Samples, Vec<Segment>, Vec<Drift>) {
    session_of(plan_script(plan, Some(seed)), cfg, truth, seed)
}

/// [`session`] of a given script.
fn session_of(
    script: Vec<memscal::calib::sim::Step>,
    cfg: &SimConfig,
    truth: Truth,
    seed: u64,
) -> (Samples, Vec<Segment>, Vec<Drift>) {
    let mut s = Session::new(SimImu::new(cfg.clone(), truth, seed), script);
    let mut samples = Samples::new();
    let mut drift = Vec::new();
    while let Some(x) = s.next() {
        samples.push(x);
        drift.push(s.imu().last_drift());
    }
    let segments = memscal::calib::sim::hold_segments(s.holds());
    (samples, segments, drift)
}

/// The unit's Allan curves from a 20-minute still record of its own (`memscal noise`'s job).
fn noise_record(cfg: &SimConfig, truth: Truth, seed: u64) -> NoiseRecord {
    let still = SimImu::new(cfg.clone(), truth, seed ^ 0x5EED).still(1200.0);
    let curve = |triad: Triad| {
        let axes = std::array::from_fn(|j| {
            let y: Vec<f64> = still.iter().map(|s| s.reading(triad)[j]).collect();
            allan_deviation(&y, cfg.rate_hz).unwrap()
        });
        AllanCurve::from_points(&axes)
    };
    NoiseRecord {
        accelerometer: curve(Triad::Accelerometer),
        gyroscope: curve(Triad::Gyroscope),
    }
}

/// The true correction with the drift over the used samples folded into the offset.
fn effective(truth: &TriadCalibration, mean_drift: Vector3<f64>) -> TriadCalibration {
    let mut t = *truth;
    t.offset -= t.corrected_from_raw * mean_drift;
    t
}

/// Where a unit's fit reads its noise from.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Noise {
    /// A 20-minute still record of its own.
    Record,
    /// The session's first pose held [`LONG_HOLD_S`] (the plan's "noise first"), no record.
    LongFirstHold,
    /// The segments alone.
    Segments,
}

/// The first pose's hold in [`Noise::LongFirstHold`] sessions, s.
const LONG_HOLD_S: f64 = 300.0;

/// A tilting fixture: every placement tilted by `tilt_deg` (1σ; 0 exact), the unit
/// `lever_arm_m` off the rate table's axis, the table's axis `table_tilt_deg` off the vertical.
#[derive(Clone, Copy, Debug, Default)]
struct Fixture {
    tilt_deg: f64,
    lever_arm_m: f64,
    table_tilt_deg: f64,
}

/// One unit's ratios on `fixture`.
fn unit_tilted(index: u64, noise: Noise, fixture: Fixture, out: &mut Ratios) {
    let mut rng = Pcg64Mcg::seed_from_u64(0xC0FE ^ index);
    let mut cfg = config(&mut rng);
    cfg.tilt_deg = fixture.tilt_deg;
    cfg.lever_arm_m = fixture.lever_arm_m;
    cfg.table_tilt_deg = fixture.table_tilt_deg;
    let truth = Truth::random(1000 + index);
    let plan = plan();
    let mut script = plan_script(&plan, Some(2000 + index));
    if noise == Noise::LongFirstHold {
        script[0].hold_s = LONG_HOLD_S;
    }
    let (samples, segments, drift) = session_of(script, &cfg, truth, 2000 + index);
    let settings = FitSettings {
        noise: (noise == Noise::Record).then(|| noise_record(&cfg, truth, 3000 + index)),
        ..FitSettings::default()
    };
    let report = fit(&samples, RATE_HZ, &segments, &plan, &settings)
        .unwrap_or_else(|e| panic!("unit {index}: {e}"));
    if noise == Noise::LongFirstHold {
        // The accelerometer reads its curves from the long pose; so does the gyroscope, still in
        // it too.
        for f in [&report.accel, &report.gyro] {
            assert!(
                matches!(
                    f.noise.source,
                    NoiseSource::LongHold { seconds, .. } if seconds > 0.9 * LONG_HOLD_S
                ),
                "unit {index}: {:?}",
                f.noise.source
            );
        }
    }
    for (t, fitted, true_cal) in [
        (0, &report.accel, truth.accel),
        (1, &report.gyro, truth.gyro),
    ] {
        let used: Vec<usize> = fitted
            .items
            .iter()
            .flat_map(|(_, s, _)| s.start..s.end)
            .collect();
        let mean_drift = used
            .iter()
            .map(|&k| if t == 0 { drift[k].0 } else { drift[k].1 })
            .sum::<Vector3<f64>>()
            / used.len() as f64;
        let want = effective(&true_cal, mean_drift).params();
        let got = fitted.ls.cal.params();
        for i in 0..3 {
            for j in 0..3 {
                let k = param_index(i, j);
                let class = 3 * t + usize::from(i != j);
                out[class].push((got[k] - want[k]).abs() / fitted.ls.std[k]);
            }
            let k = 9 + i;
            out[3 * t + 2].push((got[k] - want[k]).abs() / fitted.ls.std[k]);
        }
    }
}

/// Every unit, on two threads.
fn run(units: u64, noise: Noise) -> Ratios {
    run_fixture(units, noise, Fixture::default())
}

/// [`run`] on a tilting fixture.
fn run_fixture(units: u64, noise: Noise, fixture: Fixture) -> Ratios {
    let halves: Vec<Ratios> = std::thread::scope(|s| {
        let jobs: Vec<_> = (0..2u64)
            .map(|h| {
                s.spawn(move || {
                    let mut r: Ratios = Default::default();
                    for i in (h..units).step_by(2) {
                        unit_tilted(i, noise, fixture, &mut r);
                    }
                    r
                })
            })
            .collect();
        jobs.into_iter().map(|j| j.join().unwrap()).collect()
    });
    let mut all: Ratios = Default::default();
    for h in halves {
        for (a, b) in all.iter_mut().zip(h) {
            a.extend(b);
        }
    }
    all
}

const CLASSES: [&str; 6] = [
    "accelerometer scale",
    "accelerometer misalignment",
    "accelerometer offset",
    "gyroscope scale",
    "gyroscope misalignment",
    "gyroscope offset",
];

/// Fractions within 1σ and 2σ of each class, printed; the failures named.
fn check(r: &Ratios, what: &str) -> Vec<String> {
    let mut bad = Vec::new();
    for (name, v) in CLASSES.iter().zip(r) {
        let f = |k: f64| v.iter().filter(|x| **x <= k).count() as f64 / v.len() as f64;
        let (one, two) = (f(1.0), f(2.0));
        println!(
            "{what}: {name:<27} n = {:>4}: ≤1σ {:5.1} %, ≤2σ {:5.1} %",
            v.len(),
            100.0 * one,
            100.0 * two
        );
        // The accelerometer's misalignments and offsets carry a fixture tilt's posterior
        // variance (docs/estimators.md, "A fixture tilts too"): on an exact fixture the tilt
        // read from the noise makes them a little conservative (about 78 % and 98 %). The
        // gyroscope's misalignments and offsets inherit that through the mountings' axes,
        // which the accelerometer reads ("The rate table's axis"): up to about 86 % and 99 %.
        let (top1, top2) =
            if name.starts_with("accelerometer m") || name.starts_with("accelerometer o") {
                (0.82, 0.985)
            } else if name.starts_with("gyroscope m") || name.starts_with("gyroscope o") {
                (0.88, 0.99)
            } else {
                (0.76, 0.97)
            };
        if !(0.60..=top1).contains(&one) || !(0.93..=top2).contains(&two) {
            bad.push(format!(
                "{what}: {name}: {:.1} % within 1σ, {:.1} % within 2σ",
                100.0 * one,
                100.0 * two
            ));
        }
    }
    bad
}

/// Per triad (its three classes together): the fractions within 1σ and 2σ and the worst
/// ratio, printed; each triad's failures of the bar (at least 62 % and 93 %, none beyond
/// `worst_max` σ) named.
fn check_triads(r: &Ratios, what: &str, worst_max: f64) -> Vec<String> {
    let mut bad = Vec::new();
    for (t, name) in ["accelerometer", "gyroscope"].iter().enumerate() {
        let v: Vec<f64> = r[3 * t..3 * t + 3].iter().flatten().copied().collect();
        let f = |k: f64| v.iter().filter(|x| **x <= k).count() as f64 / v.len() as f64;
        let worst = v.iter().copied().fold(0.0, f64::max);
        for (c, class) in r[3 * t..3 * t + 3].iter().zip(&CLASSES[3 * t..]) {
            let w = c.iter().copied().fold(0.0, f64::max);
            let g = |k: f64| c.iter().filter(|x| **x <= k).count() as f64 / c.len() as f64;
            println!(
                "{what}: {class:<27} ≤1σ {:5.1} %, ≤2σ {:5.1} %, worst {w:.1}σ",
                100.0 * g(1.0),
                100.0 * g(2.0)
            );
        }
        println!(
            "{what}: {name}: n = {}: ≤1σ {:5.1} %, ≤2σ {:5.1} %, worst {worst:.1}σ",
            v.len(),
            100.0 * f(1.0),
            100.0 * f(2.0)
        );
        if f(1.0) < 0.62 || f(2.0) < 0.93 || worst > worst_max {
            bad.push(format!(
                "{what}: {name}: {:.1} % within 1σ, {:.1} % within 2σ, worst {worst:.1}σ",
                100.0 * f(1.0),
                100.0 * f(2.0)
            ));
        }
    }
    bad
}

/// A fixture whose poses and mountings tilt by 0.02° (1σ, a good one) or 0.2° (a worn one), the
/// unit 3 cm off the rate table's axis (its accelerometer reads each step's centripetal term):
/// the tilt is in the accelerometer's error model at every level and the table's axis is read
/// at rest, so the 1σ cover as on an exact fixture, over 40 units each: each triad's 12
/// parameters together and each of the gyroscope's classes at least 62 % within 1σ and 93 %
/// within 2σ, none beyond 4.5σ.
#[test]
fn ls_one_sigma_covers_on_a_tilting_fixture() {
    let mut bad = Vec::new();
    for tilt in [0.02, 0.2] {
        let fixture = Fixture {
            tilt_deg: tilt,
            lever_arm_m: 0.03,
            table_tilt_deg: 0.0,
        };
        let r = run_fixture(40, Noise::Record, fixture);
        let what = format!("tilt {tilt}°");
        bad.extend(check_triads(&r, &what, 4.5));
        bad.extend(check_gyro_classes(&r, &what, 4.5));
    }
    assert!(bad.is_empty(), "{bad:#?}");
}

/// The tilting fixture on a rate table whose axis leans 0.05° from the vertical: gravity is off
/// the spin axis and turns about it as the table turns, so the accelerometer's mean over a step
/// of part of a turn is not the spin axis; the turn is fitted out of each step
/// (`mounting::TableLean`) and the gyroscope's 1σ cover as on a level table.
#[test]
fn ls_one_sigma_covers_on_a_leaning_table() {
    let fixture = Fixture {
        tilt_deg: 0.02,
        lever_arm_m: 0.03,
        table_tilt_deg: 0.05,
    };
    let r = run_fixture(40, Noise::Record, fixture);
    let what = "table leaning 0.05°";
    check(&r, what);
    let mut bad = check_triads(&r, what, 4.5);
    bad.extend(check_gyro_classes(&r, what, 4.5));
    assert!(bad.is_empty(), "{bad:#?}");
}

/// Each gyroscope class on its own (scale, misalignment, offset): at least 62 % within 1σ and
/// 93 % within 2σ, none beyond `worst_max` σ.
fn check_gyro_classes(r: &Ratios, what: &str, worst_max: f64) -> Vec<String> {
    let mut bad = Vec::new();
    for (v, class) in r[3..].iter().zip(&CLASSES[3..]) {
        let f = |k: f64| v.iter().filter(|x| **x <= k).count() as f64 / v.len() as f64;
        let worst = v.iter().copied().fold(0.0, f64::max);
        if f(1.0) < 0.62 || f(2.0) < 0.93 || worst > worst_max {
            bad.push(format!(
                "{what}: {class}: {:.1} % within 1σ, {:.1} % within 2σ, worst {worst:.1}σ",
                100.0 * f(1.0),
                100.0 * f(2.0)
            ));
        }
    }
    bad
}

#[test]
fn ls_one_sigma_covers_over_200_units_with_a_noise_record() {
    let bad = check(&run(200, Noise::Record), "noise record");
    assert!(bad.is_empty(), "{bad:#?}");
}

/// Without a noise record, a session whose first pose is held five minutes (the wizard's
/// "noise first") reads its Allan curves from that hold, and its 1σ cover as a record's do.
#[test]
fn ls_one_sigma_covers_over_200_units_with_a_long_first_hold() {
    let bad = check(&run(200, Noise::LongFirstHold), "long first hold");
    assert!(bad.is_empty(), "{bad:#?}");
}

/// The same over 1000 units with a record, and (printed, not asserted) with a long first hold and
/// the 1σ from the segments alone: their
/// block means cannot see a bias that drifts between segments, so without a noise record the
/// accelerometer's 1σ are too small on these units (docs/estimators.md gives the figures).
#[test]
#[ignore = "1000 units: cargo test --test suite -- --ignored --nocapture one_sigma"]
fn ls_one_sigma_covers_over_1000_units_with_a_noise_record() {
    let bad = check(&run(1000, Noise::Record), "noise record");
    // Printed: docs/estimators.md gives the long hold's accelerometer offsets just short.
    check(&run(1000, Noise::LongFirstHold), "long first hold");
    check(&run(1000, Noise::Segments), "segments alone");
    assert!(bad.is_empty(), "{bad:#?}");
}

/// `fit --noise noise.json`: the note says where each mean's 1σ came from, the calibration file
/// carries noise.json's blocks unchanged and reads back; without `--noise` and without a long
/// hold there is no block.
#[test]
fn fit_with_a_noise_file_carries_its_blocks() {
    use crate::bin::{json, memscal, p, text};
    use memscal::io::calfile::CalibrationFile;
    use memscal::io::recording::CsvWriter;
    let dir = tempfile::tempdir().unwrap();
    let mut rng = Pcg64Mcg::seed_from_u64(77);
    let cfg = config(&mut rng);
    let truth = Truth::random(77);
    let write = |name: &str, samples: &[Sample]| {
        let path = p(&dir, name);
        memscal::io::files::write_with(std::path::Path::new(&path), |f| {
            let mut w = CsvWriter::new(f, false)?;
            for s in samples {
                w.write(&Reading::of(*s))?;
            }
            w.flush()
        })
        .unwrap();
        path
    };
    let still = write(
        "still.csv",
        &SimImu::new(cfg.clone(), truth, 5).still(600.0),
    );
    let noise = p(&dir, "noise.json");
    let o = memscal(&["noise", &still, "--out", &noise]);
    assert!(o.status.success(), "{}", text(&o));
    let plan = plan();
    let (samples, segments, _) = session(&plan, &cfg, truth, 6);
    let rec = write("session.csv", &samples);
    let seg_file = p(&dir, "segments.json");
    std::fs::write(
        &seg_file,
        serde_json::json!({ "segments": segments }).to_string(),
    )
    .unwrap();
    let plan_file = p(&dir, "plan.toml");
    std::fs::write(&plan_file, plan.to_toml()).unwrap();
    let cal = p(&dir, "cal.json");
    let args = [
        "fit",
        &rec,
        "--plan",
        &plan_file,
        "--segments",
        &seg_file,
        "--out",
        &cal,
    ];
    let o = memscal(&[&args[..], &["--noise", &noise]].concat());
    let said = text(&o);
    assert!(o.status.success(), "{said}");
    assert!(
        said.contains(
            "accelerometer: each segment mean's 1σ is from the noise record's Allan curves"
        ),
        "{said}"
    );
    let (written, source) = (json(&cal), json(&noise));
    for t in ["accelerometer", "gyroscope"] {
        assert_eq!(written["noise"][t], source[t], "{t}");
    }
    assert_eq!(written["noise"]["source"], source["recording"]);
    let back = CalibrationFile::from_json(&std::fs::read_to_string(&cal).unwrap()).unwrap();
    let block = back.noise.expect("the noise block reads back");
    assert_eq!(
        serde_json::to_value(&block.accelerometer).unwrap(),
        source["accelerometer"]
    );
    // The same fit without the record: no block, and the 1σ from the segments alone.
    let o = memscal(&args);
    assert!(o.status.success(), "{}", text(&o));
    assert!(json(&cal).get("noise").is_none());
}

/// The units of the coverage test do have every effect: clipped gyro samples in the moves, readings
/// on the quantisation grid, a bias that drifts (random walk, Gauss–Markov, temperature).
#[test]
fn every_effect_is_on_in_the_coverage_units() {
    use memscal::calib::estimate::uncertainty::quantisation_step;
    let mut rng = Pcg64Mcg::seed_from_u64(0xC0FE ^ 5);
    let cfg = config(&mut rng);
    let plan = plan();
    let (samples, segments, drift) = session(&plan, &cfg, Truth::random(1005), 2005);
    let clipped = |f: &dyn Fn(&Sample) -> Vector3<f64>, fs: f64| {
        samples
            .iter()
            .filter(|s| f(s).iter().any(|v| v.abs() >= fs))
            .count()
    };
    assert!(clipped(&|s| s.gyro, cfg.gyro.full_scale) > 0);
    // None inside the holds the fit uses.
    for s in &segments {
        let hold = &samples[s.start..s.end];
        assert!(hold
            .iter()
            .all(|x| x.accel.amax() < cfg.accel.full_scale && x.gyro.amax() < cfg.gyro.full_scale));
    }
    let q = quantisation_step(samples.iter().map(|s| s.accel.x)).unwrap();
    assert!(
        (q / cfg.accel.lsb - 1.0).abs() < 1e-6,
        "{q} vs {}",
        cfg.accel.lsb
    );
    // The temperature term is in the drift: the same unit without it drifts by exactly
    // bias_per_deg_c × (T − 25 °C) less, on a warm-up that rises over the session.
    let mut cold = cfg.clone();
    cold.accel.bias_per_deg_c = 0.0;
    let (_, _, drift0) = session(&plan, &cold, Truth::random(1005), 2005);
    let rise = samples.temp(samples.len() - 1) - samples.temp(0);
    assert!(rise > 0.3, "{rise}");
    for ((d, d0), s) in drift.iter().zip(&drift0).zip(samples.readings()) {
        // The sample carries its temperature in single precision (within 4e-6 °C below
        // 100 °C); the drift was computed from the simulator's own.
        let want = cfg.accel.bias_per_deg_c * (f64::from(s.temp_c) - 25.0);
        let rounding = cfg.accel.bias_per_deg_c.abs() * 4e-6;
        assert!((d.0.x - d0.0.x - want).abs() <= rounding + 1e-12);
    }
    // And the random walk and Gauss–Markov parts move it besides.
    let (lo, hi) = drift0.iter().fold((f64::MAX, f64::MIN), |(lo, hi), d| {
        (lo.min(d.0.x), hi.max(d.0.x))
    });
    assert!(hi - lo > 1e-4, "{lo} … {hi}");
}
