//! Step 2: the test plan: preset, hold times, rates, gravity.

use super::app::{App, Step};
use super::connect::labelled;
use crate::calib::plan::{normal_gravity, Plan};
use crate::calib::progress::Tracker;

pub fn show(app: &mut App, ui: &mut egui::Ui) {
    ui.heading("Test plan");
    let s = &mut app.settings;
    ui.horizontal(|ui| {
        for (name, label) in [
            ("seed", "seed (10 min per pose, as the paper)"),
            ("quick", "quick (20 s per pose)"),
        ] {
            if ui.radio(s.preset == name, label).clicked() {
                s.preset = name.into();
                let p = Plan::preset(name).unwrap_or_else(Plan::quick);
                s.pose_hold_s = p.accelerometer.hold_s;
                s.rate_hold_s = p.gyroscope.as_ref().map_or(10.0, |g| g.hold_s);
            }
        }
    });
    labelled(ui, "Hold per pose, s", |ui| {
        ui.add(egui::DragValue::new(&mut s.pose_hold_s).range(1.0..=3600.0))
    });
    labelled(ui, "Hold per rate step, s", |ui| {
        ui.add(egui::DragValue::new(&mut s.rate_hold_s).range(1.0..=3600.0))
    });
    labelled(ui, "Rates, °/s", |ui| {
        ui.text_edit_singleline(&mut s.rates_dps)
    });
    labelled(ui, "Local gravity, m/s²", |ui| {
        ui.add(
            egui::DragValue::new(&mut s.gravity)
                .speed(1e-4)
                .range(9.7..=9.9),
        )
    });
    if ui.button("Gravity at 45° latitude, sea level").clicked() {
        s.gravity = normal_gravity(45.0, 0.0);
    }
    if ui.button("Start the poses").clicked() {
        start(app);
    }
}

/// Take the plan as set and go on to the poses, or say what is wrong with it.
pub fn start(app: &mut App) {
    match build(app) {
        Ok(plan) => {
            app.tracker = Tracker::new(&plan);
            app.plan = plan;
            app.error = None;
            app.step = Step::Poses;
        }
        Err(e) => app.error = Some(e),
    }
}

fn build(app: &App) -> Result<Plan, String> {
    let s = &app.settings;
    let mut plan = Plan::preset(&s.preset).unwrap_or_else(Plan::quick);
    plan.accelerometer.hold_s = s.pose_hold_s;
    plan.gravity_mps2 = Some(s.gravity);
    if let Some(g) = &mut plan.gyroscope {
        g.hold_s = s.rate_hold_s;
        g.rates_dps = s
            .rates_dps
            .split([' ', ','])
            .filter(|t| !t.is_empty())
            .map(|t| {
                t.parse::<f64>()
                    .map_err(|_| format!("rates: '{t}' is not a number"))
            })
            .collect::<Result<_, _>>()?;
    }
    plan.validate().map_err(|e| e.to_string())?;
    Ok(plan)
}
