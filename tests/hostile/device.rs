//! Writing into the unit under a hostile user: `device` given what is not a port, an option that needs the
//! unit without one, a certificate over the history: each refused before anything is written
//! or sent, naming what is wrong, exit 1.

use super::bin::{memscal, p, text};

/// A quick-plan calibration of a simulated unit, in `dir`.
fn calibration(dir: &tempfile::TempDir) -> String {
    let (rec, cal) = (p(dir, "rec.csv"), p(dir, "cal.json"));
    let o = memscal(&["simulate", "--rate-hz", "50", "--out", &rec]);
    assert!(o.status.success(), "{}", text(&o));
    let o = memscal(&[
        "fit",
        &rec,
        "--plan",
        "quick",
        "--out",
        &cal,
        "--no-history",
        "--serial",
        "S9",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    cal
}

#[test]
fn what_is_not_a_port_is_named_for_what_it_is() {
    let dir = tempfile::tempdir().unwrap();
    let cal = calibration(&dir);
    let folder = dir.path().display().to_string();
    for (port, said) in [
        (
            "/dev/null",
            "/dev/null: not a serial port (the device is not a terminal)",
        ),
        (folder.as_str(), "is a folder, not a serial port"),
        ("/dev/ttyNOPE9", "/dev/ttyNOPE9: no such port"),
    ] {
        let o = memscal(&[
            "device",
            "write",
            &cal,
            "--port",
            port,
            "--firmware",
            "ardupilot",
            "--no-history",
        ]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(1), "{t}");
        assert!(t.contains(said), "{port}: {t}");
        assert!(!t.contains("typewriter"), "{t}");
    }
    // Nothing was saved as if a unit had been read.
    let backups = std::fs::read_dir(dir.path())
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .contains("backup")
        })
        .count();
    assert_eq!(backups, 0);
}

#[test]
fn on_top_without_the_unit_and_a_certificate_over_the_history_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cal = calibration(&dir);
    let o = memscal(&[
        "device",
        "write",
        &cal,
        "--firmware",
        "px4",
        "--dry-run",
        "--on-top",
    ]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(
        t.contains("--on-top composes with what the unit holds: give --port"),
        "{t}"
    );
    assert!(
        !t.contains("CAL_ACC"),
        "values listed before the refusal: {t}"
    );
    // The history is an input of `report --db`: the certificate may not be written over it.
    let db = p(&dir, "h.sqlite");
    let o = memscal(&[
        "fit",
        &p(&dir, "rec.csv"),
        "--plan",
        "quick",
        "--out",
        &p(&dir, "c2.json"),
        "--db",
        &db,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let before = std::fs::read(&db).unwrap();
    let o = memscal(&["report", &cal, "--db", &db, "--out", &db]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert_eq!(
        std::fs::read(&db).unwrap(),
        before,
        "the history was touched"
    );
}
