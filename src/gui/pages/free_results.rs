//! Results of a free session (no fixture, no rate table): the fit on its own thread, the
//! parameters with 1σ in the accelerometer's frame, the residual of each still window and each
//! move, the handedness verdict and the two figures a free calibration is judged by; and the
//! file Export writes, the one `memscal fit --plan free` writes.

use crate::calib::core::model::{Triad, PARAM_NAMES};
use crate::calib::core::samples::Sample;
use crate::calib::estimate::ls::Estimate;
use crate::calib::free::{FreeRefusal, FreeReport};
use crate::calib::mag::MagError;
use crate::gui::state::free::{figures, FreeFit, FreeLimits};
use crate::gui::state::free_mag::MagOutcome;
use crate::gui::state::session::ResultsView;
use crate::gui::state::wizard::{Action, Step};
use crate::gui::widgets::palette::{DONE, HOLDING, REJECTED};
use egui_plot::{Bar, BarChart};

/// The Results page of a free session.
pub fn ui(ui: &mut egui::Ui, view: &ResultsView, fit: &FreeFit) -> Option<Action> {
    let FreeFit::Done(outcome) = fit else {
        ui.horizontal(|ui| {
            ui.spinner();
            ui.label("fitting…");
        });
        return None;
    };
    ui.label(
        "Calibration without a fixture: the parameters are in the accelerometer's own frame \
         (x along its x axis, y in its x-y plane, z completing a right-handed frame), not a \
         fixture's.",
    );
    match &outcome.result {
        Err(why) => refused(ui, why, outcome.windows.len()),
        Ok(report) => done(ui, view, report, outcome.mag.as_ref()),
    }
}

fn refused(ui: &mut egui::Ui, why: &[FreeRefusal], windows: usize) -> Option<Action> {
    let lines: Vec<String> = why
        .iter()
        .map(|r| crate::gui::plain(&r.to_string()))
        .collect();
    ui.colored_label(
        REJECTED,
        format!(
            "Calibration refused ({windows} holds found):\n{}",
            lines.join("\n")
        ),
    );
    ui.label("Capture again with what it names fixed, then fit again.");
    back_buttons(ui, false)
}

fn back_buttons(ui: &mut egui::Ui, accepted: bool) -> Option<Action> {
    let mut out = None;
    ui.horizontal(|ui| {
        if accepted && ui.button("Next: export").clicked() {
            out = Some(Action::ToExport);
        }
        if ui.button("Back to the orientations").clicked() {
            out = Some(Action::GoTo(Step::Poses));
        }
        if ui.button("Fit again").clicked() {
            out = Some(Action::Refit);
        }
    });
    out
}

fn done(
    ui: &mut egui::Ui,
    view: &ResultsView,
    r: &FreeReport,
    mag: Option<&MagOutcome>,
) -> Option<Action> {
    let mag_left_out = mag.and_then(|m| m.fit.as_ref().err());
    let out = card(ui, r, &FreeLimits::default(), mag_left_out);
    if let Some(Ok(f)) = mag.map(|m| &m.fit) {
        crate::gui::pages::free_mag::summary(ui, f);
    }
    let wired = r.handedness.reversed().is_empty();
    ui.colored_label(
        if wired { DONE } else { REJECTED },
        crate::gui::widgets::words::handedness(&r.handedness),
    )
    .on_hover_text(crate::gui::widgets::words::handedness_detail(&r.handedness));
    // A move left out in words, the estimator's line behind a hover; the other warnings as said.
    let dropped: Vec<String> = r.dropped.iter().map(|d| d.to_string()).collect();
    for d in &r.dropped {
        ui.colored_label(HOLDING, crate::gui::widgets::words::dropped(d))
            .on_hover_text(crate::gui::plain(&d.to_string()));
    }
    for w in r.warnings.iter().filter(|w| !dropped.contains(w)) {
        ui.label(crate::gui::plain(&format!("warning: {w}")));
    }
    ui.separator();
    ui.strong("Parameters (± 1σ, in the accelerometer's frame)");
    ui.columns(2, |cols| {
        params(&mut cols[0], Triad::Accelerometer, &r.accel_estimate);
        params(&mut cols[1], Triad::Gyroscope, &r.gyro_estimate);
    });
    residual_plots(ui, r);
    tables(ui, view.samples, r);
    if let Some(m) = mag {
        crate::gui::pages::free_mag::results(ui, m);
    }
    out
}

/// The card's words for a magnetometer that could not be calibrated (its reason follows).
pub const MAG_LEFT_OUT: &str = "The magnetometer is left out of this calibration: the accelerometer and gyroscope are calibrated and exported without it (the file says why). To include it, go back to the orientations, turn the unit through every face slowly, in place and away from iron and magnets, and fit again.";

/// PASS or FAIL first, in large type, as the fixture's Results: the two judged figures against
/// their limits (or the sanity limit broken), what they rest on, a magnetometer left out of
/// the calibration and why, and the way on.
/// What the card's two figures are, behind a hover: the norm residual and the move residual.
const FORMULAS: [&str; 2] = [
    "norm residual: rms over the still holds of |T ū + c| − g, the corrected mean's length against local gravity",
    "move residual: rms over the turns between holds of the angle between gravity's direction the gyroscope integrated and the one the accelerometer read at the turn's end",
];

fn card(
    ui: &mut egui::Ui,
    r: &FreeReport,
    limits: &FreeLimits,
    mag_left_out: Option<&MagError>,
) -> Option<Action> {
    let figs = figures(r, limits);
    let failing = figs.iter().filter(|f| !f.pass()).count();
    let (title, colour, lines): (String, egui::Color32, Vec<String>) = if !r.rejections.is_empty() {
        (
            "FAIL: the result breaks a sanity limit".into(),
            REJECTED,
            r.rejections
                .iter()
                .map(|x| crate::gui::plain(&x.to_string()))
                .collect(),
        )
    } else if failing == 0 {
        (
            "PASS: both figures within their limits".into(),
            DONE,
            Vec::new(),
        )
    } else {
        (
            format!("FAIL: {failing} of 2 figures out of their limits"),
            REJECTED,
            Vec::new(),
        )
    };
    let mut out = None;
    egui::Frame::group(ui.style())
        .stroke(egui::Stroke::new(2.0, colour))
        .show(ui, |ui| {
            ui.set_width(ui.available_width());
            ui.label(egui::RichText::new(title).size(22.0).strong().color(colour));
            for l in &lines {
                ui.label(l);
            }
            if let Some(e) = mag_left_out {
                ui.colored_label(HOLDING, MAG_LEFT_OUT);
                ui.label(crate::gui::plain(&e.to_string()));
            }
            egui::Grid::new("free card").striped(true).show(ui, |ui| {
                for (f, formula) in figs.iter().zip(FORMULAS) {
                    ui.label(&f.title).on_hover_text(formula);
                    ui.monospace(format!(
                        "{} (limit {} {})",
                        crate::gui::widgets::numbers::against(f.value, f.limit, f.unit),
                        crate::gui::widgets::numbers::to_two(f.limit),
                        f.unit
                    ));
                    let (mark, c) = if f.pass() {
                        ("pass", DONE)
                    } else {
                        ("FAIL", REJECTED)
                    };
                    ui.colored_label(c, mark);
                    ui.end_row();
                }
            });
            ui.label(format!(
                "{} holds, {} distinct orientations; {} moves between them used for the gyroscope, {} left out.",
                r.windows.len(),
                r.orientations,
                r.gyro.moves.len(),
                r.dropped.len()
            ));
            ui.label("In-sample: both figures come from the session the calibration was fitted to. A second session by hand, fitted with this calibration applied, is the independent check.");
            out = back_buttons(ui, r.rejections.is_empty());
        });
    out
}

/// One triad's 12 parameters with their 1σ, in the fixture results' units: scale error in
/// ppm, misalignment in mrad, offset in mg or °/s.
fn params(ui: &mut egui::Ui, triad: Triad, est: &Estimate) {
    ui.strong(triad.name());
    let p = est.cal.params();
    egui::Grid::new(("free params", triad.name()))
        .striped(true)
        .show(ui, |ui| {
            for k in 0..12 {
                let (v, sd, unit) =
                    crate::gui::widgets::numbers::technician(triad, k, p[k], est.std[k]);
                ui.label(PARAM_NAMES[k]);
                if est.std[k] == 0.0 {
                    ui.monospace(format!("{v:+.0} {unit}"));
                    ui.label("(0 by the frame)");
                } else {
                    let d = crate::gui::widgets::numbers::digits(sd);
                    ui.monospace(format!("{v:+.d$} ± {sd:.d$} {unit}"));
                    ui.label("");
                }
                ui.end_row();
            }
        });
}

fn bars(values: &[f64]) -> Vec<Bar> {
    values
        .iter()
        .enumerate()
        .map(|(k, v)| {
            Bar::new((k + 1) as f64, *v)
                .width(0.7)
                .fill(egui::Color32::LIGHT_BLUE)
        })
        .collect()
}

fn residual_plots(ui: &mut egui::Ui, r: &FreeReport) {
    ui.columns(2, |cols| {
        // In mg, as the fixture's residuals (the 1-2-5 grid labels hundredths of one).
        let reset = crate::gui::widgets::plots::reset_row(
            &mut cols[0],
            "Residual per hold: the corrected gravity's strength against g, mg",
        );
        let mg = 1e3 / crate::calib::plan::STANDARD_GRAVITY;
        let mm: Vec<f64> = r.accel.norm_errors.iter().map(|v| v * mg).collect();
        crate::gui::widgets::plots::keyless("free window residuals", 150.0, reset)
            .x_axis_label("hold")
            .show(&mut cols[0], |p| {
                p.bar_chart(BarChart::new("mg", bars(&mm)));
            });
        let reset = crate::gui::widgets::plots::reset_row(
            &mut cols[1],
            "Residual per move: gravity after it against the gyroscope, mrad",
        );
        let mrad: Vec<f64> = r
            .gyro
            .move_errors_deg
            .iter()
            .map(|v| v.to_radians() * 1e3)
            .collect();
        crate::gui::widgets::plots::keyless("free move residuals", 150.0, reset)
            .x_axis_label("move")
            .show(&mut cols[1], |p| {
                p.bar_chart(BarChart::new("mrad", bars(&mrad)));
            });
    });
}

/// Every window and every move, in numbers.
fn tables(ui: &mut egui::Ui, samples: &[Sample], r: &FreeReport) {
    let time = |i: usize| samples.get(i).map_or(f64::NAN, |s| s.t_s);
    egui::CollapsingHeader::new(format!("Each hold ({})", r.windows.len())).show(ui, |ui| {
        egui::Grid::new("free windows")
            .striped(true)
            .show(ui, |ui| {
                for h in [
                    "hold",
                    "time",
                    "gravity's direction (corrected)",
                    "|g| error",
                ] {
                    ui.strong(h);
                }
                ui.end_row();
                for (k, (w, e)) in r.windows.iter().zip(&r.accel.norm_errors).enumerate() {
                    let d = r.accel.cal.apply(&w.accel.mean).normalize();
                    ui.label(format!("{}", k + 1));
                    ui.label(format!("{:.1}–{:.1} s", time(w.start), time(w.end - 1)));
                    ui.monospace(format!("({:+.3} {:+.3} {:+.3})", d.x, d.y, d.z));
                    let mg = e * 1e3 / crate::calib::plan::STANDARD_GRAVITY;
                    ui.monospace(format!("{mg:+.3} mg"));
                    ui.end_row();
                }
            });
    });
    egui::CollapsingHeader::new(format!("Each move ({})", r.gyro.moves.len())).show(ui, |ui| {
        egui::Grid::new("free moves").striped(true).show(ui, |ui| {
            for h in [
                "between holds",
                "time",
                "turn",
                "gyro against gravity's turn",
            ] {
                ui.strong(h);
            }
            ui.end_row();
            for (m, e) in r.gyro.moves.iter().zip(&r.gyro.move_errors_deg) {
                ui.label(format!("{} -> {}", m.from + 1, m.to + 1));
                ui.label(format!("{:.1}–{:.1} s", time(m.start), time(m.end)));
                ui.monospace(format!("turned {:.1}°", m.turned_deg));
                ui.monospace(format!("off by {e:.3}°"));
                ui.end_row();
            }
        });
    });
}
