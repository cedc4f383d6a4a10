//! The oscillating table's pages (egui_kittest, no window): the Bode plot with the fitted model
//! on a simulated unit's result, and the instructions of the dynamic step.

use crate::calib::dynamic::{estimate, DynamicInput};
use crate::calib::plan::{AccelPlan, DynamicPlan, Plan};
use crate::calib::sim::dynamic::{simulate_plan_dynamic, GyroDynamics};
use crate::calib::sim::{SimConfig, Truth};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;

fn plan() -> Plan {
    let mut plan = Plan::poses();
    plan.accelerometer = AccelPlan {
        poses: vec!["+z".parse().unwrap()],
        hold_s: 1.0,
    };
    plan.dynamic = Some(Box::new(DynamicPlan {
        frequencies_hz: vec![1.0, 10.0, 30.0, 60.0],
        amplitude_dps: 100.0,
        hold_s: 3.0,
        ..DynamicPlan::example()
    }));
    plan
}

#[test]
fn bode_plot_shows_each_axis_with_its_model() {
    let plan = plan();
    let config = SimConfig {
        rate_hz: 400.0,
        transition_s: 0.5,
        ..SimConfig::default()
    };
    let dynamics = GyroDynamics::random(3);
    let rec = simulate_plan_dynamic(&plan, &config, Truth::random(3), &dynamics, 3);
    let input = DynamicInput {
        samples: &rec.samples,
        table_dps: Some(&rec.table_dps),
        rate_hz: 400.0,
    };
    let result = estimate(&input, &plan).unwrap();
    let mut h = Harness::builder()
        .with_size([1000.0, 1200.0])
        .build_ui(move |ui| crate::gui::pages::bode::ui(ui, &result));
    h.run();
    h.get_by_label_contains("gain and phase against the table");
    for axis in ["x", "y", "z"] {
        let label = format!("gyro {axis}: −3 dB at");
        let node = h.get_by_label_contains(&label);
        let text = format!("{node:?}");
        assert!(text.contains("delay"), "{text}");
    }
}

#[test]
fn dynamic_step_lists_every_frequency_per_mounting() {
    let lines = crate::gui::state::dynamic::instructions(&plan());
    assert_eq!(lines.len(), 3 * (1 + 4));
    assert!(lines[0].contains("+x up"), "{lines:?}");
    assert!(lines[4].contains("60 Hz"), "{lines:?}");
    let plan = plan();
    let mut h = Harness::new_ui(move |ui| {
        for l in crate::gui::state::dynamic::instructions(&plan) {
            ui.label(l);
        }
    });
    h.run();
    let at_30 = h.query_all_by_label_contains("oscillate ±100 °/s at 30 Hz for ");
    assert_eq!(at_30.count(), 3, "once per mounting");
}
