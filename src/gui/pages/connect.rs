//! Step 1: choose the unit (a serial port or the simulated IMU), say who and what.

use crate::gui::state::session::Session;
use crate::gui::state::settings::{AccelChoice, GyroChoice, ProtocolChoice, Settings};
use crate::gui::state::wizard::Action;
use crate::gui::widgets::form::labelled;
use crate::io::reader::list_ports;

/// The Connect page's own state.
#[derive(Default)]
pub struct Form {
    /// Serial ports as last listed: (path, what the OS says of it).
    pub ports: Option<Vec<(String, String)>>,
    /// The serial port of the next unit to add beside those connected.
    pub next_port: String,
}

/// The Connect page; `all` every unit connected (the selected one, `s`, among them).
pub fn ui(
    ui: &mut egui::Ui,
    s: &Session,
    all: &[&Session],
    st: &mut Settings,
    form: &mut Form,
) -> Option<Action> {
    ui.heading("Connect the unit");
    let open = s.source.is_some();
    ui.add_enabled_ui(!open, |ui| {
        ui.radio_value(&mut st.use_sim, true, "Simulated IMU (no hardware)");
        if st.use_sim {
            crate::gui::pages::dynamic_step::sim_rate_field(ui, st);
        }
        ui.radio_value(&mut st.use_sim, false, "Serial port");
        if !st.use_sim {
            serial_fields(ui, st, form);
        }
    });
    crate::gui::widgets::port_doctor::show(ui, s, st);
    let table = crate::gui::widgets::table_form::fields(ui, s, &mut st.table, st.use_sim);
    if table.is_some() {
        return table;
    }
    ui.separator();
    labelled(ui, "Unit serial number", |ui| {
        ui.text_edit_singleline(&mut st.unit_serial)
    });
    labelled(ui, "Operator", |ui| {
        ui.text_edit_singleline(&mut st.operator)
    });
    if !open {
        let label = if st.use_sim {
            "Connect"
        } else {
            "Open and preview"
        };
        return ui.button(label).clicked().then_some(Action::Open);
    }
    if let Some(add) = add_unit_row(ui, s, all, st, form) {
        return Some(add);
    }
    if s.is_sim() {
        return ui
            .button("Continue to the plan")
            .clicked()
            .then_some(Action::Continue);
    }
    // A real unit: its data is shown here first, so a wrong column map or unit shows before
    // any capture, and a silent port says so.
    preview(ui, s);
    let mut out = None;
    ui.horizontal(|ui| {
        let go = ui
            .add_enabled(s.decoding(), egui::Button::new("Continue to the plan"))
            .on_disabled_hover_text("waits for decoded samples");
        if go.clicked() {
            out = Some(Action::Continue);
        }
        if ui.button("Close and change the settings").clicked() {
            out = Some(Action::Disconnect { keep: false });
        }
    });
    out
}

/// The units connected and "Add a unit": another port, or the simulated unit once more (each a
/// different unit, on the same fixture).
fn add_unit_row(
    ui: &mut egui::Ui,
    s: &Session,
    all: &[&Session],
    st: &Settings,
    form: &mut Form,
) -> Option<Action> {
    let mut out = None;
    ui.separator();
    if all.len() > 1 {
        let names: Vec<String> = all
            .iter()
            .map(|u| crate::gui::state::units::name(u, &st.unit_serial))
            .collect();
        ui.label(format!(
            "{} units on the fixture: {} (each its own port, samples, recording, tracker and \
             fit; placing the fixture moves them all)",
            all.len(),
            names.join(", ")
        ));
    }
    ui.horizontal(|ui| {
        if s.is_sim() {
            if ui
                .button("Add a unit")
                .on_hover_text(
                    "one more simulated unit on the same fixture: its own error model and noise",
                )
                .clicked()
            {
                out = Some(Action::AddUnit(None));
            }
            return;
        }
        ui.label("Next unit's port");
        ui.text_edit_singleline(&mut form.next_port);
        let port = form.next_port.trim().to_string();
        if ui
            .add_enabled(!port.is_empty(), egui::Button::new("Add a unit"))
            .on_hover_text("open this port too, read with the same baud, protocol and units")
            .on_disabled_hover_text("type the next unit's port")
            .clicked()
        {
            out = Some(Action::AddUnit(Some(port)));
        }
    });
    out
}

/// Port, baud, protocol and units of a serial unit.
fn serial_fields(ui: &mut egui::Ui, st: &mut Settings, form: &mut Form) {
    // The OS is asked on arrival and on Refresh, not every frame.
    let ports = form.ports.get_or_insert_with(list_ports).clone();
    ui.indent("serial", |ui| {
        if ui.button("Refresh the port list").clicked() {
            form.ports = None;
        }
        if ports.is_empty() {
            ui.label("No serial port found. Type a path (a /dev/serial/by-id/… link or a pseudo-terminal works).");
        }
        for (name, what) in &ports {
            ui.radio_value(&mut st.port, name.clone(), format!("{name}  {what}"));
        }
        labelled(ui, "Port path", |ui| ui.text_edit_singleline(&mut st.port));
        labelled(ui, "Baud", |ui| ui.add(egui::DragValue::new(&mut st.baud)));
        labelled(ui, "Protocol", |ui| {
            egui::ComboBox::from_id_salt("protocol")
                .selected_text(st.protocol.label())
                .show_ui(ui, |ui| {
                    for p in ProtocolChoice::ALL {
                        ui.selectable_value(&mut st.protocol, p, p.label());
                    }
                })
                .response
        });
        if st.protocol == ProtocolChoice::Text {
            text_fields(ui, st);
        }
    });
}

/// The text protocol's column map and units.
fn text_fields(ui: &mut egui::Ui, st: &mut Settings) {
    labelled(ui, "Column map (text)", |ui| {
        ui.text_edit_singleline(&mut st.columns)
            .on_hover_text("e.g. t,ax,ay,az,gx,gy,gz; empty for that standard order")
    });
    labelled(ui, "Accelerometer unit", |ui| {
        egui::ComboBox::from_id_salt("accel unit")
            .selected_text(st.accel_unit.label())
            .show_ui(ui, |ui| {
                for u in AccelChoice::ALL {
                    ui.selectable_value(&mut st.accel_unit, u, u.label());
                }
            })
            .response
            .on_hover_text("what the unit sends; memscal works in m/s² inside and g on screen")
    });
    if st.accel_unit == AccelChoice::Counts {
        labelled(ui, "Counts per g", |ui| {
            ui.add(egui::DragValue::new(&mut st.accel_counts_per_g).range(1.0..=1e7))
        });
    }
    labelled(ui, "Gyroscope unit", |ui| {
        egui::ComboBox::from_id_salt("gyro unit")
            .selected_text(st.gyro_unit.label())
            .show_ui(ui, |ui| {
                for u in GyroChoice::ALL {
                    ui.selectable_value(&mut st.gyro_unit, u, u.label());
                }
            })
            .response
            .on_hover_text("what the unit sends; the screen shows °/s")
    });
    if st.gyro_unit == GyroChoice::Counts {
        labelled(ui, "Counts per °/s", |ui| {
            ui.add(egui::DragValue::new(&mut st.gyro_counts_per_dps).range(1e-3..=1e7))
        });
    }
}

/// The last decoded values, what did not decode, and a silent port named.
fn preview(ui: &mut egui::Ui, s: &Session) {
    let g = crate::calib::plan::STANDARD_GRAVITY;
    // Fixed rows: the text changes, the layout does not.
    match s.samples.last() {
        Some(x) => {
            ui.monospace(format!(
                "{} samples  t {:.3} s   accel [{:+.4} {:+.4} {:+.4}] g   gyro [{:+.3} {:+.3} {:+.3}] °/s",
                s.samples.len(),
                x.t_s,
                x.accel.x / g,
                x.accel.y / g,
                x.accel.z / g,
                x.gyro.x.to_degrees(),
                x.gyro.y.to_degrees(),
                x.gyro.z.to_degrees()
            ));
            let n = x.accel.norm() / g;
            if !(0.8..=1.2).contains(&n) {
                ui.colored_label(crate::gui::widgets::palette::REJECTED, format!("|accel| reads {n:.3} g at rest, not 1 g: check the accelerometer unit and the column map"));
            }
        }
        None => match s.silent() {
            Some(why) => {
                ui.colored_label(crate::gui::widgets::palette::REJECTED, why);
            }
            None => {
                ui.label("no sample decoded yet");
            }
        },
    }
    if let Some(st) = s.link.as_ref().and_then(|l| l.status.as_ref()) {
        ui.label(format!(
            "{} bytes, {:.1} samples/s, {} malformed",
            st.bytes, st.rate_hz, st.malformed
        ));
        for e in &st.examples {
            ui.monospace(format!("  not decoded: {e}"));
        }
    }
}
