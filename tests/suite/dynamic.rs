//! The oscillating table against the simulator's known truth: a gyro with a delay
//! of a few ms and a low-pass of 50–90 Hz on a table oscillating at 0.5–80 Hz about each axis,
//! with noise, quantisation and bias drift on. The truth's response is written out here by hand
//! (`truth_gain`, `truth_phase_deg`), not taken from the estimator's model type.

use memscal::calib::dynamic::{estimate, DynamicInput, DynamicResult};
use memscal::calib::plan::{AccelPlan, DynamicPlan, Plan};
use memscal::calib::sim::dynamic::{
    simulate_plan_dynamic, simulate_plan_dynamic_timed, DynamicRecord, DynamicTiming, GyroDynamics,
};
use memscal::calib::sim::{SimConfig, Truth};
use std::f64::consts::PI;

const RATE_HZ: f64 = 1000.0;

fn plan() -> Plan {
    let mut plan = Plan::poses();
    plan.name = "dynamic".into();
    plan.accelerometer = AccelPlan {
        poses: vec!["+z".parse().unwrap()],
        hold_s: 1.0,
    };
    plan.dynamic = Some(Box::new(DynamicPlan {
        hold_s: 6.0,
        ..DynamicPlan::example()
    }));
    plan
}

/// Noise, quantisation, bias random walk and a Gauss–Markov bias on; a small mounting tilt.
fn config() -> SimConfig {
    let mut c = SimConfig {
        rate_hz: RATE_HZ,
        tilt_deg: 0.01,
        transition_s: 1.0,
        ..SimConfig::default()
    };
    c.gyro.bias_walk = 2e-5;
    c.gyro.gauss_markov = Some(memscal::calib::sim::GaussMarkov {
        sigma: 2e-4,
        correlation_s: 50.0,
    });
    c.accel.bias_walk = 1e-4;
    c
}

fn simulate(seed: u64) -> (DynamicRecord, Truth, GyroDynamics) {
    let truth = Truth::random(seed);
    let dynamics = GyroDynamics::random(seed);
    let rec = simulate_plan_dynamic(&plan(), &config(), truth, &dynamics, seed);
    (rec, truth, dynamics)
}

/// |H| of `e^{−sτ} ωn²/(s² + 2ζωn s + ωn²)` at `f`.
fn truth_gain(fn_hz: f64, zeta: f64, f: f64) -> f64 {
    let r = f / fn_hz;
    1.0 / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2)).sqrt()
}

/// Its phase, degrees, continuous from 0.
fn truth_phase_deg(tau: f64, fn_hz: f64, zeta: f64, f: f64) -> f64 {
    let r = f / fn_hz;
    -360.0 * f * tau - (2.0 * zeta * r).atan2(1.0 - r * r).to_degrees()
}

/// The −3 dB frequency, by bisection on the gain.
fn truth_bandwidth(fn_hz: f64, zeta: f64) -> f64 {
    let (mut lo, mut hi) = (1e-3, 100.0 * fn_hz);
    for _ in 0..200 {
        let mid = (lo + hi) / 2.0;
        if truth_gain(fn_hz, zeta, mid) > 0.5f64.sqrt() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

fn run(rec: &DynamicRecord, table: bool) -> DynamicResult {
    let input = DynamicInput {
        samples: &rec.samples,
        table_dps: table.then_some(&rec.table_dps[..]),
        rate_hz: RATE_HZ,
    };
    estimate(&input, &plan()).unwrap()
}

/// Worst errors against the criterion, over one unit.
#[derive(Default, Debug)]
struct Worst {
    t: f64,
    offset: f64,
    gain_rel: f64,
    phase_deg: f64,
    bandwidth_rel: f64,
    delay_ms: f64,
    group_delay_ms: f64,
    /// Largest |error| / 1σ of delay, natural frequency, damping and bandwidth.
    z: f64,
}

fn judge(seed: u64) -> Worst {
    let (rec, truth, dynamics) = simulate(seed);
    let result = run(&rec, true);
    assert_eq!(
        result.detection.segments.len(),
        24,
        "seed {seed}: {:?}",
        result.detection.rejected
    );
    let mut w = Worst::default();
    let cal = result.calibration.expect("all three axes driven");
    w.t = (cal.corrected_from_raw - truth.gyro.corrected_from_raw).amax();
    w.offset = (cal.offset - truth.gyro.offset).amax();
    for i in 0..3 {
        let d = &dynamics.axes[i];
        let resp = result.axes[i].as_ref().expect("axis driven");
        assert_eq!(resp.samples.len(), 8);
        for s in &resp.samples {
            let g = truth_gain(d.natural_hz, d.damping, s.freq_hz);
            let p = truth_phase_deg(d.delay_s, d.natural_hz, d.damping, s.freq_hz);
            w.gain_rel = w.gain_rel.max((s.gain / g - 1.0).abs());
            w.phase_deg = w.phase_deg.max((s.phase_deg.unwrap() - p).abs());
        }
        let fit = resp.model.expect("a model");
        let bw = truth_bandwidth(d.natural_hz, d.damping);
        let gd = d.delay_s + 2.0 * d.damping / (2.0 * PI * d.natural_hz);
        w.bandwidth_rel = w
            .bandwidth_rel
            .max((fit.model.bandwidth_hz() / bw - 1.0).abs());
        w.delay_ms = w.delay_ms.max((fit.model.delay_s - d.delay_s).abs() * 1e3);
        w.group_delay_ms = w
            .group_delay_ms
            .max((fit.model.group_delay_s() - gd).abs() * 1e3);
        for (err, std) in [
            (fit.model.delay_s - d.delay_s, fit.std[1]),
            (fit.model.natural_hz - d.natural_hz, fit.std[2]),
            (fit.model.damping - d.damping, fit.std[3]),
            (fit.model.bandwidth_hz() - bw, fit.bandwidth_std_hz),
        ] {
            w.z = w.z.max(err.abs() / std);
        }
    }
    w
}

#[test]
fn held_out_units_meet_the_criterion() {
    for seed in [11u64, 12, 13] {
        let w = judge(seed);
        eprintln!("seed {seed}: {w:?}");
        assert!(w.t < 1e-3, "seed {seed}: T off by {}", w.t);
        assert!(
            w.offset < 2e-3,
            "seed {seed}: offset off by {} rad/s",
            w.offset
        );
        assert!(
            w.gain_rel < 0.005,
            "seed {seed}: gain off by {}",
            w.gain_rel
        );
        assert!(
            w.phase_deg < 0.5,
            "seed {seed}: phase off by {}°",
            w.phase_deg
        );
        assert!(
            w.bandwidth_rel < 0.03,
            "seed {seed}: bandwidth off by {}",
            w.bandwidth_rel
        );
        assert!(
            w.delay_ms < 0.1,
            "seed {seed}: delay off by {} ms",
            w.delay_ms
        );
        assert!(
            w.group_delay_ms < 0.1,
            "seed {seed}: group delay off by {} ms",
            w.group_delay_ms
        );
        // The 1σ promise: every model figure within 4σ of the truth.
        assert!(w.z < 4.0, "seed {seed}: a model figure is {}σ off", w.z);
    }
}

#[test]
fn without_the_table_column_only_the_gain_is_measured_and_said() {
    let (rec, truth, dynamics) = simulate(21);
    let result = run(&rec, false);
    assert!(!result.with_reference);
    assert!(
        result.reference_note().contains("gain only"),
        "{}",
        result.reference_note()
    );
    for i in 0..3 {
        let d = &dynamics.axes[i];
        let resp = result.axes[i].as_ref().unwrap();
        for s in &resp.samples {
            assert!(s.phase_deg.is_none());
            let g = truth_gain(d.natural_hz, d.damping, s.freq_hz);
            assert!(
                (s.gain / g - 1.0).abs() < 0.005,
                "axis {i} {} Hz: {} vs {g}",
                s.freq_hz,
                s.gain
            );
        }
        let fit = resp.model.unwrap();
        assert!(!fit.with_phase);
        let bw = truth_bandwidth(d.natural_hz, d.damping);
        assert!((fit.model.bandwidth_hz() / bw - 1.0).abs() < 0.03);
    }
    // The scale factors from the planned amplitude (the table's is exact in the simulation).
    let cal = result.calibration.unwrap();
    assert!((cal.corrected_from_raw - truth.gyro.corrected_from_raw).amax() < 1e-3);
}

/// `memscal simulate` with a dynamic plan writes `table_dps`; `memscal fit` puts the response in
/// `gyroscope.frequency_response` (and the 12 parameters, the plan having no rate steps);
/// `memscal export --format c` carries the bandwidth and delays.
#[test]
fn cli_simulate_fit_export_carry_the_frequency_response() {
    use crate::bin::{json, memscal, p, text};
    let dir = tempfile::tempdir().unwrap();
    let plan = p(&dir, "plan.toml");
    std::fs::write(
        &plan,
        "name = 'table'\n[accelerometer]\nposes = ['+x','-x','+y','-y','+z','-z']\nhold_s = 5.0\n\
         [dynamic]\nmountings = ['+x','+y','+z']\nfrequencies_hz = [80, 1, 20, 0.5, 5, 40]\n\
         amplitude_dps = 150.0\nhold_s = 6.0\n",
    )
    .unwrap();
    let (rec, truth, cal, header) = (
        p(&dir, "rec.csv"),
        p(&dir, "truth.json"),
        p(&dir, "cal.json"),
        p(&dir, "cal.h"),
    );
    let o = memscal(&[
        "simulate",
        "--plan",
        &plan,
        "--rate-hz",
        "800",
        "--seed",
        "4",
        "--out",
        &rec,
        "--truth",
        &truth,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let first = std::fs::read_to_string(&rec).unwrap();
    assert!(first.starts_with("t_s,ax,ay,az,gx,gy,gz,table_dps\n"));
    let o = memscal(&["fit", &rec, "--plan", &plan, "--out", &cal]);
    assert!(o.status.success(), "{}", text(&o));
    let (c, t) = (json(&cal), json(&truth));
    let fr = &c["gyroscope"]["frequency_response"];
    assert_eq!(fr["reference"], "table_dps");
    let freqs: Vec<f64> = fr["frequency_hz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(freqs, vec![0.5, 1.0, 5.0, 20.0, 40.0, 80.0]);
    for i in 0..3 {
        let d = &t["gyroscope_dynamics"]["axes"][i];
        let (tau, fn_hz, zeta) = (
            d["delay_s"].as_f64().unwrap(),
            d["natural_hz"].as_f64().unwrap(),
            d["damping"].as_f64().unwrap(),
        );
        let delay = fr["delay_ms"][i].as_f64().unwrap();
        assert!(
            (delay - tau * 1e3).abs() < 0.1,
            "axis {i}: {delay} ms vs {tau} s"
        );
        let bw = fr["bandwidth_hz"][i].as_f64().unwrap();
        assert!((bw / truth_bandwidth(fn_hz, zeta) - 1.0).abs() < 0.03);
        for (k, f) in freqs.iter().enumerate() {
            let phase = fr["phase_deg"][i][k].as_f64().unwrap();
            assert!((phase - truth_phase_deg(tau, fn_hz, zeta, *f)).abs() < 0.5);
        }
    }
    for i in 0..3 {
        for j in 0..3 {
            let got = c["gyroscope"]["correction_matrix"][i][j].as_f64().unwrap();
            let want = t["gyroscope"]["correction_matrix"][i][j].as_f64().unwrap();
            assert!((got - want).abs() < 1e-3, "T[{i}][{j}] {got} vs {want}");
        }
        let got = c["gyroscope"]["offset"][i].as_f64().unwrap();
        let want = t["gyroscope"]["offset"][i].as_f64().unwrap();
        assert!((got - want).abs() < 2e-3);
    }
    let o = memscal(&["export", &cal, "--format", "c", "--out", &header]);
    assert!(o.status.success(), "{}", text(&o));
    let h = std::fs::read_to_string(&header).unwrap();
    for name in [
        "memscal_gyro_bandwidth_hz[3]",
        "memscal_gyro_delay_s[3]",
        "memscal_gyro_group_delay_s[3]",
    ] {
        assert!(h.contains(name), "{h}");
    }
}

/// The table's rate as a recording column (`table_dps`, empty where absent) and as the text
/// protocol's `table` column.
#[test]
fn table_rate_reads_from_the_recording_and_the_text_protocol() {
    use memscal::io::decode::text::{Column, TextConfig, TextDecoder};
    use memscal::io::decode::Decoder;
    use memscal::io::recording::read_csv;
    let csv = "t_s,ax,ay,az,gx,gy,gz,table_dps\n0,0,0,9.8,0,0,0,12.5\n0.01,0,0,9.8,0,0,0,\n";
    let rec = read_csv(csv.as_bytes(), None).unwrap();
    let t = rec.table_dps.unwrap();
    assert_eq!(t[0], 12.5);
    assert!(t[1].is_nan());
    assert!(
        read_csv("t_s,ax,ay,az,gx,gy,gz\n0,0,0,9.8,0,0,0\n".as_bytes(), None)
            .unwrap()
            .table_dps
            .is_none()
    );
    let cols = Column::parse_map("t,ax,ay,az,gx,gy,gz,table").unwrap();
    assert_eq!(cols[7], Column::Table);
    let mut d = TextDecoder::new(TextConfig {
        columns: Some(cols),
        ..TextConfig::default()
    });
    let mut out = Vec::new();
    d.feed(b"0.5,0,0,9.8,0.1,0,0,-42.25\n", &mut out);
    assert_eq!(out[0].table_dps, Some(-42.25));
    // Without the column the field stays empty.
    let mut d = TextDecoder::new(TextConfig::default());
    let mut out = Vec::new();
    d.feed(b"0,0,9.8,0.1,0,0\n", &mut out);
    assert_eq!(out[0].table_dps, None);
}

/// The gyro-only session: `[dynamic]` and nothing else, each axis up in turn
/// with a one-second still before its oscillations at 0.5–80 Hz.
fn gyro_only_plan() -> Plan {
    Plan::from_toml(
        "name = 'gyro on the table'\n[dynamic]\nmountings = ['+x', '+y', '+z']\n\
         frequencies_hz = [0.5, 1, 2, 5, 10, 20, 40, 80]\namplitude_dps = 100.0\nhold_s = 6.0\n",
    )
    .unwrap()
}

/// A gyro-only session of unit `seed` at 1 kHz, through the library: the result and the truth.
fn gyro_only(seed: u64, config: &SimConfig) -> (DynamicResult, Truth) {
    let plan = gyro_only_plan();
    let truth = Truth::random(seed);
    let dynamics = GyroDynamics::random(seed);
    let rec = simulate_plan_dynamic(&plan, config, truth, &dynamics, seed);
    let input = DynamicInput {
        samples: &rec.samples,
        table_dps: Some(&rec.table_dps),
        rate_hz: RATE_HZ,
    };
    (estimate(&input, &plan).unwrap(), truth)
}

/// The gyro-only plan fits, T and the offsets against the truth (the
/// offsets within 2e-3 rad/s, from the still parts and the oscillations together).
#[test]
fn a_gyro_only_session_fits_with_the_offsets_from_the_oscillations_too() {
    for seed in [31u64, 32, 33] {
        let (r, truth) = gyro_only(seed, &config());
        let cal = r.calibration.expect("all three axes driven");
        let t_err = (cal.corrected_from_raw - truth.gyro.corrected_from_raw).amax();
        let c_err = cal.offset - truth.gyro.offset;
        eprintln!(
            "seed {seed}: T off {t_err:.2e}, offsets off {:.2e} {:.2e} {:.2e} rad/s (1σ {:.1e} {:.1e} {:.1e}), {} parts",
            c_err[0], c_err[1], c_err[2], r.std[9], r.std[10], r.std[11], r.offset_parts.len()
        );
        assert!(t_err < 1e-3, "seed {seed}: T off by {t_err}");
        assert!(c_err.amax() < 2e-3, "seed {seed}: offsets off by {c_err}");
        // Every oscillation reads the offsets, beside the still runs.
        assert_eq!(r.offset_parts.iter().filter(|p| !p.still).count(), 24);
        assert!(r.offset_parts.iter().any(|p| p.still));
    }
}

/// A gyro-only session as a real table runs it: one second still after each mounting, then its
/// eight oscillations (8 s each) back to back with no rest between, the table's rate recorded:
/// 1.5 % of the session is still. Through the library: the result and the truth.
fn short_stills(seed: u64, table: bool) -> (DynamicResult, Truth, DynamicRecord) {
    let mut plan = gyro_only_plan();
    if let Some(d) = plan.dynamic.as_mut() {
        d.hold_s = 8.0;
    }
    let truth = Truth::random(seed);
    let dynamics = GyroDynamics::random(seed);
    let timing = DynamicTiming {
        still_before_s: 1.0,
        rest_between_s: 0.0,
    };
    let rec = simulate_plan_dynamic_timed(&plan, &config(), truth, &dynamics, timing, seed);
    let input = DynamicInput {
        samples: &rec.samples,
        table_dps: table.then_some(&rec.table_dps[..]),
        rate_hz: RATE_HZ,
    };
    (estimate(&input, &plan).unwrap(), truth, rec)
}

/// Stillness does not depend on how much of the session is still: with 1.5 % of it still,
/// the crests of the slow sines are not taken for still parts (they pulled the offsets by
/// 0.03 rad/s), the offsets come within 2e-3 rad/s of the truth, and the
/// oscillations' levels agree with the still runs' (no disagreement reported).
#[test]
fn short_stills_among_back_to_back_oscillations_give_the_offsets() {
    for (seed, table) in [(61u64, true), (62, true), (63, false)] {
        let (r, truth, rec) = short_stills(seed, table);
        let still_s: f64 = rec.samples.len() as f64 / RATE_HZ;
        let cal = r.calibration.expect("all three axes driven");
        let c_err = cal.offset - truth.gyro.offset;
        eprintln!(
            "seed {seed} table {table}: offsets off {:.2e} {:.2e} {:.2e} rad/s (1σ {:.1e} {:.1e} {:.1e}), {} still samples of {still_s:.0} s, agreement z {:?}",
            c_err[0], c_err[1], c_err[2], r.std[9], r.std[10], r.std[11], r.still_samples,
            r.offset_agreement.map(|a| a.map(|a| a.z))
        );
        assert_eq!(r.detection.segments.len(), 24, "{:?}", r.detection.rejected);
        assert!(c_err.amax() < 2e-3, "seed {seed}: offsets off by {c_err}");
        // Only the stills are still: the lead, the second after each mounting, the rests after each
        // mounting's last oscillation.
        assert!(
            r.still_samples > 0 && r.still_samples <= 5 * 1000,
            "{}",
            r.still_samples
        );
        for p in r.offset_parts.iter().filter(|p| p.still) {
            let inside = rec
                .oscillations
                .iter()
                .any(|o| p.start < o.end && o.start < p.end);
            assert!(
                !inside,
                "seed {seed}: a still run {}..{} inside an oscillation",
                p.start, p.end
            );
        }
        assert!(
            r.offset_disagreements(&rec.samples).is_empty(),
            "{:?}",
            r.offset_disagreements(&rec.samples)
        );
    }
}

/// A still run that is not still (a slow drift of the gyro's level there, 0.01 rad/s over
/// it, as a unit nudged during its rest would read) is named: the stills and the oscillations
/// disagree, and the sentence says which part lies farthest off.
#[test]
fn stills_that_disagree_with_the_oscillations_are_named() {
    let (r, _, rec) = short_stills(64, true);
    assert!(r.offset_disagreements(&rec.samples).is_empty());
    let mut plan = gyro_only_plan();
    if let Some(d) = plan.dynamic.as_mut() {
        d.hold_s = 8.0;
    }
    let mut samples = rec.samples.clone();
    // Every still run reads the x channel 0.01 rad/s high: their offsets then disagree with the
    // oscillations' levels by far more than either's 1σ.
    for p in r.offset_parts.iter().filter(|p| p.still) {
        for s in &mut samples[p.start..p.end] {
            s.gyro.x += 0.01;
        }
    }
    let input = DynamicInput {
        samples: &samples,
        table_dps: Some(&rec.table_dps),
        rate_hz: RATE_HZ,
    };
    let shifted = estimate(&input, &plan).unwrap();
    let said = shifted.offset_disagreements(&samples);
    assert_eq!(said.len(), 1, "{said:?}");
    assert!(
        said[0].starts_with("gyro offset x: the still runs read"),
        "{}",
        said[0]
    );
    assert!(said[0].contains("the still run at"), "{}", said[0]);
}

/// The offsets' 1σ is a promise: over held-out units (white noise and quantisation, the
/// simulator's default gyro) the truth lies within 1σ about 68 % and within 2σ about 95 % of
/// the time.
#[test]
fn the_gyro_only_offsets_1_sigma_covers_the_truth() {
    let config = SimConfig {
        rate_hz: RATE_HZ,
        transition_s: 1.0,
        ..SimConfig::default()
    };
    let mut z = Vec::new();
    for seed in 40u64..60 {
        let (r, truth) = gyro_only(seed, &config);
        let cal = r.calibration.unwrap();
        for i in 0..3 {
            z.push(((cal.offset[i] - truth.gyro.offset[i]) / r.std[9 + i]).abs());
        }
    }
    let within = |k: f64| z.iter().filter(|v| **v <= k).count() as f64 / z.len() as f64;
    let worst = z.iter().fold(0.0f64, |a, v| a.max(*v));
    eprintln!(
        "{} offsets: {:.3} within 1σ, {:.3} within 2σ, worst {worst:.2}σ",
        z.len(),
        within(1.0),
        within(2.0)
    );
    // 60 draws: a true 1σ gives 68 ± 6 % within 1σ and 95 ± 3 % within 2σ.
    assert!((0.53..=0.83).contains(&within(1.0)), "{}", within(1.0));
    assert!(within(2.0) >= 0.88, "{}", within(2.0));
    assert!(worst < 4.5, "{worst}");
}

/// At the binary level: `simulate` and `fit` of the gyro-only plan; the file's
/// gyroscope against the truth, its accelerometer marked not calibrated; `apply`, `export`,
/// `report`, `verify` and `history` cope with it.
#[test]
fn cli_a_gyro_only_plan_fits_and_every_command_copes_with_its_file() {
    use crate::bin::{json, memscal, p, text};
    let dir = tempfile::tempdir().unwrap();
    let plan = p(&dir, "plan.toml");
    std::fs::write(&plan, gyro_only_plan().to_toml()).unwrap();
    let [rec, truth, cal, db] =
        ["rec.csv", "truth.json", "cal.json", "h.sqlite"].map(|n| p(&dir, n));
    let o = memscal(&[
        "simulate",
        "--plan",
        &plan,
        "--rate-hz",
        "1000",
        "--seed",
        "6",
        "--out",
        &rec,
        "--truth",
        &truth,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = memscal(&[
        "fit", &rec, "--plan", &plan, "--out", &cal, "--serial", "G-1", "--db", &db,
    ]);
    let said = text(&o);
    assert!(o.status.success(), "{said}");
    assert!(said.contains("accelerometer not calibrated"), "{said}");
    let (c, t) = (json(&cal), json(&truth));
    assert_eq!(c["accelerometer"]["scope"], "not_calibrated");
    assert!(c["accelerometer"]["std"].as_object().unwrap().is_empty());
    assert_eq!(c["gyroscope"]["scope"], "full");
    assert_eq!(c["gyroscope"]["method"], "ft");
    assert!(c["gyroscope"]["frequency_response"]["bandwidth_hz"][2].is_number());
    for i in 0..3 {
        for j in 0..3 {
            let got = c["gyroscope"]["correction_matrix"][i][j].as_f64().unwrap();
            let want = t["gyroscope"]["correction_matrix"][i][j].as_f64().unwrap();
            assert!((got - want).abs() < 1e-3, "T[{i}][{j}] {got} vs {want}");
            let a = c["accelerometer"]["correction_matrix"][i][j]
                .as_f64()
                .unwrap();
            assert_eq!(a, if i == j { 1.0 } else { 0.0 });
        }
        let got = c["gyroscope"]["offset"][i].as_f64().unwrap();
        let want = t["gyroscope"]["offset"][i].as_f64().unwrap();
        assert!((got - want).abs() < 2e-3, "c[{i}] {got} vs {want}");
    }
    // apply: the accelerometer passes through as read, and says so.
    let corrected = p(&dir, "corrected.csv");
    let o = memscal(&["apply", &cal, &rec, "--out", &corrected]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("accelerometer is not calibrated"),
        "{}",
        text(&o)
    );
    let raw = std::fs::read_to_string(&rec).unwrap();
    let out = std::fs::read_to_string(&corrected).unwrap();
    let col = |l: &str, k: usize| l.split(',').nth(k).unwrap().parse::<f64>().unwrap();
    let (r1, o1) = (raw.lines().nth(1).unwrap(), out.lines().nth(1).unwrap());
    for k in 1..=3 {
        assert!((col(r1, k) - col(o1, k)).abs() < 1e-9, "{r1} vs {o1}");
    }
    // export: C marks it; imucal, which cannot, refuses.
    let header = p(&dir, "cal.h");
    let o = memscal(&["export", &cal, "--format", "c", "--out", &header]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(std::fs::read_to_string(&header)
        .unwrap()
        .contains("memscal_accel: NOT CALIBRATED"));
    let o = memscal(&[
        "export",
        &cal,
        "--format",
        "imucal",
        "--out",
        &p(&dir, "i.json"),
    ]);
    assert!(!o.status.success());
    assert!(
        text(&o).contains("accelerometer is not calibrated"),
        "{}",
        text(&o)
    );
    // report: no accelerometer parameters, said in words.
    let html = p(&dir, "unit.html");
    let o = memscal(&["report", &cal, "--out", &html]);
    assert!(o.status.success(), "{}", text(&o));
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("not calibrated by this plan"));
    assert!(!page.contains("NaN"), "a 1σ of nothing is not shown");
    // verify against the same plan: nothing to check, refused (never a PASS of no check).
    let o = memscal(&["verify", &cal, &rec, "--plan", &plan, "--db", &db]);
    assert!(!o.status.success());
    assert!(text(&o).contains("nothing to verify"), "{}", text(&o));
    // history: a second session of the same unit is compared on the gyroscope only (the
    // accelerometer's identity has no 1σ to judge a change by).
    let rec2 = p(&dir, "rec2.csv");
    let o = memscal(&[
        "simulate",
        "--plan",
        &plan,
        "--rate-hz",
        "1000",
        "--seed",
        "7",
        "--unit-seed",
        "6",
        "--out",
        &rec2,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = memscal(&[
        "fit",
        &rec2,
        "--plan",
        &plan,
        "--out",
        &p(&dir, "cal2.json"),
        "--serial",
        "G-1",
        "--db",
        &db,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = memscal(&["history", "G-1", "--db", &db]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(!text(&o).contains("MOVED"), "{}", text(&o));
}
