//! The session's memory: a capture recorded to disk keeps a bounded tail in memory, and its fit
//! reads the rest back, to the same numbers as a capture held whole.

use super::*;
use crate::calib::sim::simulate_plan;
use crate::calib::sim::{SimConfig, Truth};
use crate::gui::state::recovery::resegment;

/// The quick plan's simulated capture and the captures the detection finds in it.
fn capture() -> (Plan, crate::calib::core::samples::Samples, Vec<Segment>) {
    let plan = Plan::quick();
    let samples = simulate_plan(&plan, &SimConfig::default(), Truth::random(7), 7, None);
    let segments = resegment(&samples, &plan);
    (plan, samples, segments)
}

/// The fit of the capture, the samples held in memory at the end, and the fit's samples.
fn fitted(recorded: Option<&std::path::Path>) -> (Box<FitReport>, usize, usize) {
    let (plan, samples, segments) = capture();
    let mut s = Session::new(1.0);
    s.restart_capture(plan);
    if let Some(path) = recorded {
        s.samples = Samples::new().with_bound(1000);
        s.samples.record_to(path).unwrap();
    }
    for a in (0..samples.len()).step_by(500) {
        s.push_samples(&samples.range(a..(a + 500).min(samples.len())));
    }
    let held = s.samples.held_len();
    s.tracker.captured = segments;
    s.start_fit();
    s.settle();
    s.background(false);
    let shown = s.fitted_samples().len();
    match std::mem::replace(&mut s.fit, FitState::Idle) {
        FitState::Done(r) => (r, held, shown),
        FitState::Failed(e) => panic!("{e}"),
        _ => panic!("no fit"),
    }
}

#[test]
fn a_recorded_capture_holds_a_bounded_tail_and_fits_to_the_same_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let (_, samples, _) = capture();
    let (whole, held_whole, _) = fitted(None);
    let (recorded, held, shown) = fitted(Some(&dir.path().join("recording.csv")));
    // Held whole in memory without a recording; at most twice the bound with one.
    assert_eq!(held_whole, samples.len());
    assert!(held < 2000 + 500, "{held} of {} held", samples.len());
    assert!(samples.len() > 10 * held);
    // The fit read every sample back, and its numbers are the in-memory fit's, to the bit.
    assert_eq!(shown, samples.len());
    assert_eq!(
        format!("{:?}", recorded.accel.ls),
        format!("{:?}", whole.accel.ls)
    );
    assert_eq!(
        format!("{:?}", recorded.gyro.ls),
        format!("{:?}", whole.gyro.ls)
    );
    assert_eq!(recorded.segments, whole.segments);
}
