//! Step 7: verify a calibration on a fresh capture of the plan (or of the poses alone): each
//! check against its tolerance, pass or fail, and overall, saved beside the calibration.

use crate::calib::verify::{Outcome, Verification};
use crate::gui::state::session::Session;
use crate::gui::state::settings::Settings;
use crate::gui::state::wizard::Action;
use crate::gui::widgets::form::labelled;
use crate::gui::widgets::numbers::display_units;

/// The Verify page.
pub fn ui(ui: &mut egui::Ui, s: &Session, st: &mut Settings) -> Option<Action> {
    ui.heading("Verify");
    ui.label("Apply a calibration to a fresh capture and check each pose and step against its tolerance.");
    // Wide enough for a whole path.
    labelled(ui, "Calibration file", |ui| {
        ui.add(egui::TextEdit::singleline(&mut st.verify_path).desired_width(560.0))
    });
    labelled(ui, "Tolerance file (TOML, empty for the defaults)", |ui| {
        ui.add(egui::TextEdit::singleline(&mut st.tolerance_path).desired_width(400.0))
    });
    if st.verify_path.is_empty() {
        if let Some(cal) = s.exported.first() {
            st.verify_path = cal.clone();
        }
    }
    if matches!(
        s.device,
        Some(crate::gui::state::device::DeviceStage::Written(_))
    ) {
        let then = match s.mode() {
            crate::gui::state::session::Mode::Free => "",
            _ => " Export's \"Verify on the unit's own output\" checks what the unit does.",
        };
        ui.colored_label(
            crate::gui::widgets::palette::INTERRUPTED,
            format!(
                "The unit corrects its own output since the calibration was written into it: a \
                 check of the file here applies it a second time.{then}"
            ),
        );
    }
    let mut out = None;
    ui.horizontal(|ui| {
        if ui.button("Load and capture the plan again").clicked() {
            out = Some(Action::StartVerify {
                calibration: st.verify_path.clone(),
                tolerance: st.tolerance_path.clone(),
                poses_only: false,
            });
        }
        if ui
            .button("Quick check: the six poses only")
            .on_hover_text(
                "no rate table: checks the accelerometer and the gyroscope's bias at rest",
            )
            .clicked()
        {
            out = Some(Action::StartVerify {
                calibration: st.verify_path.clone(),
                tolerance: st.tolerance_path.clone(),
                poses_only: true,
            });
        }
        if ui.button("Calibrate the next unit").clicked() {
            out = Some(Action::NextUnit);
        }
    });
    let Some(v) = &s.verify else {
        ui.label("No calibration under test.");
        return out;
    };
    ui.label(format!("under test: {}", v.source));
    let Some(result) = &v.result else {
        ui.label("Capturing: hold each pose and rate step again.");
        return out;
    };
    verdict(ui, result);
    if v.on_unit {
        not_checked(ui, result);
    }
    if ui
        .button("Certificate")
        .on_hover_text("the unit's certificate with this verification (HTML, print to A4)")
        .clicked()
    {
        out = Some(Action::Certificate(Some(v.path.display().to_string())));
    }
    match &v.saved {
        Some(Ok(p)) => {
            ui.label(format!("saved: {}", p.display()));
        }
        Some(Err(e)) => {
            ui.colored_label(
                crate::gui::widgets::palette::REJECTED,
                format!("not saved: {e}"),
            );
        }
        None => {}
    }
    table(ui, result);
    out
}

/// The verdict, saying what it covers ("PASS on 12 of 12 measured checks; rate steps not
/// measured"): what was not captured is not measured, never failed.
fn verdict(ui: &mut egui::Ui, result: &Verification) {
    let colour = if result.passed() {
        crate::gui::widgets::palette::DONE
    } else {
        crate::gui::widgets::palette::REJECTED
    };
    ui.label(
        egui::RichText::new(result.verdict())
            .size(22.0)
            .strong()
            .color(colour),
    );
}

/// What a check of the unit's own output on the poses alone leaves out, said under its verdict:
/// the gyroscope's scales and misalignments written into the unit show only when it turns.
fn not_checked(ui: &mut egui::Ui, result: &Verification) {
    use crate::calib::verify::CheckKind;
    let rates = result.checks.iter().any(|c| {
        matches!(c.kind, CheckKind::RateError { .. }) && c.outcome() != Outcome::NotMeasured
    });
    if !rates {
        ui.colored_label(
            crate::gui::widgets::palette::INTERRUPTED,
            NOT_CHECKED_ON_UNIT,
        );
    }
}

/// The words under the verdict of the unit's own output checked on the six poses.
pub const NOT_CHECKED_ON_UNIT: &str = "Not checked: the gyroscope's scales and misalignments written into the unit. The six poses hold the unit still, so they check the accelerometer and the gyroscope's bias at rest only; the gyroscope's scales and misalignments show only on the rate table's steps.";

/// Every check, in a scrolled table whose bar is always shown.
fn table(ui: &mut egui::Ui, result: &Verification) {
    // A solid bar, not egui's thin floating one that shows only on hover.
    ui.style_mut().spacing.scroll = egui::style::ScrollStyle::solid();
    egui::ScrollArea::vertical()
        .id_salt("verify checks")
        .max_height(360.0)
        .scroll_bar_visibility(egui::scroll_area::ScrollBarVisibility::AlwaysVisible)
        .show(ui, |ui| {
            egui::Grid::new("verify-checks")
                .striped(true)
                .num_columns(4)
                .show(ui, |ui| {
                    for h in ["", "check", "value", "limit"] {
                        ui.strong(h);
                    }
                    ui.end_row();
                    for c in &result.checks {
                        let outcome = c.outcome();
                        let (mark, colour) = match outcome {
                            Outcome::Pass => ("pass", crate::gui::widgets::palette::DONE),
                            Outcome::Fail => ("FAIL", crate::gui::widgets::palette::REJECTED),
                            Outcome::NotMeasured => ("—", ui.visuals().weak_text_color()),
                        };
                        ui.colored_label(colour, mark);
                        ui.label(crate::gui::plain(&c.name));
                        let (v, l, unit) = display_units(c);
                        if outcome == Outcome::NotMeasured {
                            // No value and no limit: "±0.0000" would read as one.
                            ui.monospace("not measured");
                            ui.monospace("");
                        } else {
                            ui.monospace(if v.is_finite() {
                                format!(
                                    "{} {unit}",
                                    crate::gui::widgets::numbers::signed_against(v, l)
                                )
                            } else {
                                "not a number".into()
                            });
                            ui.monospace(format!(
                                "±{} {unit}",
                                crate::gui::widgets::numbers::to_two(l)
                            ));
                        }
                        ui.end_row();
                    }
                });
        });
}
