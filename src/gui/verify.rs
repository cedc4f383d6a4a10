//! Step 7: verify a calibration on a fresh capture of the plan: each check against its tolerance,
//! pass or fail, and overall.

use super::app::{App, Step};
use super::connect::labelled;
use crate::calib::correction::Correction;
use crate::calib::verify::{verify, Tolerances, Verification};
use crate::io::formats::load;

/// A calibration under test and, once the capture is complete, its checks.
pub struct VerifyState {
    pub correction: Correction,
    pub source: String,
    pub tolerances: Tolerances,
    pub result: Option<Verification>,
}

impl VerifyState {
    /// A calibration file (memscal or imucal) and a tolerance file (empty: the defaults).
    pub fn load(path: &str, tolerance_path: &str) -> Result<VerifyState, String> {
        let loaded = load::from_file(std::path::Path::new(path))?;
        let t = tolerance_path.trim();
        let tolerances = load::tolerances((!t.is_empty()).then(|| std::path::Path::new(t)))?;
        Ok(VerifyState {
            correction: loaded.correction,
            source: format!("{path} ({})", loaded.format),
            tolerances,
            result: None,
        })
    }
}

/// Start a fresh capture of the plan for `state`: recorded samples of the calibration stay in
/// the exported raw file; the wizard goes back to the poses.
pub fn begin(app: &mut App, state: VerifyState) {
    app.say(format!(
        "verification of {}: capture the plan again",
        state.source
    ));
    app.verify = Some(state);
    app.restart_capture(app.plan.clone());
    app.step = Step::Poses;
}

/// The capture is complete: run the checks.
pub fn finish(app: &mut App) {
    let (samples, segments, plan) = (&app.samples, &app.tracker.captured, &app.plan);
    if let Some(v) = &mut app.verify {
        v.result = Some(verify(
            samples,
            segments,
            plan,
            &v.correction,
            &v.tolerances,
        ));
    }
    app.step = Step::Verify;
}

pub fn show(app: &mut App, ui: &mut egui::Ui) {
    ui.heading("Verify");
    ui.label("Apply a calibration to a fresh capture of the poses and rate steps and check each against its tolerance.");
    labelled(ui, "Calibration file", |ui| {
        ui.text_edit_singleline(&mut app.verify_path)
    });
    labelled(ui, "Tolerance file (TOML, empty for the defaults)", |ui| {
        ui.text_edit_singleline(&mut app.tolerance_path)
    });
    if ui.button("Load and capture the plan again").clicked() {
        match VerifyState::load(&app.verify_path, &app.tolerance_path) {
            Ok(state) => begin(app, state),
            Err(e) => app.error = Some(e),
        }
    }
    let Some(v) = &app.verify else {
        ui.label("No calibration under test.");
        return;
    };
    ui.label(format!("under test: {}", v.source));
    let Some(result) = &v.result else {
        ui.label("Capturing: hold each pose and rate step again.");
        return;
    };
    let (text, colour) = if result.passed() {
        (
            format!("PASS: all {} checks within tolerance", result.checks.len()),
            egui::Color32::from_rgb(40, 160, 70),
        )
    } else {
        (
            format!(
                "FAIL: {} of {} checks out of tolerance",
                result.failures().len(),
                result.checks.len()
            ),
            egui::Color32::from_rgb(200, 50, 40),
        )
    };
    ui.colored_label(colour, egui::RichText::new(text).strong());
    egui::ScrollArea::vertical().show(ui, |ui| {
        egui::Grid::new("verify-checks")
            .striped(true)
            .show(ui, |ui| {
                for h in ["", "check", "value", "limit"] {
                    ui.strong(h);
                }
                ui.end_row();
                for c in &result.checks {
                    let mark = if c.pass {
                        ("pass", egui::Color32::from_rgb(40, 160, 70))
                    } else {
                        ("FAIL", egui::Color32::from_rgb(200, 50, 40))
                    };
                    ui.colored_label(mark.1, mark.0);
                    ui.label(&c.name);
                    ui.label(if c.value.is_finite() {
                        format!("{:+.5} {}", c.value, c.unit)
                    } else {
                        "not measured".into()
                    });
                    ui.label(format!("±{} {}", c.limit, c.unit));
                    ui.end_row();
                }
            });
    });
}
