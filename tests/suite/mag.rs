//! The magnetometer against the simulator's truth: judged 9-axis hand sessions from
//! the command line (`simulate --plan free --mag`, `fit --plan free --segments auto`), a
//! mag-only recording with `--plan mag`, and the 1σ of every parameter tested for coverage.

use memscal::calib::core::samples::Samples;
use memscal::calib::estimate::quality::Limits;
use memscal::calib::free::sim::{simulate_free, FreeSim};
use memscal::calib::free::still::still_windows;
use memscal::calib::free::{self, FreeReport};
use memscal::calib::mag::{self, MagFit, MagSettings};
use memscal::calib::plan::Detection;
use memscal::calib::sim::mag::{clip_readings, MagSim};
use memscal::calib::sim::Truth;
use nalgebra::Matrix3;

fn unit_det(w: &Matrix3<f64>) -> Matrix3<f64> {
    w / w.determinant().cbrt()
}

/// A simulated 9-axis hand session of `seed` at `rate_hz`, its operator and magnetometer as
/// `shape` makes them, and its free fit: the magnetometer's truth, the unit's, the samples and
/// the free fit.
pub fn hand_session(
    seed: u64,
    rate_hz: f64,
    shape: impl Fn(&mut FreeSim, &mut MagSim),
) -> (MagSim, Truth, Samples, FreeReport) {
    let (m, truth, samples, sim) = simulate(seed, rate_hz, shape);
    let plan = sim.plan();
    let w = still_windows(&samples, rate_hz, &plan, &Detection::default());
    let r = free::fit(&samples, rate_hz, &w, &plan, 9.80665, &Limits::default()).unwrap();
    (m, truth, samples, r)
}

/// The samples of [`hand_session`] without its fit, and the operator.
fn simulate(
    seed: u64,
    rate_hz: f64,
    shape: impl Fn(&mut FreeSim, &mut MagSim),
) -> (MagSim, Truth, Samples, FreeSim) {
    let mut sim = FreeSim::default();
    sim.config.rate_hz = rate_hz;
    let mut m = MagSim::random(seed, 2.0);
    shape(&mut sim, &mut m);
    sim.config.mag = Some(m.clone());
    let truth = Truth::random(seed);
    let s = simulate_free(&sim, truth, seed);
    (m, truth, s.samples, sim)
}

/// A judged session of `seed` at `rate_hz`, fitted: the free fit, then the magnetometer.
fn session(seed: u64, rate_hz: f64) -> (MagSim, Truth, FreeReport, MagFit) {
    let (m, truth, samples, r) = hand_session(seed, rate_hz, |_, _| ());
    let mw = mag::windows::from_still(&r.windows, &r.accel.cal);
    let fit = mag::fit(&samples, &mw, &MagSettings::default()).unwrap();
    (m, truth, r, fit)
}

/// A 48 µT field on a chip clipped at ±30 µT: each axis sits at the range's end in a good part
/// of the attitudes. The fit leaves those samples out and either refuses the magnetometer, naming
/// the levels, or gets the hard iron right within 3σ (and its 1σ honest).
#[test]
fn a_clipped_magnetometer_is_refused_or_right_within_three_sigma() {
    let (mut refused, mut fitted) = (0, 0);
    for (seed, full_scale) in [
        (41u64, 30.0),
        (42, 30.0),
        (43, 30.0),
        (44, 55.0),
        (45, 55.0),
        (46, 55.0),
    ] {
        let (m, _, mut samples, r) = hand_session(seed, 50.0, |_, _| ());
        let n = clip_readings(&mut samples, full_scale);
        assert!(n > samples.len() / 20, "seed {seed}: only {n} clipped");
        let mw = mag::windows::from_still(&r.windows, &r.accel.cal);
        match mag::fit(&samples, &mw, &MagSettings::default()) {
            Err(e) => {
                let said = e.to_string();
                println!("seed {seed}: refused: {said}");
                assert!(said.contains("full scale"), "{said}");
                refused += 1;
            }
            Ok(fit) => {
                let z = (fit.hard_iron - m.hard_iron).component_div(&fit.hard_iron_std);
                println!(
                    "seed {seed}: b off by {:.3} µT, {:.2}σ; {} clipped",
                    (fit.hard_iron - m.hard_iron).amax(),
                    z.amax(),
                    fit.clipped
                );
                assert!(z.amax() < 3.0, "seed {seed}: b off by {z} σ");
                assert!(!fit.clip_levels.is_empty() && fit.clipped > 0);
                assert!(fit.warnings.iter().any(|w| w.contains("full scale")));
                fitted += 1;
            }
        }
    }
    println!("clipped: {refused} refused, {fitted} fitted");
    assert!(
        fitted > 0,
        "every clipped session refused: the fitting branch is not tested"
    );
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

/// Each parameter's 1σ is a promise: over many simulated units (36), `|error| / 1σ` of `W`'s
/// cells (the truth in the fit's frame, at the convention's scale `det W = 1`), of `b` and of
/// the inclination is ≤ 1 and ≤ 2 about as often as a normal error's (68 %, 95 %). The field's
/// magnitude has no 1σ: the data do not determine it.
#[test]
fn magnetometer_one_sigma_covers_the_truth() {
    let mut z: [Vec<f64>; 3] = Default::default();
    for seed in 200..236u64 {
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
        assert_eq!(fit.field_std, None, "seed {seed}: a 1σ for the field");
        // No drift in these units: its test's level is 0.1 %.
        let found = fit.iron_drift.is_some_and(|d| d.found());
        assert!(!found, "seed {seed}: a drift found: {:?}", fit.iron_drift);
    }
    for (name, zs) in ["soft iron", "hard iron", "inclination"].iter().zip(&z) {
        let n = zs.len() as f64;
        let f1 = zs.iter().filter(|v| v.abs() <= 1.0).count() as f64 / n;
        let f2 = zs.iter().filter(|v| v.abs() <= 2.0).count() as f64 / n;
        let worst = zs.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        println!("{name}: within 1σ {f1:.3}, within 2σ {f2:.3} of {n}, worst {worst:.2}σ");
        // The windows' correlation in time widens the inclination's 1σ where none is (τ read
        // from two dozen residuals): conservative there.
        let high = if *name == "inclination" { 0.90 } else { 0.80 };
        assert!((0.58..=high).contains(&f1), "{name}: within 1σ {f1:.3}");
        assert!((0.91..=1.0).contains(&f2), "{name}: within 2σ {f2:.3}");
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
    // No --field-ut: the scale is the convention's, and the field carries no 1σ.
    assert_eq!(m["scale"], "unit_determinant");
    assert!(m["std"].get("field_ut").is_none(), "{}", m["std"]);
    assert!(text(&o).contains("det W = 1"), "{}", text(&o));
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
/// soft iron, its norm rms no worse than the Li & Griffiths fit of the same points (but for the
/// noise's own share of the norm, which the adjusted least squares leaves in); with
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
    assert_eq!(m["scale"], "given_field");
    assert!(m["std"].get("field_ut").is_none(), "{}", m["std"]);
    assert_eq!(c["accelerometer"]["scope"], "not_calibrated");
    let (rms, alg) = (
        m["quality"]["norm_rms_ut"].as_f64().unwrap(),
        m["quality"]["algebraic_norm_rms_ut"].as_f64().unwrap(),
    );
    // The adjusted least squares leaves the noisy readings' norm at `F + s²/F` on average (the
    // noise's own share, 0.15²/48 µT here), where a plain norm fit would have pulled it to `F`.
    assert!(
        rms <= alg + 0.15 * 0.15 / 48.0,
        "norm fit {rms} µT, Li & Griffiths {alg} µT"
    );
    assert!(rms < 0.2, "{rms}");
    // A mag-only recording cannot feed a free plan: said, with what to do.
    let o = memscal(&["fit", &rec, "--plan", "free", "--out", &cal]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("--plan mag"), "{}", text(&o));
}

/// The true heading error of a correction over a session's still windows: each window's
/// corrected field, in the unit's body, against true north about true up (both from noise-free
/// runs of the same session with a field pointing north, then down), its rms about the mean.
/// `to_body` takes the corrected field into the body (the fit's frame is the truth's turned).
fn true_heading_rms(
    samples: &Samples,
    r: &FreeReport,
    (north, down): (&Samples, &Samples),
    corr: &dyn Fn(&nalgebra::Vector3<f64>) -> nalgebra::Vector3<f64>,
) -> f64 {
    let mean = |s: &Samples, a: usize, b: usize| {
        let xs: Vec<_> = s.mags(a..b).filter_map(|x| x.get()).collect();
        xs.iter().sum::<nalgebra::Vector3<f64>>() / xs.len().max(1) as f64
    };
    let errs: Vec<f64> = r
        .windows
        .iter()
        .map(|w| {
            let (n, d) = (mean(north, w.start, w.end), mean(down, w.start, w.end));
            let up = -d.normalize();
            let n = (n - up * up.dot(&n)).normalize();
            let e = n.cross(&up);
            let v = corr(&mean(samples, w.start, w.end));
            v.dot(&e).atan2(v.dot(&n)).to_degrees()
        })
        .collect();
    let m = errs.iter().sum::<f64>() / errs.len() as f64;
    (errs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / errs.len() as f64).sqrt()
}

/// A correction of a raw reading.
type Correction<'a> = dyn Fn(&nalgebra::Vector3<f64>) -> nalgebra::Vector3<f64> + 'a;

/// A fit's correction into the body: its accelerometer frame is the truth's turned by `Qᵀ`.
fn body_of(f: &MagFit, q: nalgebra::Matrix3<f64>) -> Box<Correction<'_>> {
    match f.frame {
        mag::MagFrame::Accelerometer => Box::new(move |x| q * f.apply(x)),
        mag::MagFrame::Magnetometer => Box::new(move |x| f.apply(x)),
    }
}

/// A noise-free, iron-free magnetometer whose field points along `dip_deg` below north: its
/// readings are the body's north (0°) or down (90°) exactly.
fn probe(field_dip_deg: f64) -> MagSim {
    MagSim {
        field_ut: 1.0,
        dip_deg: field_dip_deg,
        noise_ut: 0.0,
        ..MagSim::default()
    }
}

/// Hand sessions memscal's judged ones are not: a cloud with gaps (few faces), fast moves, a chip
/// its maker calibrated already, and a magnet standing near (the field bent by a few µT that
/// changes as the unit turns in the hand). Checked on heading against the gyroscope on moves it
/// was not fitted on, the calibration is never worse than the raw readings on the true heading
/// and no worse than the ellipsoid fit alone, or it is declined with the reason.
#[test]
fn a_magnetometer_calibration_never_makes_the_heading_worse() {
    use memscal::calib::sim::mag::Magnet;
    use nalgebra::{Matrix3, Vector3};
    type Shape = fn(&mut FreeSim, &mut MagSim);
    let kinds: [(&str, Shape); 6] = [
        ("gaps (12 faces)", |f, _| f.poses = 12),
        ("fast moves", |f, _| {
            f.poses = 14;
            f.move_s = 0.8;
        }),
        ("factory calibrated, 12 faces", |f, m| {
            f.poses = 12;
            m.hard_iron = Vector3::new(0.4, -0.3, 0.2);
            m.distortion =
                Matrix3::new(1.004, 0.002, 0.0, 0.002, 0.997, -0.001, 0.0, -0.001, 1.002);
        }),
        ("a magnet standing near", |f, m| {
            f.poses = 16;
            for k in 0..12 {
                let t = 20.0 + 6.0 * k as f64;
                let s = if k % 2 == 0 { 1.0 } else { -1.0 };
                m.magnets.push(Magnet {
                    start_s: t,
                    duration_s: 9.0,
                    peak_ut: Vector3::new(4.0 * s, -3.0, 2.5 * s),
                });
            }
        }),
        ("judged", |_, _| ()),
        ("factory calibrated in place, a magnet near", |f, m| {
            f.poses = 12;
            m.hard_iron = Vector3::new(0.2, -0.1, 0.1);
            m.distortion = Matrix3::identity();
            for k in 0..12 {
                let t = 20.0 + 6.0 * k as f64;
                let s = if k % 2 == 0 { 1.0 } else { -1.0 };
                m.magnets.push(Magnet {
                    start_s: t,
                    duration_s: 9.0,
                    peak_ut: Vector3::new(4.0 * s, -3.0, 2.5 * s),
                });
            }
        }),
    ];
    let mut declined = 0;
    for (name, shape) in kinds {
        for seed in [61u64, 62] {
            let (_, truth, samples, r) = hand_session(seed, 50.0, shape);
            let probe_run = |dip: f64| {
                simulate(seed, 50.0, |f, g| {
                    shape(f, g);
                    *g = probe(dip);
                })
                .2
            };
            let (north, down) = (probe_run(0.0), probe_run(90.0));
            let qr = truth.accel.corrected_from_raw.qr();
            let signs = Matrix3::from_diagonal(&qr.r().diagonal().map(f64::signum));
            let q = qr.q() * signs;
            let probes = (&north, &down);
            let raw = true_heading_rms(&samples, &r, probes, &|x| *x);
            let mw = mag::windows::from_still(&r.windows, &r.accel.cal);
            let plain = mag::fit(&samples, &mw, &MagSettings::default())
                .map(|f| true_heading_rms(&samples, &r, probes, &*body_of(&f, q)));
            match mag::fit_checked(&samples, &mw, &MagSettings::default(), &r.gyro.cal) {
                Ok(f) => {
                    let got = true_heading_rms(&samples, &r, probes, &*body_of(&f, q));
                    let h = f.heading.as_ref();
                    println!(
                        "{name} seed {seed}: true heading rms {got:.3}° ({:?}), raw {raw:.3}°, ellipsoid alone {plain:.3?}; held out {:.3?}° vs raw {:.3?}°; gaps {:.1} %",
                        f.shape,
                        h.map(|h| h.held_out_deg),
                        h.map(|h| h.raw_deg),
                        f.motioncal.gaps_pct
                    );
                    assert!(
                        got <= raw,
                        "{name} seed {seed}: {got}° worse than raw {raw}°"
                    );
                    if let Ok(p) = plain {
                        assert!(
                            got <= 1.1 * p + 0.05,
                            "{name} seed {seed}: {got}° worse than the ellipsoid's {p}°"
                        );
                    }
                }
                Err(e) => {
                    println!("{name} seed {seed}: declined: {e}; raw {raw:.3}°, ellipsoid alone {plain:.3?}");
                    assert!(
                        matches!(
                            e,
                            mag::MagError::WorseThanRaw { .. } | mag::MagError::NoShapeHolds
                        ),
                        "{name} seed {seed}: {e}"
                    );
                    declined += 1;
                }
            }
        }
    }
    // A factory-calibrated chip with a magnet near: the ellipsoid alone is worse than the raw
    // readings (8.8° against 6.6° on seed 61), and the check declines.
    assert!(declined >= 1, "no session declined");
}

/// What [`near_face_coverage`] gathers over its units.
#[derive(Default)]
struct Coverage {
    /// `|error| / 1σ` of each unit's inclination.
    incl: Vec<f64>,
    /// Of each axis of each unit's hard iron (against the hard iron the session averages).
    iron: Vec<f64>,
    /// Of each axis of the hard iron's drift, against the truth's own linear trend over the
    /// session's samples (the simulator's curve fitted by a line).
    drift: Vec<f64>,
    /// Units fitted.
    units: usize,
    /// Units whose fit models the drift.
    modelled: usize,
    /// Units whose drift is found (its F test passed) and said.
    kept: usize,
}

/// The true hard iron's mean over `samples` and its least-squares slope in time, µT/s.
fn true_iron_trend(
    m: &MagSim,
    samples: &Samples,
) -> (nalgebra::Vector3<f64>, nalgebra::Vector3<f64>) {
    let n = samples.len() as f64;
    let t_mid = samples.iter().map(|s| s.t_s).sum::<f64>() / n;
    let mean = samples
        .iter()
        .map(|s| m.hard_iron_at(s.t_s))
        .sum::<nalgebra::Vector3<f64>>()
        / n;
    let (num, den) = samples
        .iter()
        .fold((nalgebra::Vector3::zeros(), 0.0), |(v, d), s| {
            let dt = s.t_s - t_mid;
            (v + (m.hard_iron_at(s.t_s) - mean) * dt, d + dt * dt)
        });
    (mean, num / den)
}

/// `|error| / 1σ` of the inclination, of each axis of the hard iron (against the hard iron the
/// session averages: its drift's mean over the samples) and of the drift where kept, over the
/// hand sessions of `seeds` at 25 Hz, a hand that goes on from the face it holds (each face
/// 35–70° from the last, in 5 s moves), the magnetometer as `mag` makes it.
fn near_face_coverage(seeds: std::ops::Range<u64>, mag: impl Fn(u64, &mut MagSim)) -> Coverage {
    let mut c = Coverage::default();
    for seed in seeds {
        let (m, _, samples, r) = hand_session(seed, 25.0, |s, m| {
            s.move_s = 5.0;
            s.turn_deg = 70.0;
            mag(seed, m);
        });
        let mw = mag::windows::from_still(&r.windows, &r.accel.cal);
        let Ok(fit) = mag::fit(&samples, &mw, &MagSettings::default()) else {
            continue;
        };
        let (Some(i), Some(s)) = (fit.inclination_deg, fit.inclination_std) else {
            continue;
        };
        c.units += 1;
        c.incl.push((i - m.dip_deg) / s);
        let (mean, slope) = true_iron_trend(&m, &samples);
        c.iron
            .extend((0..3).map(|k| (fit.hard_iron[k] - mean[k]) / fit.hard_iron_std[k]));
        if let Some(d) = fit.iron_drift {
            c.modelled += 1;
            c.kept += usize::from(d.found());
            assert_eq!(
                fit.warnings.iter().any(|w| w.contains("hard iron drifted")),
                d.found(),
                "seed {seed}: {:?}",
                fit.warnings
            );
            c.drift
                .extend((0..3).map(|k| (d.rate[k] - slope[k]) / d.rate_std[k]));
        }
        assert_eq!(fit.field_std, None, "seed {seed}: a 1σ for the field");
    }
    c
}

/// Within 1σ, within 2σ and the worst `|z|` of `z`, said under `name`, and whether they cover: at
/// least 62 % and 93 %, none beyond 4.5σ.
fn covers(name: &str, z: &[f64]) -> bool {
    let frac = |t: f64| z.iter().filter(|x| x.abs() <= t).count() as f64 / z.len() as f64;
    let worst = z.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let (f1, f2) = (frac(1.0), frac(2.0));
    println!(
        "{name}: within 1σ {f1:.3}, within 2σ {f2:.3} of {}, worst {worst:.2}σ",
        z.len()
    );
    f1 >= 0.62 && f2 >= 0.93 && worst <= 4.5
}

/// A hand that goes on from the face it holds (each face 35–70° from the last, in 5 s moves)
/// at 25 Hz, with 0.25 µT of noise correlated over 0.1 s (a chip's own filter) and a hard iron
/// that moves by 1.5 µT as the chip warms (300 s): neighbouring still windows see near attitudes
/// and near errors, so their dip residuals agree, and the cloud has 35–60 % gaps. The
/// inclination's 1σ covers (at least 62 % within 1σ, 93 % within 2σ, none beyond 4.5σ over 60
/// units): without the windows' correlation in time 55.9 % and 88.1 %; with it, but the norm's
/// correlation counted only as a number of independent samples (no blocks in time), 66.1 % and
/// 89.8 %. The hard iron's (against its mean over the session) covers with its drift in the
/// model ([`mag::drift`]: 54 % / 80 %, worst 4.3σ with one hard iron for the session), the drift
/// is kept on nearly every unit, and the drift found is the truth's linear trend within its 1σ.
#[test]
fn the_inclinations_one_sigma_covers_on_slow_correlated_hand_sessions() {
    let c = near_face_coverage(300..360, |seed, m| {
        m.noise_ut = 0.25;
        m.drift.noise_corr_s = 0.1;
        let dir = nalgebra::Vector3::new((seed as f64).sin(), (seed as f64 * 1.7).cos(), 0.5);
        m.drift.iron_drift_ut = dir.normalize() * 1.5;
    });
    assert!(c.units >= 55, "only {} units fitted", c.units);
    println!("drift found on {} of {} units", c.kept, c.units);
    let iron = covers("hard iron, drifting", &c.iron);
    let drift = covers("the drift against the truth's trend", &c.drift);
    assert!(covers("inclination", &c.incl));
    assert!(iron, "the hard iron's 1σ does not cover its drift");
    assert_eq!(c.modelled, c.units, "the drift not modelled on every unit");
    assert!(
        4 * c.kept >= c.units,
        "drift found on {} of {}",
        c.kept,
        c.units
    );
    assert!(drift, "the drift found is not the truth's");
}

/// The same near faces and correlated noise without the hard iron's drift: the hard iron's 1σ
/// and the inclination's cover over 60 units, and no drift is found where there is none more
/// often than its test's level (0.1 %) says: at most once in the 60.
#[test]
fn the_hard_irons_one_sigma_covers_on_correlated_near_face_sessions() {
    let c = near_face_coverage(300..360, |_, m| {
        m.noise_ut = 0.25;
        m.drift.noise_corr_s = 0.1;
    });
    let (a, b) = (
        covers("inclination, correlated", &c.incl),
        covers("hard iron, correlated", &c.iron),
    );
    println!("drift kept on {} of {} units without one", c.kept, c.units);
    assert!(a && b, "the 1σ does not cover");
    assert!(
        c.kept <= 1,
        "a drift found on {} of {} drift-free units",
        c.kept,
        c.units
    );
}

/// The same near faces with white noise of 0.5 µT, no drift: the norm fit's errors-in-variables
/// bias grows as the noise's variance (the plain norm fit: 30 % within 1σ, 63 % within 2σ, 7σ),
/// and the adjusted least squares ([`mag::debias`]) leaves none: the hard iron's 1σ covers over
/// 40 units, and no drift is found.
#[test]
fn the_hard_irons_one_sigma_covers_on_noisy_near_face_sessions() {
    let c = near_face_coverage(400..440, |_, m| m.noise_ut = 0.5);
    assert!(c.iron.len() >= 110, "only {} units fitted", c.units);
    assert!(covers("hard iron, 0.5 µT white", &c.iron));
    assert!(
        c.kept <= 1,
        "a drift found on {} of {} drift-free units",
        c.kept,
        c.units
    );
}
