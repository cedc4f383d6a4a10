//! Several simulated units on one fixture, driven through the wizard like a technician: each a
//! different unit (its own seed, its own error model), the fixture's poses and table moving
//! them all, each unit's own gravity and stillness deciding what it holds.

use super::*;
use crate::calib::plan::segments::SegmentKind;
use crate::gui::state::session::Session;

/// Connect the simulated unit, go back and add two more, then start the quick plan's poses.
pub(super) fn three_units(h: &mut Harness<'static, App>) {
    click(h, "Connect");
    click(h, "Back");
    assert_eq!(h.state().step(), Step::Connect);
    click(h, "Add a unit");
    click(h, "Add a unit");
    assert_eq!(h.state().units.count(), 3, "{:?}", h.state().session.error);
    click(h, "Continue to the plan");
    assert_eq!(h.state().step(), Step::Plan);
    click(h, "Start the poses");
    assert_eq!(h.state().step(), Step::Poses);
}

pub(super) fn has(s: &Session, kind: SegmentKind) -> bool {
    s.tracker.captured.iter().any(|c| c.kind == kind)
}

/// Whether every unit holds `kind` captured.
pub(super) fn by_all(a: &App, kind: SegmentKind) -> bool {
    a.all_units().iter().all(|s| has(s, kind))
}

/// The unit whose serial is `serial`.
pub(super) fn unit<'a>(a: &'a App, serial: &str) -> &'a Session {
    a.all_units()
        .into_iter()
        .find(|s| s.unit.serial == serial)
        .expect("a unit of that serial")
}

/// Each pose placed once on the fixture, until every unit holds it.
pub(super) fn capture_poses_by_all(h: &mut Harness<'static, App>) {
    for p in SignedAxis::ALL {
        click(h, &format!("Place {p} up"));
        until(h, 20.0, &format!("pose {p} by every unit"), |a| {
            by_all(a, SegmentKind::Pose { pose: p })
        });
    }
}

/// Every unit's poses and rate steps (the simulated table turns them all), then to Results
/// until every unit's fit is accepted.
pub(super) fn capture_and_fit_all(h: &mut Harness<'static, App>) {
    capture_poses_by_all(h);
    rates_by_all(h);
    click(h, "Next: results");
    until(h, 90.0, "every unit's fit", |a| {
        a.all_units().iter().all(|s| s.fit_accepted())
    });
    frame(h);
}

/// From the last pose: every rate step by every unit, the tables stopped.
pub(super) fn rates_by_all(h: &mut Harness<'static, App>) {
    click(h, "Next: gyroscope");
    assert_eq!(h.state().step(), Step::Rates);
    click(h, "Run the remaining steps");
    until(h, 120.0, "every rate step by every unit", |a| {
        a.all_units().iter().all(|s| s.rates_complete())
    });
    until(h, 20.0, "the tables stopped", |a| {
        a.all_units().iter().all(|s| !s.table_turning())
    });
    h.step();
}

/// The calibration JSON `path` against the simulated unit of seed `seed` (the one-unit test's
/// tolerances); whether it is as far from `other`'s truth (another unit's) as to tell them apart.
pub(super) fn check_truth(path: &str, seed: u64, other: u64) {
    let cal: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let (truth, neighbour) = (Truth::random(seed), Truth::random(other));
    let mut apart = 0.0f64;
    for (name, t, n) in [
        ("accelerometer", truth.accel, neighbour.accel),
        ("gyroscope", truth.gyro, neighbour.gyro),
    ] {
        for i in 0..3 {
            for j in 0..3 {
                let got = cal[name]["correction_matrix"][i][j].as_f64().unwrap();
                let want = t.corrected_from_raw[(i, j)];
                assert!(
                    (got - want).abs() < 3e-4,
                    "{path}: {name} T[{i}][{j}] {got} vs {want}"
                );
                apart = apart.max((got - n.corrected_from_raw[(i, j)]).abs());
            }
            let got = cal[name]["offset"][i].as_f64().unwrap();
            assert!(
                (got - t.offset[i]).abs() < 3e-3,
                "{path}: {name} c[{i}] {got} vs {}",
                t.offset[i]
            );
        }
    }
    assert!(
        apart > 3e-3,
        "{path} is as near unit {other}'s truth ({apart})"
    );
}

#[test]
fn three_units_are_each_calibrated_to_their_own_truth_and_exported_under_their_serials() {
    let dir = tempfile::tempdir().unwrap();
    let st = Settings {
        export_dir: dir.path().display().to_string(),
        record_history: false,
        ..Settings::default()
    };
    let mut h = harness_with(st, 60.0);
    three_units(&mut h);
    h.get_by_label("Show unit SIM-2").click();
    frame(&mut h);
    frame(&mut h);
    assert_eq!(h.state().session.unit.serial, "SIM-2");
    capture_and_fit_all(&mut h);
    // The table of the units, each row opening its page.
    h.get_by_label("Open SIM-1").click();
    frame(&mut h);
    frame(&mut h);
    assert_eq!(h.state().session.unit.serial, "SIM-1");
    assert_eq!(h.get_all_by_label("PASS").count(), 3);
    // A file of SIM-3's that the export must not replace, and an earlier summary.
    let day = chrono::Utc::now().format("%Y%m%d");
    let theirs = dir.path().join(format!("SIM-3_{day}.json"));
    std::fs::write(&theirs, "an earlier calibration").unwrap();
    std::fs::write(dir.path().join("batch.csv"), "an earlier batch").unwrap();
    click(&mut h, "Next: export");
    click(&mut h, "Write the files");
    for (serial, seed, other) in [("SIM-1", 1, 2), ("SIM-2", 2, 3), ("SIM-3", 3, 1)] {
        let exported = unit(h.state(), serial).exported.clone();
        assert_eq!(exported.len(), 4, "{serial}: {:?}", h.state().session.log);
        assert!(
            exported[0].contains(&format!("{serial}_{day}")),
            "{exported:?}"
        );
        check_truth(&exported[0], seed, other);
    }
    assert_eq!(
        std::fs::read_to_string(&theirs).unwrap(),
        "an earlier calibration"
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("batch.csv")).unwrap(),
        "an earlier batch"
    );
    let summary = std::fs::read_to_string(dir.path().join("batch-2.csv")).unwrap();
    let rows: Vec<&str> = summary.lines().skip(1).collect();
    assert_eq!(rows.len(), 3, "{summary}");
    for (row, serial) in rows.iter().zip(["SIM-1", "SIM-2", "SIM-3"]) {
        assert!(row.starts_with(&format!("{serial},")), "{row}");
        assert!(row.contains(",PASS,"), "{row}");
        let cal = &unit(h.state(), serial).exported[0];
        assert!(row.contains(cal.as_str()), "{row} names {cal}");
    }
}

#[test]
fn a_unit_lying_in_another_pose_is_named_on_the_tile_and_the_tile_does_not_fill() {
    let mut h = harness(60.0);
    three_units(&mut h);
    // The fixture has +x up; SIM-2 is bolted on crooked: it lies with -y up.
    click(&mut h, "Place +x up");
    let crooked = h
        .state()
        .units
        .others
        .iter()
        .find(|s| s.unit.serial == "SIM-2")
        .expect("SIM-2");
    crooked.command(Command::Pose(pose("-y")));
    let px = SegmentKind::Pose { pose: pose("+x") };
    let my = SegmentKind::Pose { pose: pose("-y") };
    until(&mut h, 20.0, "+x by SIM-1 and SIM-3", |a| {
        has(unit(a, "SIM-1"), px) && has(unit(a, "SIM-3"), px)
    });
    until(&mut h, 20.0, "-y by SIM-2", |a| has(unit(a, "SIM-2"), my));
    frame(&mut h);
    // Its own gravity decided: SIM-2 holds -y, not the fixture's +x; the others hold no -y.
    assert!(!has(unit(h.state(), "SIM-2"), px));
    assert!(!has(unit(h.state(), "SIM-1"), my));
    assert!(
        h.query_all_by_label_contains("2 of 3 done; SIM-2 reads -y up")
            .count()
            >= 1,
        "the +x tile names SIM-2 and what it reads"
    );
    assert!(!by_all(h.state(), px));
    // The -y tile: SIM-2 alone holds it, the other two named with the +x they read.
    assert!(
        h.query_all_by_label_contains("1 of 3 done; SIM-1 reads +x up")
            .count()
            >= 1
    );
    let over = crate::gui::state::units::pose_over(&h.state().all_units(), pose("-y"), "");
    assert_eq!((over.done, over.of), (1, 3));
    assert!(
        over.off.iter().any(|w| w.starts_with("SIM-3 reads +x up")),
        "{over:?}"
    );
    assert!(h
        .get_by_label("Next: gyroscope")
        .accesskit_node()
        .is_disabled());
    // Squared up: it captures +x of its own, and the tile fills.
    unit(h.state(), "SIM-2").command(Command::Pose(pose("+x")));
    until(&mut h, 20.0, "+x by every unit", |a| by_all(a, px));
    frame(&mut h);
    assert!(h.query_by_label_contains("SIM-2 reads").is_none());
    assert!(h.get_all_by_label("done by all 3 units").count() >= 1);
}

#[test]
fn with_several_units_a_plan_of_one_unit_at_a_time_is_not_started() {
    let mut h = harness(60.0);
    three_units(&mut h);
    click(&mut h, "Back");
    let free = crate::calib::plan::Plan::free();
    h.state_mut().apply(Action::StartPoses(Box::new(free)));
    frame(&mut h);
    assert_eq!(h.state().step(), Step::Plan);
    let said = h.state().session.error.clone().unwrap_or_default();
    assert!(said.contains("turned by hand"), "{said}");
    assert!(
        h.query_all_by_label_contains("only the fixture's plans are offered")
            .count()
            >= 1
    );
}

/// Memory with several units: the shown unit keeps its two minutes, each unit beside it half a
/// minute (what its card reads), and a unit selected (its card clicked) takes the long one.
#[test]
fn the_shown_unit_keeps_the_long_tail_and_a_selected_one_takes_it() {
    use crate::gui::state::samples::{BESIDE, HELD};
    let mut h = harness(60.0);
    three_units(&mut h);
    let bounds = |a: &App| {
        let mut v: Vec<(usize, usize)> = a
            .all_units()
            .iter()
            .map(|s| (s.unit.index, s.samples.bound()))
            .collect();
        v.sort();
        v
    };
    assert_eq!(h.state().session.unit.index, 0);
    assert_eq!(bounds(h.state()), vec![(0, HELD), (1, BESIDE), (2, BESIDE)]);
    // The second unit's card clicked.
    h.state_mut().apply(Action::SelectUnit(1));
    frame(&mut h);
    assert_eq!(h.state().session.unit.index, 1, "the card shows its unit");
    assert_eq!(bounds(h.state()), vec![(0, BESIDE), (1, HELD), (2, BESIDE)]);
}
