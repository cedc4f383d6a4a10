//! A free session whose magnetometer cannot be calibrated is calibrated without it, as
//! `memscal fit --plan free` does: Results passes on the two figures, says plainly that the
//! magnetometer is left out and why, and the file carries the reason and no magnetometer block.

use crate::calib::core::samples::{Reading, Samples};
use crate::calib::free::sim::{simulate_free, FreeSim};
use crate::calib::plan::Plan;
use crate::calib::sim::Truth;
use crate::gui::app::App;
use crate::gui::pages::free_results::MAG_LEFT_OUT;
use crate::gui::state::free::FreeFit;
use crate::gui::state::free_mag::sim_mag;
use crate::gui::state::session::FitState;
use crate::gui::state::settings::Settings;
use crate::gui::state::wizard::Step;
use crate::gui::tests::{harness_of, until};
use egui_kittest::kittest::Queryable;

#[test]
fn a_magnetometer_that_cannot_be_calibrated_is_left_out_and_the_rest_is_calibrated() {
    let mut sim = FreeSim {
        poses: 24,
        ..FreeSim::default()
    };
    sim.config.rate_hz = 100.0;
    sim.config.mag = Some(sim_mag());
    let free = simulate_free(&sim, Truth::random(3), 3);
    // The magnetometer stuck on its first reading: no ellipsoid to fit, whatever the turns.
    let stuck = free.samples.mag(0);
    let samples: Samples = free
        .samples
        .readings()
        .map(|x| Reading { mag: stuck, ..x })
        .collect();
    let mut plan = Plan::free();
    plan.free = Some(Box::new(sim.plan()));
    let mut app = App::new(Settings::default(), 1.0);
    app.session.plan = plan.clone();
    app.session.samples = samples.clone().into();
    app.session.capture_started = true;
    app.session.start_free_fit();
    app.show_page(Step::Results);
    let mut h = harness_of(app, 1.0, 900.0);
    until(&mut h, 60.0, "the free fit", |a| {
        matches!(&a.session.fit, FitState::Free(FreeFit::Done(_)))
    });
    h.step();
    h.step();
    let FitState::Free(FreeFit::Done(outcome)) = &h.state().session.fit else {
        unreachable!("waited for it above");
    };
    let why = outcome
        .mag_left_out()
        .expect("a stuck magnetometer is not calibrated")
        .to_string();
    assert!(
        h.state().session.fit_accepted(),
        "the accelerometer and gyroscope are calibrated without it"
    );
    h.get_by_label_contains("PASS: both figures within their limits");
    h.get_by_label(MAG_LEFT_OUT);
    h.get_by_label_contains("Not calibrated, left out of the file");
    assert!(h.query_by_label_contains("FAIL").is_none());
    h.get_by_label("Next: export");
    let file = h
        .state()
        .session
        .fit
        .free()
        .and_then(|f| f.file(&plan, &samples, Default::default()))
        .expect("a file");
    assert!(file.magnetometer.is_none());
    assert!(
        file.quality
            .warnings
            .iter()
            .any(|w| w.contains(&why) && w.contains("calibrated without it")),
        "{:?}",
        file.quality.warnings
    );
}
