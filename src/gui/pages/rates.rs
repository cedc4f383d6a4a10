//! Step 4: the gyroscope's rate-table steps: a grid of mounting × rate, one instruction at a
//! time, and the table stopped before leaving.

use crate::calib::plan::segments::SegmentKind;
use crate::gui::pages::poses::{live_attitude, progress_row, Form};
use crate::gui::state::session::Session;
use crate::gui::state::settings::{duration_text, Settings};
use crate::gui::state::table::RunKind;
use crate::gui::state::wizard::Action;
use crate::gui::widgets::palette::{DONE, HOLDING, REJECTED, ROW, TODO};
use crate::gui::widgets::plots;

/// A rate in °/s with its sign and at most three decimals.
fn rate_text(rate_dps: f64) -> String {
    let t = format!("{rate_dps:+.3}");
    t.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// The Gyroscope page.
pub fn ui(ui: &mut egui::Ui, s: &Session, st: &mut Settings, form: &mut Form) -> Option<Action> {
    let mut out = crate::gui::pages::thermal_step::panel(ui, s);
    ui.heading("Gyroscope: rate table");
    let Some(gp) = s.plan.gyroscope.clone() else {
        ui.label("This plan has no rate steps.");
        return ui.button("Next").clicked().then_some(Action::RatesDone);
    };
    let missing: Vec<SegmentKind> = s
        .tracker
        .missing()
        .into_iter()
        .filter(|k| !k.is_pose())
        .collect();
    let total = gp.mountings.len() * gp.rates_dps.len();
    ui.label(if missing.is_empty() {
        format!("All {total} rate steps captured.")
    } else {
        format!(
            "{} of {total} rate steps captured; about {} of turning left ({} s per step).",
            total - missing.len(),
            duration_text(missing.len() as f64 * gp.hold_s),
            gp.hold_s
        )
    });
    grid(ui, s, &gp.mountings, &gp.rates_dps);
    out = instruction(ui, s, missing.first().copied()).or(out);
    progress_row(ui, s, false);
    if s.held_again.is_some_and(|k| !k.is_pose()) {
        out = crate::gui::pages::poses::held_again_row(ui, s).or(out);
    }
    live_attitude(ui, s);
    out = leave_row(ui, s, missing.is_empty()).or(out);
    plots::time_series(ui, s.samples.held(), &mut st.plots, &mut form.frozen_end);
    out
}

/// Mounting × rate, each cell done / now / to do.
fn grid(
    ui: &mut egui::Ui,
    s: &Session,
    mountings: &[crate::calib::core::axis::SignedAxis],
    rates: &[f64],
) {
    let next = s.rate_step_shown_next();
    // With the table running the steps the grid marks the run's step alone: right after a
    // Skip the unit still turns at the skipped rate for a moment, and that hold is not the
    // step the run's line names.
    let run = s
        .rate_table
        .running(crate::gui::state::table::RunKind::Rates);
    let now = s
        .holding
        .map(|h| h.kind)
        .filter(|k| !run || Some(*k) == next);
    egui::Grid::new("rate grid").striped(true).show(ui, |ui| {
        ui.strong("mounting \\ °/s");
        for r in rates {
            ui.strong(rate_text(*r));
        }
        ui.end_row();
        for &m in mountings {
            ui.strong(format!("{m} up"));
            for &r in rates {
                let kind = SegmentKind::Rate {
                    mounting: m,
                    rate_dps: r,
                };
                let (text, colour) = if s.tracker.captured.iter().any(|c| c.kind == kind) {
                    ("done", DONE)
                } else if now == Some(kind) {
                    ("now", HOLDING)
                } else if next == Some(kind) {
                    ("next", HOLDING)
                } else {
                    ("to do", TODO)
                };
                ui.colored_label(colour, text);
            }
            ui.end_row();
        }
    });
}

/// What to do for the next step, and the simulated table's buttons.
fn instruction(ui: &mut egui::Ui, s: &Session, next: Option<SegmentKind>) -> Option<Action> {
    let mut out = None;
    if s.rate_table.connected() || s.rate_table.note.is_some() {
        return table_instruction(ui, s, next);
    }
    let text = match next {
        Some(SegmentKind::Rate { mounting, rate_dps }) => format!(
            "Mount the unit with {mounting} up on the table, then set the table to {} °/s.",
            rate_text(rate_dps)
        ),
        _ => "All rate steps captured.".to_string(),
    };
    ui.add_sized(
        [ui.available_width(), 28.0],
        egui::Label::new(egui::RichText::new(text).size(18.0)),
    );
    // The row is there even for a real unit, empty, so the rows below stay put.
    ui.horizontal(|ui| {
        ui.set_min_height(ROW);
        if !s.is_sim() || next.is_none() {
            return;
        }
        if ui.button("Do it on the simulated table").clicked() {
            out = Some(Action::TableStep);
        }
        let auto = ui
            .add_enabled(!s.table_auto, egui::Button::new("Run the remaining steps"))
            .on_hover_text("the simulated table sets each remaining step in turn, by itself")
            .on_disabled_hover_text("the simulated table runs them already");
        if auto.clicked() {
            out = Some(Action::RunTable);
        }
        if s.table_auto {
            ui.label("the simulated table runs the remaining steps…");
        }
    });
    out
}

/// With a rate table connected: the table runs the steps ("Run the steps"), the page shows
/// which, and the red stop is on the bar above every page.
fn table_instruction(ui: &mut egui::Ui, s: &Session, next: Option<SegmentKind>) -> Option<Action> {
    let text = match next {
        Some(_) if s.rate_table.running(RunKind::Rates) => {
            "The table runs the rate steps: each hold starts once it is settled and the gyro agrees."
        }
        Some(_) => "Run the steps: the table turns through every step still missing, by itself.",
        None => "All rate steps captured.",
    };
    ui.add_sized(
        [ui.available_width(), 28.0],
        egui::Label::new(egui::RichText::new(text).size(18.0)),
    );
    crate::gui::widgets::table_bar::run_panel(ui, s, RunKind::Rates)
}

/// Leaving the step: the table must be stopped first.
fn leave_row(ui: &mut egui::Ui, s: &Session, complete: bool) -> Option<Action> {
    let mut out = None;
    let verifying = s.verifying();
    ui.horizontal(|ui| {
        ui.set_min_height(ROW);
        let turning = s.table_turning();
        let label = match (complete, verifying) {
            (true, true) => "Next: verification",
            (true, false) => "Next: results",
            (false, true) => "Verify with what is captured",
            (false, false) => "Fit with what is captured",
        };
        // With an oscillating table the rate steps lead to it, not to the fit.
        let label = match (s.dynamic_planned(), complete) {
            (true, true) => "Next: oscillating table",
            (true, false) => "Skip to the oscillating table",
            (false, _) => label,
        };
        if ui
            .add_enabled(!turning, egui::Button::new(label))
            .on_disabled_hover_text("stop the table first")
            .clicked()
        {
            out = Some(Action::RatesDone);
        }
        if turning {
            let text = match s.recent_turn() {
                Some((up, w)) => format!(
                    "The table still turns (the gyro reads {} °/s about {up} up): stop it before going on.",
                    rate_text(w.round())
                ),
                None => "The table still turns: stop it before going on.".to_string(),
            };
            // A warning once every step is in; while steps remain it is only the state.
            if complete {
                ui.colored_label(REJECTED, text);
            } else {
                ui.label(text);
            }
            if s.is_sim() && !s.rate_table.connected() && ui.button("Stop the table").clicked() {
                out = Some(Action::StopTable);
            }
        }
    });
    out
}
