//! Step 2: the test plan: preset, hold times, rates, gravity.

use crate::calib::plan::{normal_gravity, Plan};
use crate::gui::state::errors::PlanFormError;
use crate::gui::state::session::Session;
use crate::gui::state::settings::{duration_text, hold_time_s, Preset, Settings};
use crate::gui::state::wizard::Action;
use crate::gui::widgets::form::labelled;

/// The Plan page's own state.
#[derive(Default)]
pub struct Form {
    /// What went wrong with the last load or save, until the next one.
    pub error: Option<PlanFormError>,
    /// A hand-held session's recording, fitted in place of a capture (a free plan).
    pub hand_held: crate::gui::widgets::hand_held_log::HandHeldLog,
}

/// The Plan page.
pub fn ui(ui: &mut egui::Ui, s: &Session, st: &mut Settings, form: &mut Form) -> Option<Action> {
    ui.heading("Test plan");
    // A preset is its own plan: none has an oscillating table, so none is offered while the
    // plan has one (it would look chosen while the plan is not that preset's).
    let oscillating = st.dynamic.is_some();
    for preset in Preset::OFFERED {
        let radio = ui
            .add_enabled(
                !oscillating,
                egui::RadioButton::new(st.preset == preset && !oscillating, preset.label()),
            )
            .on_disabled_hover_text(
                "the plan has an oscillating table, which no preset has: \"Drop the oscillating \
                 table\" below first, or load another plan",
            );
        let radio = match preset {
            Preset::Free => radio.on_hover_text(crate::gui::pages::free_step::PRESET_TIP),
            _ => radio,
        };
        if radio.clicked() {
            st.choose_preset(preset);
            // A file's error is about that file, not the plan chosen now.
            form.error = None;
        }
    }
    if st.preset == Preset::Custom {
        ui.label("Custom plan (loaded or changed by hand).");
    }
    if st.preset == Preset::Free {
        crate::gui::pages::free_step::plan_fields(ui, st);
    } else if holds(ui, st) {
        form.error = None;
    }
    gravity(ui, st);
    ui.separator();
    labelled(ui, "Plan file", |ui| {
        ui.text_edit_singleline(&mut st.plan_path)
    });
    ui.horizontal(|ui| {
        if ui.button("Load plan").clicked() {
            form.error = load(&st.plan_path).map(|p| st.apply_plan(&p)).err();
        }
        if ui.button("Save plan").clicked() {
            let path = st.plan_path.clone();
            form.error = st.plan().and_then(|p| save(&path, &p)).err();
        }
    });
    crate::gui::pages::dynamic_step::plan_row(ui, st);
    let plan = st.plan().and_then(|p| s.check_dynamic_rate(p));
    match (&plan, &form.error) {
        (_, Some(e)) | (Err(e), None) => {
            ui.label(error_text(e));
        }
        (Ok(p), None) => {
            if let Some(why) = s.beyond_the_table(p) {
                ui.colored_label(
                    crate::gui::widgets::palette::REJECTED,
                    format!("{why}. \"Run the steps\" will refuse it: change the plan here, or turn those steps by hand."),
                );
            }
            ui.label(
                crate::gui::state::thermal::hold_time_text(p).unwrap_or_else(|| {
                    format!(
                        "Total hold time: {} (moving the unit between holds not counted).",
                        duration_text(hold_time_s(p))
                    )
                }),
            );
        }
    }
    // Below the choices, so that it appearing does not move them under the pointer.
    captures_line(ui, s);
    let (go_on, start, noise) = buttons(ui, s, &plan);
    let fit = match st.preset {
        Preset::Free => form.hand_held.ui(ui, plan.as_ref().ok()),
        _ => None,
    };
    if fit.is_some() {
        return fit;
    }
    if noise {
        return Some(Action::GoTo(crate::gui::state::wizard::Step::Noise));
    }
    if go_on {
        return Some(Action::GoTo(crate::gui::state::wizard::Step::Poses));
    }
    plan.ok()
        .filter(|_| start)
        .map(|p| Action::StartPoses(Box::new(p)))
}

/// The way on: go on with the captures, start (again), or the noise first.
fn buttons(
    ui: &mut egui::Ui,
    s: &Session,
    plan: &Result<Plan, PlanFormError>,
) -> (bool, bool, bool) {
    let mut go_on = false;
    let (start, noise) = ui
        .horizontal(|ui| {
            if go_on_offered(s) {
                go_on = ui
                    .button("Go on with the captures")
                    .on_hover_text("back to the poses, nothing discarded")
                    .clicked();
            }
            let words = if go_on_offered(s) && s.exported.is_empty() {
                "Start again (discards the captures)"
            } else if go_on_offered(s) {
                "Start a new calibration"
            } else {
                "Start the poses"
            };
            let start = ui
                .add_enabled(plan.is_ok(), egui::Button::new(words))
                .on_disabled_hover_text(match plan {
                    Err(e) => format!("the plan cannot be used: {e}"),
                    Ok(_) => String::new(),
                })
                .clicked();
            let noise = ui
                .button("Noise first: a long still hold")
                .on_hover_text("optional: the Allan deviation of each axis over a still hold of up to hours (noise densities, bias instability, random walk; Kalibr's imu.yaml)")
                .clicked();
            (start, noise)
        })
        .inner;
    (go_on, start, noise)
}

/// Whether the current plan has captures to go on with.
fn go_on_offered(s: &Session) -> bool {
    s.capture_started && !s.tracker.captured.is_empty()
}

fn holds(ui: &mut egui::Ui, st: &mut Settings) -> bool {
    let before = (st.pose_hold_s, st.rate_hold_s, st.rates_dps.clone());
    labelled(ui, "Hold per pose, s", |ui| {
        ui.add(egui::DragValue::new(&mut st.pose_hold_s).range(1.0..=3600.0))
            .on_hover_text("how long the unit stays still in each of the six poses")
    });
    labelled(ui, "Hold per rate step, s", |ui| {
        ui.add(egui::DragValue::new(&mut st.rate_hold_s).range(1.0..=3600.0))
            .on_hover_text("how long the table turns steadily at each rate")
    });
    labelled(ui, "Rates, °/s", |ui| {
        ui.text_edit_singleline(&mut st.rates_dps)
            .on_hover_text("table rates in degrees per second, separated by spaces; each is done with x, y and z up")
    });
    labelled(ui, "Gyroscope full scale, °/s", |ui| {
        ui.add(egui::DragValue::new(&mut st.gyro_full_scale_dps).range(1.0..=100_000.0))
            .on_hover_text(
                "the unit's gyroscope range (its datasheet): every rate step must stay within it",
            )
    });
    labelled(ui, "Chamber plateaus, °C", |ui| {
        ui.text_edit_singleline(&mut st.plateaus_c)
            .on_hover_text("temperature-chamber plateaus, separated by spaces (empty: no chamber); the poses and rate steps are held at each")
    });
    let changed = before != (st.pose_hold_s, st.rate_hold_s, st.rates_dps.clone());
    if changed {
        st.preset = Preset::Custom;
    }
    changed
}

fn gravity(ui: &mut egui::Ui, st: &mut Settings) {
    labelled(ui, "Local gravity, m/s²", |ui| {
        ui.add(
            egui::DragValue::new(&mut st.gravity)
                .speed(1e-4)
                .range(9.7..=9.9),
        )
        .on_hover_text("the reference |g| for the poses; 9.80665 is standard gravity")
    });
    ui.horizontal(|ui| {
        labelled(ui, "Latitude, °", |ui| {
            ui.add(
                egui::DragValue::new(&mut st.latitude_deg)
                    .speed(0.01)
                    .range(-90.0..=90.0),
            )
        });
        labelled(ui, "Height, m", |ui| {
            ui.add(
                egui::DragValue::new(&mut st.height_m)
                    .speed(1.0)
                    .range(-500.0..=9000.0),
            )
        });
        if ui
            .button("Gravity from latitude and height")
            .on_hover_text("WGS-84 normal gravity at this latitude and height")
            .clicked()
        {
            st.gravity = normal_gravity(st.latitude_deg, st.height_m);
        }
    });
    ui.checkbox(&mut st.earth_rate, "Include the Earth's rotation in the rate references")
        .on_hover_text("adds the vertical part of the Earth's rate (15 °/h × sin latitude) to each rate step's reference; matters only for very good gyroscopes");
}

/// A plan's error as the page shows it, in red and in monospace: a TOML error quotes the line
/// with a caret under the column, which only a font of equal widths keeps under it.
pub fn error_text(e: &PlanFormError) -> egui::RichText {
    egui::RichText::new(crate::gui::plain(&e.to_string()))
        .monospace()
        .color(crate::gui::widgets::palette::REJECTED)
}

/// Whether a `--plan` spec names a preset rather than a file.
pub fn is_preset(spec: &str) -> bool {
    Plan::preset(spec).is_some()
}

fn load(path: &str) -> Result<Plan, PlanFormError> {
    let text = std::fs::read_to_string(path).map_err(|source| PlanFormError::Read {
        path: path.to_string(),
        source,
    })?;
    Plan::from_toml(&text).map_err(|source| PlanFormError::Parse {
        path: path.to_string(),
        source,
    })
}

fn save(path: &str, plan: &Plan) -> Result<(), PlanFormError> {
    crate::io::files::write_bytes(std::path::Path::new(path), plan.to_toml().as_bytes()).map_err(
        |source| PlanFormError::Write {
            path: path.to_string(),
            source,
        },
    )
}

/// What starting the poses again does to the captures on the current plan: discards them, or,
/// exported (they are in their files), begins the next calibration.
fn captures_line(ui: &mut egui::Ui, s: &Session) {
    if !s.capture_started || s.tracker.captured.is_empty() {
        return;
    }
    let n = s.tracker.captured.len();
    let what = if n == 1 { "capture" } else { "captures" };
    ui.label(if s.exported.is_empty() {
        format!("{n} {what} on the current plan: starting the poses again discards them.")
    } else {
        format!(
            "{n} {what} on the current plan, exported (their files are written): starting the \
             poses again begins a new calibration, whose files never replace them."
        )
    });
}
