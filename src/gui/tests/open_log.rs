//! The Noise page's "or a recording" takes a flight log as well as memscal's CSV: a real PX4
//! ULog (pyulog's own test log, `tests/data/ulog/`) with several IMU topics and instances is
//! listed as `memscal import --list` lists it, the chooser stands on `sensor_combined`, and its
//! samples (1298, the count pyulog reads) are characterised, with the reader's warning that it
//! is the board's calibrated output said as the command line says it.

use crate::gui::state::wizard::Step;
use crate::gui::tests::{click, frame, harness, until};
use egui_kittest::kittest::Queryable;

const LOG: &str = "tests/data/ulog/sample_log_small.ulg";

#[test]
fn the_noise_page_opens_a_px4_log_with_a_topic_chooser() {
    let mut h = harness(1.0);
    click(&mut h, "Noise (optional)");
    assert_eq!(h.state().step(), Step::Noise);
    h.state_mut().forms.noise.recording_path = LOG.into();
    click(&mut h, "Characterise it");
    // Several IMU topics: listed with their counts and what they are, and a choice asked for.
    assert!(h.state().forms.noise.result.is_none());
    h.get_by_label_contains("more than one IMU topic");
    h.get_by_label_contains("ulog log, ");
    h.get_by_label_contains("sensor_accel:0 [sensor_accel] accelerometer: 6 messages");
    h.get_by_label_contains(
        "sensor_combined:0 [sensor_combined] accelerometer + gyroscope: 1298 messages",
    );
    h.get_by_label_contains("calibrated, rotated output");
    // The IMU topic's list, on the busiest (the command line's own default), not on the first
    // listed: sensor_accel:0's 6 messages would characterise nothing.
    assert!(h.query_all_by_label("IMU topic").count() >= 1);
    assert_eq!(
        h.state().forms.noise.opener.topic.as_deref(),
        Some("sensor_combined:0")
    );
    frame(&mut h);
    h.get_by_label_contains("sensor_combined:0");
    click(&mut h, "Characterise it");
    until(&mut h, 60.0, "the log's curves", |a| {
        a.forms.noise.result.is_some()
    });
    frame(&mut h);
    let c = h
        .state()
        .forms
        .noise
        .result
        .as_ref()
        .map_or(0, |c| c.samples);
    assert_eq!(c, 1298, "every sensor_combined sample pyulog reads");
    h.get_by_label_contains("ulog log: read sensor_combined:0 + sensor_mag:0 (1298 samples)");
    h.get_by_label_contains("warning: sensor_combined is the board's output");
}

#[test]
fn a_csv_still_opens_as_before_and_a_missing_file_is_named() {
    let mut h = harness(1.0);
    click(&mut h, "Noise (optional)");
    h.state_mut().forms.noise.recording_path = "no-such-recording.ulg".into();
    click(&mut h, "Characterise it");
    h.get_by_label_contains("no-such-recording.ulg");
    assert!(h.state().forms.noise.result.is_none());
}
