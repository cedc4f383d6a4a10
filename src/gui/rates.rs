//! Step 4: the gyroscope's rate-table steps, one instruction at a time.

use super::app::{App, Step};
use super::plots;
use super::poses::live_attitude;
use crate::calib::segments::SegmentKind;
use crate::calib::sim::Command;

pub fn show(app: &mut App, ui: &mut egui::Ui) {
    ui.heading("Gyroscope: rate table");
    let missing: Vec<SegmentKind> = app
        .tracker
        .missing()
        .into_iter()
        .filter(|k| !k.is_pose())
        .collect();
    let total = app
        .tracker
        .planned()
        .iter()
        .filter(|k| !k.is_pose())
        .count();
    ui.label(format!(
        "{} of {total} rate steps captured",
        total - missing.len()
    ));
    // Without a table to hand the operator may still fit: the fit then says what it lacks.
    let verifying = app.verify.is_some();
    let label = if verifying {
        "Verify with what is captured"
    } else {
        "Fit with what is captured"
    };
    if !missing.is_empty() && ui.button(label).clicked() {
        if verifying {
            super::verify::finish(app);
        } else {
            app.step = Step::Results;
            app.start_fit();
        }
        return;
    }
    match missing.first() {
        Some(&SegmentKind::Rate { mounting, rate_dps }) => {
            ui.label(egui::RichText::new(format!("Mount the unit with {mounting} up on the table, then set the table to {rate_dps:+} °/s.")).size(18.0));
            if let Some((label, f, left)) = &app.holding {
                ui.add(
                    egui::ProgressBar::new(*f as f32)
                        .text(format!("{label}: {:.0} %, {left:.0} s left", f * 100.0)),
                );
            }
            // A fixed id: the progress bar above comes and goes, which would renumber the button.
            let is_sim = app.source.as_ref().is_some_and(|s| s.is_sim());
            let clicked = ui
                .push_id("sim table", |ui| {
                    is_sim && ui.button("Do it on the simulated table").clicked()
                })
                .inner;
            if clicked {
                let commands = table_commands(app, mounting, rate_dps, false);
                if let Some(src) = &app.source {
                    for c in &commands {
                        src.command(*c);
                    }
                }
                app.say(format!("simulated table: {commands:?}"));
            }
        }
        _ => {
            ui.label("All rate steps captured.");
            let next = if app.verify.is_some() {
                "Next: verification"
            } else {
                "Next: results"
            };
            if ui.button(next).clicked() {
                if app.verify.is_some() {
                    super::verify::finish(app);
                } else {
                    app.step = Step::Results;
                    app.start_fit();
                }
            }
        }
    }
    live_attitude(app, ui);
    plots::time_series(
        ui,
        &app.samples,
        &mut app.settings.plots,
        &mut app.frozen_end,
    );
}

/// What the simulated table needs for a step: remount the unit when it is not already up on
/// that axis (or always, with `remount`), then set the rate.
pub fn table_commands(
    app: &App,
    mounting: crate::calib::axis::SignedAxis,
    rate_dps: f64,
    remount: bool,
) -> Vec<Command> {
    let up = app
        .samples
        .last()
        .and_then(|s| crate::calib::axis::SignedAxis::nearest(&s.accel))
        .map(|(a, _)| a);
    let mut commands = Vec::new();
    if remount || up != Some(mounting) {
        commands.push(Command::Mount(mounting));
    }
    commands.push(Command::Rate(rate_dps));
    commands
}
