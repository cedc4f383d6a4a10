//! Export never lands on an earlier calibration's files: two calibrations of one unit on one
//! day get two names, and a name typed by hand that is taken is refused with the reason. One
//! fit is one record, and the certificate on Results is a view until Export.

use super::*;

fn settings(dir: &std::path::Path) -> Settings {
    let mut st = Settings::default();
    st.choose_preset(crate::gui::state::settings::Preset::Poses);
    st.export_dir = dir.join("out").display().to_string();
    st.unit_serial = "SN-42".into();
    st.history_db = dir.join("h.sqlite").display().to_string();
    st
}

/// Capture the six poses and fit them: on Results.
fn capture_and_fit(h: &mut Harness<'static, App>) {
    capture_poses(h, &SignedAxis::ALL);
    click(h, "Next: results");
    fit(h);
    assert!(
        h.state().session.fit_accepted(),
        "{:?}",
        h.state().session.log
    );
}

fn bytes(files: &[String]) -> Vec<Vec<u8>> {
    files.iter().map(|f| std::fs::read(f).unwrap()).collect()
}

fn records(dir: &std::path::Path) -> usize {
    let target = crate::io::history::Target::parse(&dir.join("h.sqlite").display().to_string());
    let mut store = crate::io::history::Store::open(&target).unwrap();
    let filter = crate::io::history::Filter {
        serial: Some("SN-42".into()),
        since: None,
    };
    store.calibrations(&filter).unwrap().len()
}

#[test]
fn a_second_calibration_of_the_day_never_replaces_the_first_s_files() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness_with(settings(dir.path()), 40.0);
    connect_and_plan(&mut h);
    capture_and_fit(&mut h);
    click(&mut h, "Next: export");
    click(&mut h, "Write the files");
    let first = h.state().session.exported.clone();
    assert_eq!(first.len(), 4, "{:?}", h.state().session.error);
    let before = bytes(&first);
    // The same unit calibrated again the same day.
    click(&mut h, "Cancel");
    click(&mut h, "Yes, discard");
    click(&mut h, "Start the poses");
    capture_and_fit(&mut h);
    click(&mut h, "Next: export");
    // A name typed by hand that the first calibration holds is refused, and says why.
    let stem = std::path::Path::new(&first[0])
        .file_stem()
        .unwrap()
        .to_string_lossy()
        .into_owned();
    h.state_mut().settings.export_name = stem;
    h.step();
    h.get_by_label_contains("exists already: an earlier calibration's files are never replaced");
    click(&mut h, "Write the files");
    let said = h.state().session.export_error.clone().unwrap_or_default();
    assert!(said.contains("exists already"), "{said}");
    assert!(
        h.state().session.exported.is_empty(),
        "a refused write listed as written"
    );
    assert_eq!(
        bytes(&first),
        before,
        "the typed name replaced the first's files"
    );
    // The name left to the wizard: one of its own.
    h.state_mut().settings.export_name.clear();
    h.step();
    click(&mut h, "Write the files");
    let second = h.state().session.exported.clone();
    assert_eq!(second.len(), 4, "{:?}", h.state().session.error);
    for (a, b) in first.iter().zip(&second) {
        assert_ne!(a, b, "the second export took the first's name");
    }
    assert!(second[0].contains("SN-42_"), "{second:?}");
    assert_eq!(
        bytes(&first),
        before,
        "the first calibration's files changed"
    );
    assert_eq!(records(dir.path()), 2);
}

#[test]
fn one_fit_is_one_record_and_the_certificate_on_results_is_a_view() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness_with(settings(dir.path()), 40.0);
    connect_and_plan(&mut h);
    capture_and_fit(&mut h);
    click(&mut h, "Certificate");
    let out = dir.path().join("out");
    assert!(!out.exists(), "the certificate on Results exported files");
    let line = h.state().session.log.last().cloned().unwrap_or_default();
    assert!(
        line.starts_with("certificate to look at: "),
        "{line} {:?}",
        h.state().session.error
    );
    let page = line
        .trim_start_matches("certificate to look at: ")
        .split(" (nothing exported")
        .next()
        .unwrap();
    assert!(std::fs::read_to_string(page).unwrap().contains("SN-42"));
    assert!(!dir.path().join("h.sqlite").exists() || records(dir.path()) == 0);
    click(&mut h, "Next: export");
    click(&mut h, "Write the files");
    assert_eq!(h.state().session.exported.len(), 4);
    let written = h.state().session.exported.clone();
    // Written again: the same fit is not a second calibration.
    click(&mut h, "Write the files");
    let said = h.state().session.export_error.clone().unwrap_or_default();
    assert!(said.contains("exported already"), "{said}");
    assert_eq!(h.state().session.exported, written);
    assert_eq!(records(dir.path()), 1);
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 4);
}
