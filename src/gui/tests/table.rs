//! The wizard drives the rate table: the simulated table (the Aerosmith set, turning the
//! simulated unit) connected on Connect, "Run the steps" on the Gyroscope page, and the table
//! stopped on every way out. The truth is the simulated unit's own gyro: a table that turns,
//! turns the unit.

use super::*;
use crate::calib::plan::Plan;
use crate::gui::widgets::table_bar::STOP;
use crate::io::table::worker::Order;
use crate::io::table::{Capabilities, Identity, Reading, Table, TableError};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Connect the simulated unit with the simulated table, as the technician does on Connect.
pub(super) fn connect_with_table(h: &mut Harness<'static, App>) {
    click(h, "Connect a rate table");
    assert!(h.state().settings.table.enabled);
    click(h, "Connect");
    assert_eq!(h.state().step(), Step::Plan);
    assert!(
        h.state().session.rate_table.connected(),
        "no table: {:?} {:?}",
        h.state().session.error,
        h.state().session.log
    );
}

/// A short plan: one mounting, two rates.
pub(super) fn short_plan() -> Plan {
    let mut p = Plan::quick();
    if let Some(g) = &mut p.gyroscope {
        g.mountings = vec![pose("+z")];
        g.rates_dps = vec![100.0, -200.0];
    }
    p
}

/// On the Gyroscope page with `plan`'s capture started (its poses are not needed to drive the
/// table).
pub(super) fn on_rates(h: &mut Harness<'static, App>, plan: Plan) {
    h.state_mut().apply(Action::StartPoses(Box::new(plan)));
    h.state_mut().show_page(Step::Rates);
    frame(h);
    frame(h);
}

/// The unit's turn about the up axis now, °/s (the truth: the gyro of the simulated unit).
fn turn_dps(app: &App) -> f64 {
    app.session.recent_turn().map_or(0.0, |(_, w)| w)
}

fn last_order(app: &App) -> Option<Order> {
    app.session
        .rate_table
        .link
        .as_ref()
        .and_then(|l| l.last_order().0)
}

/// Steps frames until the unit turns near a planned rate under the table's run.
fn until_turning(h: &mut Harness<'static, App>) {
    until(h, 60.0, "the table turning the unit", |a| {
        turn_dps(a).abs() > 80.0
    });
}

/// Frames until the unit stands still, then `more` frames to show it stays so.
fn stays_still(h: &mut Harness<'static, App>, more: usize) {
    until(h, 30.0, "the unit still", |a| turn_dps(a).abs() < 3.0);
    for _ in 0..more {
        frame(h);
        assert!(
            turn_dps(h.state()).abs() < 3.0,
            "the table turns again: {} °/s; log {:#?}",
            turn_dps(h.state()),
            h.state().session.log
        );
    }
}

#[test]
fn the_rate_steps_run_by_themselves_on_the_simulated_table_and_it_is_left_stopped() {
    let mut h = harness(60.0);
    connect_with_table(&mut h);
    click(&mut h, "Start the poses");
    capture_poses(&mut h, &SignedAxis::ALL);
    click(&mut h, "Next: gyroscope");
    assert_eq!(h.state().step(), Step::Rates);
    click(&mut h, "Run the steps");
    assert!(h
        .state()
        .session
        .rate_table
        .running(crate::gui::state::table::RunKind::Rates));
    // No hand from here: the wizard mounts the simulated unit, the table turns it.
    until(&mut h, 900.0, "every rate step", |a| {
        a.session.rates_complete()
    });
    until(&mut h, 60.0, "the run's end", |a| {
        a.session.rate_table.run.is_none()
    });
    let s = &h.state().session;
    let note = s.rate_table.note.clone().unwrap_or_default().0;
    assert!(note.contains("every rate step run"), "{note}");
    // Each planned step captured at its rate: the unit's gyro about its mounting and the
    // table's own column over the capture both read the planned rate.
    let g = s.plan.gyroscope.clone().unwrap();
    let table = s.dynstep.table_dps.clone();
    assert_eq!(table.len(), s.samples.len());
    for &m in &g.mountings {
        for &r in &g.rates_dps {
            let kind = SegmentKind::Rate {
                mounting: m,
                rate_dps: r,
            };
            let seg = s
                .tracker
                .captured
                .iter()
                .find(|c| c.kind == kind)
                .unwrap_or_else(|| panic!("{} not captured", kind.label()));
            let span = &s.samples[seg.start..seg.end];
            let gyro = span
                .iter()
                .map(|x| x.gyro.dot(&m.unit()))
                .sum::<f64>()
                .to_degrees()
                / span.len() as f64;
            assert!(
                (gyro - r).abs() < 0.03 * r.abs() + 1.0,
                "{}: gyro {gyro}",
                kind.label()
            );
            let t: Vec<f64> = table[seg.start..seg.end].to_vec();
            let mean = t.iter().sum::<f64>() / t.len() as f64;
            assert!((mean - r).abs() < 0.5, "{}: table {mean}", kind.label());
        }
    }
    assert_eq!(last_order(h.state()), Some(Order::Stop));
    stays_still(&mut h, 20);
}

#[test]
fn stop_and_esc_mid_step_leave_the_table_stopped_and_back_does_too() {
    let mut h = harness(60.0);
    connect_with_table(&mut h);
    on_rates(&mut h, short_plan());
    click(&mut h, "Run the steps");
    until_turning(&mut h);
    click(&mut h, STOP);
    assert!(h.state().session.rate_table.run.is_none());
    // The order reaches the table once its thread's read under way is answered (the frame-
    // stepped unit answers once a frame): the unit standing still shows it, then the order.
    stays_still(&mut h, 20);
    assert_eq!(last_order(h.state()), Some(Order::Stop));
    // Again, and Esc.
    click(&mut h, "Run the steps");
    until_turning(&mut h);
    h.key_press(egui::Key::Escape);
    frame(&mut h);
    assert!(
        h.state().session.rate_table.run.is_none(),
        "Esc did not stop the run"
    );
    stays_still(&mut h, 20);
    // Again, and Back to the poses.
    click(&mut h, "Run the steps");
    until_turning(&mut h);
    click(&mut h, "Back");
    assert_eq!(h.state().step(), Step::Poses);
    assert!(h.state().session.rate_table.run.is_none());
    stays_still(&mut h, 20);
    let log = h.state().session.log.join("\n");
    assert!(
        log.contains("stopped (left for 3 Accelerometer poses)"),
        "{log}"
    );
}

#[test]
fn the_window_closed_mid_step_stops_the_table() {
    let mut h = harness(60.0);
    connect_with_table(&mut h);
    on_rates(&mut h, short_plan());
    click(&mut h, "Run the steps");
    until_turning(&mut h);
    h.input_mut()
        .viewports
        .entry(egui::ViewportId::ROOT)
        .or_default()
        .events
        .push(egui::ViewportEvent::Close);
    frame(&mut h);
    assert!(h.state().session.rate_table.run.is_none());
    stays_still(&mut h, 20);
    assert_eq!(last_order(h.state()), Some(Order::Stop));
}

#[test]
fn a_plan_rate_beyond_the_tables_max_is_named_before_it_turns() {
    let mut h = harness(60.0);
    click(&mut h, "Connect a rate table");
    h.state_mut().settings.table.max_rate_dps = 150.0;
    click(&mut h, "Connect");
    on_rates(&mut h, short_plan());
    click(&mut h, "Run the steps");
    let s = &h.state().session;
    assert!(s.rate_table.run.is_none());
    let (note, alarm) = s.rate_table.note.clone().unwrap();
    assert!(alarm);
    assert!(
        note.contains("-200 °/s (mounting +z) is beyond the table's fastest, 150 °/s, by 50.0 °/s"),
        "{note}"
    );
    assert!(note.contains("nothing was moved"), "{note}");
    assert_eq!(last_order(h.state()), None);
    stays_still(&mut h, 5);
}

/// The plan page says what of the plan the connected table cannot turn, before the poses start
/// (the quick plan's ±300 °/s on a table that turns at most 150 °/s), and not with a table fast
/// enough.
#[test]
fn the_plan_page_names_a_rate_the_connected_table_cannot_turn() {
    let mut h = harness(60.0);
    click(&mut h, "Connect a rate table");
    h.state_mut().settings.table.max_rate_dps = 150.0;
    click(&mut h, "Connect");
    frame(&mut h);
    assert!(h
        .query_by_label_contains("is beyond the table's fastest, 150 °/s, by 150.0 °/s")
        .is_some());
    let mut h = harness(60.0);
    click(&mut h, "Connect a rate table");
    click(&mut h, "Connect");
    frame(&mut h);
    assert!(h
        .query_by_label_contains("beyond the table's fastest")
        .is_none());
}

/// The simulated table, until it is told to fall silent: then nothing it is asked is answered.
struct Muting {
    inner: Box<dyn Table>,
    mute: Arc<AtomicBool>,
}

impl Muting {
    fn check(&self, command: &str) -> Result<(), TableError> {
        if self.mute.load(Ordering::SeqCst) {
            return Err(TableError::Silent {
                port: "/dev/pretend-table".into(),
                command: command.into(),
                waited_ms: 2000,
            });
        }
        Ok(())
    }
}

impl Table for Muting {
    fn identify(&mut self) -> Result<Identity, TableError> {
        self.check("STA")?;
        self.inner.identify()
    }
    fn capabilities(&self) -> Capabilities {
        self.inner.capabilities()
    }
    fn set_rate(&mut self, rate_dps: f64, accel_dps2: f64) -> Result<(), TableError> {
        self.check(&format!("JOG{rate_dps}"))?;
        self.inner.set_rate(rate_dps, accel_dps2)
    }
    fn stop(&mut self) -> Result<(), TableError> {
        self.check("STO")?;
        self.inner.stop()
    }
    fn settled(&mut self, tolerance_dps: f64) -> Result<bool, TableError> {
        self.check("MCO1")?;
        self.inner.settled(tolerance_dps)
    }
    fn read(&mut self) -> Result<Reading, TableError> {
        self.check("PVE")?;
        self.inner.read()
    }
    fn port(&self) -> &str {
        "/dev/pretend-table"
    }
}

#[test]
fn a_table_that_falls_silent_mid_step_is_named_and_the_run_stopped() {
    let mut h = harness(60.0);
    click(&mut h, "Connect");
    on_rates(&mut h, short_plan());
    let mute = Arc::new(AtomicBool::new(false));
    let inner = match &h.state().session.source {
        Some(crate::gui::state::source::Source::Sim(live)) => live.table(),
        _ => panic!("no simulated unit"),
    };
    let table = Box::new(Muting {
        inner,
        mute: mute.clone(),
    });
    let choice = crate::gui::state::table::TableChoice::default();
    h.state_mut()
        .session
        .attach_table(
            table,
            "/dev/pretend-table".into(),
            "a pretend table".into(),
            &choice,
        )
        .unwrap();
    frame(&mut h);
    click(&mut h, "Run the steps");
    until_turning(&mut h);
    mute.store(true, Ordering::SeqCst);
    until(&mut h, 10.0, "the silence named", |a| {
        a.session.rate_table.link.is_none()
    });
    let s = &h.state().session;
    assert!(s.rate_table.run.is_none());
    let err = s.error.clone().unwrap_or_default();
    assert!(
        err.contains("table on /dev/pretend-table: no answer to `"),
        "{err}"
    );
    assert!(err.contains("check its cable and power"), "{err}");
    // The page says it in red where the steps were, and the error line above.
    assert!(
        h.query_all_by_label_contains("the steps are stopped and the table told to stop")
            .count()
            >= 2,
        "not on the page"
    );
}

#[test]
fn the_oscillations_run_by_themselves_and_their_end_is_said_as_theirs() {
    let mut h = harness(60.0);
    connect_with_table(&mut h);
    let mut plan = short_plan();
    plan.dynamic = Some(Box::new(crate::calib::plan::DynamicPlan {
        mountings: vec![pose("+z")],
        frequencies_hz: vec![5.0],
        amplitude_dps: 100.0,
        hold_s: 2.0,
    }));
    h.state_mut().apply(Action::StartPoses(Box::new(plan)));
    h.state_mut().show_page(Step::Dynamic);
    frame(&mut h);
    frame(&mut h);
    click(&mut h, "Run the oscillations");
    assert!(h
        .state()
        .session
        .rate_table
        .running(crate::gui::state::table::RunKind::Oscillations));
    until(&mut h, 600.0, "the oscillation captured", |a| {
        a.session.oscillation_captured(pose("+z"), 5.0)
    });
    until(&mut h, 60.0, "the run's end", |a| {
        a.session.rate_table.run.is_none()
    });
    // The end is said as the oscillations' own: this page's run, not the rate steps'.
    let note = h
        .state()
        .session
        .rate_table
        .note
        .clone()
        .unwrap_or_default()
        .0;
    assert!(note.contains("every oscillation run"), "{note}");
    frame(&mut h);
    h.get_by_label_contains("every oscillation run; the table is stopped");
    assert!(h.query_by_label_contains("every rate step run").is_none());
    stays_still(&mut h, 5);
}
