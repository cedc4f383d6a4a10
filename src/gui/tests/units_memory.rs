//! The wizard's memory over a long session: every sample in the capture's recording, a
//! bounded tail in memory, and the fit, the export and the noise figures of every sample.

use super::*;
use crate::gui::state::samples::Samples;

/// At most this many samples stay in memory in these tests (twice it between two trims).
const BOUND: usize = 2000;

fn recorded_app(
    out: &std::path::Path,
    root: &std::path::Path,
    speed: f64,
) -> Harness<'static, App> {
    let st = Settings {
        export_dir: out.display().to_string(),
        unit_serial: "SN-MEM".into(),
        record_history: false,
        ..Settings::default()
    };
    let app = App::new(st, speed).with_recovery(root.to_path_buf());
    let mut h = harness_of(app, speed, 900.0);
    h.state_mut().session.samples = Samples::new().with_bound(BOUND);
    h
}

/// The most samples held in memory at any frame while `done` waits.
fn until_held(
    h: &mut Harness<'static, App>,
    secs: f64,
    what: &str,
    mut done: impl FnMut(&App) -> bool,
) -> usize {
    let mut most = 0;
    until(h, secs, what, |a| {
        most = most.max(a.session.samples.held_len());
        done(a)
    });
    most
}

#[test]
fn a_recorded_calibration_holds_a_bounded_tail_and_exports_every_sample_to_the_truth() {
    let (root, out) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let mut h = recorded_app(out.path(), root.path(), 60.0);
    connect_and_plan(&mut h);
    capture_poses(&mut h, &SignedAxis::ALL);
    click(&mut h, "Next: gyroscope");
    click(&mut h, "Run the remaining steps");
    let most = until_held(&mut h, 90.0, "every rate step", |a| {
        a.session.rates_complete()
    });
    until(&mut h, 20.0, "the table stopped", |a| {
        !a.session.table_turning()
    });
    h.step();
    let n = h.state().session.samples.len();
    assert!(most < 2 * BOUND + 1000, "{most} samples held");
    assert!(n > 10 * most, "{n} samples, {most} held");
    click(&mut h, "Next: results");
    fit(&mut h);
    assert!(
        h.state().session.fit_accepted(),
        "{:?}",
        h.state().session.log
    );
    click(&mut h, "Next: export");
    click(&mut h, "Write the files");
    let exported = h.state().session.exported.clone();
    assert_eq!(exported.len(), 4, "{:?}", h.state().session.error);
    // The calibration is the simulated unit's truth.
    let cal: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&exported[0]).unwrap()).unwrap();
    let truth = Truth::random(1);
    for (name, t) in [("accelerometer", truth.accel), ("gyroscope", truth.gyro)] {
        for i in 0..3 {
            for j in 0..3 {
                let got = cal[name]["correction_matrix"][i][j].as_f64().unwrap();
                let want = t.corrected_from_raw[(i, j)];
                assert!(
                    (got - want).abs() < 3e-4,
                    "{name} T[{i}][{j}] {got} vs {want}"
                );
            }
        }
    }
    // The raw file holds every sample of the fit, not memory's tail.
    let raw =
        crate::io::recording::read_csv_file(std::path::Path::new(&exported[1]), None).unwrap();
    assert!(
        raw.samples.len() >= n,
        "{} of {n} samples exported",
        raw.samples.len()
    );
}

#[test]
fn a_long_noise_hold_holds_a_bounded_tail_and_its_figures_are_of_the_whole_hold() {
    let (root, out) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let mut h = recorded_app(out.path(), root.path(), 60.0);
    click(&mut h, "Connect");
    click(&mut h, "Noise first: a long still hold");
    h.state_mut().forms.noise.target_min = 3.0;
    click(&mut h, "Start the hold");
    let most = until_held(&mut h, 60.0, "the hold to end at its length", |a| {
        !a.forms.noise.is_holding()
    });
    let n = h.state().session.samples.len();
    assert!(most < 2 * BOUND + 1000, "{most} samples held");
    assert!(n > 5 * most, "{n} samples, {most} held");
    // The figures at the end are of the whole hold, read back from the recording.
    until(&mut h, 60.0, "the curves over 3 min", |a| {
        a.forms.noise.result.as_ref().is_some_and(|c| {
            c.samples as f64 / c.rate_hz > 170.0 && c.channels.iter().all(|r| r.is_ok())
        })
    });
    let spec = crate::calib::sim::SimConfig::default();
    let c = h.state().forms.noise.result.as_ref().unwrap();
    for (ch, r) in c.channels.iter().enumerate() {
        let want = if ch < 3 {
            spec.accel.noise_density
        } else {
            spec.gyro.noise_density
        } / 2f64.sqrt();
        let got = r.as_ref().unwrap().1.white.clone().unwrap().value;
        assert!(
            (got / want - 1.0).abs() < 0.1,
            "channel {ch}: N {got:e} vs {want:e}"
        );
    }
}
