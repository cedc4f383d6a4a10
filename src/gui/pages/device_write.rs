//! Export's "Write to the unit": the mapping and what it leaves out, the values the
//! unit holds beside those to be written, a confirmation, the read-back, then the check of what
//! the unit itself now outputs.

use crate::gui::state::device::{all_read_back, DeviceStage, Preview};
use crate::gui::state::session::Session;
use crate::gui::state::wizard::Action;
use crate::gui::widgets::palette::{DONE, REJECTED};
use crate::io::device::engine::{Row, State};

/// The section under Export's files: `None` until the files are written.
pub fn ui(ui: &mut egui::Ui, s: &Session) -> Option<Action> {
    s.exported.first()?;
    ui.separator();
    ui.strong("The unit");
    if !s.can_write_device() {
        ui.label(
            "This unit is on a serial port: write its calibration with \
             `memscal device write CAL.json --port P --firmware ardupilot|px4|witmotion|memscal` \
             (docs/device.md), then verify it with the six poses.",
        );
        return None;
    }
    match &s.device {
        None => offer(ui),
        Some(DeviceStage::Preview(p)) => preview(ui, p),
        Some(DeviceStage::Written(w)) => {
            let ok = all_read_back(&w.rows);
            let (colour, words) = match ok {
                true => (
                    DONE,
                    "written into the unit, every value read back as written",
                ),
                false => (
                    REJECTED,
                    "written, but not every value reads back as written",
                ),
            };
            ui.colored_label(colour, words);
            ui.label(format!("the values it held before: {}", w.backup.display()));
            // The six poses against g need the fixture; a hand-held calibration has none.
            let out = match s.mode() {
                crate::gui::state::session::Mode::Free => {
                    ui.label(
                        "The unit now corrects its own output. A hand-held calibration is checked \
                         by a second hand-held session on that output, not by the six poses: \
                         there is no fixture to hold them.",
                    );
                    None
                }
                _ => {
                    ui.label(
                        "The unit now corrects its own output: check it with the button below \
                         (the file's own check would apply the calibration to that output a \
                         second time).",
                    );
                    verify_button(ui)
                }
            };
            rows(ui, &w.rows);
            out
        }
        Some(DeviceStage::Failed(f)) => {
            ui.colored_label(REJECTED, format!("not written: {}", f.cause));
            rows(ui, &f.rows);
            offer(ui)
        }
    }
}

fn offer(ui: &mut egui::Ui) -> Option<Action> {
    ui.button("Write to the unit…")
        .on_hover_text("shows what the unit can hold and the values it holds now; nothing is written before you confirm")
        .clicked()
        .then_some(Action::DevicePreview)
}

fn preview(ui: &mut egui::Ui, p: &Preview) -> Option<Action> {
    for (k, l) in p.lines.iter().enumerate() {
        let line = ui.label(l);
        if k == 0 {
            // The firmware's own formula, for whoever wants it.
            line.on_hover_text(p.firmware.mapping_words());
        }
    }
    for r in &p.refused {
        ui.colored_label(REJECTED, format!("refused: {r}"));
    }
    // The decision first, then the values it is about, in two columns of rows (in view at
    // 900 px).
    let out = confirm(ui, p);
    egui::Grid::new("device values")
        .striped(true)
        .show(ui, |ui| {
            for _ in 0..2 {
                ui.strong("value");
                ui.strong("the unit holds");
                ui.strong("to be written");
            }
            ui.end_row();
            for row in two_columns(&p.values) {
                for (name, now, new) in row {
                    let (words, _) = technician(name, *now);
                    ui.label(words).on_hover_text(name);
                    ui.monospace(technician(name, *now).1);
                    ui.monospace(technician(name, *new).1);
                }
                ui.end_row();
            }
        });
    out
}

fn confirm(ui: &mut egui::Ui, p: &Preview) -> Option<Action> {
    let mut out = None;
    ui.horizontal(|ui| {
        let ok = p.refused.is_empty();
        if ui
            .add_enabled(ok, egui::Button::new("Write these values into the unit"))
            .on_hover_text("the values it holds now are saved first, beside the calibration")
            .clicked()
        {
            out = Some(Action::DeviceWrite);
        }
        if ui.button("Do not write").clicked() {
            out = Some(Action::DeviceCancel);
        }
    });
    out
}

/// Each parameter's before → written and its state, in two columns of rows.
fn rows(ui: &mut egui::Ui, rows: &[Row]) {
    egui::Grid::new("device rows").striped(true).show(ui, |ui| {
        for row in two_columns(rows) {
            for r in row {
                let (words, before) = technician(&r.name, r.before);
                ui.label(words).on_hover_text(&r.name);
                ui.monospace(format!("{before} → {}", technician(&r.name, r.asked).1));
                let (colour, words) = match &r.state {
                    State::Written => (DONE, "written, read back".to_string()),
                    State::Untouched => (ui.visuals().text_color(), "untouched".to_string()),
                    State::Restored => (REJECTED, "put back to its old value".to_string()),
                    State::NotRestored(why) => (REJECTED, format!("NOT put back: {why}")),
                };
                ui.colored_label(colour, words);
            }
            ui.end_row();
        }
    });
}

fn verify_button(ui: &mut egui::Ui) -> Option<Action> {
    ui.button("Verify on the unit's own output")
        .on_hover_text("captures the six poses from what the unit now reports, with nothing applied by memscal, and judges them against g")
        .clicked()
        .then_some(Action::VerifyOnUnit)
}

/// `items` as rows of two: the first half down the left column, the rest down the right.
fn two_columns<T>(items: &[T]) -> impl Iterator<Item = impl Iterator<Item = &T>> {
    let half = items.len().div_ceil(2);
    (0..half).map(move |k| [items.get(k), items.get(k + half)].into_iter().flatten())
}

/// A unit's parameter as Results says it: memscal's `A.k_x` is "accelerometer x scale error" in
/// ppm, `A.m_xy` "accelerometer misalignment x–y" in mrad, `G.c_z` "gyroscope z offset" in °/s
/// (the internal name stays behind a hover). Another firmware's parameter keeps its name and
/// value as the firmware holds it.
pub fn technician(name: &str, value: f64) -> (String, String) {
    use crate::calib::core::model::{Triad, PARAM_NAMES};
    let parsed = name.split_once('.').and_then(|(t, p)| {
        let triad = match t {
            "A" => Triad::Accelerometer,
            "G" => Triad::Gyroscope,
            _ => return None,
        };
        PARAM_NAMES
            .iter()
            .position(|n| *n == p)
            .map(|k| (triad, k, p))
    });
    let Some((triad, k, p)) = parsed else {
        return (name.to_string(), format!("{value:+.6}"));
    };
    let sensor = match triad {
        Triad::Accelerometer => "accelerometer",
        Triad::Gyroscope => "gyroscope",
    };
    let axes = &p[2..];
    let words = match k {
        0..=2 => format!("{sensor} {axes} scale error"),
        3..=8 => format!("{sensor} misalignment {}–{}", &axes[..1], &axes[1..]),
        _ => format!("{sensor} {axes} offset"),
    };
    let (v, _, unit) = crate::gui::widgets::numbers::technician(triad, k, value, 0.0);
    let d = match unit {
        "ppm" => 1,
        "°/s" => 4,
        _ => 3,
    };
    (words, format!("{v:+.d$} {unit}"))
}
