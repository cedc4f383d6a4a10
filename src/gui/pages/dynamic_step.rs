//! Step 4b: the oscillating table, for plans with `[dynamic]`. One instruction at a
//! time per mounting and frequency, a live view of the gyro and the table's own rate over the
//! last cycles, each oscillation captured from the live stream (whole cycles after the
//! settling, found by [`crate::calib::dynamic::detect_oscillations`] on the stream since the last rest), and the
//! estimate from the captured oscillations for Results' Bode plot and the export.
//!
//! The table's rate comes with the samples (`table_dps`: the simulated table, or a text
//! unit's `table` column); without it only the gain is measured, and the result says so.

use crate::calib::core::axis::AXIS_NAMES;
use crate::calib::plan::DynamicPlan;
use crate::gui::state::dynamic::{instructions, sim_rate_hz, SIM_RATES_HZ};
use crate::gui::state::session::Session;
use crate::gui::state::settings::{duration_text, Settings};
use crate::gui::state::wizard::Action;
use crate::gui::widgets::palette::{DONE, HOLDING, REJECTED, ROW, TODO};
use egui_plot::{Line, PlotPoints};

/// The table's line in the live view: apart from the three gyro axes' colours.
const TABLE: egui::Color32 = egui::Color32::from_gray(225);
/// Cycles of the oscillation shown live.
const LIVE_CYCLES: f64 = 4.0;
/// The live view spans at most this, seconds (and at least a tenth of a second).
const LIVE_MAX_S: f64 = 4.0;

/// The Plan page's line on the oscillating table: what it holds, and a way to drop it.
pub fn plan_row(ui: &mut egui::Ui, st: &mut Settings) {
    let Some(d) = &st.dynamic else {
        return;
    };
    let mounts: Vec<String> = d.mountings.iter().map(|m| m.to_string()).collect();
    let freqs: Vec<String> = d.frequencies_hz.iter().map(|f| f.to_string()).collect();
    let text = format!(
        "Oscillating table: {} up; {} Hz; ±{} °/s, {} s each — {} of oscillating",
        mounts.join(", "),
        freqs.join(", "),
        d.amplitude_dps,
        d.hold_s,
        duration_text(d.duration_s())
    );
    let mut drop = false;
    ui.horizontal(|ui| {
        ui.label(text);
        drop = ui.button("Drop the oscillating table").clicked();
    });
    if drop {
        st.dynamic = None;
        st.preset = crate::gui::state::settings::Preset::Custom;
    }
}

/// The Connect page's sample rate of the simulated unit.
pub fn sim_rate_field(ui: &mut egui::Ui, st: &mut Settings) {
    crate::gui::widgets::form::labelled(ui, "Simulated sample rate", |ui| {
        egui::ComboBox::from_id_salt("sim rate")
            .selected_text(format!("{} Hz", sim_rate_hz(st)))
            .show_ui(ui, |ui| {
                for r in SIM_RATES_HZ {
                    ui.selectable_value(&mut st.sim_rate_hz, r, format!("{r} Hz"));
                }
            })
            .response
            .on_hover_text(format!(
                "an oscillating table needs {} samples per cycle: 80 Hz needs 640 Hz",
                crate::calib::dynamic::MIN_SAMPLES_PER_CYCLE
            ))
    });
}

/// The Dynamic page.
pub fn ui(ui: &mut egui::Ui, s: &Session) -> Option<Action> {
    ui.heading("Dynamic: the oscillating table");
    let Some(d) = s.plan.dynamic.clone() else {
        ui.label("This plan has no oscillating table.");
        return ui.button("Next").clicked().then_some(Action::DynamicDone);
    };
    let total = d.mountings.len() * d.frequencies_hz.len();
    let done = s.dynstep.captured.len();
    ui.label(if done >= total {
        format!("{total} of {total} oscillations captured (±{} °/s).", d.amplitude_dps)
    } else {
        format!(
            "{done} of {total} oscillations captured; about {} of oscillating left ({} s each, ±{} °/s).",
            duration_text((total - done) as f64 * d.hold_s),
            d.hold_s,
            d.amplitude_dps
        )
    });
    grid(ui, s, &d);
    let mut out = instruction(ui, s, &d);
    status_row(ui, s);
    live_plot(ui, s, &d);
    out = leave_row(ui, s, done >= total).or(out);
    egui::CollapsingHeader::new("The whole sequence")
        .default_open(false)
        .show(ui, |ui| {
            for line in instructions(&s.plan) {
                ui.label(line);
            }
        });
    out
}

/// Mounting × frequency, each cell done / now / next / to do.
fn grid(ui: &mut egui::Ui, s: &Session, d: &DynamicPlan) {
    let now = s.dynstep.under_way.map(|u| (u.mounting, u.planned_hz));
    let next = s.next_oscillation();
    egui::Grid::new("oscillation grid")
        .striped(true)
        .show(ui, |ui| {
            ui.strong("mounting \\ Hz");
            for f in &d.frequencies_hz {
                ui.strong(f.to_string());
            }
            ui.end_row();
            for &m in &d.mountings {
                ui.strong(format!("{m} up"));
                for &f in &d.frequencies_hz {
                    let (text, colour) = if s.oscillation_captured(m, f) {
                        ("done", DONE)
                    } else if now == Some((m, f)) {
                        ("now", HOLDING)
                    } else if next == Some((m, f)) {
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

/// What to do next, in large type, and the simulated table's buttons.
fn instruction(ui: &mut egui::Ui, s: &Session, d: &DynamicPlan) -> Option<Action> {
    let next = s.next_oscillation();
    let text = match next {
        Some((m, f)) => format!(
            "Mount the unit with {m} up, oscillate at {f} Hz, ±{} °/s, for {}, then stop.",
            d.amplitude_dps,
            crate::gui::state::dynamic::oscillation_length(&s.plan, d, f)
        ),
        None => "All oscillations captured.".to_string(),
    };
    ui.add_sized(
        [ui.available_width(), 28.0],
        egui::Label::new(egui::RichText::new(text).size(18.0)),
    );
    if s.rate_table.connected() || s.rate_table.note.is_some() {
        // The connected table runs them: "Run the oscillations", and the red stop above.
        return crate::gui::widgets::table_bar::run_panel(
            ui,
            s,
            crate::gui::state::table::RunKind::Oscillations,
        );
    }
    let mut out = None;
    // The row is there for a real unit too, empty, so the rows below stay put.
    ui.horizontal(|ui| {
        ui.set_min_height(ROW);
        if !s.is_sim() || next.is_none() {
            return;
        }
        if ui.button("Oscillate the simulated table").clicked() {
            out = Some(Action::Oscillate);
        }
        let auto = ui
            .add_enabled(
                !s.dynstep.auto,
                egui::Button::new("Run the remaining oscillations"),
            )
            .on_hover_text("the simulated table runs each remaining oscillation in turn")
            .on_disabled_hover_text("the simulated table runs them already");
        if auto.clicked() {
            out = Some(Action::RunOscillations);
        }
        if s.dynstep.auto {
            ui.label("the simulated table runs the remaining oscillations…");
        }
    });
    out
}

/// The oscillation under way, or why the last one was not captured.
fn status_row(ui: &mut egui::Ui, s: &Session) {
    ui.horizontal(|ui| {
        ui.set_min_height(ROW);
        let hold = s.plan.dynamic.as_ref().map_or(0.0, |d| d.hold_s);
        if let Some(u) = s.dynstep.under_way {
            ui.colored_label(
                HOLDING,
                format!(
                    "oscillating at {} Hz with {} up: {:.1} of {hold} s",
                    u.planned_hz, u.mounting, u.held_s
                ),
            );
        } else if s.table_oscillating() {
            ui.colored_label(HOLDING, "the table moves: waiting for whole cycles…");
        } else if let Some(r) = &s.dynstep.rejection {
            ui.colored_label(REJECTED, crate::gui::plain(r));
        }
    });
}

/// The gyro's three axes and the table's rate over the last few cycles, °/s.
fn live_plot(ui: &mut egui::Ui, s: &Session, d: &DynamicPlan) {
    let freq = s
        .dynstep
        .under_way
        .map(|u| u.planned_hz)
        .or(s.next_oscillation().map(|(_, f)| f))
        .or(d.frequencies_hz.first().copied())
        .unwrap_or(1.0);
    let span = (LIVE_CYCLES / freq).clamp(0.1, LIVE_MAX_S);
    let recent = s.samples.tail((span * s.rate_hz()) as usize);
    let (n, from) = (recent.len(), s.samples.len() - recent.len());
    let reset = crate::gui::widgets::plots::reset_row(ui, "gyro and table over the last cycles");
    crate::gui::widgets::plots::plot("dynamic live", 220.0, reset)
        .x_axis_label("time, s")
        .y_axis_label("°/s")
        .show(ui, |p| {
            if let Some(t) = s.dynstep.table_dps.get(from..from + n) {
                let pts: Vec<[f64; 2]> = recent
                    .iter()
                    .zip(t)
                    .filter(|(_, v)| v.is_finite())
                    .map(|(x, v)| [x.t_s, *v])
                    .collect();
                if !pts.is_empty() {
                    p.line(
                        Line::new("table", PlotPoints::new(pts))
                            .color(TABLE)
                            .width(2.5),
                    );
                }
            }
            for k in 0..3 {
                let pts: Vec<[f64; 2]> = recent
                    .iter()
                    .map(|x| [x.t_s, x.gyro[k].to_degrees()])
                    .collect();
                p.line(
                    Line::new(format!("gyro {}", AXIS_NAMES[k]), PlotPoints::new(pts))
                        .color(crate::gui::widgets::plots::colour(3 + k)),
                );
            }
        });
}

/// Leaving the step: the table must be at rest first.
fn leave_row(ui: &mut egui::Ui, s: &Session, complete: bool) -> Option<Action> {
    let mut out = None;
    ui.horizontal(|ui| {
        ui.set_min_height(ROW);
        let moving = s.table_oscillating();
        let label = match (complete, s.dynstep.captured.is_empty()) {
            (true, _) => "Next: results",
            (false, false) => "Fit with what is captured",
            (false, true) => "Skip the oscillating table",
        };
        if ui
            .add_enabled(!moving, egui::Button::new(label))
            .on_disabled_hover_text("the table still oscillates")
            .clicked()
        {
            out = Some(Action::DynamicDone);
        }
        if moving {
            ui.label("The table oscillates: wait for it to stop before going on.");
        }
    });
    out
}

/// The autopilot on this page: run the oscillations, then on to the fit.
pub fn autopilot(s: &Session) -> Option<Action> {
    if s.next_oscillation().is_none() {
        return (!s.table_oscillating()).then_some(Action::DynamicDone);
    }
    (!s.dynstep.auto).then_some(Action::RunOscillations)
}
