//! The Connect page's rate table: "Connect a rate table" — its port, protocol, baud and
//! fastest rate, or (with the simulated unit) the simulated table that turns it — and, once
//! connected, what it is and a way to close it.

use crate::gui::state::session::Session;
use crate::gui::state::table::TableChoice;
use crate::gui::state::wizard::Action;
use crate::gui::widgets::form::labelled;
use crate::io::table::Protocol;

/// The table's part of the Connect page; `sim_unit` says whether the simulated IMU is chosen.
pub fn fields(
    ui: &mut egui::Ui,
    s: &Session,
    c: &mut TableChoice,
    sim_unit: bool,
) -> Option<Action> {
    ui.separator();
    if let Some(link) = &s.rate_table.link {
        let mut out = None;
        ui.horizontal(|ui| {
            ui.label(format!(
                "Rate table: {} — {}, up to {} °/s",
                link.name, link.about, link.caps.max_rate_dps
            ));
            if ui.button("Close the table").clicked() {
                out = Some(Action::CloseTable);
            }
        });
        return out;
    }
    ui.checkbox(&mut c.enabled, "Connect a rate table")
        .on_hover_text("memscal turns the table through the rate steps and oscillations, and stops it on every way out");
    if !c.enabled {
        return None;
    }
    if !sim_unit {
        c.sim = false;
    }
    ui.indent("table", |ui| {
        if sim_unit {
            ui.radio_value(&mut c.sim, true, "Simulated table (turns the simulated unit)");
            ui.radio_value(&mut c.sim, false, "A table on a serial port");
        }
        if !c.sim {
            labelled(ui, "Table port", |ui| ui.text_edit_singleline(&mut c.port));
            labelled(ui, "Table protocol", |ui| {
                egui::ComboBox::from_id_salt("table protocol")
                    .selected_text(protocol_name(c.protocol))
                    .show_ui(ui, |ui| {
                        for p in [Protocol::Aerosmith, Protocol::Gcode] {
                            ui.selectable_value(&mut c.protocol, p, protocol_name(p));
                        }
                    })
                    .response
            });
            labelled(ui, "Table baud", |ui| ui.add(egui::DragValue::new(&mut c.baud)));
        }
        labelled(ui, "Table max rate °/s", |ui| {
            ui.add(egui::DragValue::new(&mut c.max_rate_dps).range(1.0..=100_000.0))
                .on_hover_text("the table's fastest rate from its specification: every planned rate is checked against it before the table turns")
        });
        labelled(ui, "Table acceleration °/s²", |ui| {
            ui.add(egui::DragValue::new(&mut c.accel_dps2).range(1.0..=10_000.0))
        });
    });
    // Once the unit is open the table connects on its own button; before, with the unit.
    let open = s.source.is_some();
    (open && ui.button("Connect the table").clicked())
        .then(|| Action::OpenTable(Box::new(c.clone())))
}

/// A protocol's name on screen.
fn protocol_name(p: Protocol) -> &'static str {
    match p {
        Protocol::Aerosmith => "Ideal Aerosmith (ASCII)",
        Protocol::Gcode => "G-code (Klipper, Marlin, GRBL)",
    }
}
