//! The wizard's memory after the capture: an exported capture's unit streams on with a
//! bounded tail in memory (its recording goes on until the capture closes, and is not offered
//! at the next start), the table's column follows the samples memory holds, and a noise hold
//! longer than memory says what its live curves cover. The truths: the bound the session is
//! given, the hold's own length.

use super::*;
use crate::gui::state::samples::Samples;

/// At most this many samples stay in memory in these tests (twice it between two trims).
const BOUND: usize = 2000;

fn recorded(out: &std::path::Path, root: &std::path::Path) -> Harness<'static, App> {
    let st = Settings {
        export_dir: out.display().to_string(),
        unit_serial: "SN-KEPT".into(),
        record_history: false,
        ..Settings::default()
    };
    let app = App::new(st, 60.0).with_recovery(root.to_path_buf());
    let mut h = harness_of(app, 60.0, 900.0);
    h.state_mut().session.samples = Samples::new().with_bound(BOUND);
    h
}

#[test]
fn after_export_the_unit_streams_on_in_bounded_memory_and_is_not_offered_again() {
    let (root, out) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let mut h = recorded(out.path(), root.path());
    connect_and_plan(&mut h);
    capture_plan(&mut h);
    click(&mut h, "Next: results");
    fit(&mut h);
    assert!(
        h.state().session.fit_accepted(),
        "{:?}",
        h.state().session.log
    );
    click(&mut h, "Next: export");
    click(&mut h, "Write the files");
    assert_eq!(
        h.state().session.exported.len(),
        4,
        "{:?}",
        h.state().session.error
    );
    // The unit streams on for a simulated five minutes on the Export page.
    let n0 = h.state().session.samples.len();
    let mut most = 0;
    for _ in 0..300 {
        frame(&mut h);
        let s = &h.state().session;
        most = most.max(s.samples.held_len());
        assert!(
            s.dynstep.table_dps.len() <= s.samples.held_len(),
            "the table's column holds {} values, memory {} samples",
            s.dynstep.table_dps.len(),
            s.samples.held_len()
        );
    }
    let n = h.state().session.samples.len();
    assert!(n > n0 + 10 * BOUND, "{n0} then {n} samples");
    assert!(
        most < 2 * BOUND + 1000,
        "{most} samples held after the export"
    );
    // Exported: the next start offers nothing, and leaves no folder of it behind.
    assert!(crate::gui::state::recovery::unfinished(root.path()).is_empty());
    let left: Vec<_> = std::fs::read_dir(root.path()).unwrap().collect();
    assert!(left.is_empty(), "{left:?} left in the captures' folder");
}

#[test]
fn after_export_the_plan_page_offers_a_new_calibration_not_a_discard() {
    let (root, out) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let mut h = recorded(out.path(), root.path());
    h.state_mut()
        .settings
        .choose_preset(crate::gui::state::settings::Preset::Poses);
    connect_and_plan(&mut h);
    capture_poses(&mut h, &SignedAxis::ALL);
    click(&mut h, "Next: results");
    fit(&mut h);
    click(&mut h, "Next: export");
    click(&mut h, "Write the files");
    assert_eq!(
        h.state().session.exported.len(),
        4,
        "{:?}",
        h.state().session.error
    );
    click(&mut h, "2 Plan");
    assert_eq!(h.state().step(), Step::Plan);
    h.get_by_label_contains("exported (their files are written)");
    assert!(h
        .query_by_label("Start again (discards the captures)")
        .is_none());
    click(&mut h, "Start a new calibration");
    assert_eq!(h.state().step(), Step::Poses);
}

#[test]
fn a_noise_hold_longer_than_memory_says_what_its_live_curves_cover() {
    let (root, out) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let mut h = recorded(out.path(), root.path());
    click(&mut h, "Connect");
    click(&mut h, "Noise first: a long still hold");
    h.state_mut().forms.noise.target_min = 30.0;
    click(&mut h, "Start the hold");
    // Curves computed live from a part of the hold: memory holds no more than its tail.
    until(&mut h, 1800.0, "live curves over part of the hold", |a| {
        let n = &a.forms.noise;
        n.is_holding()
            && a.session.samples.held_from() > 2 * BOUND
            && n.result.as_ref().is_some_and(|c| {
                c.samples as f64 / c.rate_hz < 0.5 * n.unsaved_hold_s().unwrap_or(0.0)
            })
    });
    frame(&mut h);
    frame(&mut h);
    h.get_by_label_contains("The curves and figures cover the latest");
}
