//! The wizard on a chamber plan, driven on the simulated unit (egui_kittest, no window): the
//! chamber panel, waiting for the chamber to settle, plateaus as tiles, the next plateau; and
//! the whole chamber session through Export, judged on a held-out session.

use crate::calib::core::axis::SignedAxis;
use crate::calib::core::samples::Samples;
use crate::calib::plan::segments::{Segment, SegmentKind};
use crate::calib::plan::Plan;
use crate::calib::sim::thermal::{chamber_script, Chamber, ChamberSpec, ThermalTruth, SOAK_S};
use crate::calib::sim::{Session as SimSession, SimConfig, SimImu, Truth};
use crate::calib::thermal::ThermalPlan;
use crate::cmd::input::Input;
use crate::gui::app::App;
use crate::gui::state::settings::Settings;
use crate::gui::state::wizard::Step;
use crate::gui::tests::{click, until};
use crate::io::recording::{read_csv_file, CsvWriter};
use egui_kittest::kittest::{NodeT, Queryable};
use egui_kittest::Harness;
use nalgebra::Vector3;

fn harness(speed: f64) -> Harness<'static, App> {
    harness_sized(speed, 900.0)
}

fn harness_sized(speed: f64, height: f32) -> Harness<'static, App> {
    let mut h = crate::gui::tests::harness_sized(Settings::default(), speed, height);
    // The wizard holds a pose back until the chamber has settled, judged once a frame: a frame
    // of seconds lets a hold start up to a frame before the settle (in the window, at 12 frames
    // a second, a twelfth of a second). Half a second a frame keeps the holds on the plateau.
    h.state_mut().session.pacing = crate::io::livesim::Pacing::PerPoll(SIM_S_PER_FRAME);
    h
}

/// The simulated seconds a frame of the chamber tests.
const SIM_S_PER_FRAME: f64 = 0.5;

fn chamber_plan() -> Plan {
    let mut plan = Plan::quick();
    plan.thermal = Some(Box::new(ThermalPlan::new(vec![25.0, 40.0])));
    plan
}

#[test]
fn the_chamber_panel_waits_for_the_plateau_and_drives_the_simulated_chamber() {
    let mut h = harness(20.0);
    click(&mut h, "Connect");
    click(&mut h, "Start the poses");
    assert_eq!(h.state().step(), Step::Poses);
    h.state_mut().session.restart_capture(chamber_plan());
    h.step();
    // At 25 °C already: settled, the first plateau highlighted as the one under way.
    until(&mut h, 20.0, "the settled line", |a| {
        a.session.chamber_settled()
    });
    h.step();
    h.get_by_label_contains("at the 25 °C plateau");
    h.get_by_label_contains("now\n0 of");
    h.get_by_label_contains("to come");
    // The simulated chamber set to the next plateau: it ramps, and nothing is captured meanwhile.
    h.state_mut().session.next_plateau();
    until(&mut h, 20.0, "the ramp", |a| {
        crate::gui::state::thermal::chamber_reading(a.session.samples.held())
            .is_some_and(|(t, r)| t > 27.0 && r > 1.0)
    });
    h.step();
    h.get_by_label_contains("waiting for the chamber to reach 40 °C");
    h.get_by_label_contains("rising");
    assert!(
        h.state().session.tracker.captured.is_empty(),
        "nothing captured on the ramp"
    );
    until(&mut h, 60.0, "40 °C settled", |a| {
        a.session.chamber_settled()
    });
    h.step();
    h.get_by_label_contains("at the 40 °C plateau");
    click(&mut h, "Set the simulated chamber to 40 °C");
    assert_eq!(h.state().session.thermal.current, 1);
    assert_eq!(h.state().session.thermal.done.len(), 1);
}

/// Six 4 s poses and ±100, ±300 °/s on three mountings at each of five plateaus: the
/// judged chamber session, with holds short enough for a test.
fn judged_plan(plateaus: &[f64]) -> Plan {
    let mut plan = Plan::quick();
    plan.accelerometer.hold_s = 4.0;
    if let Some(g) = plan.gyroscope.as_mut() {
        g.rates_dps = vec![-300.0, -100.0, 100.0, 300.0];
        g.hold_s = 3.0;
    }
    plan.thermal = Some(Box::new(ThermalPlan::new(plateaus.to_vec())));
    plan
}

fn captured(a: &App, kind: SegmentKind) -> bool {
    a.session.tracker.captured.iter().any(|s| s.kind == kind)
}

/// One plateau on the live simulated unit: wait for the chamber, each pose by its button, the
/// rate steps by the simulated table.
fn capture_plateau(h: &mut Harness<'static, App>, plateau_c: f64) {
    assert_eq!(h.state().step(), Step::Poses);
    until(h, 120.0, &format!("the chamber at {plateau_c} °C"), |a| {
        a.session.chamber_settled()
    });
    h.step();
    h.get_by_label_contains(&format!("at the {plateau_c} °C plateau"));
    for p in SignedAxis::ALL {
        click(h, &format!("Place {p} up"));
        until(h, 30.0, &format!("pose {p} at {plateau_c} °C"), |a| {
            captured(a, SegmentKind::Pose { pose: p })
        });
    }
    click(h, "Next: gyroscope");
    assert_eq!(h.state().step(), Step::Rates);
    click(h, "Run the remaining steps");
    until(
        h,
        120.0,
        &format!("the rate steps at {plateau_c} °C"),
        |a| a.session.rates_complete(),
    );
    until(h, 20.0, "the table stopped", |a| !a.session.table_turning());
    h.step();
}

/// The simulated unit of the wizard (the same truth and drift), in a separate chamber session at
/// `plateaus`: its samples and the simulator's own holds as segments.
fn held_out_session(plan: &Plan, plateaus: &[f64]) -> (Samples, Vec<Segment>) {
    let spec = ChamberSpec {
        sensor_noise_c: 0.0,
        ..ChamberSpec::default()
    };
    let config = SimConfig {
        rate_hz: 200.0,
        ..SimConfig::default()
    };
    let imu = SimImu::new(config, Truth::random(1), 77)
        .with_thermal(Chamber::new(spec, 25.0), ThermalTruth::random(1));
    let mut s = SimSession::new(imu, chamber_script(plan, plateaus, SOAK_S, None));
    let samples: Samples = s.by_ref().collect();
    let segments = crate::calib::sim::hold_segments(s.holds());
    (samples, segments)
}

/// The chamber's criterion on the wizard's own export: the whole chamber session on the live
/// simulated unit (plateaus as tiles, each plateau captured, Results with the curves, Export),
/// then a separate session of the same unit at 0 and 50 °C corrected by the exported file
/// through `memscal apply`: every pose within 0.005 m/s² of g along its axis, every rate step
/// within 0.05 °/s.
#[test]
fn a_chamber_session_through_export_corrects_a_held_out_session_at_0_and_50_c() {
    let dir = tempfile::tempdir().unwrap();
    let plateaus = [-10.0, 10.0, 25.0, 40.0, 60.0];
    // Tall enough that Results shows the curves and the card's buttons without scrolling.
    let mut h = harness_sized(100.0, 2000.0);
    click(&mut h, "Connect");
    click(&mut h, "Start the poses");
    h.state_mut()
        .session
        .restart_capture(judged_plan(&plateaus));
    h.step();
    h.step();
    // Five plateau tiles, the first under way; the simulated chamber set to it from the panel.
    h.get_by_label_contains("now\n0 of 18");
    assert_eq!(h.get_all_by_label_contains("to come").count(), 4);
    click(&mut h, "Set the simulated chamber to -10 °C");
    until(&mut h, 30.0, "the chamber falling", |a| {
        crate::gui::state::thermal::chamber_reading(a.session.samples.held())
            .is_some_and(|(t, _)| t < 24.0)
    });
    h.step();
    h.get_by_label_contains("waiting for the chamber to reach -10 °C");
    for (k, &t) in plateaus.iter().enumerate() {
        capture_plateau(&mut h, t);
        if let Some(next) = plateaus.get(k + 1) {
            click(&mut h, &format!("Next plateau: {next} °C"));
            assert_eq!(h.state().session.thermal.current, k + 1);
            let done = h.get_all_by_label_contains("done\n18 captured").count();
            assert_eq!(done, k + 1, "a done tile per plateau kept");
        }
    }
    click(&mut h, "Next: results");
    assert_eq!(h.state().step(), Step::Results);
    until(&mut h, 120.0, "the thermal fit", |a| {
        a.session.thermal.model.is_some() && a.session.fit_accepted()
    });
    h.step();
    h.step();
    h.get_by_label_contains("Thermal model: ΔT = T − 25 °C");
    for curve in [
        "accelerometer offset (m/s²)",
        "accelerometer scale − 1",
        "gyroscope offset (°/s)",
        "gyroscope scale − 1",
    ] {
        h.get_by_label(curve);
    }
    let residuals: Vec<String> = h
        .get_all_by_label_contains(" °C: 18 segments")
        .filter_map(|n| n.accesskit_node().value())
        .collect();
    for t in plateaus {
        let start = format!("{t} °C: 18 segments");
        assert!(
            residuals.iter().any(|l| l.starts_with(&start)),
            "{start}: {residuals:?}"
        );
    }
    // The card: the reference plateau's fit, in-sample, on its own plateau.
    h.get_by_label_contains("PASS: all");
    click(&mut h, "Next: export");
    assert_eq!(h.state().step(), Step::Export);
    h.state_mut().settings.export_dir = dir.path().display().to_string();
    h.step();
    click(&mut h, "Write the files");
    let exported = h.state().session.exported.clone();
    assert!(!exported.is_empty(), "{:?}", h.state().session.error);
    let cal = std::path::PathBuf::from(&exported[0]);
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&cal).unwrap()).unwrap();
    assert!(file.get("thermal").is_some(), "a thermal block");
    held_out_at_0_and_50_c_is_corrected(&cal, dir.path());
}

/// The judged criterion: a separate session at 0 and 50 °C, corrected by `memscal apply` with
/// the calibration `cal`, within 5 mm/s² on every pose and 0.05 °/s on every rate step.
fn held_out_at_0_and_50_c_is_corrected(cal: &std::path::Path, dir: &std::path::Path) {
    let held_out = [0.0, 50.0];
    let plan = judged_plan(&held_out);
    let (raw, segments) = held_out_session(&plan, &held_out);
    let rec = dir.join("held_out.csv");
    crate::io::files::write_with(&rec, |f| {
        let mut w = CsvWriter::new(f, true)?;
        raw.readings().try_for_each(|s| w.write(&s))?;
        w.flush()
    })
    .unwrap();
    let out = dir.join("corrected.csv");
    let input = Input {
        recording: Some(rec),
        ..Input::default()
    };
    let mut said = Vec::new();
    crate::cmd::apply::run(cal, &input, &out, &mut said).unwrap();
    let said = String::from_utf8_lossy(&said);
    assert!(!said.contains("warning"), "{said}");
    let corrected = read_csv_file(&out, None).unwrap().samples;
    assert_eq!(corrected.len(), raw.len());
    let g = plan.gravity();
    let (mut poses, mut rates, mut worst) = (0, 0, (0.0f64, 0.0f64));
    for s in &segments {
        let part = &corrected[s.start..s.end];
        let n = part.len() as f64;
        let a = part.iter().map(|x| x.accel).sum::<Vector3<f64>>() / n;
        let w = part.iter().map(|x| x.gyro).sum::<Vector3<f64>>() / n;
        let temp = corrected.temps(s.start..s.end).map(f64::from).sum::<f64>() / n;
        match s.kind {
            SegmentKind::Pose { pose } => {
                let e = a.dot(&pose.unit()) - g;
                assert!(
                    e.abs() <= 0.005,
                    "pose {pose} at {temp:.1} °C: {e:+.5} m/s²"
                );
                worst.0 = worst.0.max(e.abs());
                poses += 1;
            }
            SegmentKind::Rate { mounting, rate_dps } => {
                let e = w.dot(&mounting.unit()).to_degrees() - rate_dps;
                assert!(
                    e.abs() <= 0.05,
                    "rate {mounting} {rate_dps} °/s at {temp:.1} °C: {e:+.4} °/s"
                );
                worst.1 = worst.1.max(e.abs());
                rates += 1;
            }
        }
    }
    eprintln!(
        "held out at 0 and 50 °C: worst pose {:.5} m/s², worst rate step {:.4} °/s",
        worst.0, worst.1
    );
    assert_eq!(
        (poses, rates),
        (12, 24),
        "every pose and step at 0 and 50 °C"
    );
}

/// A chamber plan without rate steps: six poses at each of two plateaus, the unit left lying in
/// the last pose while the chamber moves on (as a technician leaves it).
#[test]
fn a_poses_only_chamber_session_is_fitted() {
    let plateaus = [10.0, 25.0, 40.0];
    let mut h = harness_sized(100.0, 2000.0);
    click(&mut h, "Connect");
    click(&mut h, "Start the poses");
    let mut plan = judged_plan(&plateaus);
    plan.gyroscope = None;
    h.state_mut().session.restart_capture(plan);
    h.step();
    h.step();
    click(&mut h, "Set the simulated chamber to 10 °C");
    until(&mut h, 30.0, "the chamber falling", |a| {
        crate::gui::state::thermal::chamber_reading(a.session.samples.held())
            .is_some_and(|(t, _)| t < 24.0)
    });
    for (k, &t) in plateaus.iter().enumerate() {
        until(&mut h, 120.0, &format!("the chamber at {t} °C"), |a| {
            a.session.chamber_settled()
        });
        h.step();
        for p in SignedAxis::ALL {
            click(&mut h, &format!("Place {p} up"));
            until(&mut h, 30.0, &format!("pose {p} at {t} °C"), |a| {
                captured(a, SegmentKind::Pose { pose: p })
            });
        }
        if let Some(next) = plateaus.get(k + 1) {
            click(&mut h, &format!("Next plateau: {next} °C"));
            click(&mut h, &format!("Set the simulated chamber to {next} °C"));
        }
    }
    click(&mut h, "Next: results");
    until(&mut h, 120.0, "the thermal fit", |a| {
        !matches!(
            a.session.fit,
            crate::gui::state::session::FitState::Running(_)
                | crate::gui::state::session::FitState::Idle
        )
    });
    assert!(
        h.state().session.fit_accepted(),
        "{:?}",
        h.state().session.log
    );
    until(&mut h, 30.0, "the thermal model", |a| {
        a.session.thermal.model.is_some()
    });
}
