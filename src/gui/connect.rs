//! Step 1: choose the unit (a serial port or the simulated IMU), say who and what.

use super::app::{App, Step};
use super::source::Source;
use crate::calib::sim::{SimConfig, SimImu, Truth};
use crate::io::livesim::LiveSim;
use crate::io::protocol::Protocol;
use crate::io::reader::{list_ports, Reader, ReaderConfig};

pub fn show(app: &mut App, ui: &mut egui::Ui) {
    ui.heading("Connect the unit");
    // The OS is asked on arrival and on Refresh, not every frame.
    if app.ports.is_none() {
        app.ports = Some(list_ports());
    }
    let ports = app.ports.clone().unwrap_or_default();
    ui.radio_value(
        &mut app.settings.use_sim,
        true,
        "Simulated IMU (no hardware)",
    );
    ui.radio_value(&mut app.settings.use_sim, false, "Serial port");
    if !app.settings.use_sim {
        ui.indent("serial", |ui| {
            if ui.button("Refresh the port list").clicked() {
                app.ports = None;
            }
            if ports.is_empty() {
                ui.label("No serial port found. Type a path (a /dev/serial/by-id/… link or a pseudo-terminal works).");
            }
            for (name, what) in &ports {
                ui.radio_value(&mut app.settings.port, name.clone(), format!("{name}  {what}"));
            }
            labelled(ui, "Port path", |ui| ui.text_edit_singleline(&mut app.settings.port));
            labelled(ui, "Baud", |ui| ui.add(egui::DragValue::new(&mut app.settings.baud)));
            labelled(ui, "Protocol", |ui| {
                egui::ComboBox::from_id_salt("protocol").selected_text(app.settings.protocol.clone()).show_ui(ui, |ui| {
                    for p in ["text", "mavlink", "witmotion"] {
                        ui.selectable_value(&mut app.settings.protocol, p.to_string(), p);
                    }
                }).response
            });
            labelled(ui, "Column map (text)", |ui| ui.text_edit_singleline(&mut app.settings.columns));
            labelled(ui, "Accelerometer unit", |ui| ui.text_edit_singleline(&mut app.settings.accel_unit));
            labelled(ui, "Gyroscope unit", |ui| ui.text_edit_singleline(&mut app.settings.gyro_unit));
        });
    }
    ui.separator();
    labelled(ui, "Unit serial number", |ui| {
        ui.text_edit_singleline(&mut app.settings.unit_serial)
    });
    labelled(ui, "Operator", |ui| {
        ui.text_edit_singleline(&mut app.settings.operator)
    });
    if app.settings.use_sim {
        if ui.button("Connect").clicked() {
            connect(app);
        }
        return;
    }
    // A real unit: open it here first, so a wrong column map or unit shows before any capture.
    match &app.source {
        None => {
            if ui.button("Open and preview").clicked() {
                match open(app) {
                    Ok(src) => {
                        app.source = Some(src);
                        app.error = None;
                    }
                    Err(e) => app.error = Some(e),
                }
            }
        }
        Some(_) => {
            preview(app, ui);
            ui.horizontal(|ui| {
                if ui.button("Continue to the plan").clicked() {
                    app.step = Step::Plan;
                }
                if ui.button("Close and change the settings").clicked() {
                    app.source = None;
                    app.restart_capture(app.plan.clone());
                    app.status = None;
                }
            });
        }
    }
}

/// The last decoded values and what did not decode.
fn preview(app: &App, ui: &mut egui::Ui) {
    let g = crate::calib::plan::STANDARD_GRAVITY;
    match app.samples.last() {
        Some(s) => {
            ui.monospace(format!(
                "{} samples  t {:.3} s   accel [{:+.4} {:+.4} {:+.4}] g   gyro [{:+.3} {:+.3} {:+.3}] °/s",
                app.samples.len(),
                s.t_s,
                s.accel.x / g,
                s.accel.y / g,
                s.accel.z / g,
                s.gyro.x.to_degrees(),
                s.gyro.y.to_degrees(),
                s.gyro.z.to_degrees()
            ));
            let n = s.accel.norm() / g;
            if !(0.8..=1.2).contains(&n) {
                ui.colored_label(egui::Color32::from_rgb(220, 80, 60), format!("|accel| reads {n:.3} g at rest, not 1 g: check the accelerometer unit and the column map"));
            }
        }
        None => {
            ui.label("no sample decoded yet");
        }
    }
    if let Some(st) = &app.status {
        ui.label(format!(
            "{} bytes, {:.1} samples/s, {} malformed",
            st.bytes, st.rate_hz, st.malformed
        ));
        for e in &st.examples {
            ui.monospace(format!("  not decoded: {e}"));
        }
    }
}

/// Open the chosen source and go on to the plan, or say why not.
pub fn connect(app: &mut App) {
    match open(app) {
        Ok(src) => {
            app.source = Some(src);
            app.error = None;
            app.step = Step::Plan;
        }
        Err(e) => app.error = Some(e),
    }
}

/// A label in front of a widget, tied to it for screen readers (and the UI tests).
pub fn labelled(ui: &mut egui::Ui, label: &str, add: impl FnOnce(&mut egui::Ui) -> egui::Response) {
    ui.horizontal(|ui| {
        let l = ui.label(label);
        add(ui).labelled_by(l.id);
    });
}

fn open(app: &mut App) -> Result<Source, String> {
    if app.settings.use_sim {
        let config = SimConfig {
            rate_hz: 200.0,
            ..SimConfig::default()
        };
        let imu = SimImu::new(config, Truth::random(1), 1);
        app.connection = "simulated IMU, 200 Hz".into();
        return LiveSim::spawn(imu, app.speed)
            .map(Source::Sim)
            .map_err(|e| e.to_string());
    }
    let s = &app.settings;
    if s.port.trim().is_empty() {
        return Err("Choose a port or type its path.".into());
    }
    let protocol = Protocol::configured(
        &s.protocol,
        Some(&s.columns),
        &s.accel_unit,
        &s.gyro_unit,
        0,
    )?;
    app.connection = format!("{} at {} baud, {}", s.port, s.baud, s.protocol);
    Reader::spawn(ReaderConfig::new(&s.port, s.baud, protocol))
        .map(Source::Serial)
        .map_err(|e| e.to_string())
}
