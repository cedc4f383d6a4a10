//! Step 7: verify a calibration on a fresh capture of the plan (or of the poses alone): each
//! check against its tolerance, pass or fail, and overall, saved beside the calibration.

use super::connect::labelled;
use super::session::Session;
use super::settings::Settings;
use super::wizard::Action;
use crate::calib::core::correction::Correction;
use crate::calib::plan::Plan;
use crate::calib::verify::{verify, Outcome, Tolerances, Verification};
use crate::io::formats::load;
use crate::io::report::verification::{self, Binding};
use std::path::{Path, PathBuf};

/// A calibration under test and, once the capture is complete, its checks.
pub struct VerifyState {
    pub correction: Correction,
    /// The file and its format, in words.
    pub source: String,
    /// The calibration file.
    pub path: PathBuf,
    /// Its SHA-256 and serial, as loaded: the verification file names them.
    pub binding: Binding,
    pub tolerances: Tolerances,
    pub result: Option<Verification>,
    /// Where the result was saved, or why it could not be.
    pub saved: Option<Result<PathBuf, String>>,
    /// The plan the unit was calibrated on, to go back to for the next unit.
    pub calibration_plan: Option<Plan>,
}

impl VerifyState {
    /// A calibration file (memscal or imucal) and a tolerance file (empty: the defaults).
    pub fn load(path: &str, tolerance_path: &str) -> Result<VerifyState, String> {
        let (loaded, binding) =
            verification::load_calibration(Path::new(path)).map_err(|e| e.to_string())?;
        let t = tolerance_path.trim();
        let tolerances =
            load::tolerances((!t.is_empty()).then(|| Path::new(t))).map_err(|e| e.to_string())?;
        Ok(VerifyState {
            correction: loaded.correction,
            source: format!("{path} ({})", loaded.format),
            path: PathBuf::from(path),
            binding,
            tolerances,
            result: None,
            saved: None,
            calibration_plan: None,
        })
    }
}

/// Where a verification of `cal` is saved: beside it, `NAME.verify.json`.
pub fn result_path(cal: &Path) -> PathBuf {
    let stem = cal
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "calibration".into());
    cal.with_file_name(format!("{stem}.verify.json"))
}

/// The capture is complete: run the checks and save them beside the calibration.
pub fn finish(s: &mut Session) {
    let (samples, segments, plan) = (&s.samples, &s.tracker.captured, &s.plan);
    let Some(v) = &mut s.verify else { return };
    let result = verify(samples, segments, plan, &v.correction, &v.tolerances);
    let path = result_path(&v.path);
    let text = verification::to_json(&result, &v.binding);
    let saved = crate::io::files::write_bytes(&path, text.as_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))
        .map(|_| path);
    let line = match &saved {
        // The verdict's first word: the page shows it whole (twice would be one too many).
        Ok(p) => format!(
            "verification {}: saved to {}",
            result
                .verdict()
                .split([':', ' '])
                .next()
                .unwrap_or_default(),
            p.display()
        ),
        Err(e) => format!("verification result not saved: {e}"),
    };
    v.result = Some(result);
    v.saved = Some(saved);
    s.say(line);
}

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
            ui.colored_label(super::poses::REJECTED, format!("not saved: {e}"));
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
        super::poses::DONE
    } else {
        super::poses::REJECTED
    };
    ui.label(
        egui::RichText::new(result.verdict())
            .size(22.0)
            .strong()
            .color(colour),
    );
}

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
                            Outcome::Pass => ("pass", super::poses::DONE),
                            Outcome::Fail => ("FAIL", super::poses::REJECTED),
                            Outcome::NotMeasured => ("—", ui.visuals().weak_text_color()),
                        };
                        ui.colored_label(colour, mark);
                        ui.label(super::plain(&c.name));
                        let (v, l, unit) = display_units(c);
                        if outcome == Outcome::NotMeasured {
                            // No value and no limit: "±0.0000" would read as one.
                            ui.monospace("not measured");
                            ui.monospace("");
                        } else {
                            ui.monospace(if v.is_finite() {
                                format!("{} {unit}", super::results::signed_against(v, l))
                            } else {
                                "not a number".into()
                            });
                            ui.monospace(format!("±{} {unit}", super::results::to_two(l)));
                        }
                        ui.end_row();
                    }
                });
        });
}

/// A check's value and limit in screen units: mg for the accelerometer, °/s for the gyroscope.
pub fn display_units(c: &crate::calib::verify::Check) -> (f64, f64, &'static str) {
    if c.unit.starts_with("m/s") {
        let k = 1e3 / crate::calib::plan::STANDARD_GRAVITY;
        (c.value * k, c.limit * k, "mg")
    } else {
        (c.value, c.limit, c.unit)
    }
}
