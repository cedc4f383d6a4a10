//! Step 7: verify a calibration on a fresh capture of the plan (or of the poses alone), or on a
//! recording (memscal's CSV, a flight log or a bag, as `memscal verify --recording` checks one):
//! each check against its tolerance, pass or fail, and overall, saved beside the calibration.

use crate::calib::verify::{Outcome, Verification};
use crate::gui::state::open_recording::{check_recording, Checked};
use crate::gui::state::session::Session;
use crate::gui::state::settings::Settings;
use crate::gui::state::wizard::Action;
use crate::gui::widgets::form::labelled;
use crate::gui::widgets::numbers::display_units;
use crate::gui::widgets::open_log::{self, Opener, Outcome as Opened};

/// The Verify page's own state: the recording to check the calibration on, and its check.
#[derive(Default)]
pub struct Form {
    /// The recording: memscal's CSV, or a flight log or a bag.
    pub recording_path: String,
    /// The log's topics and the ones chosen.
    pub opener: Opener,
    /// What was read from a log and what its reader noted, as the command line says it.
    pub told: Vec<String>,
    /// The calibration checked on the recording (shown until a live check starts).
    pub checked: Option<Checked>,
    /// Why the recording could not be checked.
    pub error: Option<String>,
}

/// The Verify page.
/// `several`: several units are calibrated together (the live checks then take each unit's own
/// exported calibration, not the field).
pub fn ui(
    ui: &mut egui::Ui,
    s: &Session,
    several: bool,
    st: &mut Settings,
    form: &mut Form,
) -> Option<Action> {
    ui.heading("Verify");
    ui.label("Apply a calibration to a fresh capture, or to a recording, and check each pose and step against its tolerance.");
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
    if several {
        let own = s
            .exported
            .first()
            .map_or("none exported yet".to_string(), |c| c.clone());
        ui.label(format!(
            "With several units the live checks below take each unit's own exported \
             calibration (the shown unit's: {own}), not the file above; the file above is the \
             one a recording is checked with."
        ));
    }
    written_warning(ui, s);
    let out = live_buttons(ui, s, st, form);
    recording_row(ui, s, st, form);
    if let Some(c) = &form.checked {
        checked(ui, c);
        return out;
    }
    let Some(v) = &s.verify else {
        ui.label("No calibration under test.");
        return out;
    };
    ui.label(format!("under test: {}", v.source));
    let Some(result) = &v.result else {
        ui.label("Capturing: hold each pose and rate step again.");
        return out;
    };
    // The plan checked on is the session's while a verification is under way.
    verdict(ui, result, &s.plan);
    let out = certificate_button(ui, &v.path).or(out);
    saved_line(ui, v.saved.as_ref());
    table(ui, result);
    out
}

/// After a write into the unit: a check of the file applies it a second time.
fn written_warning(ui: &mut egui::Ui, s: &Session) {
    if !matches!(
        s.device,
        Some(crate::gui::state::device::DeviceStage::Written(_))
    ) {
        return;
    }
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

/// The live checks (a unit connected) and the next unit.
fn live_buttons(ui: &mut egui::Ui, s: &Session, st: &Settings, form: &mut Form) -> Option<Action> {
    let mut out = None;
    let unit = s.source.is_some();
    let no_unit = "connect a unit first (1 Connect), or check the calibration on a recording below";
    ui.horizontal(|ui| {
        let again = ui
            .add_enabled(unit, egui::Button::new("Load and capture the plan again"))
            .on_disabled_hover_text(no_unit);
        if again.clicked() {
            out = Some(Action::StartVerify {
                calibration: st.verify_path.clone(),
                tolerance: st.tolerance_path.clone(),
                poses_only: false,
            });
        }
        let quick = ui
            .add_enabled(unit, egui::Button::new("Quick check: the six poses only"))
            .on_hover_text(
                "no rate table: checks the accelerometer and the gyroscope's bias at rest",
            )
            .on_disabled_hover_text(no_unit);
        if quick.clicked() {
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
    if out.is_some() {
        // A live check under way: its result is the one shown.
        form.checked = None;
    }
    out
}

/// The plan a recording is checked on: the session's (the one calibrated on) once a capture
/// started, else the Plan page's; a hand-held plan has no poses of its own, so its recording is
/// checked on the fixture's six (as the quick check is).
fn recording_plan(
    s: &Session,
    st: &Settings,
) -> Result<crate::calib::plan::Plan, crate::gui::state::errors::PlanFormError> {
    let plan = match s.verify.as_ref().and_then(|v| v.calibration_plan.clone()) {
        Some(p) => p,
        None if s.capture_started => s.plan.clone(),
        None => st.plan()?,
    };
    if !plan.is_free() {
        return Ok(plan);
    }
    let mut six = crate::calib::plan::Plan::quick();
    six.gyroscope = None;
    six.gravity_mps2 = Some(plan.gravity());
    Ok(six)
}

/// "or a recording": the field, the log's topics to choose, and its check.
fn recording_row(ui: &mut egui::Ui, s: &Session, st: &Settings, form: &mut Form) {
    let what = "a recording of the plan's poses (and rate steps) with the calibration to check";
    if open_log::field(
        ui,
        "or a recording",
        &mut form.recording_path,
        "Check it",
        what,
    ) {
        check(s, st, form);
    }
    let typed = form.recording_path.clone();
    form.opener.chooser(ui, &typed);
    for l in &form.told {
        ui.label(crate::gui::plain(l));
    }
    if let Some(e) = &form.error {
        ui.colored_label(crate::gui::widgets::palette::REJECTED, crate::gui::plain(e));
    }
}

/// Read the recording named on the page and check the calibration on it.
fn check(s: &Session, st: &Settings, form: &mut Form) {
    form.told.clear();
    form.error = None;
    let opened = match form.opener.open(&form.recording_path) {
        Ok(Opened::Opened(o)) => o,
        Ok(Opened::Choose) => {
            form.told = vec![open_log::choose_line("Check it")];
            return;
        }
        Err(e) => {
            form.error = Some(e.to_string());
            return;
        }
    };
    form.told = opened.lines;
    let plan = match recording_plan(s, st) {
        Ok(p) => p,
        Err(e) => {
            form.error = Some(format!("the Plan page's plan: {e}"));
            return;
        }
    };
    match check_recording(
        &st.verify_path,
        &st.tolerance_path,
        &plan,
        &opened.name,
        &opened.recording,
    ) {
        Ok(c) => form.checked = Some(c),
        Err(e) => form.error = Some(e.to_string()),
    }
}

/// A recording's check: what was checked on what, the verdict, what was left out, the table.
fn checked(ui: &mut egui::Ui, c: &Checked) {
    let plan = c
        .state
        .calibration_plan
        .as_ref()
        .map_or(String::new(), |p| format!(", plan '{}'", p.name));
    ui.label(format!(
        "under test: {} on the recording {} ({} segment(s) found{plan})",
        c.state.source, c.recording, c.segments
    ));
    let Some(result) = &c.state.result else {
        return;
    };
    if let Some(plan) = &c.state.calibration_plan {
        verdict(ui, result, plan);
    }
    for l in &c.said {
        ui.label(format!("magnetometer: {}", crate::gui::plain(l)));
    }
    saved_line(ui, c.state.saved.as_ref());
    table(ui, result);
}

/// The certificate of the calibration under test.
fn certificate_button(ui: &mut egui::Ui, cal: &std::path::Path) -> Option<Action> {
    ui.button("Certificate")
        .on_hover_text("the unit's certificate with this verification (HTML, print to A4)")
        .clicked()
        .then(|| Action::Certificate(Some(cal.display().to_string())))
}

/// Where the verification was saved, or why not.
fn saved_line(
    ui: &mut egui::Ui,
    saved: Option<&Result<std::path::PathBuf, crate::gui::state::errors::SaveError>>,
) {
    match saved {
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
}

/// The verdict, saying what it covers ("PASS on 12 of 12 measured checks; rate steps not
/// measured") and what the plan checked on cannot see ("not checked: the gyroscope's scales and
/// misalignments"): what was not captured is not measured, never failed.
fn verdict(ui: &mut egui::Ui, result: &Verification, plan: &crate::calib::plan::Plan) {
    let colour = if result.passed() {
        crate::gui::widgets::palette::DONE
    } else {
        crate::gui::widgets::palette::REJECTED
    };
    ui.label(
        egui::RichText::new(result.verdict_on(plan))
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
