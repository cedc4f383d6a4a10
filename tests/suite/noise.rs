//! `memscal noise` and the numerics behind it, against independent truth: the simulator's known
//! N and K (with a Gauss–Markov bias in the way), allantools' `oadev`, the files read back.
//!
//! The allantools comparison needs a Python with allantools (`.ci/imucal-venv` installs it in
//! `target/imucal-venv`); without one it says so and passes, unless MEMSCAL_REQUIRE_IMUCAL is set.

use crate::bin::{json, memscal, p, text};
use memscal::calib::core::samples::Sample;
use memscal::calib::noise::allan::allan_deviation;
use memscal::calib::noise::characterise;
use memscal::calib::sim::{GaussMarkov, SimConfig, SimImu, Truth};
use memscal::io::recording::CsvWriter;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

/// True random walks, m/s³/√Hz and rad/s²/√Hz.
const K_ACCEL: f64 = 1e-4;
const K_GYRO: f64 = 2e-5;

/// The simulator with a bias random walk and a Gauss–Markov bias (τc = 30 s) on every axis,
/// quantisation off (it would add its own white noise to N).
fn noisy_config(rate_hz: f64) -> SimConfig {
    let mut c = SimConfig {
        rate_hz,
        ..SimConfig::default()
    };
    c.accel.lsb = 0.0;
    c.gyro.lsb = 0.0;
    c.accel.bias_walk = K_ACCEL;
    c.gyro.bias_walk = K_GYRO;
    c.accel.gauss_markov = Some(GaussMarkov {
        sigma: 1e-4,
        correlation_s: 30.0,
    });
    c.gyro.gauss_markov = Some(GaussMarkov {
        sigma: 2e-5,
        correlation_s: 30.0,
    });
    c
}

fn channel(samples: &[Sample], ch: usize) -> Vec<f64> {
    samples
        .iter()
        .map(|s| if ch < 3 { s.accel[ch] } else { s.gyro[ch - 3] })
        .collect()
}

fn write_csv(path: &Path, samples: &[Sample]) {
    let mut w = CsvWriter::new(std::fs::File::create(path).unwrap(), false).unwrap();
    for s in samples {
        w.write(&memscal::calib::core::samples::Reading::of(*s))
            .unwrap();
    }
    w.flush().unwrap();
}

fn still_csv(dir: &tempfile::TempDir, name: &str, seconds: f64, seed: u64) -> String {
    let mut imu = SimImu::new(noisy_config(100.0), Truth::random(seed), seed);
    let path = p(dir, name);
    write_csv(Path::new(&path), &imu.still(seconds));
    path
}

#[test]
fn n_and_k_are_recovered_from_simulated_still_records() {
    let (rate, mut inside, mut total) = (100.0, 0, 0);
    for seed in [11, 12, 13] {
        let config = noisy_config(rate);
        // The simulator's densities are one-sided; Allan's N is σ(1 s), two-sided.
        let n_true = [
            config.accel.noise_density / 2f64.sqrt(),
            config.gyro.noise_density / 2f64.sqrt(),
        ];
        let mut imu = SimImu::new(config, Truth::random(seed), seed);
        let samples = imu.still(7200.0);
        for ch in 0..6 {
            let curve = allan_deviation(&channel(&samples, ch), rate).unwrap();
            let c = characterise(&curve).unwrap();
            let white = c.white.unwrap();
            let walk = c.random_walk.unwrap();
            let (n, k) = (n_true[ch / 3], [K_ACCEL, K_GYRO][ch / 3]);
            assert!(
                (white.value / n - 1.0).abs() < 0.03,
                "seed {seed} channel {ch}: N {} vs {n}",
                white.value
            );
            // The regions lie where the terms dominate: white at short τ, the walk past 10 s.
            assert!(white.tau_s[0] == 0.01 && white.tau_s[1] < walk.tau_s[0]);
            assert!(walk.tau_s[0] > 10.0 && walk.tau_s[1] <= 720.0);
            let ok = walk.ci95[0] <= k && k <= walk.ci95[1];
            eprintln!(
                "seed {seed} channel {ch}: K/true {:.3}, interval [{:.3}, {:.3}] {}",
                walk.value / k,
                walk.ci95[0] / k,
                walk.ci95[1] / k,
                if ok { "" } else { "MISSED" }
            );
            inside += ok as usize;
            total += 1;
        }
    }
    // A 95 % interval misses one time in twenty: of 18, at least 16 must hold (a binomial
    // with p = 0.95 gives 15 or fewer 6 % of the time; the bound here is conservative).
    assert!(
        inside >= 16,
        "K inside its 95 % interval {inside} of {total}"
    );
}

#[test]
fn a_record_too_short_for_k_says_so() {
    // A minute: a tenth is 6 s, before the walk dominates.
    let mut imu = SimImu::new(noisy_config(100.0), Truth::random(1), 1);
    let samples = imu.still(60.0);
    let c = characterise(&allan_deviation(&channel(&samples, 3), 100.0).unwrap()).unwrap();
    assert!(c.white.is_ok());
    let e = c.random_walk.unwrap_err();
    assert!(e.to_string().contains("record longer"), "{e}");
}

/// allantools' `oadev` of each column of a memscal CSV, at the given rate and cluster times.
const OADEV: &str = r#"
import json, sys
import numpy as np
import allantools
path, rate, taus = sys.argv[1], float(sys.argv[2]), json.loads(sys.argv[3])
data = np.loadtxt(path, delimiter=",", skiprows=1)
out = []
for ch in range(1, 7):
    t, ad, _, _ = allantools.oadev(data[:, ch], rate=rate, data_type="freq", taus=np.array(taus))
    out.append({"tau": list(t), "adev": list(ad)})
print(json.dumps(out))
"#;

#[test]
fn the_curve_equals_allantools_oadev() {
    let Some(py) = crate::bin::python_with("allantools") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    // Accelerometer z reads 9.8 m/s²: the offset tests the summation as much as the noise.
    let rec = still_csv(&dir, "still.csv", 300.0, 5);
    let out = p(&dir, "noise.json");
    let o = memscal(&["noise", &rec, "--out", &out]);
    assert!(o.status.success(), "{}", text(&o));
    let file = json(&out);
    let rate = file["rate_hz"].as_f64().unwrap();
    let ours: Vec<Vec<f64>> = ["accelerometer", "gyroscope"]
        .iter()
        .flat_map(|t| (0..3).map(move |i| (t, i)))
        .map(|(t, i)| serde_json::from_value(file[t]["allan"]["adev"][i].clone()).unwrap())
        .collect();
    let taus = file["accelerometer"]["allan"]["tau_s"].to_string();
    let py_out = Command::new(&py)
        .args(["-c", OADEV, &rec, &format!("{rate:.17e}"), &taus])
        .output()
        .unwrap();
    assert!(py_out.status.success(), "{}", text(&py_out));
    let theirs: Vec<serde_json::Value> = serde_json::from_slice(&py_out.stdout).unwrap();
    let tau_ours: Vec<f64> = serde_json::from_str(&taus).unwrap();
    for (ch, (a, b)) in ours.iter().zip(&theirs).enumerate() {
        let tb: Vec<f64> = serde_json::from_value(b["tau"].clone()).unwrap();
        let ab: Vec<f64> = serde_json::from_value(b["adev"].clone()).unwrap();
        assert_eq!(
            tb.len(),
            tau_ours.len(),
            "channel {ch}: allantools took other τ"
        );
        for k in 0..a.len() {
            assert!((tb[k] / tau_ours[k] - 1.0).abs() < 1e-12);
            let rel = (a[k] / ab[k] - 1.0).abs();
            assert!(
                rel < 1e-6,
                "channel {ch} τ {}: {} vs {} ({rel:e})",
                tb[k],
                a[k],
                ab[k]
            );
        }
    }
}

/// Kalibr's imu.yaml read strictly: `key: value` lines (a trailing `# …` comment allowed),
/// comment lines, nothing else, no key twice.
fn read_kalibr(text: &str) -> BTreeMap<String, String> {
    let mut keys = BTreeMap::new();
    for line in text.lines() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let body = line.split(" #").next().unwrap().trim();
        let (k, v) = body.split_once(": ").expect("a key: value line");
        assert!(
            keys.insert(k.to_string(), v.trim().to_string()).is_none(),
            "{k} twice"
        );
    }
    keys
}

fn largest(v: &serde_json::Value) -> f64 {
    v.as_array()
        .unwrap()
        .iter()
        .filter_map(|x| x.as_f64())
        .fold(f64::MIN, f64::max)
}

#[test]
fn cli_writes_noise_json_and_a_kalibr_file_that_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let rec = still_csv(&dir, "still.csv", 1800.0, 3);
    let (out, yaml) = (p(&dir, "noise.json"), p(&dir, "imu.yaml"));
    let o = memscal(&[
        "noise",
        &rec,
        "--out",
        &out,
        "--kalibr",
        &yaml,
        "--rostopic",
        "/vi/imu",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("µg/√Hz") && t.contains("°/√h") && t.contains("°/h"),
        "{t}"
    );
    let file = json(&out);
    assert_eq!(file["format"], "memscal-noise");
    for triad in ["accelerometer", "gyroscope"] {
        for key in ["noise_density", "random_walk", "bias_instability"] {
            assert_eq!(
                file[triad][key].as_array().unwrap().len(),
                3,
                "{triad}.{key}"
            );
        }
        assert_eq!(
            file[triad]["random_walk_95"][0].as_array().unwrap().len(),
            2
        );
        let taus = file[triad]["allan"]["tau_s"].as_array().unwrap().len();
        assert_eq!(
            file[triad]["allan"]["adev"][2].as_array().unwrap().len(),
            taus
        );
    }
    let keys = read_kalibr(&std::fs::read_to_string(&yaml).unwrap());
    let names: Vec<&str> = keys.keys().map(|k| k.as_str()).collect();
    assert_eq!(
        names,
        [
            "accelerometer_noise_density",
            "accelerometer_random_walk",
            "gyroscope_noise_density",
            "gyroscope_random_walk",
            "rostopic",
            "update_rate"
        ]
    );
    assert_eq!(keys["rostopic"], "/vi/imu");
    let num = |k: &str| keys[k].parse::<f64>().unwrap();
    assert!((num("update_rate") - 100.0).abs() < 1e-6);
    for (k, triad, field) in [
        (
            "accelerometer_noise_density",
            "accelerometer",
            "noise_density",
        ),
        ("accelerometer_random_walk", "accelerometer", "random_walk"),
        ("gyroscope_noise_density", "gyroscope", "noise_density"),
        ("gyroscope_random_walk", "gyroscope", "random_walk"),
    ] {
        let want = largest(&file[triad][field]);
        assert!(
            (num(k) / want - 1.0).abs() < 1e-6,
            "{k}: {} vs {want}",
            num(k)
        );
    }
    // Kalibr's values are continuous-time: the gyro density is N, not a per-sample σ.
    let n_gyro = SimConfig::default().gyro.noise_density / 2f64.sqrt();
    assert!((num("gyroscope_noise_density") / n_gyro - 1.0).abs() < 0.03);
}

#[test]
fn cli_refuses_an_output_that_is_an_input_and_reports_errors() {
    let dir = tempfile::tempdir().unwrap();
    let rec = still_csv(&dir, "still.csv", 60.0, 2);
    let before = std::fs::read(&rec).unwrap();
    let o = memscal(&["noise", &rec, "--out", &rec]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert_eq!(
        std::fs::read(&rec).unwrap(),
        before,
        "the recording was touched"
    );
    let same = p(&dir, "x.json");
    let o = memscal(&["noise", &rec, "--out", &same, "--kalibr", &same]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(!Path::new(&same).exists());
    // A minute is too short for K: noise.json says why and gives the bound the curve does
    // support; Kalibr's file takes the bound and says so for each axis.
    let (out, yaml) = (p(&dir, "n.json"), p(&dir, "imu.yaml"));
    let o = memscal(&["noise", &rec, "--out", &out, "--kalibr", &yaml]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let file = json(&out);
    assert!(file["gyroscope"]["random_walk"][0].is_null());
    assert!(file["gyroscope"]["random_walk_missing"][0]
        .as_str()
        .unwrap()
        .contains("record longer"));
    let bound = file["gyroscope"]["random_walk_upper_95"][0]
        .as_f64()
        .unwrap();
    // The bound holds the truth (the simulator's walk) and is no measurement of it.
    assert!(bound > K_GYRO, "{bound}");
    let yaml_text = std::fs::read_to_string(&yaml).unwrap();
    assert!(
        yaml_text.contains("# gyroscope x: the curve does not rise")
            && yaml_text.contains("95 % upper bound"),
        "{yaml_text}"
    );
    // Unreadable input and a bad topic: exit 1.
    let o = memscal(&["noise", &p(&dir, "missing.csv")]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let o = memscal(&["noise", &rec, "--rostopic", "a: b"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
}

#[test]
fn the_noise_schema_in_docs_is_the_one_the_types_give() {
    let path = "docs/noise.schema.json";
    let now = memscal::io::noisefile::schema();
    if std::env::var_os("MEMSCAL_BLESS").is_some() {
        std::fs::write(path, &now).unwrap();
    }
    let golden = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        golden == now,
        "{path} differs from the types (MEMSCAL_BLESS=1 to accept)"
    );
}

/// A session for the long-hold case: still for three hours, a random walk that only the last
/// cluster times show, and a Gauss–Markov bias (τc 60 s) that bends the curve in between.
fn walk_session_config(rate_hz: f64, seed: u64) -> (SimConfig, [f64; 6]) {
    let mut c = SimConfig {
        rate_hz,
        ..SimConfig::default()
    };
    c.accel.lsb = 0.0;
    c.gyro.lsb = 0.0;
    // Held-out: each session its own walk, within a factor 2 of a level where the walk
    // dominates only past a few hundred seconds.
    let f = 1.0 + (seed % 5) as f64 * 0.25;
    c.accel.bias_walk = 1.5e-5 * f;
    c.gyro.bias_walk = 1.2e-6 * f;
    c.accel.gauss_markov = Some(GaussMarkov {
        sigma: 1.2e-4,
        correlation_s: 60.0,
    });
    c.gyro.gauss_markov = Some(GaussMarkov {
        sigma: 1.5e-5,
        correlation_s: 60.0,
    });
    let (ka, kg) = (c.accel.bias_walk, c.gyro.bias_walk);
    (c, [ka, ka, ka, kg, kg, kg])
}

/// Per channel of one simulated 3 h session: (K / truth, whether the interval holds it), or
/// `None` where only a bound was given.
fn k_on_a_session(rate_hz: f64, seed: u64) -> Vec<Option<(f64, bool)>> {
    let (config, truth) = walk_session_config(rate_hz, seed);
    let mut imu = SimImu::new(config, Truth::random(seed), seed);
    let samples = imu.still(3.0 * 3600.0);
    (0..6)
        .map(|ch| {
            let curve = allan_deviation(&channel(&samples, ch), rate_hz).unwrap();
            let c = characterise(&curve).unwrap();
            c.random_walk.ok().map(|k| {
                let r = k.value / truth[ch];
                eprintln!(
                    "seed {seed} ch {ch}: K/true {r:.3} [{:.3}, {:.3}] τ {:.0}–{:.0} s{}",
                    k.ci95[0] / truth[ch],
                    k.ci95[1] / truth[ch],
                    k.tau_s[0],
                    k.tau_s[1],
                    if c.random_walk_from_tail {
                        " (tail)"
                    } else {
                        ""
                    }
                );
                (r, k.ci95[0] <= truth[ch] && truth[ch] <= k.ci95[1])
            })
        })
        .collect()
}

/// K within 35 % with its interval holding the truth on at least
/// five of the six channels of every session.
fn assert_k_holds(rate_hz: f64, seeds: &[u64]) {
    for &seed in seeds {
        let per = k_on_a_session(rate_hz, seed);
        let good = per
            .iter()
            .filter(|c| matches!(c, Some((r, true)) if (r - 1.0).abs() <= 0.35))
            .count();
        assert!(good >= 5, "seed {seed}: {good} of 6 channels: {per:?}");
    }
}

#[test]
fn k_is_read_on_three_hour_sessions_where_only_the_last_points_rise() {
    // 10 Hz keeps it quick: the long cluster times, where K is read, do not depend on the rate.
    assert_k_holds(10.0, &[21, 22, 23, 24]);
}

#[test]
#[ignore = "three hours at 200 Hz, six sessions: a minute in release (cargo test --release -- --ignored)"]
fn k_is_read_on_three_hour_sessions_at_200_hz() {
    assert_k_holds(200.0, &[31, 32, 33, 34, 35, 36]);
}

/// The Allan curves and figures of every channel of `samples`, as `memscal noise` would write
/// them: here of a whole calibration recording, which the old `noise` took.
fn noise_file_of(samples: &[Sample], rate: f64) -> memscal::io::noisefile::NoiseFile {
    use memscal::io::noisefile::{NoiseFile, TriadNoise};
    let triad = |k: usize| {
        let curves: [Vec<_>; 3] =
            std::array::from_fn(|i| allan_deviation(&channel(samples, 3 * k + i), rate).unwrap());
        let figures = std::array::from_fn(|i| characterise(&curves[i]).unwrap());
        TriadNoise::new(&curves, &figures)
    };
    NoiseFile {
        format: "memscal-noise".into(),
        version: 1,
        recording: "moving".into(),
        rate_hz: rate,
        duration_s: samples.len() as f64 / rate,
        accelerometer: triad(0),
        gyroscope: triad(1),
    }
}

#[test]
fn noise_on_a_calibration_recording_takes_its_still_span_and_fit_refuses_a_moving_record() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, out) = (p(&dir, "rec.csv"), p(&dir, "n.json"));
    let o = memscal(&["simulate", "--plan", "quick", "--seed", "5", "--out", &rec]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let o = memscal(&["noise", &rec, "--out", &out]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    assert!(
        t.contains("the unit moved at") && t.contains("the unit turned at"),
        "{t}"
    );
    assert!(t.contains("longest still span"), "{t}");
    let file = json(&out);
    let samples = memscal::io::recording::read_csv_file(Path::new(&rec), None)
        .unwrap()
        .samples;
    let whole = samples[samples.len() - 1].t_s - samples[0].t_s;
    let span = file["duration_s"].as_f64().unwrap();
    assert!(span < 0.5 * whole && span > 3.0, "{span} of {whole} s");
    // The gyro's white noise from the still span is the simulator's (one pose is enough).
    let n = file["gyroscope"]["noise_density"][0].as_f64().unwrap();
    let n_true = SimConfig::default().gyro.noise_density / 2f64.sqrt();
    assert!((n / n_true - 1.0).abs() < 0.2, "N {n} vs {n_true}");
    // The record from the still span agrees with the session: the fit takes it.
    let cal = p(&dir, "cal.json");
    let o = memscal(&[
        "fit",
        &rec,
        "--plan",
        "quick",
        "--noise",
        &out,
        "--out",
        &cal,
        "--no-history",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    // The whole moving recording's curves (what `noise` took before) are refused, by how much.
    let moving = p(&dir, "moving.json");
    let rate = 1.0 / (samples[1].t_s - samples[0].t_s);
    std::fs::write(&moving, noise_file_of(&samples, rate).to_json().unwrap()).unwrap();
    let o = memscal(&[
        "fit",
        &rec,
        "--plan",
        "quick",
        "--noise",
        &moving,
        "--out",
        &cal,
        "--no-history",
    ]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(
        t.contains("contradicts the record")
            && t.contains("× larger")
            && t.contains("memscal noise"),
        "{t}"
    );
}

#[test]
fn a_gap_in_a_still_record_is_said_with_its_time_and_length() {
    let dir = tempfile::tempdir().unwrap();
    let mut imu = SimImu::new(noisy_config(100.0), Truth::random(7), 7);
    let mut samples = imu.still(1200.0);
    for s in samples.iter_mut().skip(60_000) {
        s.t_s += 600.0;
    }
    let rec = p(&dir, "gap.csv");
    write_csv(Path::new(&rec), &samples);
    let out = p(&dir, "n.json");
    let o = memscal(&["noise", &rec, "--out", &out]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    // The real span (1800 s), the gap's place and length, and the stretch the curve is read from.
    assert!(t.contains("over 1800.0 s"), "{t}");
    assert!(t.contains("600.000 s missing after 599.990 s"), "{t}");
    assert!(t.contains("longest still span without a gap"), "{t}");
    let span = json(&out)["duration_s"].as_f64().unwrap();
    assert!((span - 600.0).abs() < 0.02, "{span}");
}

#[test]
fn a_record_too_short_for_a_curve_says_how_long_it_must_be() {
    let dir = tempfile::tempdir().unwrap();
    let mut imu = SimImu::new(noisy_config(100.0), Truth::random(8), 8);
    let rec = p(&dir, "short.csv");
    write_csv(Path::new(&rec), &imu.still(0.25));
    let o = memscal(&["noise", &rec]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("at least 30 samples (0.300 s at 100"), "{t}");
}
