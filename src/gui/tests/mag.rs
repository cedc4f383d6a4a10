//! The magnetometer in the wizard, driven like a technician on the wizard's own
//! simulated unit (the one Connect opens, with [`sim_mag`]'s magnetometer): the coverage
//! sphere and MotionCal's figures on the hand-held page moving toward passing as the unit
//! turns, the fit on Results, and the exported file's `magnetometer` block against the
//! simulator's truth within the tolerances of `tests/suite/mag.rs`.

use crate::calib::sim::Truth;
use crate::gui::app::App;
use crate::gui::state::free::FreeFit;
use crate::gui::state::free_mag::{judged, sim_mag, Judged};
use crate::gui::state::session::FitState;
use crate::gui::state::wizard::Step;
use crate::gui::tests::{click, harness, until};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use nalgebra::{Matrix3, Vector3};

const SPEED: f64 = 60.0;

fn unit_det(w: &Matrix3<f64>) -> Matrix3<f64> {
    w / w.determinant().cbrt()
}

fn matrix(v: &serde_json::Value) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| v[i][j].as_f64().unwrap_or(f64::NAN))
}

fn vector(v: &serde_json::Value) -> Vector3<f64> {
    Vector3::from_fn(|i, _| v[i].as_f64().unwrap_or(f64::NAN))
}

/// The live gaps figure (100 % before there is a live fit).
fn gaps(a: &App) -> f64 {
    a.forms
        .free
        .live
        .as_ref()
        .and_then(|l| l.mag.as_ref())
        .and_then(|m| m.figures)
        .map_or(100.0, |f| f.gaps_pct)
}

fn live_judged(a: &App) -> Option<[Judged; 4]> {
    let live = a.forms.free.live.as_ref()?.mag.as_ref()?;
    live.figures.as_ref().map(judged)
}

fn held(a: &App, after: usize) -> bool {
    a.forms.free.live.as_ref().is_some_and(|l| {
        l.windows.len() > after && l.hold.is_some_and(|h| h.counted && h.held_s >= 2.0)
    })
}

fn orientations(a: &App) -> usize {
    a.forms
        .free
        .live
        .as_ref()
        .map_or(0, |l| l.status.orientations)
}

/// Connect the wizard's own simulated unit, choose the free plan and hold the still start.
fn start(h: &mut Harness<'static, App>) {
    click(h, "Connect");
    assert_eq!(h.state().step(), Step::Plan);
    h.get_by_label_contains("By hand (no fixture, no rate table)")
        .click();
    h.step();
    h.step();
    click(h, "Start the poses");
    assert_eq!(h.state().step(), Step::Poses);
    until(h, 30.0, "the still start", |a| {
        a.forms
            .free
            .live
            .as_ref()
            .is_some_and(|l| l.duration_s >= 30.0 && held(a, 0))
    });
}

/// Faces until the plan's orientations are in: the live gaps figure after each.
fn turn_faces(h: &mut Harness<'static, App>) -> Vec<f64> {
    let mut trail = vec![gaps(h.state())];
    while orientations(h.state()) <= 24 {
        assert!(trail.len() < 45, "{} turns", trail.len());
        let before = h
            .state()
            .forms
            .free
            .live
            .as_ref()
            .map_or(0, |l| l.windows.len());
        click(h, "Turn the simulated unit to a new face");
        until(h, 20.0, "the face held", |a| held(a, before));
        trail.push(gaps(h.state()));
    }
    trail
}

/// The exported file's `magnetometer` block against the simulated unit's truth: `T_a⁻¹ W`
/// (scale- and frame-free) within 3e-3, `b` within 0.3 µT, the inclination within 0.2°, the
/// field the sensor's own scale reads within 0.5 %.
fn check_block(cal: &serde_json::Value, truth: &Truth) {
    let m = &cal["magnetometer"];
    assert_eq!(m["frame"], "accelerometer", "{m}");
    let sim = sim_mag();
    let (w, b) = sim.correction();
    let ta = matrix(&cal["accelerometer"]["correction_matrix"]);
    let ta_inv = ta.try_inverse().unwrap_or_else(Matrix3::zeros);
    let truth_inv = truth
        .accel
        .corrected_from_raw
        .try_inverse()
        .unwrap_or_else(Matrix3::zeros);
    let got = unit_det(&(ta_inv * matrix(&m["soft_iron"])));
    let want = unit_det(&(truth_inv * w));
    let dw = (got - want).amax();
    assert!(dw < 3e-3, "T_a⁻¹W off by {dw:.2e}: {got} vs {want}");
    let db = (vector(&m["hard_iron"]) - b).amax();
    assert!(db < 0.3, "hard iron off by {db:.3} µT");
    let incl = m["inclination_deg"].as_f64().unwrap_or(f64::NAN);
    assert!((incl - sim.dip_deg).abs() < 0.2, "inclination {incl}°");
    // det W = 1: the field the truth's W reads, over its mean scale.
    let field = sim.field_ut / w.determinant().cbrt();
    let got = m["field_ut"].as_f64().unwrap_or(f64::NAN);
    assert!(
        (got / field - 1.0).abs() < 5e-3,
        "field {got} vs {field} µT"
    );
    println!(
        "magnetometer against the truth: T_a⁻¹W {dw:.2e}, b {db:.3} µT, inclination {:.3}°, field {:.3} µT",
        incl - sim.dip_deg,
        got - field
    );
    let dips = m["quality"]["window_dips_deg"]
        .as_array()
        .map_or(0, Vec::len);
    assert!(dips >= 20, "{dips} windows' dips");
}

#[test]
fn the_magnetometer_fills_its_sphere_passes_and_exports_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(SPEED);
    start(&mut h);
    // Still: the field points one way, the sphere nearly empty.
    h.get_by_label_contains("Magnetometer: turn the unit through every attitude");
    let trail = turn_faces(&mut h);
    let last = trail.last().copied().unwrap_or(f64::NAN);
    assert!(trail[0] > 90.0, "gaps {trail:?}");
    assert!(trail[3] > last + 30.0, "gaps {trail:?}");
    let quarter = trail.len() / 4;
    assert!(
        trail[quarter] > trail[3 * quarter],
        "gaps do not fall: {trail:?}"
    );
    println!("live gaps after each face, %: {trail:?}");
    let rows = live_judged(h.state()).expect("the live figures");
    assert!(rows.iter().all(Judged::pass), "{rows:?} (gaps {trail:?})");
    h.get_by_label_contains("All four figures within MotionCal's limits");
    h.get_by_label_contains("MotionCal magnitude variance");
    click(&mut h, "Next: results");
    assert_eq!(h.state().step(), Step::Results);
    until(&mut h, 60.0, "the free fit", |a| {
        matches!(&a.session.fit, FitState::Free(FreeFit::Done(_)))
    });
    h.step();
    h.step();
    assert!(
        h.state().session.fit_accepted(),
        "{:?}",
        h.state().session.log
    );
    h.get_by_label_contains("Magnetometer: MotionCal's four figures within their limits");
    // The field's strength is the normalisation's number, not a measurement, as `fit` says.
    h.get_by_label_contains("Magnetometer fitted: field strength not measured");
    h.get_by_label_contains("inclination (dip)");
    h.get_by_label_contains("Dip per hold about the fitted");
    click(&mut h, "Next: export");
    h.state_mut().settings.export_dir = dir.path().display().to_string();
    h.step();
    click(&mut h, "Write the files");
    let exported = h.state().session.exported.clone();
    assert_eq!(exported.len(), 4, "{:?}", h.state().session.error);
    let text = std::fs::read_to_string(&exported[0]).unwrap_or_default();
    let cal: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
    check_block(&cal, &Truth::random(1));
    // The recording carries the field, and `memscal fit --plan free` of it gives the same block.
    let rec = crate::io::recording::read_csv_file(std::path::Path::new(&exported[1]), None)
        .expect("the exported recording");
    assert!(rec.samples.readings().all(|s| s.mag.is_some()));
    let plan = h.state().session.plan.clone();
    let refit = crate::gui::state::free::fit_free(&rec.samples, &plan).expect("a refit");
    let mag = refit.mag.expect("a magnetometer").fit.expect("its fit");
    let d = (mag.soft_iron - matrix(&cal["magnetometer"]["soft_iron"])).amax();
    assert!(d < 1e-9, "refit of the exported recording off by {d:.2e}");
    verify_six_poses_checks_the_field(&mut h, &exported[0]);
}

/// The Verify step on six poses of the same simulated unit checks the file's magnetometer
/// block on the capture's field, as `memscal verify` does: its norm (and, the block aligned to
/// the accelerometer, its dip) within tolerance, written with the other checks.
fn verify_six_poses_checks_the_field(h: &mut Harness<'static, App>, calibration: &str) {
    use crate::calib::verify::CheckKind;
    // The technician checks the calibration by hand on the six-pose fixture: Verify's quick
    // check, which for a calibration by hand is the fixture's six poses.
    click(h, "7 Verify");
    assert_eq!(h.state().step(), Step::Verify);
    h.state_mut().settings.verify_path = calibration.to_string();
    h.step();
    click(h, "Quick check: the six poses only");
    assert_eq!(
        h.state().step(),
        Step::Poses,
        "{:?}",
        h.state().session.error
    );
    crate::gui::tests::capture_poses(h, &crate::calib::core::axis::SignedAxis::ALL);
    click(h, "Next: verification");
    assert_eq!(h.state().step(), Step::Verify);
    let v = h.state().session.verify.as_ref().expect("a verification");
    let result = v.result.clone().expect("its result");
    let field: Vec<_> = result
        .checks
        .iter()
        .filter(|c| matches!(c.kind, CheckKind::MagNormRms | CheckKind::MagDipRms))
        .collect();
    assert!(
        field
            .iter()
            .any(|c| matches!(c.kind, CheckKind::MagNormRms)),
        "no magnetometer check in {:#?}",
        result.checks
    );
    assert!(field.iter().all(|c| c.pass), "{field:#?}");
    assert!(result.passed(), "{:#?}", result.failures());
    let saved: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(v.saved_to()).expect("the verification file"),
    )
    .expect("its JSON");
    assert_eq!(
        saved["checks"].as_array().map(|c| c.len()),
        Some(result.checks.len())
    );
}
