//! The strip of unit cards on the capture pages when several units are calibrated together:
//! each card its unit's serial, what it shows now (streaming, still, the pose it sees and how
//! far from it) and what it has captured; clicking a card shows that unit's plots.

use crate::gui::state::session::Session;
use crate::gui::state::units;
use crate::gui::state::wizard::Action;
use crate::gui::widgets::palette::{DONE, HOLDING, REJECTED};

/// A card's width, points: four cards side by side in a 1280-point window.
const CARD_W: f32 = 290.0;

/// The strip: one card per unit, the selected one framed; a click selects another.
pub fn strip(
    ui: &mut egui::Ui,
    all: &[&Session],
    selected: usize,
    first_serial: &str,
) -> Option<Action> {
    let mut out = None;
    egui::ScrollArea::horizontal()
        .id_salt("unit cards")
        .show(ui, |ui| {
            ui.horizontal(|ui| {
                for s in all {
                    if card(ui, s, s.unit.index == selected, first_serial) {
                        out = Some(Action::SelectUnit(s.unit.index));
                    }
                }
            });
        });
    out
}

/// One unit's card; whether it was clicked.
fn card(ui: &mut egui::Ui, s: &Session, selected: bool, first_serial: &str) -> bool {
    let name = units::name(s, first_serial);
    let (live, counts) = units::card_lines(s);
    let colour = match units::reading(s) {
        _ if s.source.is_none() => REJECTED,
        Some(r) if r.still => DONE,
        Some(_) => HOLDING,
        None => REJECTED,
    };
    let stroke = if selected {
        egui::Stroke::new(2.0, ui.visuals().strong_text_color())
    } else {
        egui::Stroke::new(1.0, ui.visuals().weak_text_color())
    };
    let frame = egui::Frame::group(ui.style())
        .stroke(stroke)
        .inner_margin(4.0);
    let inner = frame.show(ui, |ui| {
        ui.set_width(CARD_W);
        ui.vertical(|ui| {
            ui.horizontal(|ui| {
                let title = if selected {
                    format!("{name} (shown)")
                } else {
                    name.clone()
                };
                ui.strong(title);
                let (dot, _) = ui.allocate_exact_size(egui::vec2(10.0, 10.0), egui::Sense::hover());
                ui.painter().circle_filled(dot.center(), 5.0, colour);
            });
            ui.label(live);
            ui.small(counts);
        });
    });
    let r = ui
        .interact(
            inner.response.rect,
            ui.scope_id().with(("unit card", s.unit.index)),
            egui::Sense::click(),
        )
        .on_hover_text(format!("show {name}'s plots and pages"));
    r.widget_info(|| {
        egui::WidgetInfo::labeled(egui::Role::Button, true, format!("Show unit {name}"))
    });
    r.clicked()
}

/// Results' table of the units: serial, PASS/FAIL, the parameter nearest its limit and how
/// near, the residuals; each row's button opens that unit's page below.
pub fn results_table(
    ui: &mut egui::Ui,
    rows: &[units::ResultRow],
    selected: usize,
) -> Option<Action> {
    let mut out = None;
    ui.heading(format!("{} units", rows.len()));
    egui::Grid::new("units results")
        .striped(true)
        .num_columns(6)
        .show(ui, |ui| {
            for h in [
                "unit",
                "result",
                "nearest its limit",
                "of the limit",
                "residual RMS",
                "",
            ] {
                ui.strong(h);
            }
            ui.end_row();
            for r in rows {
                ui.label(&r.serial);
                let colour = match r.status {
                    "PASS" => DONE,
                    "fitting" | "not fitted" => HOLDING,
                    _ => REJECTED,
                };
                ui.colored_label(colour, r.status);
                // Whole, never truncated: a grid's column is as wide as its last frame's cells,
                // so a truncated cell would keep its column (and itself) cut at 1280 points.
                ui.add(egui::Label::new(&r.worst).extend());
                ui.label(
                    r.of_limit
                        .map_or(String::new(), |f| format!("{:.0} %", f * 100.0)),
                );
                ui.label(r.residual.map_or(String::new(), |(a, g)| {
                    format!("{:.2} mg, {:.3} °/s", a / 9.80665 * 1e3, g.to_degrees())
                }));
                if r.index == selected {
                    ui.label("shown below");
                } else if ui.button(format!("Open {}", r.serial)).clicked() {
                    out = Some(Action::SelectUnit(r.index));
                }
                ui.end_row();
            }
        });
    ui.separator();
    out
}

/// Verify's table of the units: each unit against its own calibration, its verdict whole; each
/// row's button shows that unit's checks below.
pub fn verify_table(
    ui: &mut egui::Ui,
    rows: &[units::VerifyRow],
    selected: usize,
) -> Option<Action> {
    let mut out = None;
    ui.heading(format!(
        "{} units, each verified against its own calibration",
        rows.len()
    ));
    egui::Grid::new("units verified")
        .striped(true)
        .num_columns(4)
        .show(ui, |ui| {
            for h in ["unit", "result", "verdict", ""] {
                ui.strong(h);
            }
            ui.end_row();
            for r in rows {
                ui.label(&r.serial);
                let colour = match r.status {
                    "PASS" => DONE,
                    "capturing" => HOLDING,
                    "FAIL" => REJECTED,
                    _ => ui.visuals().weak_text_color(),
                };
                ui.colored_label(colour, r.status);
                ui.add(egui::Label::new(&r.verdict).extend())
                    .on_hover_text(&r.checked);
                if r.index == selected {
                    ui.label("shown below");
                } else if ui.button(format!("Show {}", r.serial)).clicked() {
                    out = Some(Action::SelectUnit(r.index));
                }
                ui.end_row();
            }
        });
    ui.separator();
    out
}
