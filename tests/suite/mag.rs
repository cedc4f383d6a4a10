//! The magnetometer (issue 25) against the simulator's truth: judged 9-axis hand sessions from
//! the command line (`simulate --plan free --mag`, `fit --plan free --segments auto`), a
//! mag-only recording with `--plan mag`, and the 1σ of every parameter tested for coverage.

use memscal::calib::estimate::quality::Limits;
use memscal::calib::free::sim::{simulate_free, FreeSim};
use memscal::calib::free::still::still_windows;
use memscal::calib::free::{self, FreeReport};
use memscal::calib::mag::{self, MagFit, MagSettings};
use memscal::calib::plan::Detection;
use memscal::calib::sim::mag::MagSim;
use memscal::calib::sim::Truth;
use nalgebra::Matrix3;

fn unit_det(w: &Matrix3<f64>) -> Matrix3<f64> {
    w / w.determinant().cbrt()
}

/// A judged session of `seed` at `rate_hz`, fitted: the free fit, then the magnetometer.
fn session(seed: u64, rate_hz: f64) -> (MagSim, Truth, FreeReport, MagFit) {
    let mut sim = FreeSim::default();
    sim.config.rate_hz = rate_hz;
    let m = MagSim::random(seed, 2.0);
    sim.config.mag = Some(m.clone());
    let truth = Truth::random(seed);
    let s = simulate_free(&sim, truth, seed);
    let plan = sim.plan();
    let w = still_windows(&s.samples, rate_hz, &plan, &Detection::default());
    let r = free::fit(&s.samples, rate_hz, &w, &plan, 9.80665, &Limits::default()).unwrap();
    let mw = mag::windows::from_still(&r.windows, &r.accel.cal);
    let fit = mag::fit(&s.samples, &mw, &MagSettings::default()).unwrap();
    (m, truth, r, fit)
}

/// The truth of `W` in the fit's accelerometer frame (`T_a = Q R`: the fit's frame is `Qᵀ` of
/// the truth's), at the fit's own scale (its field over the true 48 µT).
fn truth_in_fit_frame(m: &MagSim, truth: &Truth, fit: &MagFit) -> Matrix3<f64> {
    let qr = truth.accel.corrected_from_raw.qr();
    let signs = Matrix3::from_diagonal(&qr.r().diagonal().map(f64::signum));
    let q = qr.q() * signs;
    q.transpose() * m.correction().0 * (fit.field_ut / m.field_ut)
}

/// The judged figures on simulated hand sessions, one seed after another: the norm's
/// rms within 1.15× its noise floor, every still window's dip within 0.15°, `T_a⁻¹ W`
/// (scale-free, frame-free) within 3e-3, `b` within 0.3 µT, the inclination within 0.2°.
#[test]
fn hand_sessions_meet_the_judged_figures() {
    for seed in [1u64, 2, 3, 4] {
        let (m, truth, r, fit) = session(seed, 100.0);
        let (w, b) = m.correction();
        let ta = r.accel.cal.corrected_from_raw;
        let got = unit_det(&(ta.try_inverse().unwrap() * fit.soft_iron));
        let want = unit_det(&(truth.accel.corrected_from_raw.try_inverse().unwrap() * w));
        let dw = (got - want).amax();
        let db = (fit.hard_iron - b).amax();
        let di = (fit.inclination_deg.unwrap() - m.dip_deg).abs();
        let dip = fit
            .window_dips_deg
            .iter()
            .map(|d| (d - m.dip_deg).abs())
            .fold(0.0, f64::max);
        let floor = 0.15 * fit.field_ut / m.field_ut * (w.norm_squared() / 3.0).sqrt();
        let ratio = fit.norm_rms_ut / floor;
        println!(
            "seed {seed}: W {dw:.2e}, b {db:.3} µT, inclination {di:.3}°, worst window dip {dip:.3}°, norm rms {ratio:.3}× floor, turn {:.2}°",
            fit.rotation_deg
        );
        assert!(dw < 3e-3 && db < 0.3 && di < 0.2 && dip < 0.15 && ratio < 1.15);
        // An ellipsoid fit alone leaves the chip's turn: its symmetric W, in the
        // accelerometer's frame as it stands, misses the dip by about the turn.
        assert!(
            fit.warnings.iter().all(|w| !w.contains("scatters")),
            "{:?}",
            fit.warnings
        );
    }
}

/// Each parameter's 1σ is a promise: over many simulated units, `|error| / 1σ` of `W`'s cells
/// (the truth in the fit's frame), of `b` and of the inclination is ≤ 1 and ≤ 2 about as often
/// as a normal error's.
#[test]
fn magnetometer_one_sigma_covers_the_truth() {
    let mut z: [Vec<f64>; 3] = Default::default();
    for seed in 200..224u64 {
        let (m, truth, _, fit) = session(seed, 50.0);
        let want = truth_in_fit_frame(&m, &truth, &fit);
        for i in 0..3 {
            for j in 0..3 {
                z[0].push((fit.soft_iron[(i, j)] - want[(i, j)]) / fit.soft_iron_std[(i, j)]);
            }
            z[1].push((fit.hard_iron[i] - m.hard_iron[i]) / fit.hard_iron_std[i]);
        }
        let incl = fit.inclination_deg.unwrap() - m.dip_deg;
        z[2].push(incl / fit.inclination_std.unwrap());
    }
    for (name, zs) in ["soft iron", "hard iron", "inclination"].iter().zip(&z) {
        let n = zs.len() as f64;
        let f1 = zs.iter().filter(|v| v.abs() <= 1.0).count() as f64 / n;
        let f2 = zs.iter().filter(|v| v.abs() <= 2.0).count() as f64 / n;
        println!("{name}: within 1σ {f1:.3}, within 2σ {f2:.3} of {n}");
        assert!((0.5..=0.88).contains(&f1), "{name}: within 1σ {f1:.3}");
        assert!((0.85..=1.0).contains(&f2), "{name}: within 2σ {f2:.3}");
    }
}

/// From the command line: a 9-axis free session with a magnet passing, fitted with `--plan free
/// --segments auto`, and its file's `magnetometer` block against the truth file; `apply` writes
/// corrected `mx,my,mz` whose norm is the field; the C header carries it.
#[test]
fn simulate_and_fit_a_nine_axis_session_from_the_command_line() {
    use crate::bin::{memscal, p, text};
    let dir = tempfile::tempdir().unwrap();
    let (rec, truth, cal, fixed, header) = (
        p(&dir, "rec.csv"),
        p(&dir, "truth.json"),
        p(&dir, "cal.json"),
        p(&dir, "fixed.csv"),
        p(&dir, "cal.h"),
    );
    let o = memscal(&[
        "simulate",
        "--plan",
        "free",
        "--mag",
        "--magnet",
        "--rate-hz",
        "100",
        "--seed",
        "5",
        "--out",
        &rec,
        "--truth",
        &truth,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = memscal(&[
        "fit",
        &rec,
        "--plan",
        "free",
        "--segments",
        "auto",
        "--out",
        &cal,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("magnet or a tool passing"),
        "{}",
        text(&o)
    );
    let read = |path: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
    };
    let (t, c) = (read(&truth), read(&cal));
    let mat = |v: &serde_json::Value| Matrix3::from_fn(|i, j| v[i][j].as_f64().unwrap());
    let m = &c["magnetometer"];
    assert_eq!(m["frame"], "accelerometer");
    let got = unit_det(
        &(mat(&c["accelerometer"]["correction_matrix"])
            .try_inverse()
            .unwrap()
            * mat(&m["soft_iron"])),
    );
    let want = unit_det(
        &(mat(&t["accelerometer"]["correction_matrix"])
            .try_inverse()
            .unwrap()
            * mat(&t["magnetometer"]["soft_iron"])),
    );
    assert!((got - want).amax() < 3e-3, "{got} vs {want}");
    for i in 0..3 {
        let d = m["hard_iron"][i].as_f64().unwrap()
            - t["magnetometer"]["hard_iron"][i].as_f64().unwrap();
        assert!(d.abs() < 0.3, "hard iron {i} off by {d} µT");
    }
    let incl = m["inclination_deg"].as_f64().unwrap();
    assert!((incl - 62.0).abs() < 0.2, "{incl}");
    let outliers = m["quality"]["outliers"].as_array().unwrap();
    assert_eq!(outliers.len(), 1, "{outliers:?}");
    let start = outliers[0]["start_s"].as_f64().unwrap();
    assert!((34.9..36.5).contains(&start), "{start}");
    // apply: the corrected field's norm is the field, away from the magnet.
    let o = memscal(&["apply", &cal, &rec, "--out", &fixed]);
    assert!(o.status.success(), "{}", text(&o));
    let out = std::fs::read_to_string(&fixed).unwrap();
    let mut lines = out.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let (t_col, mx) = (col("t_s"), col("mx"));
    let field = m["field_ut"].as_f64().unwrap();
    let errs: Vec<f64> = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse::<f64>().unwrap())
                .collect::<Vec<_>>()
        })
        .filter(|v| !(34.0..38.0).contains(&v[t_col]))
        .map(|v| (v[mx] * v[mx] + v[mx + 1] * v[mx + 1] + v[mx + 2] * v[mx + 2]).sqrt() - field)
        .collect();
    let rms = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt();
    assert!(rms < 0.2, "corrected norm rms {rms} µT");
    let o = memscal(&["export", &cal, "--format", "c", "--out", &header]);
    assert!(o.status.success(), "{}", text(&o));
    let h = std::fs::read_to_string(&header).unwrap();
    assert!(h.contains("memscal_mag_soft_iron[3][3]") && h.contains("memscal_mag_hard_iron[3]"));
}

/// A mag-only recording (`t_s,mx,my,mz`) with `--plan mag`: the magnetometer alone, symmetric
/// soft iron, its norm rms no worse than the Li & Griffiths fit of the same points; with
/// `--field-ut` the corrected norm is the field given.
#[test]
fn a_mag_only_recording_fits_with_plan_mag() {
    use crate::bin::{memscal, p, text};
    let dir = tempfile::tempdir().unwrap();
    let (rec, truth, cal) = (
        p(&dir, "mag.csv"),
        p(&dir, "truth.json"),
        p(&dir, "cal.json"),
    );
    let o = memscal(&[
        "simulate",
        "--plan",
        "mag",
        "--rate-hz",
        "50",
        "--seed",
        "7",
        "--out",
        &rec,
        "--truth",
        &truth,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(std::fs::read_to_string(&rec)
        .unwrap()
        .starts_with("t_s,mx,my,mz\n"));
    let o = memscal(&[
        "fit",
        &rec,
        "--plan",
        "mag",
        "--field-ut",
        "48",
        "--out",
        &cal,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&cal).unwrap()).unwrap();
    let m = &c["magnetometer"];
    assert_eq!(m["frame"], "magnetometer");
    assert_eq!(m["field_ut"].as_f64(), Some(48.0));
    assert_eq!(c["accelerometer"]["scope"], "not_calibrated");
    let (rms, alg) = (
        m["quality"]["norm_rms_ut"].as_f64().unwrap(),
        m["quality"]["algebraic_norm_rms_ut"].as_f64().unwrap(),
    );
    assert!(rms <= alg, "norm fit {rms} µT, Li & Griffiths {alg} µT");
    assert!(rms < 0.2, "{rms}");
    // A mag-only recording cannot feed a free plan: said, with what to do.
    let o = memscal(&["fit", &rec, "--plan", "free", "--out", &cal]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("--plan mag"), "{}", text(&o));
}
