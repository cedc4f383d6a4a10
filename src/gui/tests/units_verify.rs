//! Verify with several simulated units: the batch captured again, each unit checked against its
//! own calibration, a row per unit; and each unit's own output after the write into it checked
//! on the plan's rate steps too, so that a gyroscope scale written wrong is found.

use super::units::{capture_and_fit_all, capture_poses_by_all, rates_by_all, three_units, unit};
use super::*;
use crate::calib::verify::{CheckKind, Outcome};
use crate::io::device::{session, Firmware, Patience};

/// Settings exporting into `dir`, no history.
fn settings_in(dir: &std::path::Path) -> Settings {
    Settings {
        export_dir: dir.display().to_string(),
        record_history: false,
        ..Settings::default()
    }
}

/// From the verification's poses: every pose and rate step by every unit, then each unit's
/// checks.
fn verify_all(h: &mut Harness<'static, App>) {
    capture_poses_by_all(h);
    rates_by_all(h);
    click(h, "Next: verification");
    until(h, 20.0, "every unit's checks", |a| {
        a.all_units()
            .iter()
            .all(|s| s.verify.as_ref().is_some_and(|v| v.result.is_some()))
    });
    frame(h);
    assert_eq!(h.state().step(), Step::Verify);
}

/// Whether `s`'s checks include a rate step measured, and whether every one of them passed.
fn rate_steps(s: &crate::gui::state::session::Session) -> (usize, bool) {
    let r = s.verify.as_ref().and_then(|v| v.result.as_ref()).unwrap();
    let rates: Vec<_> = r
        .checks
        .iter()
        .filter(|c| matches!(c.kind, CheckKind::RateError { .. }))
        .filter(|c| c.outcome() != Outcome::NotMeasured)
        .collect();
    (
        rates.len(),
        rates.iter().all(|c| c.outcome() == Outcome::Pass),
    )
}

#[test]
fn verify_runs_the_batch_again_each_unit_against_its_own_calibration() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness_sized(settings_in(dir.path()), 60.0, 1200.0);
    three_units(&mut h);
    capture_and_fit_all(&mut h);
    click(&mut h, "Next: export");
    click(&mut h, "Write the files");
    click(&mut h, "Verify the units");
    assert_eq!(h.state().step(), Step::Poses);
    for serial in ["SIM-1", "SIM-2", "SIM-3"] {
        let u = unit(h.state(), serial);
        let v = u
            .verify
            .as_ref()
            .unwrap_or_else(|| panic!("{serial}: no verification"));
        assert_eq!(v.path.display().to_string(), u.exported[0], "{serial}");
        assert!(!v.on_unit);
    }
    verify_all(&mut h);
    for serial in ["SIM-1", "SIM-2", "SIM-3"] {
        let u = unit(h.state(), serial);
        let v = u.verify.as_ref().unwrap();
        let r = v.result.as_ref().unwrap();
        assert!(r.passed(), "{serial}: {:#?}", r.failures());
        assert!(rate_steps(u).0 > 0, "{serial}: no rate step checked");
        let saved = crate::gui::state::verify::result_path(&v.path);
        assert!(saved.exists(), "{}", saved.display());
    }
    // A row per unit, each with its verdict.
    h.get_by_label("3 units, each verified against its own calibration");
    assert_eq!(h.get_all_by_label("PASS").count(), 3);
    assert!(h.query_all_by_label_contains("PASS: all").count() >= 3);
    // Another unit shown: Verify's file field names its own calibration, and the page says
    // the live checks take each unit's own.
    let other = h.state().units.others[0].unit.index;
    h.state_mut().apply(Action::SelectUnit(other));
    frame(&mut h);
    let shown = h.state().session.exported[0].clone();
    assert_eq!(h.state().settings.verify_path, shown);
    assert_eq!(
        h.query_all_by_label_contains("take each unit's own exported calibration")
            .count(),
        1
    );
}

#[test]
fn the_units_own_output_is_checked_on_the_rate_steps_and_a_gyro_scale_written_wrong_fails() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness_sized(settings_in(dir.path()), 60.0, 1600.0);
    three_units(&mut h);
    capture_and_fit_all(&mut h);
    click(&mut h, "Next: export");
    click(&mut h, "Write the files");
    click(&mut h, "Write to the units…");
    click(&mut h, "Write these values into 3 units");
    // SIM-3's gyroscope x scale off by 2 % in the unit after the write (a bad write, or
    // another tool's): the poses hold the unit still and cannot see it; a rate step about x can.
    let link = unit(h.state(), "SIM-3")
        .source
        .as_ref()
        .and_then(|s| s.firmware())
        .unwrap();
    let mut dev = session::open(Firmware::Memscal, Box::new(link), Patience::default()).unwrap();
    let k = dev.read("G.k_x").unwrap();
    dev.write("G.k_x", k * 1.02).unwrap();
    click(&mut h, "Verify on the units' own output");
    assert_eq!(h.state().step(), Step::Poses);
    for serial in ["SIM-1", "SIM-2", "SIM-3"] {
        let u = unit(h.state(), serial);
        let v = u.verify.as_ref().unwrap();
        assert!(v.on_unit, "{serial}");
        assert!(
            u.plan.gyroscope.is_some(),
            "{serial}: the rate steps are checked"
        );
    }
    verify_all(&mut h);
    for serial in ["SIM-1", "SIM-2"] {
        let u = unit(h.state(), serial);
        let r = u.verify.as_ref().and_then(|v| v.result.as_ref()).unwrap();
        assert!(r.passed(), "{serial}: {:#?}", r.failures());
        let (n, pass) = rate_steps(u);
        assert!(n > 0 && pass, "{serial}: {n} rate steps");
    }
    let u = unit(h.state(), "SIM-3");
    let r = u.verify.as_ref().and_then(|v| v.result.as_ref()).unwrap();
    assert!(
        !r.passed(),
        "SIM-3's wrong gyro scale passed: {}",
        r.verdict()
    );
    assert!(
        r.failures()
            .iter()
            .all(|c| matches!(c.kind, CheckKind::RateError { .. })),
        "{:#?}",
        r.failures()
    );
    assert_eq!(h.get_all_by_label("FAIL").count(), 1);
    assert!(h
        .query_by_label_contains("not checked: the gyroscope")
        .is_none());
}
