//! `memscal noise` and the numerics behind it, against independent truth: the simulator's known
//! N and K (with a Gauss–Markov bias in the way), allantools' `oadev`, the files read back.
//!
//! The allantools comparison needs a Python with allantools (`.ci/imucal-venv` installs it in
//! `target/imucal-venv`); without one it says so and passes, unless MEMSCAL_REQUIRE_IMUCAL is set.

use crate::bin::{json, memscal, p, text};
use memscal::calib::allan::allan_deviation;
use memscal::calib::noise::characterise;
use memscal::calib::samples::Sample;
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
        w.write(s).unwrap();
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
    // A minute is too short for K: noise.json says why, and Kalibr's file is refused whole.
    let (out, yaml) = (p(&dir, "n.json"), p(&dir, "imu.yaml"));
    let o = memscal(&["noise", &rec, "--out", &out, "--kalibr", &yaml]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("random walk"), "{}", text(&o));
    assert!(!Path::new(&out).exists() && !Path::new(&yaml).exists());
    let o = memscal(&["noise", &rec, "--out", &out]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let file = json(&out);
    assert!(file["gyroscope"]["random_walk"][0].is_null());
    assert!(file["gyroscope"]["random_walk_missing"][0]
        .as_str()
        .unwrap()
        .contains("record longer"));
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
