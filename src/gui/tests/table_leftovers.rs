//! The rate table in the wizard, its smaller parts: the table's reading during the simulated
//! table's sines, the run's line and the grid naming one step, the table's settings kept
//! between runs, and a real table's rate stamped on a serial unit's samples. The truths: the
//! simulated table's planned amplitude, the grid's own columns, the settings as typed, and a
//! pretend table that reports one known rate.

use super::table::{connect_with_table, on_rates, short_plan};
use super::*;
use crate::io::table::{Capabilities, Identity, Reading, Table, TableError, Travel};
use std::time::Instant;

/// While the simulated table oscillates (±100 °/s at 1 Hz), the reading the table's row shows
/// follows the sine: it is read from the table itself, not left at its last value at rest.
#[test]

fn the_tables_reading_follows_the_simulated_sine() {
    let mut h = harness(60.0);
    connect_with_table(&mut h);
    let mut plan = short_plan();
    plan.dynamic = Some(Box::new(crate::calib::plan::DynamicPlan {
        mountings: vec![pose("+z")],
        frequencies_hz: vec![1.0],
        amplitude_dps: 100.0,
        hold_s: 4.0,
    }));
    h.state_mut().apply(Action::StartPoses(Box::new(plan)));
    h.state_mut().show_page(Step::Dynamic);
    frame(&mut h);
    frame(&mut h);
    click(&mut h, "Run the oscillations");
    until(&mut h, 120.0, "the table oscillating", |a| {
        a.session.recent_turn().is_some_and(|(_, w)| w.abs() > 30.0)
    });
    let mut most: f64 = 0.0;
    for _ in 0..240 {
        frame(&mut h);
        let reading = h
            .state()
            .session
            .rate_table
            .link
            .as_ref()
            .and_then(|l| l.rate_dps())
            .map_or(0.0, |(r, _)| r);
        most = most.max(reading.abs());
    }
    assert!(
        most > 20.0,
        "the table's reading stayed at {most:.2} °/s while it oscillated ±100 °/s"
    );
    // And the row says so.
    h.get_by_label_contains("the simulated table: reads");
}

/// The x of the middle of the grid's cell that says `text` ("now" or "next"), if one does.
fn cell_x(h: &Harness<'static, App>, text: &str) -> Option<f32> {
    h.query_all_by_label(text)
        .next()
        .map(|n| n.rect().center().x)
}

/// After a step is skipped the run goes on to the next, and the run's line ("step 2 of 2:
/// -200 °/s") and the grid's marked cell are the same step: the marked cell is in the column
/// headed by the line's rate.
#[test]

fn the_runs_line_and_the_grid_mark_the_same_step() {
    let mut h = harness(60.0);
    connect_with_table(&mut h);
    on_rates(&mut h, short_plan());
    click(&mut h, "Run the steps");
    until(&mut h, 60.0, "the first step under way", |a| {
        a.session
            .rate_table
            .run
            .as_ref()
            .is_some_and(|r| r.steps.step_index().is_some())
    });
    click(&mut h, "Skip this step");
    until(&mut h, 30.0, "the run on to the next step", |a| {
        a.session
            .rate_table
            .run
            .as_ref()
            .is_some_and(|r| r.steps.step_index() == Some((0, 1)))
    });
    frame(&mut h);
    h.get_by_label_contains("step 2 of 2: -200 °/s");
    let header = h.get_by_label("-200").rect().center().x;
    let marked = cell_x(&h, "now")
        .or_else(|| cell_x(&h, "next"))
        .expect("a cell marked now or next");
    let skipped = h.get_by_label("+100").rect().center().x;
    assert!(
        (marked - header).abs() < (header - skipped).abs() / 2.0,
        "the grid marks the cell at x {marked}, the line's step is the column at x {header} (the skipped +100 at {skipped})"
    );
}

/// What the technician set for the table on Connect (a real table: its port, G-code, its
/// baud, fastest rate and acceleration) comes back on the next run, as the other settings do.
#[test]
fn the_tables_settings_are_kept_between_runs() {
    let mut h = harness(1.0);
    click(&mut h, "Connect a rate table");
    {
        let t = &mut h.state_mut().settings.table;
        t.sim = false;
        t.port = "/dev/ttyTABLE7".into();
        t.protocol = crate::io::table::Protocol::Gcode;
        t.baud = 57_600;
        t.max_rate_dps = 240.0;
        t.accel_dps2 = 35.0;
    }
    frame(&mut h);
    // What eframe keeps (its storage holds the settings serialized) and gives the next run.
    let kept = serde_json::to_string(&h.state().settings).unwrap();
    let again: Settings = serde_json::from_str(&kept).unwrap();
    let t = &again.table;
    assert!(t.enabled && !t.sim, "{t:?}");
    assert_eq!(t.port, "/dev/ttyTABLE7");
    assert_eq!(t.protocol, crate::io::table::Protocol::Gcode);
    assert_eq!(
        (t.baud, t.max_rate_dps, t.accel_dps2),
        (57_600, 240.0, 35.0)
    );
    // The next run's Connect page shows them.
    let mut h = harness_with(again, 1.0);
    h.state_mut().settings.use_sim = false;
    frame(&mut h);
    frame(&mut h);
    assert!(
        h.query_all_by_value("/dev/ttyTABLE7").next().is_some(),
        "the port is not shown"
    );
}

/// A table that reports one measured rate, always: the truth the stamped samples are held to.
struct Steady(f64);

impl Table for Steady {
    fn identify(&mut self) -> Result<Identity, TableError> {
        Ok(Identity {
            protocol: "pretend".into(),
            about: "a table at one rate".into(),
        })
    }
    fn capabilities(&self) -> Capabilities {
        Capabilities {
            max_rate_dps: 1000.0,
            max_accel_dps2: 1000.0,
            measured_rate: true,
            sinusoid: false,
            travel: Travel::Continuous,
        }
    }
    fn set_rate(&mut self, _rate_dps: f64, _accel_dps2: f64) -> Result<(), TableError> {
        Ok(())
    }
    fn stop(&mut self) -> Result<(), TableError> {
        Ok(())
    }
    fn settled(&mut self, _tolerance_dps: f64) -> Result<bool, TableError> {
        Ok(true)
    }
    fn read(&mut self) -> Result<Reading, TableError> {
        Ok(Reading {
            rate_dps: self.0,
            position_deg: 0.0,
            at: Instant::now(),
            measured: true,
        })
    }
    fn port(&self) -> &str {
        "/dev/pretend-table"
    }
}

/// A unit on a serial port (text lines on a pseudo-terminal, no table column) beside a real
/// table: each sample that arrives while the table reads 123.5 °/s gets 123.5 °/s as its
/// `table_dps`, as `calibrate --table` stamps it.
#[test]
fn a_serial_units_samples_get_the_real_tables_rate() {
    use serialport::SerialPort;
    use std::io::Write;
    let (mut master, slave) = serialport::TTYPort::pair().unwrap();
    let mut h = harness(1.0);
    h.state_mut().settings.use_sim = false;
    h.state_mut().settings.port = slave.name().unwrap();
    frame(&mut h);
    click(&mut h, "Open and preview");
    let choice = crate::gui::state::table::TableChoice::default();
    h.state_mut()
        .session
        .attach_table(
            Box::new(Steady(123.5)),
            "/dev/pretend-table".into(),
            "a pretend table".into(),
            &choice,
        )
        .unwrap();
    // The table is read every 50 ms: a reading is there before the samples come.
    std::thread::sleep(Duration::from_millis(300));
    for k in 0..400 {
        let t = k as f64 * 0.005;
        master
            .write_all(format!("{t:.3},0.0,0.0,9.81,0.0,0.0,0.0\n").as_bytes())
            .unwrap();
        if k % 20 == 19 {
            std::thread::sleep(Duration::from_millis(20));
            frame(&mut h);
        }
    }
    until(&mut h, 10.0, "the samples", |a| {
        a.session.samples.len() >= 400
    });
    let s = &h.state().session;
    let column = &s.dynstep.table_dps;
    assert_eq!(column.len(), s.samples.len());
    let stamped = column.iter().filter(|v| (**v - 123.5).abs() < 1e-9).count();
    assert!(
        stamped >= 390,
        "{stamped} of {} samples have the table's rate: {:?}",
        column.len(),
        &column[..10.min(column.len())]
    );
}
