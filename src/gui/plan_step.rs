//! Step 2: the test plan: preset, hold times, rates, gravity.

use super::app::{App, Step};
use super::connect::labelled;
use crate::calib::plan::{normal_gravity, Plan};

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
    ui.horizontal(|ui| {
        labelled(ui, "Latitude, °", |ui| {
            ui.add(
                egui::DragValue::new(&mut s.latitude_deg)
                    .speed(0.01)
                    .range(-90.0..=90.0),
            )
        });
        labelled(ui, "Height, m", |ui| {
            ui.add(
                egui::DragValue::new(&mut s.height_m)
                    .speed(1.0)
                    .range(-500.0..=9000.0),
            )
        });
        if ui.button("Gravity from latitude and height").clicked() {
            s.gravity = normal_gravity(s.latitude_deg, s.height_m);
        }
    });
    ui.checkbox(
        &mut s.earth_rate,
        "Earth rate in the gyro references (vertical part, from the latitude)",
    );
    ui.separator();
    labelled(ui, "Plan file", |ui| {
        ui.text_edit_singleline(&mut s.plan_path)
    });
    let (load_clicked, save_clicked) = ui
        .horizontal(|ui| {
            (
                ui.button("Load plan").clicked(),
                ui.button("Save plan").clicked(),
            )
        })
        .inner;
    if load_clicked {
        match load(&app.settings.plan_path) {
            Ok(plan) => {
                apply(&mut app.settings, &plan);
                app.error = None;
            }
            Err(e) => app.error = Some(e),
        }
    }
    if save_clicked {
        let path = app.settings.plan_path.clone();
        app.error = build(app)
            .and_then(|plan| {
                std::fs::write(&path, plan.to_toml()).map_err(|e| format!("{path}: {e}"))
            })
            .err();
    }
    if ui.button("Start the poses").clicked() {
        start(app);
    }
}

fn load(path: &str) -> Result<Plan, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    Plan::from_toml(&text).map_err(|e| format!("{path}: {e}"))
}

/// Put a loaded plan's values into the fields.
fn apply(s: &mut super::app::Settings, plan: &Plan) {
    s.preset = if plan.name == "seed" {
        "seed".into()
    } else {
        "quick".into()
    };
    s.pose_hold_s = plan.accelerometer.hold_s;
    s.gravity = plan.gravity();
    s.earth_rate = plan.earth_rate;
    if let Some(lat) = plan.latitude_deg {
        s.latitude_deg = lat;
    }
    if let Some(g) = &plan.gyroscope {
        s.rate_hold_s = g.hold_s;
        s.rates_dps = g
            .rates_dps
            .iter()
            .map(|r| r.to_string())
            .collect::<Vec<_>>()
            .join(" ");
    }
}

/// Take the plan as set and go on to the poses, or say what is wrong with it.
pub fn start(app: &mut App) {
    match build(app) {
        Ok(plan) => {
            app.restart_capture(plan);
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
    plan.latitude_deg = Some(s.latitude_deg);
    plan.height_m = Some(s.height_m);
    plan.earth_rate = s.earth_rate;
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
