//! The Noise step driven like a technician would (egui_kittest, no window): a long still hold
//! on the simulated unit, a recording with a random walk, and the curves set as the
//! calibration's 1σ. Apart from `tests.rs`, to keep each file under 1,000 lines.

use crate::calib::sim::Truth;
use crate::gui::state::session::FitState;
use crate::gui::state::wizard::Step;
use crate::gui::tests::*;
use egui_kittest::kittest::Queryable;

#[test]
fn the_noise_step_reads_the_simulated_units_white_noise_and_writes_both_files() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(60.0);
    h.state_mut().settings.export_dir = dir.path().join("noise").display().to_string();
    click(&mut h, "Connect");
    click(&mut h, "Noise first: a long still hold");
    assert_eq!(h.state().step(), Step::Noise);
    h.state_mut().forms.noise.target_min = 3.0;
    click(&mut h, "Start the hold");
    // Three simulated minutes, then curves computed over (nearly) all of them.
    until(&mut h, 60.0, "the curves over 3 min", |a| {
        a.forms.noise.result.as_ref().is_some_and(|c| {
            c.samples as f64 / c.rate_hz > 170.0 && c.channels.iter().all(|r| r.is_ok())
        })
    });
    // The hold ends by itself at its set length: no Stop is needed.
    until(&mut h, 60.0, "the hold to end at its length", |a| {
        !a.forms.noise.is_holding()
    });
    h.step();
    assert!(h.query_by_label("Stop the hold").is_none());
    h.get_by_label("Start the hold");
    // The simulator's white noise, one-sided per √Hz, is the Allan N times √2 (plus a little
    // quantisation): each axis within 10 %.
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
    h.get_by_label("N");
    click(&mut h, "Write noise.json and Kalibr's imu.yaml");
    let written = h.state().forms.noise.written.clone();
    let written = written.unwrap_or_else(|| panic!("{:?}", h.state().forms.noise.error));
    let kalibr = written.kalibr.clone().expect("Kalibr's file");
    // The simulated unit has no bias random walk: in 3 min the curves never rise as τ^½, so
    // Kalibr's file takes each triad's 95 % upper bound in place of K and says so (never
    // nothing).
    assert!(
        kalibr.to_string_lossy().ends_with("imu.yaml"),
        "{written:?}"
    );
    let yaml = std::fs::read_to_string(&kalibr).unwrap();
    assert!(
        yaml.contains("95 % upper bound, not a measurement"),
        "{yaml}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&written.noise_json).unwrap()).unwrap();
    let n = json["gyroscope"]["noise_density"][2].as_f64().unwrap();
    assert!((n / (spec.gyro.noise_density / 2f64.sqrt()) - 1.0).abs() < 0.1);
    // No K was measured, so the record carries none: only the bound.
    assert!(json["gyroscope"]["random_walk"][2].is_null(), "{json}");
    assert!(json["gyroscope"]["random_walk_upper_95"][2]
        .as_f64()
        .is_some_and(|b| b > 0.0));
}

#[test]
fn the_noise_step_characterises_a_recording_with_a_random_walk_for_kalibr() {
    use crate::calib::sim::{SimConfig, SimImu};
    let dir = tempfile::tempdir().unwrap();
    // 20 min at 50 Hz with a bias random walk strong enough to show within a tenth of it.
    let mut c = SimConfig {
        rate_hz: 50.0,
        ..SimConfig::default()
    };
    c.accel.bias_walk = 2e-3;
    c.gyro.bias_walk = 2e-4;
    let mut imu = SimImu::new(c.clone(), Truth::random(3), 3);
    let samples = imu.still(1200.0);
    let rec = dir.path().join("still.csv");
    crate::io::files::write_with(&rec, |f| {
        let mut w = crate::io::recording::CsvWriter::new(f, false)?;
        for s in samples.readings() {
            w.write(&s)?;
        }
        w.flush()
    })
    .unwrap();
    let mut h = harness(1.0);
    h.state_mut().settings.export_dir = dir.path().display().to_string();
    click(&mut h, "Noise (optional)");
    assert_eq!(h.state().step(), Step::Noise);
    h.state_mut().forms.noise.recording_path = rec.display().to_string();
    click(&mut h, "Characterise it");
    until(&mut h, 60.0, "the recording's curves", |a| {
        a.forms.noise.result.is_some()
    });
    let got = h.state().forms.noise.result.as_ref().unwrap();
    assert_eq!(got.samples, samples.len());
    for (ch, r) in got.channels.iter().enumerate() {
        let want = if ch < 3 {
            c.accel.bias_walk
        } else {
            c.gyro.bias_walk
        };
        let k = r.as_ref().unwrap().1.random_walk.clone().unwrap();
        assert!(
            k.ci95[0] * 0.8 < want && want < k.ci95[1] * 1.25,
            "channel {ch}: K {:e} [{:e}, {:e}] vs {want:e}",
            k.value,
            k.ci95[0],
            k.ci95[1]
        );
    }
    h.step();
    click(&mut h, "Write noise.json and Kalibr's imu.yaml");
    let written = h
        .state()
        .forms
        .noise
        .written
        .clone()
        .expect("the files written");
    let kalibr = written.kalibr.clone().expect("Kalibr's file");
    assert!(
        kalibr.to_string_lossy().ends_with("_imu.yaml"),
        "{written:?}"
    );
    let yaml = std::fs::read_to_string(&kalibr).unwrap();
    assert!(yaml.contains("gyroscope_random_walk:"), "{yaml}");
    // A file that is not there says so, and the curves shown stay.
    h.state_mut().forms.noise.recording_path = dir.path().join("nope.csv").display().to_string();
    click(&mut h, "Characterise it");
    h.get_by_label_contains("nope.csv");
}

#[test]
fn the_noise_steps_curves_set_the_calibrations_one_sigma_and_go_into_its_file() {
    use crate::calib::estimate::uncertainty::NoiseSource;
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(60.0);
    h.state_mut().settings.export_dir = dir.path().join("out").display().to_string();
    click(&mut h, "Connect");
    click(&mut h, "Noise first: a long still hold");
    h.state_mut().forms.noise.target_min = 3.0;
    click(&mut h, "Start the hold");
    until(&mut h, 60.0, "the curves over 3 min", |a| {
        a.session
            .noise
            .as_ref()
            .is_some_and(|n| n.duration_s > 170.0)
    });
    until(&mut h, 60.0, "the hold to end at its length", |a| {
        !a.forms.noise.is_holding()
    });
    h.step();
    h.get_by_label_contains("This unit's calibration takes each segment mean's 1σ");
    click(&mut h, "2 Plan");
    click(&mut h, "Start the poses");
    // A new capture of the same unit keeps its noise.
    assert!(h.state().session.noise.is_some());
    capture_plan(&mut h);
    click(&mut h, "Next: results");
    fit(&mut h);
    let FitState::Done(report) = &h.state().session.fit else {
        panic!("{:?}", h.state().session.log);
    };
    assert_eq!(report.accel.noise.source, NoiseSource::Record);
    assert_eq!(report.gyro.noise.source, NoiseSource::Record);
    // Said for each triad.
    assert_eq!(
        h.get_all_by_label_contains(
            "each segment mean's 1σ is from the noise record's Allan curves"
        )
        .count(),
        2
    );
    click(&mut h, "Next: export");
    click(&mut h, "Write the files");
    let exported = h.state().session.exported.clone();
    assert_eq!(exported.len(), 4, "{:?}", h.state().session.error);
    let cal: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&exported[0]).unwrap()).unwrap();
    // The block is the hold's: its white noise is the simulator's (one-sided density / √2).
    let spec = crate::calib::sim::SimConfig::default();
    for (t, density) in [
        ("accelerometer", spec.accel.noise_density),
        ("gyroscope", spec.gyro.noise_density),
    ] {
        for i in 0..3 {
            let n = cal["noise"][t]["noise_density"][i].as_f64().unwrap();
            let want = density / 2f64.sqrt();
            assert!((n / want - 1.0).abs() < 0.1, "{t} {i}: {n:e} vs {want:e}");
        }
    }
    assert_eq!(
        cal["noise"]["source"].as_str(),
        h.state()
            .session
            .noise
            .as_ref()
            .map(|n| n.recording.as_str())
    );
    // The next unit does not inherit it.
    click(&mut h, "Calibrate the next unit");
    assert!(h.state().session.noise.is_none());
}
