//! Calibration without a fixture (plan kind `free`): the truth of simulated free sessions
//! recovered in frame-free form, a reversed gyroscope axis refused, and imu_tk's hand-held
//! session fitted, judged by an independent still-window detector.

use memscal::calib::core::model::TriadCalibration;
use memscal::calib::core::samples::Sample;
use memscal::calib::estimate::quality::Limits;
use memscal::calib::free::accel::{self, MeanReading};
use memscal::calib::free::gyro::{self, Dropped};
use memscal::calib::free::sim::{simulate_free, FreeSim};
use memscal::calib::free::still::{still_windows, StillWindow};
use memscal::calib::free::{self, FreeRefusal, FreeReport};
use memscal::calib::plan::{Detection, FreePlan};
use memscal::calib::sim::Truth;
use nalgebra::{Matrix3, Vector3};

const DATA: &str = "../shared/data";

fn fit_sim(sim: &FreeSim, truth: Truth, seed: u64) -> Result<FreeReport, Vec<FreeRefusal>> {
    let s = simulate_free(sim, truth, seed);
    let plan = sim.plan();
    let w = still_windows(&s.samples, sim.config.rate_hz, &plan, &Detection::default());
    free::fit(
        &s.samples,
        sim.config.rate_hz,
        &w,
        &plan,
        sim.config.gravity,
        &Limits::default(),
    )
}

fn inv(m: &Matrix3<f64>) -> Matrix3<f64> {
    m.try_inverse().unwrap()
}

/// The frame-free comparison of a fit with the truth, as the issue judges it.
fn check_frame_free(r: &FreeReport, truth: &Truth, what: &str) {
    let (ta, tg) = (
        r.accel.cal.corrected_from_raw,
        r.gyro.cal.corrected_from_raw,
    );
    let (xa, xg) = (
        truth.accel.corrected_from_raw,
        truth.gyro.corrected_from_raw,
    );
    let metric = (ta.transpose() * ta - xa.transpose() * xa).amax();
    assert!(metric < 5e-4, "{what}: TᵀT off by {metric:.2e}");
    // Sensor form T⁻¹c (= −b): a 150 µg/√Hz unit over 24 windows, to about a milli-g.
    let b = (inv(&ta) * r.accel.cal.offset - inv(&xa) * truth.accel.offset).amax();
    assert!(b < 0.01, "{what}: T⁻¹c off by {b:.2e} m/s²");
    let rel = (inv(&ta) * tg - inv(&xa) * xg).amax();
    assert!(rel < 3e-3, "{what}: T_a⁻¹T_g off by {rel:.2e}");
    let gb = (r.gyro.cal.bias().unwrap() - truth.gyro.bias().unwrap()).amax();
    assert!(
        gb < 0.02f64.to_radians(),
        "{what}: gyro bias off by {:.3} °/s",
        gb.to_degrees()
    );
    assert!(ta.determinant() > 0.0 && tg.determinant() > 0.0);
}

/// Several units, each with noise, 16-bit quantisation, bias random walk on both triads and a
/// shaking hand; the accelerometer's upper-triangular result within 4σ of the truth rotated into
/// its frame.
#[test]
fn free_sessions_recover_the_truth_frame_free() {
    for seed in [1u64, 2, 3, 4] {
        let truth = Truth::random(seed);
        let r = fit_sim(&FreeSim::default(), truth, seed).unwrap();
        check_frame_free(&r, &truth, &format!("seed {seed}"));
        assert!(r.rejections.is_empty(), "{:?}", r.rejections);
        assert!(r.dropped.is_empty(), "{:?}", r.dropped);
        // The truth in the accelerometer's frame: T = Q R with R upper triangular.
        let qr = truth.accel.corrected_from_raw.qr();
        let signs = Matrix3::from_diagonal(&qr.r().diagonal().map(f64::signum));
        let want_t = signs * qr.r();
        let want_c = signs * qr.q().transpose() * truth.accel.offset;
        let got = &r.accel_estimate;
        for (k, (i, j)) in [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]
            .into_iter()
            .enumerate()
        {
            let z = (got.cal.corrected_from_raw[(i, j)] - want_t[(i, j)]).abs() / r.accel.std[k];
            assert!(z < 4.0, "seed {seed}: T[{i}][{j}] off by {z:.1}σ");
        }
        // The offset walks during the session (bias random walk K): the fit gives its mean over
        // the session, which differs from the starting value by K·√(T/3) (1σ of the mean of a
        // Wiener process over T), beside the fit's own 1σ.
        let sim = FreeSim::default();
        let span_s = r.windows.last().unwrap().end as f64 / sim.config.rate_hz;
        let walk = sim.config.accel.bias_walk * (span_s / 3.0).sqrt();
        for i in 0..3 {
            let sigma = r.accel.std[6 + i].hypot(walk);
            let z = (got.cal.offset[i] - want_c[i]).abs() / sigma;
            assert!(z < 4.0, "seed {seed}: c[{i}] off by {z:.1}σ");
        }
    }
}

/// A move that saturates the gyroscope (a fast flip on a ±300 °/s unit) is dropped and named;
/// the rest still give the truth.
#[test]
fn a_clipped_move_is_dropped_and_named() {
    let mut sim = FreeSim {
        fast_move: Some(7),
        ..FreeSim::default()
    };
    sim.config.gyro.full_scale = 300f64.to_radians();
    let truth = Truth::random(31);
    let r = fit_sim(&sim, truth, 31).unwrap();
    assert_eq!(r.dropped.len(), 1, "{:?}", r.dropped);
    let Dropped::Clipped { number, .. } = r.dropped[0] else {
        panic!("{:?}", r.dropped)
    };
    // Move 8 leads into the 8th orientation, from window 8 (the still start is window 1).
    assert_eq!(number, 8, "{}", r.dropped[0]);
    let said = r.dropped[0].to_string();
    assert!(said.contains("clips") && said.contains("dropped"), "{said}");
    assert!(
        r.warnings.iter().any(|w| w.contains("clips")),
        "{:?}",
        r.warnings
    );
    check_frame_free(&r, &truth, "clipped session");
}

/// Each gyroscope axis wired reversed is refused by name; no reversed fit is ever accepted.
#[test]
fn a_reversed_gyro_axis_is_refused_in_a_free_session() {
    for k in 0..3 {
        let mut truth = Truth::random(40 + k as u64);
        truth.gyro.corrected_from_raw.row_mut(k).neg_mut();
        let refusals = fit_sim(&FreeSim::default(), truth, 40 + k as u64).unwrap_err();
        let axis = ['x', 'y', 'z'][k];
        let named: Vec<char> = refusals
            .iter()
            .filter_map(|r| match r {
                FreeRefusal::Reversed(rev) => Some(rev.axis),
                _ => None,
            })
            .collect();
        assert_eq!(named, [axis], "axis {axis}: {refusals:?}");
        let said = refusals[0].to_string();
        assert!(
            said.contains(&format!("gyroscope {axis} reads reversed")),
            "{said}"
        );
    }
}

/// imu_tk's Xsens session in SI units from the nominal sensitivities of the data's README.
fn imu_tk() -> Vec<Sample> {
    let read = |name: &str| -> Vec<[f64; 4]> {
        std::fs::read_to_string(format!("{DATA}/imu_tk/{name}"))
            .unwrap()
            .lines()
            .filter_map(|l| {
                let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
                (v.len() == 4).then(|| [v[0], v[1], v[2], v[3]])
            })
            .collect()
    };
    let (acc, gyr) = (read("xsens_acc.mat"), read("xsens_gyro.mat"));
    let si = |r: &[f64; 4], per: [f64; 3]| Vector3::from_fn(|k, _| (r[k + 1] - 32768.0) / per[k]);
    acc.iter()
        .zip(&gyr)
        .map(|(a, g)| Sample {
            t_s: a[0],
            accel: si(a, [415.0, 413.0, 415.0]),
            gyro: si(g, [4778.0, 4758.0, 4766.0]),
        })
        .collect()
}

/// Still windows found independently of memscal's detector: at least two seconds in which
/// every sample's accelerometer reading stays within 0.05 m/s² of the median over the half
/// second around it, and the gyroscope within 0.02 rad/s of the still start's median.
fn independent_windows(samples: &[Sample], rate_hz: f64) -> Vec<StillWindow> {
    let half = (0.25 * rate_hz) as usize;
    let start = &samples[..(40.0 * rate_hz) as usize];
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let bias = Vector3::from_fn(|k, _| median(&mut start.iter().map(|s| s.gyro[k]).collect()));
    let quiet: Vec<bool> = (0..samples.len())
        .map(|i| {
            let (lo, hi) = (i.saturating_sub(half), (i + half).min(samples.len()));
            let part = &samples[lo..hi];
            let m = Vector3::from_fn(|k, _| median(&mut part.iter().map(|s| s.accel[k]).collect()));
            part.iter()
                .all(|s| (s.accel - m).norm() < 0.05 && (s.gyro - bias).norm() < 0.02)
        })
        .collect();
    let mut out = Vec::new();
    let mut begin = None;
    for (i, &q) in quiet.iter().chain([false].iter()).enumerate() {
        match (q, begin) {
            (true, None) => begin = Some(i),
            (false, Some(s)) => {
                if (i - s) as f64 >= 2.0 * rate_hz {
                    out.push(StillWindow::of(samples, s, i));
                }
                begin = None;
            }
            _ => {}
        }
    }
    out
}

fn judge(
    samples: &[Sample],
    windows: &[StillWindow],
    accel: &TriadCalibration,
    gyro: &TriadCalibration,
) -> free::Figures {
    let dirs: Vec<Vector3<f64>> = windows
        .iter()
        .map(|w| accel.apply(&w.accel.mean).normalize())
        .collect();
    let (moves, _) = gyro::moves(samples, windows, &dirs, 10.0);
    free::figures(samples, 100.0, windows, &moves, accel, gyro, 9.81744)
}

/// imu_tk's session with `--plan free`, judged on windows memscal's detector did not pick: both
/// figures far better than the nominal sensitivities give, and near what the data's own noise
/// allows (window means of 0.1–0.5 mg; gyro white noise integrated over a move of a few
/// seconds, plus its offset drift, some tenths of a degree).
#[test]
fn imu_tk_session_fits_with_plan_free() {
    let samples = imu_tk();
    let plan = FreePlan::default();
    let windows = still_windows(&samples, 100.0, &plan, &Detection::default());
    let r = free::fit(
        &samples,
        100.0,
        &windows,
        &plan,
        9.81744,
        &Limits::default(),
    )
    .unwrap();
    assert!(r.rejections.is_empty(), "{:?}", r.rejections);
    assert!(r.windows.len() >= 30, "{} windows", r.windows.len());
    let judged = independent_windows(&samples, 100.0);
    assert!(judged.len() >= 25, "{} independent windows", judged.len());
    let ours = judge(&samples, &judged, &r.accel.cal, &r.gyro.cal);
    let nominal = judge(
        &samples,
        &judged,
        &TriadCalibration::identity(),
        &TriadCalibration::identity(),
    );
    assert!(ours.moves >= 20, "{ours:?}");
    assert!(ours.norm_rms_mps2 < 0.002, "{ours:?} (nominal {nominal:?})");
    assert!(
        ours.norm_rms_mps2 < 0.1 * nominal.norm_rms_mps2,
        "{ours:?} vs {nominal:?}"
    );
    assert!(ours.move_rms_deg < 0.8, "{ours:?} (nominal {nominal:?})");
    assert!(
        ours.move_rms_deg < 0.5 * nominal.move_rms_deg,
        "{ours:?} vs {nominal:?}"
    );
    // The gyroscope's scale needs no nominal sensitivity: from counts it comes out the same.
    let counts: Vec<Sample> = samples
        .iter()
        .map(|s| Sample {
            gyro: s.gyro.component_mul(&Vector3::new(4778.0, 4758.0, 4766.0)),
            ..*s
        })
        .collect();
    let windows = still_windows(&counts, 100.0, &plan, &Detection::default());
    let rc = free::fit(&counts, 100.0, &windows, &plan, 9.81744, &Limits::default()).unwrap();
    // The same gyroscope in counts: T_counts = T_SI · diag(1 / nominal).
    let nominal = Matrix3::from_diagonal(&Vector3::new(4778.0, 4758.0, 4766.0));
    let t_si = rc.gyro.cal.corrected_from_raw * nominal;
    let d = (t_si - r.gyro.cal.corrected_from_raw).amax();
    assert!(d < 1e-6, "{t_si} vs {}", r.gyro.cal.corrected_from_raw);
    assert!((rc.figures.move_rms_deg - r.figures.move_rms_deg).abs() < 1e-6);
}

/// On imu_tk's real session the windows' norms scatter far more than their
/// noise explains, so the misfit, not each window's noise, sets the weights: the norm rms over
/// the windows is no worse than the unweighted fit of the same windows (which minimises
/// exactly that figure), on memscal's windows and on the independent detector's.
#[test]
fn imu_tk_norms_are_no_worse_than_the_unweighted_fit() {
    let samples = imu_tk();
    let plan = FreePlan::default();
    let windows = still_windows(&samples, 100.0, &plan, &Detection::default());
    let g = 9.81744;
    let r = free::fit(&samples, 100.0, &windows, &plan, g, &Limits::default()).unwrap();
    assert!(r.accel.chi2_dof > 5.0, "χ²/dof {}", r.accel.chi2_dof);
    println!(
        "χ²/dof {:.1}, misfit {:.5} m/s²",
        r.accel.chi2_dof, r.accel.misfit_mps2
    );
    assert!(r.accel.misfit_mps2 > 0.0);
    let equal: Vec<MeanReading> = r
        .windows
        .iter()
        .map(|w| MeanReading {
            mean: w.accel.mean,
            cov: Matrix3::identity() * 1e-6,
        })
        .collect();
    let flat = accel::fit(&equal, g).unwrap();
    let rms = |cal: &TriadCalibration, ws: &[StillWindow]| {
        let s: f64 = ws
            .iter()
            .map(|w| (cal.apply(&w.accel.mean).norm() - g).powi(2))
            .sum();
        (s / ws.len() as f64).sqrt()
    };
    let (ours, unweighted) = (rms(&r.accel.cal, &r.windows), rms(&flat.cal, &r.windows));
    println!(
        "memscal's {} windows: {ours:.6} m/s² (unweighted {unweighted:.6})",
        r.windows.len()
    );
    assert!(
        ours <= 1.01 * unweighted,
        "{ours:.6} vs unweighted {unweighted:.6} m/s²"
    );
    let judged = independent_windows(&samples, 100.0);
    let (ours, unweighted) = (rms(&r.accel.cal, &judged), rms(&flat.cal, &judged));
    println!(
        "independent {} windows: {ours:.6} m/s² (unweighted {unweighted:.6})",
        judged.len()
    );
    assert!(
        ours <= 1.02 * unweighted,
        "{ours:.6} vs unweighted {unweighted:.6} m/s²"
    );
}

/// The command line on imu_tk's count files: `--plan free` without `--gyro-scale`, the two
/// figures printed and in the file's quality block, `frame: accelerometer`.
#[test]
fn imu_tk_count_files_fit_from_the_command_line() {
    use crate::bin::{memscal, p, text};
    let dir = tempfile::tempdir().unwrap();
    let out = p(&dir, "cal.json");
    let o = memscal(&[
        "fit",
        "--format",
        "imu_tk",
        "--accel",
        &format!("{DATA}/imu_tk/xsens_acc.mat"),
        "--gyro",
        &format!("{DATA}/imu_tk/xsens_gyro.mat"),
        "--plan",
        "free",
        "--gravity",
        "9.81744",
        "--out",
        &out,
    ]);
    let said = text(&o);
    assert!(o.status.success(), "{said}");
    assert!(said.contains("rms |corrected mean accel| − g"), "{said}");
    assert!(
        said.contains("gyroscope counts per rad/s found from the moves"),
        "{said}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v["frame"], "accelerometer");
    let fig = &v["quality"]["free"]["figures"];
    assert!(fig["norm_rms_mps2"].as_f64().unwrap() < 0.002, "{fig}");
    assert!(fig["move_rms_deg"].as_f64().unwrap() < 0.8, "{fig}");
    // The file reads back and applies like any other.
    let applied = p(&dir, "applied.csv");
    let rec = p(&dir, "rec.csv");
    let o = memscal(&[
        "simulate",
        "--plan",
        "free",
        "--rate-hz",
        "100",
        "--out",
        &rec,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = memscal(&["apply", &out, &rec, "--out", &applied]);
    assert!(o.status.success(), "{}", text(&o));
}

/// `simulate --plan free` and `fit --plan free --segments auto` end to end, against the truth
/// file the simulator writes.
#[test]
fn simulate_and_fit_free_from_the_command_line() {
    use crate::bin::{memscal, p, text};
    let dir = tempfile::tempdir().unwrap();
    let (rec, truth, cal) = (
        p(&dir, "rec.csv"),
        p(&dir, "truth.json"),
        p(&dir, "cal.json"),
    );
    let o = memscal(&[
        "simulate",
        "--plan",
        "free",
        "--rate-hz",
        "100",
        "--seed",
        "9",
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
    let read = |path: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
    };
    let (t, c) = (read(&truth), read(&cal));
    let mat = |v: &serde_json::Value| Matrix3::from_fn(|i, j| v[i][j].as_f64().unwrap());
    let (ta, xa) = (
        mat(&c["accelerometer"]["correction_matrix"]),
        mat(&t["accelerometer"]["correction_matrix"]),
    );
    let (tg, xg) = (
        mat(&c["gyroscope"]["correction_matrix"]),
        mat(&t["gyroscope"]["correction_matrix"]),
    );
    assert!((ta.transpose() * ta - xa.transpose() * xa).amax() < 5e-4);
    assert!((inv(&ta) * tg - inv(&xa) * xg).amax() < 3e-3);
    assert_eq!(c["frame"], "accelerometer");
    // A --segments file has no meaning for a free plan.
    let o = memscal(&[
        "fit",
        &rec,
        "--plan",
        "free",
        "--segments",
        "parts",
        "--out",
        &cal,
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("--segments auto"), "{}", text(&o));
}

/// The gyroscope's printed 1σ is a promise too: over many simulated units, `T_g`'s entries (the
/// truth turned into the fit's accelerometer frame) fall within 1σ and 2σ about as often as a
/// normal error would.
#[test]
fn gyro_one_sigma_covers_the_truth() {
    let (mut in1, mut in2, mut all) = (0usize, 0usize, 0usize);
    for seed in 100..130u64 {
        let truth = Truth::random(seed);
        let r = fit_sim(&FreeSim::default(), truth, seed).unwrap();
        // The fit's frame: T_a = Q R, corrected_fit = Qᵀ corrected_truth.
        let qr = truth.accel.corrected_from_raw.qr();
        let signs = Matrix3::from_diagonal(&qr.r().diagonal().map(f64::signum));
        let q = qr.q() * signs;
        let want = q.transpose() * truth.gyro.corrected_from_raw;
        let got = r.gyro.cal.corrected_from_raw;
        for i in 0..3 {
            for j in 0..3 {
                let z = (got[(i, j)] - want[(i, j)]).abs() / r.gyro.t_std[(i, j)];
                in1 += usize::from(z <= 1.0);
                in2 += usize::from(z <= 2.0);
                all += 1;
            }
        }
    }
    let (f1, f2) = (in1 as f64 / all as f64, in2 as f64 / all as f64);
    assert!((0.55..=0.85).contains(&f1), "within 1σ: {f1:.3}");
    assert!((0.88..=1.0).contains(&f2), "within 2σ: {f2:.3}");
}
