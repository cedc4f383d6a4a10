//! Closing the window never throws a calibration away: the capture is on disk from its first
//! sample, the close asks while captures are not exported, and the next start resumes it.

use super::*;
use crate::gui::state::settings::Preset;

fn settings(out: &std::path::Path) -> Settings {
    let mut st = Settings::default();
    st.choose_preset(Preset::Poses);
    st.unit_serial = "SN-77".into();
    st.export_dir = out.display().to_string();
    st.record_history = false;
    st
}

/// The window's close button, as the desktop sends it.
fn close_button(h: &mut Harness<'static, App>) {
    h.input_mut()
        .viewports
        .entry(egui::ViewportId::ROOT)
        .or_default()
        .events
        .push(egui::ViewportEvent::Close);
    h.step();
}

fn commands(h: &Harness<'static, App>) -> Vec<egui::ViewportCommand> {
    h.output()
        .viewport_output
        .get(&egui::ViewportId::ROOT)
        .map(|v| v.commands.clone())
        .unwrap_or_default()
}

fn poses(names: &[&str]) -> Vec<SignedAxis> {
    names.iter().map(|n| pose(n)).collect()
}

#[test]
fn a_window_closed_mid_capture_asks_keeps_the_recording_and_the_next_start_resumes_it() {
    let (root, out) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let app = App::new(settings(out.path()), 40.0).with_recovery(root.path().to_path_buf());
    let mut h = harness_of(app, 40.0, 900.0);
    connect_and_plan(&mut h);
    let first = poses(&["+x", "-x", "+y"]);
    capture_poses(&mut h, &first);
    let dir = h
        .state()
        .recording_dir()
        .expect("no recording")
        .to_path_buf();
    close_button(&mut h);
    // Not closed: the question is asked first.
    assert!(
        commands(&h).contains(&egui::ViewportCommand::CancelClose),
        "{:?}",
        commands(&h)
    );
    h.step();
    h.get_by_label_contains("3 captures of SN-77 are not exported");
    h.get_by_label("Keep the recording and close").click();
    h.step();
    assert!(commands(&h).contains(&egui::ViewportCommand::Close));
    let recorded = h.state().session.samples.len();
    drop(h);
    // On disk: every sample, whole lines.
    let rec = crate::io::recording::read_csv_file(&dir.join("recording.csv"), None).unwrap();
    assert_eq!(rec.samples.len(), recorded);

    // The next start offers it; resumed, the plan and the three poses are back.
    let app = App::new(settings(out.path()), 40.0).with_recovery(root.path().to_path_buf());
    let mut h = harness_of(app, 40.0, 900.0);
    h.step();
    h.get_by_label_contains("An unfinished calibration of SN-77");
    h.get_by_label_contains("3 captures (pose +x … pose +y)");
    click(&mut h, "Resume this calibration");
    let s = &h.state().session;
    assert_eq!(s.plan.name, "poses");
    assert_eq!(s.samples.len(), recorded);
    for p in &first {
        assert!(captured(h.state(), SegmentKind::Pose { pose: *p }), "{p}");
    }
    assert_eq!(s.tracker.captured.len(), 3, "{:?}", s.tracker.captured);
    // Connected again, the capture goes on where it stood and the fit takes all six.
    click(&mut h, "Connect");
    assert_eq!(h.state().step(), Step::Poses);
    capture_poses(&mut h, &poses(&["-y", "+z", "-z"]));
    click(&mut h, "Next: results");
    fit(&mut h);
    assert!(
        h.state().session.fit_accepted(),
        "{:?}",
        h.state().session.log
    );
    // The old folder goes once the new recording holds its samples; the new one is there.
    until(&mut h, 10.0, "the old recording removed", |_| !dir.exists());
    assert!(h.state().recording_dir().is_some_and(|d| d.exists()));
    // Exported: nothing left to keep, and the window closes without a question.
    click(&mut h, "Next: export");
    click(&mut h, "Write the files");
    assert_eq!(
        h.state().session.exported.len(),
        4,
        "{:?}",
        h.state().session.error
    );
    frame(&mut h);
    // Its recording goes on while the unit streams (memory holds its tail), never offered.
    assert!(crate::gui::state::recovery::unfinished(root.path()).is_empty());
    close_button(&mut h);
    assert!(!commands(&h).contains(&egui::ViewportCommand::CancelClose));
    assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 0);
}

#[test]
fn an_unfinished_capture_s_recording_can_be_kept_and_a_discarded_one_goes() {
    let (root, out) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let app = App::new(settings(out.path()), 40.0).with_recovery(root.path().to_path_buf());
    let mut h = harness_of(app, 40.0, 900.0);
    connect_and_plan(&mut h);
    capture_poses(&mut h, &poses(&["+z"]));
    // Discarded by the technician's word: its recording goes with it.
    let discarded = h.state().recording_dir().unwrap().to_path_buf();
    click(&mut h, "Cancel");
    click(&mut h, "Yes, discard");
    frame(&mut h);
    assert!(!discarded.exists());
    click(&mut h, "Start the poses");
    capture_poses(&mut h, &poses(&["-z"]));
    let n = h.state().session.samples.len();
    // A crash: the window gone without a word (the recorder's thread ends with it).
    drop(h);
    let app = App::new(settings(out.path()), 40.0).with_recovery(root.path().to_path_buf());
    let mut h = harness_of(app, 40.0, 900.0);
    h.step();
    click(&mut h, "Keep its recording in the export folder");
    let kept: Vec<_> = std::fs::read_dir(out.path())
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(kept.len(), 1, "{kept:?}");
    assert!(kept[0]
        .display()
        .to_string()
        .ends_with("_unfinished_raw.csv"));
    let rec = crate::io::recording::read_csv_file(&kept[0], None).unwrap();
    assert_eq!(rec.samples.len(), n);
    assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 0);
    assert!(h
        .query_by_label_contains("An unfinished calibration")
        .is_none());
}

/// A resumed capture's unit, connected again, streams on from the capture's time: the
/// simulated unit's clock starts at 0 again, and the samples after the join come after the
/// kept ones (the plots and the fit read them in time order).
#[test]
fn a_resumed_capture_goes_on_in_time_after_its_kept_samples() {
    let (root, out) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let app = App::new(settings(out.path()), 40.0).with_recovery(root.path().to_path_buf());
    let mut h = harness_of(app, 40.0, 900.0);
    connect_and_plan(&mut h);
    capture_poses(&mut h, &poses(&["+x", "-x"]));
    close_button(&mut h);
    h.step();
    h.get_by_label("Keep the recording and close").click();
    h.step();
    drop(h);
    let app = App::new(settings(out.path()), 40.0).with_recovery(root.path().to_path_buf());
    let mut h = harness_of(app, 40.0, 900.0);
    h.step();
    click(&mut h, "Resume this calibration");
    let kept = h.state().session.samples.len();
    let last = h.state().session.samples.last().map(|s| s.t_s).unwrap();
    click(&mut h, "Connect");
    until(&mut h, 10.0, "samples after the join", |a| {
        a.session.samples.len() > kept + 1000
    });
    let s = &h.state().session.samples;
    let after = s.get(kept..kept + 1000).expect("the join in memory");
    assert!(
        after[0].t_s > last && after[0].t_s - last < 0.1,
        "the first sample after the join at {} s, the kept ones end at {last} s",
        after[0].t_s
    );
    assert!(
        s.held().windows(2).all(|w| w[1].t_s > w[0].t_s),
        "the capture's time goes back"
    );
}
