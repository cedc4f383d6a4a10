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
    values(ui, p, "device values");
    out
}

/// The values `p` would write beside those the unit holds, in two columns of rows.
fn values(ui: &mut egui::Ui, p: &Preview, id: impl std::hash::Hash + std::fmt::Debug) {
    egui::Grid::new(id).striped(true).show(ui, |ui| {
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
    rows_in(ui, rows, "device rows");
}

/// [`rows`] in a grid of its own id.
fn rows_in(ui: &mut egui::Ui, rows: &[Row], id: impl std::hash::Hash + std::fmt::Debug) {
    egui::Grid::new(id).striped(true).show(ui, |ui| {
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
        .on_hover_text("captures the plan again (its poses, and its rate steps when it has them) from what the unit now reports, with nothing applied by memscal, and judges them against g and the table's rates")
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

/// With several units, "Write to the units": each unit's own calibration into its own device
/// through the one procedure (backup, write, read back, restore): the mapping once (one
/// firmware, one plan for every unit), then a row per unit with its values and their read-back
/// behind it. One unit's failure is that unit's: it is named with what to do, the others are
/// written. `None` until a unit's files are written.
pub fn units_ui(ui: &mut egui::Ui, all: &[&Session], first: &str) -> Option<Action> {
    let exported: Vec<&Session> = all
        .iter()
        .copied()
        .filter(|s| !s.exported.is_empty())
        .collect();
    if exported.is_empty() {
        return None;
    }
    ui.separator();
    ui.strong(format!(
        "The units: {} with a calibration written",
        exported.len()
    ));
    if exported.iter().any(|s| !s.can_write_device()) {
        ui.label(
            "A unit on a serial port is written with `memscal device write CAL.json --port P \
             --firmware ardupilot|px4|witmotion|memscal` (docs/device.md), its own file on its \
             own port.",
        );
    }
    let writable: Vec<&Session> = exported
        .iter()
        .copied()
        .filter(|s| s.can_write_device())
        .collect();
    if writable.is_empty() {
        return None;
    }
    if let Some(p) = writable.iter().find_map(|s| match &s.device {
        Some(DeviceStage::Preview(p)) => Some(p),
        _ => None,
    }) {
        // The mapping once: every unit has the same firmware and the same plan.
        for (k, l) in p.lines.iter().enumerate() {
            let line = ui.label(l);
            if k == 0 {
                line.on_hover_text(p.firmware.mapping_words());
            }
        }
    }
    let out = units_buttons(ui, &writable);
    for s in &writable {
        unit_row(ui, s, first);
    }
    out
}

/// The write's buttons for every unit: confirm or set aside the previews, write those not
/// written, verify those written on their own output.
fn units_buttons(ui: &mut egui::Ui, writable: &[&Session]) -> Option<Action> {
    let count = |f: fn(&DeviceStage) -> bool| {
        writable
            .iter()
            .filter(|s| s.device.as_ref().is_some_and(f))
            .count()
    };
    let previewed = count(|d| matches!(d, DeviceStage::Preview(_)));
    let written = count(|d| matches!(d, DeviceStage::Written(_)));
    let mut out = None;
    ui.horizontal(|ui| {
        if previewed > 0 {
            if ui
                .button(format!("Write these values into {}", some_units(previewed)))
                .on_hover_text(
                    "each unit's values before are saved first, beside its calibration; a unit \
                     that refuses is named and the others are written",
                )
                .clicked()
            {
                out = Some(Action::DeviceWrite);
            }
            if ui.button("Do not write").clicked() {
                out = Some(Action::DeviceCancel);
            }
        } else if written < writable.len() {
            let words = if written == 0 {
                "Write to the units…".to_string()
            } else {
                format!(
                    "Write to the {} not written…",
                    some_units(writable.len() - written)
                )
            };
            if ui
                .button(words)
                .on_hover_text(
                    "shows what each unit holds and what would be written into it; nothing is \
                     written before you confirm, and a unit written already is not written again",
                )
                .clicked()
            {
                out = Some(Action::DevicePreview);
            }
        }
        let fixture = writable
            .iter()
            .any(|s| s.mode() != crate::gui::state::session::Mode::Free);
        if written > 0
            && fixture
            && ui
                .button("Verify on the units' own output")
                .on_hover_text(
                    "each unit written captures the plan again (its poses and rate steps) from \
                     what it now reports, nothing applied by memscal, each judged on its own",
                )
                .clicked()
        {
            out = Some(Action::VerifyOnUnit);
        }
    });
    out
}

/// "1 unit", "3 units".
fn some_units(n: usize) -> String {
    match n {
        1 => "1 unit".into(),
        n => format!("{n} units"),
    }
}

/// One unit's row of the write: its name, where its write stands (or why it failed and what to
/// do), and its values behind a fold.
fn unit_row(ui: &mut egui::Ui, s: &Session, first: &str) {
    let name = crate::gui::state::units::name(s, first);
    let (colour, words) = unit_words(ui, s);
    ui.horizontal_wrapped(|ui| {
        ui.strong(&name);
        ui.colored_label(colour, words);
    });
    let Some(stage) = &s.device else { return };
    let index = s.unit.index;
    egui::CollapsingHeader::new(format!("{name}: its values"))
        .id_salt(("unit device values", index))
        .show(ui, |ui| match stage {
            DeviceStage::Preview(p) => values(ui, p, ("unit device preview", index)),
            DeviceStage::Written(w) => rows_in(ui, &w.rows, ("unit device rows", index)),
            DeviceStage::Failed(f) => rows_in(ui, &f.rows, ("unit device rows", index)),
        });
}

/// Where one unit's write stands, in words and their colour.
fn unit_words(ui: &egui::Ui, s: &Session) -> (egui::Color32, String) {
    let plain = ui.visuals().text_color();
    match &s.device {
        None => (plain, "not written into the unit yet".into()),
        Some(DeviceStage::Preview(p)) if !p.refused.is_empty() => (
            REJECTED,
            format!(
                "refused, nothing will be written into it: {}",
                p.refused.join("; ")
            ),
        ),
        Some(DeviceStage::Preview(p)) => (
            plain,
            format!(
                "{} values to be written (what it holds now beside them, below)",
                p.values.len()
            ),
        ),
        Some(DeviceStage::Written(w)) if all_read_back(&w.rows) => (
            DONE,
            format!(
                "written, its {} values each read back as written; its values before: {}",
                w.rows.len(),
                w.backup.display()
            ),
        ),
        Some(DeviceStage::Written(w)) => (
            REJECTED,
            format!(
                "written, but not every value reads back as written: write it again, or put \
                 back its values before with `memscal device write --restore {}`",
                w.backup.display()
            ),
        ),
        Some(DeviceStage::Failed(f)) => (
            REJECTED,
            format!("NOT written: {}; {}", f.cause, what_to_do(&f.rows)),
        ),
    }
}

/// What to do about a unit whose write failed, from the state each of its values was left in.
pub fn what_to_do(rows: &[Row]) -> &'static str {
    if rows
        .iter()
        .any(|r| matches!(r.state, State::NotRestored(_)))
    {
        "some of its values were NOT put back: restore it from the backup beside its \
         calibration (`memscal device write --restore BACKUP.json --port P`) before it is used"
    } else if rows.iter().any(|r| r.state == State::Restored) {
        "what had been written was put back, it holds its values from before: see that it takes \
         a write (its firmware's answer above), then write it again (the units written are not \
         written twice)"
    } else {
        "nothing in it was changed: see that it takes a write (its firmware's answer above), \
         then write it again (the units written are not written twice)"
    }
}
