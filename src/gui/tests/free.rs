//! The wizard's free flow (no fixture, no rate table) driven like a technician would, on the
//! live simulated unit (egui_kittest, no window): the plan choice, the still start, one face
//! after another with the simulated unit's button, a move that clips the gyroscope, Results,
//! Export; the exported calibration against the unit's truth, frame-free.

use crate::calib::core::model::TriadCalibration;
use crate::calib::sim::{SimConfig, SimImu, Truth};
use crate::gui::app::App;
use crate::gui::state::session::FitState;
use crate::gui::state::source::Source;
use crate::gui::state::wizard::Step;
use crate::gui::tests::{click, harness, until};
use crate::io::livesim::LiveSim;
use egui_kittest::kittest::NodeT;
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use nalgebra::{Matrix3, Vector3};

const SPEED: f64 = 60.0;
/// The simulated unit's bias random walks (m/s³/√Hz, rad/s²/√Hz).
const ACCEL_WALK: f64 = 5e-5;
const GYRO_WALK: f64 = 2e-5;

/// A realistic unit: noise, 16-bit quantisation, bias random walk on both triads, 200 Hz.
fn unit(truth: Truth, seed: u64) -> SimImu {
    let mut config = SimConfig::default();
    config.accel.bias_walk = ACCEL_WALK;
    config.gyro.bias_walk = GYRO_WALK;
    SimImu::new(config, truth, seed)
}

/// Connect (the simulated unit), put `imu` in its place, choose the free plan, start it.
fn connect_free(h: &mut Harness<'static, App>, imu: SimImu) {
    click(h, "Connect");
    assert_eq!(h.state().step(), Step::Plan);
    let sim = LiveSim::stepped(imu, SPEED / crate::gui::tests::FPS);
    h.state_mut().session.source = Some(Source::Sim(sim));
    h.get_by_label_contains("By hand (no fixture, no rate table)")
        .click();
    h.step();
    h.step();
    assert!(h.state().settings.plan().unwrap().is_free());
    click(h, "Start the poses");
    assert_eq!(h.state().step(), Step::Poses);
    assert!(h.state().session.plan.is_free());
}

fn windows(a: &App) -> usize {
    a.forms.free.live.as_ref().map_or(0, |l| l.windows.len())
}

/// The hold under way is counted and held for the plan's hold time.
fn held(a: &App, after: usize) -> bool {
    a.forms.free.live.as_ref().is_some_and(|l| {
        l.windows.len() > after && l.hold.is_some_and(|h| h.counted && h.held_s >= 2.0)
    })
}

/// The still start, then faces until the plan's orientations are in; one move clips the
/// gyroscope when `clip` is set.
fn capture_faces(h: &mut Harness<'static, App>, clip: bool) {
    until(h, 30.0, "the still start", |a| {
        a.forms
            .free
            .live
            .as_ref()
            .is_some_and(|l| l.duration_s >= 30.0 && held(a, 0))
    });
    h.get_by_label_contains("Captured: turn it to a new face");
    let mut turns = 0;
    while h
        .state()
        .forms
        .free
        .live
        .as_ref()
        .is_none_or(|l| l.status.orientations <= 24)
    {
        assert!(turns < 45, "{turns} turns");
        let before = windows(h.state());
        let label = if clip && turns == 5 {
            "Flip it too fast"
        } else {
            "Turn the simulated unit to a new face"
        };
        click(h, label);
        turns += 1;
        until(h, 20.0, &format!("face {turns} held"), |a| held(a, before));
        if clip && turns == 6 {
            until(h, 5.0, "the clip", |a| {
                a.forms
                    .free
                    .live
                    .as_ref()
                    .is_some_and(|l| !l.clips.is_empty())
            });
            h.step();
            let named = h.query_all_by_label_contains("saturated");
            assert!(named.count() >= 1, "the clip is not said");
        }
    }
    h.get_by_label_contains("Every planned orientation is captured");
    h.get_by_label_contains("every parameter determined");
    h.get_by_label_contains("Gravity in the holds so far: off 1 g by");
}

fn fit_done(a: &App) -> bool {
    matches!(
        &a.session.fit,
        FitState::Free(crate::gui::state::free::FreeFit::Done(_))
    )
}

fn matrix(v: &serde_json::Value) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| v[i][j].as_f64().unwrap())
}

fn vector(v: &serde_json::Value) -> Vector3<f64> {
    Vector3::from_fn(|i, _| v[i].as_f64().unwrap())
}

/// Sensor-form bias `T⁻¹c`, which no choice of frame changes.
fn sensor_bias(t: &Matrix3<f64>, c: &Vector3<f64>) -> Vector3<f64> {
    t.try_inverse().unwrap() * c
}

/// The fit against the truth, frame-free. The biases wander (a random walk of density `K`): the
/// session's mean wander after `seconds` has σ = K √(seconds/3), allowed four times over.
fn check_against_truth(cal: &serde_json::Value, truth: &Truth, seconds: f64) {
    let wander = |k: f64| 4.0 * k * (seconds / 3.0).sqrt();
    let (ta, ca) = (
        matrix(&cal["accelerometer"]["correction_matrix"]),
        vector(&cal["accelerometer"]["offset"]),
    );
    let (tg, cg) = (
        matrix(&cal["gyroscope"]["correction_matrix"]),
        vector(&cal["gyroscope"]["offset"]),
    );
    let (xa, xg): (&TriadCalibration, &TriadCalibration) = (&truth.accel, &truth.gyro);
    let (xta, xtg) = (xa.corrected_from_raw, xg.corrected_from_raw);
    let metric = (ta.transpose() * ta - xta.transpose() * xta).amax();
    assert!(metric < 1e-3, "accel TᵀT off by {metric:.2e}");
    let db = (sensor_bias(&ta, &ca) - sensor_bias(&xta, &xa.offset)).amax();
    let allowed = 1e-3 + wander(ACCEL_WALK);
    assert!(
        db < allowed,
        "accel T⁻¹c off by {db:.2e} m/s² (allowed {allowed:.1e})"
    );
    let rel = (ta.try_inverse().unwrap() * tg - xta.try_inverse().unwrap() * xtg).amax();
    assert!(rel < 5e-3, "gyro T_a⁻¹T_g off by {rel:.2e}");
    let dg = (sensor_bias(&tg, &cg) - sensor_bias(&xtg, &xg.offset)).amax();
    let allowed = 1e-4 + wander(GYRO_WALK);
    assert!(
        dg < allowed,
        "gyro T⁻¹c off by {dg:.2e} rad/s (allowed {allowed:.1e})"
    );
}

#[test]
fn the_free_flow_on_the_simulated_unit_exports_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let truth = Truth::random(31);
    let mut h = harness(SPEED);
    connect_free(&mut h, unit(truth, 31));
    capture_faces(&mut h, true);
    click(&mut h, "Next: results");
    assert_eq!(h.state().step(), Step::Results);
    until(&mut h, 60.0, "the free fit", fit_done);
    h.step();
    h.step();
    assert!(
        h.state().session.fit_accepted(),
        "{:?}",
        h.state().session.log
    );
    h.get_by_label_contains("PASS: both figures within their limits");
    h.get_by_label_contains("accelerometer's own frame");
    h.get_by_label_contains("Gravity in the still holds, off 1 g by (rms over");
    h.get_by_label_contains("Turns between holds, off the way gravity turned by (rms over");
    // The verdict is shown and never calls this unit's (correctly wired) gyro reversed; an axis
    // the live moves happened to turn little about may be undecided (the moves follow wall time).
    let verdict: Vec<String> = h
        .get_all_by_label_contains("Axis signs")
        .filter_map(|n| n.accesskit_node().value())
        .collect();
    assert!(
        !verdict.is_empty() && verdict.iter().all(|v| !v.contains("wrong way")),
        "{verdict:?}"
    );
    h.get_by_label_contains("Parameters (± 1σ, in the accelerometer's frame)");
    // This unit has no magnetometer: nothing of one is shown.
    assert!(h.query_by_label_contains("Magnetometer").is_none());
    // The clipped flip is dropped and named.
    h.get_by_label_contains("was too fast: gyroscope");
    click(&mut h, "Next: export");
    assert_eq!(h.state().step(), Step::Export);
    h.state_mut().settings.export_dir = dir.path().display().to_string();
    h.step();
    click(&mut h, "Write the files");
    let exported = h.state().session.exported.clone();
    assert_eq!(exported.len(), 4, "{:?}", h.state().session.error);
    let cal: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&exported[0]).unwrap()).unwrap();
    assert_eq!(cal["frame"], "accelerometer");
    assert!(
        cal.get("magnetometer").is_none_or(|m| m.is_null()),
        "{}",
        cal["magnetometer"]
    );
    let figures = &cal["quality"]["free"]["figures"];
    assert!(
        figures["norm_rms_mps2"].as_f64().unwrap() < 5e-3,
        "{figures}"
    );
    assert!(figures["move_rms_deg"].as_f64().unwrap() < 1.0, "{figures}");
    let rec =
        crate::io::recording::read_csv_file(std::path::Path::new(&exported[1]), None).unwrap();
    let seconds = rec.samples.last().unwrap().t_s - rec.samples[0].t_s;
    check_against_truth(&cal, &truth, seconds);
    // The same file `memscal fit --plan free` writes from the recording exported beside it.
    let plan = h.state().session.plan.clone();
    let refit = crate::gui::state::free::fit_free(&rec.samples, &plan).unwrap();
    let report = refit.result.unwrap();
    assert_eq!(rec.samples.len(), refit.samples);
    let t = report.accel.cal.corrected_from_raw;
    let d = (t - matrix(&cal["accelerometer"]["correction_matrix"])).amax();
    assert!(d < 1e-9, "refit of the exported recording off by {d:.2e}");
}

#[test]
fn a_reversed_gyroscope_axis_is_refused_on_results_naming_it() {
    let mut truth = Truth::random(32);
    truth.gyro.corrected_from_raw.row_mut(1).neg_mut();
    let mut h = harness(SPEED);
    connect_free(&mut h, unit(truth, 32));
    capture_faces(&mut h, false);
    click(&mut h, "Next: results");
    until(&mut h, 60.0, "the free fit", fit_done);
    h.step();
    h.step();
    assert!(!h.state().session.fit_accepted());
    h.get_by_label_contains("Calibration refused");
    h.get_by_label_contains("gyroscope y reads reversed relative to the accelerometer");
    assert!(h.query_by_label("Next: export").is_none());
}
