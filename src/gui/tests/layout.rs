//! The pages at 1280×800, the window the wizard opens in on a lab PC: a tile's reason wraps in
//! the tile instead of being cut, and Noise's way on (its figures and "Write noise.json…") is on
//! the first screen, above the curves, and so is the poses page's way on.

use crate::calib::plan::detect::Unusable;
use crate::calib::sim::{SimConfig, SimImu, Truth};
use crate::gui::state::settings::Settings;
use crate::gui::state::wizard::Step;
use crate::gui::tests::{click, connect_and_plan, frame, harness_sized, until};
use crate::gui::widgets::palette::ROW;
use egui_kittest::kittest::Queryable;

const HEIGHT: f32 = 800.0;

#[test]
fn a_tilted_poses_reason_wraps_in_its_tile_whole() {
    let mut h = harness_sized(Settings::default(), 20.0, HEIGHT);
    connect_and_plan(&mut h);
    let up = "+z"
        .parse()
        .unwrap_or(crate::calib::core::axis::SignedAxis::ALL[0]);
    h.state_mut().session.rejection = Some(Unusable::Tilted {
        up,
        angle_deg: 42.3,
        tolerance_deg: 10.0,
    });
    frame(&mut h);
    frame(&mut h);
    // Said whole on the tile, in the tile's width, over two lines rather than one cut short.
    let tile = h.get_by_label("rejected: tilted 42°, over the 10° allowed: square it up");
    let r = tile.rect();
    assert!(r.width() <= 168.5, "{r:?}");
    assert!(r.height() > 1.5 * ROW, "one line only: {r:?}");
}

#[test]
fn noises_write_button_is_on_the_first_screen() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let c = SimConfig {
        rate_hz: 100.0,
        ..SimConfig::default()
    };
    let samples = SimImu::new(c, Truth::random(6), 6).still(300.0);
    let rec = dir.path().join("still.csv");
    crate::io::files::write_with(&rec, |f| {
        let mut w = crate::io::recording::CsvWriter::new(f, false)?;
        for s in samples.readings() {
            w.write(&s)?;
        }
        w.flush()
    })
    .expect("the recording written");
    let mut h = harness_sized(Settings::default(), 1.0, HEIGHT);
    click(&mut h, "Noise (optional)");
    assert_eq!(h.state().step(), Step::Noise);
    h.state_mut().forms.noise.recording_path = rec.display().to_string();
    click(&mut h, "Characterise it");
    until(&mut h, 60.0, "the recording's curves", |a| {
        a.forms.noise.result.is_some()
    });
    frame(&mut h);
    frame(&mut h);
    let write = h
        .get_by_label("Write noise.json and Kalibr's imu.yaml")
        .rect();
    // Above the bottom panel (the way on and four lines of log, about 150 points).
    assert!(
        write.bottom() < HEIGHT - 150.0,
        "the write button at {write:?} in a window {HEIGHT} tall"
    );
}

#[test]
fn the_poses_way_on_is_on_the_first_screen() {
    // Three units: their cards above the tiles as well.
    let mut h = harness_sized(Settings::default(), 20.0, HEIGHT);
    click(&mut h, "Connect");
    click(&mut h, "Back");
    click(&mut h, "Add a unit");
    click(&mut h, "Add a unit");
    assert_eq!(h.state().units.count(), 3, "{:?}", h.state().session.error);
    click(&mut h, "Continue to the plan");
    click(&mut h, "Start the poses");
    assert_eq!(h.state().step(), Step::Poses);
    frame(&mut h);
    frame(&mut h);
    // Beside the heading, above the tiles and the plots (the page scrolls below them).
    let next = h.get_by_label("Next: gyroscope").rect();
    assert!(
        next.bottom() < HEIGHT - 150.0,
        "the poses' way on at {next:?} in a window {HEIGHT} tall"
    );
}

#[test]
fn a_new_page_opens_at_its_top_not_at_the_last_pages_offset() {
    // A short window: the Plan page scrolls.
    let mut h = harness_sized(Settings::default(), 20.0, 500.0);
    click(&mut h, "Connect");
    assert_eq!(h.state().step(), Step::Plan);
    let heading = h.get_by_label("Test plan").rect().top();
    // The wheel over the page, as a technician scrolls down to its way on.
    h.hover_at(egui::pos2(640.0, 200.0));
    h.step();
    h.event(egui::Event::MouseWheel {
        unit: egui::MouseWheelUnit::Point,
        delta: egui::vec2(0.0, -400.0),
        phase: egui::TouchPhase::Move,
        source: egui::MouseWheelSource::Trackpad,
        modifiers: egui::Modifiers::NONE,
    });
    for _ in 0..10 {
        frame(&mut h);
    }
    let scrolled = h.get_by_label("Test plan").rect().top();
    assert!(
        scrolled < heading - 50.0,
        "the Plan page did not scroll: {heading} then {scrolled}"
    );
    click(&mut h, "Start the poses");
    assert_eq!(h.state().step(), Step::Poses);
    frame(&mut h);
    let top = h
        .get_by_label("Accelerometer: hold the unit still in each pose")
        .rect()
        .top();
    assert!(
        (top - heading).abs() < 30.0,
        "the poses page's heading at y {top}, the page's top at {heading}: it opened scrolled"
    );
}

#[test]
fn the_poses_live_plots_start_on_the_first_screen() {
    // The window the wizard opens at on a 1280×800 screen.
    const WINDOW: f32 = 740.0;
    let mut h = harness_sized(Settings::default(), 20.0, WINDOW);
    connect_and_plan(&mut h);
    frame(&mut h);
    frame(&mut h);
    // The time series' own row (Pause, the channels, its window) and 100 points of the plot
    // under it, above the bottom panel (the way on and four lines of log, about 150 points).
    let row = h.get_by_label("Pause").rect();
    assert!(
        row.bottom() + 100.0 < WINDOW - 150.0,
        "the poses' plots start at y {} in a window {WINDOW} tall",
        row.bottom()
    );
}
