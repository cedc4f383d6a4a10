//! "Write to the units" with several simulated units (the simulated memscal firmware): each
//! unit's own calibration into its own device, the mapping shown once, a row per unit; one unit
//! whose firmware refuses the write is named with what to do, and the others are written.

use super::units::{capture_and_fit_all, three_units, unit};
use super::*;
use crate::calib::core::correction::Correction;
use crate::calib::core::model::{Triad, TriadCalibration};
use crate::gui::state::device::{all_read_back, DeviceStage};
use crate::gui::state::session::Session;
use crate::gui::state::source::Source;
use crate::io::device::engine::State;

/// The simulated unit behind `s`.
fn sim_of(s: &Session) -> &crate::io::livesim::LiveSim {
    match &s.source {
        Some(Source::Sim(sim)) => sim,
        _ => panic!("{}: not a simulated unit", s.unit.serial),
    }
}

/// What `s`'s firmware holds now, read over its own link.
fn held(s: &Session) -> Correction {
    s.unit_correction()
        .expect("a simulated unit")
        .expect("its firmware answers")
}

/// The correction of `s`'s exported calibration file.
fn its_file(s: &Session) -> Correction {
    let cal = std::path::Path::new(&s.exported[0]);
    crate::io::formats::load::from_file(cal).unwrap().correction
}

/// The largest difference between two corrections' 24 parameters.
fn apart(a: &Correction, b: &Correction) -> f64 {
    (a.accel.params() - b.accel.params())
        .amax()
        .max((a.gyro.params() - b.gyro.params()).amax())
}

#[test]
fn each_unit_is_written_into_its_own_device_and_one_that_refuses_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let st = Settings {
        export_dir: dir.path().display().to_string(),
        history_db: dir.path().join("h.sqlite").display().to_string(),
        ..Settings::default()
    };
    let mut h = harness_sized(st.clone(), 60.0, 1600.0);
    three_units(&mut h);
    capture_and_fit_all(&mut h);
    click(&mut h, "Next: export");
    click(&mut h, "Write the files");
    // Each unit's firmware tells its own serial, as its card does.
    for serial in ["SIM-1", "SIM-2", "SIM-3"] {
        let u = unit(h.state(), serial);
        assert_eq!(u.exported.len(), 4, "{serial}: {:?}", h.state().session.log);
        let link = u.source.as_ref().unwrap().firmware().unwrap();
        let fw = crate::io::device::memscal_fw::MemscalFw::connect(
            Box::new(link),
            crate::io::device::Patience::default(),
        )
        .unwrap();
        assert_eq!(fw.serial, serial);
    }
    // SIM-2's firmware takes no gyroscope calibration (its storage for it is locked).
    sim_of(unit(h.state(), "SIM-2")).refuse_writes(Some((Triad::Gyroscope, "locked")));
    click(&mut h, "Write to the units…");
    // The mapping once for the three; each unit's own preview, read from its own device.
    assert_eq!(
        h.query_all_by_label_contains("memscal firmware holds the whole model")
            .count(),
        1
    );
    let identity = TriadCalibration::identity().params();
    for serial in ["SIM-1", "SIM-2", "SIM-3"] {
        let Some(DeviceStage::Preview(p)) = &unit(h.state(), serial).device else {
            panic!("{serial}: no preview: {:?}", unit(h.state(), serial).error);
        };
        assert_eq!(p.values.len(), 24, "{serial}");
        assert!(p
            .values
            .iter()
            .enumerate()
            .all(|(k, v)| v.1 == identity[k % 12]));
        h.get_by_label(&format!("{serial}: its values"));
    }
    click(&mut h, "Write these values into 3 units");
    // SIM-1 and SIM-3 each hold their own file's values (not their neighbour's), read back.
    for (serial, other) in [("SIM-1", "SIM-3"), ("SIM-3", "SIM-1")] {
        let u = unit(h.state(), serial);
        let Some(DeviceStage::Written(w)) = &u.device else {
            panic!("{serial} not written: {:?}", u.device);
        };
        assert!(all_read_back(&w.rows), "{serial}: {:?}", w.rows);
        assert!(w.backup.exists(), "{}", w.backup.display());
        assert!(apart(&held(u), &its_file(u)) < 1e-9, "{serial}");
        assert!(
            apart(&held(u), &its_file(unit(h.state(), other))) > 1e-4,
            "{serial} holds {other}'s values"
        );
        // Recorded in the history under its own serial, this very file.
        let (_, sha) = crate::gui::pages::records::last_device_write(&st, serial)
            .unwrap_or_else(|| panic!("{serial}: no device write recorded"));
        let file = crate::io::sha::of_file(std::path::Path::new(&u.exported[0])).unwrap();
        assert_eq!(sha, file, "{serial}");
    }
    // SIM-2 refused: named with what to do; what had been written put back (its identity).
    let u = unit(h.state(), "SIM-2");
    let Some(DeviceStage::Failed(f)) = &u.device else {
        panic!("SIM-2: {:?}", u.device);
    };
    assert!(f.cause.contains("locked"), "{}", f.cause);
    // The accelerometer's values put back; the gyroscope's refused, so never changed.
    assert!(
        f.rows[..12].iter().all(|r| r.state == State::Restored),
        "{:?}",
        f.rows
    );
    assert!(
        f.rows[12..].iter().all(|r| r.state == State::Untouched),
        "{:?}",
        f.rows
    );
    let back = held(u);
    assert_eq!(back.accel.params(), identity);
    assert_eq!(back.gyro.params(), identity);
    assert!(crate::gui::pages::records::last_device_write(&st, "SIM-2").is_none());
    assert!(
        h.query_all_by_label_contains("NOT written: ").count() >= 1,
        "the failed unit's row"
    );
    let said = h.state().session.log.join("\n");
    assert!(
        said.contains("written into 2 of 3 units (SIM-1, SIM-3); SIM-2 NOT written (")
            && said.contains("then write it again"),
        "{said}\n{:?}",
        f.rows
    );
    written_again_alone(&mut h);
}

/// SIM-2's storage unlocked: it alone is written, the two written are not written twice.
fn written_again_alone(h: &mut Harness<'static, App>) {
    // Its storage unlocked, it alone is written: the two written are not written twice.
    sim_of(unit(h.state(), "SIM-2")).refuse_writes(None);
    click(h, "Write to the 1 unit not written…");
    assert!(matches!(
        unit(h.state(), "SIM-1").device,
        Some(DeviceStage::Written(_))
    ));
    click(h, "Write these values into 1 unit");
    let u = unit(h.state(), "SIM-2");
    assert!(
        matches!(&u.device, Some(DeviceStage::Written(w)) if all_read_back(&w.rows)),
        "{:?}",
        u.device
    );
    assert!(apart(&held(u), &its_file(u)) < 1e-9);
}
