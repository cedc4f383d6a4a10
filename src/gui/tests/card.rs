//! Results' card and the certificate are one list of checks, rounded one way: the card's
//! count and limits are the certificate's.

use crate::gui::state::session::FitState;
use crate::gui::tests::*;
use egui_kittest::kittest::Queryable;

#[test]
fn the_card_and_the_certificate_count_and_round_the_same_checks() {
    // The list by hand: the certificate's own, from the file the fit gives.
    let (mut h, rows) = fitted_with_checks();
    let n = rows.len();
    assert_eq!(n, 6 + 24, "six poses and 24 rate steps");
    h.get_by_label(&format!("PASS: all {n} checks within tolerance"));
    h.get_by_label(&format!("All {n} checks"));
    click(&mut h, "Certificate");
    let said = h
        .state()
        .session
        .log
        .iter()
        .rev()
        .find_map(|l| l.strip_prefix("certificate to look at: "))
        .and_then(|l| l.split(" (nothing exported").next())
        .map(str::to_string)
        .unwrap_or_else(|| panic!("no certificate: {:?}", h.state().session.error));
    let page = std::fs::read_to_string(&said).unwrap();
    assert!(page.contains(&format!("{n} of {n} checks")), "{said}");
    // 0.02 m/s² is 2.0394 mg: shown "2.0" on both, as the card's limit reads.
    click(&mut h, &format!("All {n} checks"));
    let shown = h.query_all_by_label_contains("(limit ±2.0 mg)").count();
    assert_eq!(
        shown, 6,
        "each pose's |g| check, its limit as the certificate rounds it"
    );
    assert!(page.contains("± 2.0 mg"), "{said}");
    assert!(!page.contains("2.0394"), "{said}");
}

/// The quick plan captured and fitted, with the certificate's own list of checks on the file
/// the fit gives (what the card must agree with).
pub(super) fn fitted_with_checks() -> (Harness<'static, App>, Vec<crate::io::report::CheckRow>) {
    let mut h = harness(60.0);
    connect_and_plan(&mut h);
    capture_plan(&mut h);
    click(&mut h, "Next: results");
    fit(&mut h);
    let FitState::Done(report) = &h.state().session.fit else {
        panic!("no fit")
    };
    let s = &h.state().session;
    let file = crate::io::calfile::CalibrationFile::new(
        report,
        &s.plan,
        h.state().settings.method,
        s.rate_hz(),
        s.samples.held(),
        Default::default(),
    );
    let rows =
        crate::io::report::in_sample_checks(&file, &crate::calib::verify::Tolerances::default());
    (h, rows)
}
