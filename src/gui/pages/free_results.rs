//! Results of a free session (no fixture, no rate table): the fit on its own thread, the
//! parameters with 1σ in the accelerometer's frame, the residual of each still window and each
//! move, the handedness verdict and the two figures a free calibration is judged by; and the
//! file Export writes, the one `memscal fit --plan free` writes.

use crate::calib::core::model::{Triad, PARAM_NAMES};
use crate::calib::core::samples::{rate_from_time, Sample};
use crate::calib::estimate::ls::Estimate;
use crate::calib::estimate::quality::Limits;
use crate::calib::free::still::{still_windows, StillWindow};
use crate::calib::free::{self, FreeRefusal, FreeReport};
use crate::calib::plan::Plan;
use crate::gui::pages::poses::{DONE, REJECTED};
use crate::gui::state::session::{FitState, ResultsView, Session};
use crate::gui::state::wizard::{Action, Step};
use crate::io::calfile::{CalibrationFile, Metadata};
use crossbeam_channel::Receiver;
use egui_plot::{Bar, BarChart};

/// What a free fit gave.
pub struct FreeOutcome {
    /// The samples it ran on (the first so many of the session's: the stream goes on).
    pub samples: usize,
    /// The sample rate it ran at.
    pub rate_hz: f64,
    /// The still windows found.
    pub windows: Vec<StillWindow>,
    /// The fit, or why there is none.
    pub result: Result<Box<FreeReport>, Vec<FreeRefusal>>,
}

/// A free fit under way or done.
pub enum FreeFit {
    /// On its own thread.
    Running(Receiver<FreeOutcome>),
    /// Finished.
    Done(Box<FreeOutcome>),
}

/// Fit a free capture as `memscal fit --plan free` does: the still windows found in the
/// samples, then the 9 + 12 parameter fit.
pub fn fit_free(samples: &[Sample], plan: &Plan) -> Option<FreeOutcome> {
    let free = plan.free.as_deref()?;
    let rate_hz = rate_from_time(samples)?;
    let windows = still_windows(samples, rate_hz, free, &plan.detection);
    let result = free::fit(
        samples,
        rate_hz,
        &windows,
        free,
        plan.gravity(),
        &Limits::default(),
    )
    .map(Box::new);
    Some(FreeOutcome {
        samples: samples.len(),
        rate_hz,
        windows,
        result,
    })
}

/// Start the fit of the session's free capture in the background.
pub fn start(s: &mut Session) {
    let samples = s.samples.clone();
    let plan = s.plan.clone();
    let (tx, rx) = crossbeam_channel::bounded(1);
    let spawned = std::thread::Builder::new()
        .name("free fit".into())
        .spawn(move || {
            let outcome = fit_free(&samples, &plan).unwrap_or(FreeOutcome {
                samples: samples.len(),
                rate_hz: f64::NAN,
                windows: Vec::new(),
                result: Err(vec![FreeRefusal::TooFewOrientations {
                    found: 0,
                    needed: crate::calib::plan::MIN_FREE_POSES,
                    distinct_deg: free::DISTINCT_DEG,
                }]),
            });
            let _ = tx.send(outcome);
        });
    s.fit_started = true;
    s.fit = match spawned {
        Ok(_) => FitState::Free(FreeFit::Running(rx)),
        Err(e) => FitState::Failed(format!("could not start the fit: {e}")),
    };
}

/// Collect a finished free fit.
pub fn poll(fit: &mut FitState) {
    if let FitState::Free(FreeFit::Running(rx)) = fit {
        if let Ok(outcome) = rx.try_recv() {
            *fit = FitState::Free(FreeFit::Done(Box::new(outcome)));
        }
    }
}

/// The report of a finished free fit that breaks no sanity limit.
fn accepted_report(fit: &FitState) -> Option<(&FreeOutcome, &FreeReport)> {
    match fit {
        FitState::Free(FreeFit::Done(o)) => match &o.result {
            Ok(r) if r.rejections.is_empty() => Some((o, r)),
            _ => None,
        },
        _ => None,
    }
}

/// How many of the session's samples a finished free fit used: the recording exported with
/// it is those, so that `memscal fit --plan free` on it gives the same calibration.
pub fn fitted_samples(fit: &FitState) -> Option<usize> {
    match fit {
        FitState::Free(FreeFit::Done(o)) => Some(o.samples),
        _ => None,
    }
}

/// Whether `fit` is a free fit that gave an accepted calibration.
pub fn accepted(fit: &FitState) -> bool {
    accepted_report(fit).is_some()
}

/// The calibration file of an accepted free fit, as `memscal fit --plan free` writes it.
pub fn file(
    fit: &FitState,
    plan: &Plan,
    samples: &[Sample],
    metadata: Metadata,
) -> Option<CalibrationFile> {
    let (outcome, report) = accepted_report(fit)?;
    Some(CalibrationFile::new_free(
        report,
        plan,
        outcome.rate_hz,
        samples,
        metadata,
    ))
}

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
        Ok(report) => done(ui, view, report),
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
            "Calibration refused ({windows} still windows found):\n{}",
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

fn done(ui: &mut egui::Ui, view: &ResultsView, r: &FreeReport) -> Option<Action> {
    let out = card(ui, r, &FreeLimits::default());
    let wired = r.handedness.reversed().is_empty();
    ui.colored_label(
        if wired { DONE } else { REJECTED },
        crate::gui::plain(&r.handedness.to_string()),
    );
    for w in &r.warnings {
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
    out
}

/// The limits of the two figures a free calibration is judged by. The one place they are set
/// in the wizard (the defaults the tolerance file takes for them, `free_norm_rms_mps2` and
/// `free_move_rms_deg`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeLimits {
    /// Largest RMS over the still windows of `|T ū + c| − g`, m/s².
    pub norm_rms_mps2: f64,
    /// Largest RMS over the moves of the gravity-direction error, degrees.
    pub move_rms_deg: f64,
}

impl Default for FreeLimits {
    fn default() -> Self {
        FreeLimits {
            norm_rms_mps2: 0.02,
            move_rms_deg: 1.0,
        }
    }
}

/// One judged figure as the card shows it, in the fixture card's units: mg for the gravity
/// norm, mrad for an angle (as misalignments are given).
pub struct Figure {
    /// What it is, in words.
    pub title: String,
    pub value: f64,
    pub limit: f64,
    pub unit: &'static str,
}

impl Figure {
    /// Within its limit (a figure that is not a number is not).
    pub fn pass(&self) -> bool {
        self.value.is_finite() && self.value <= self.limit
    }
}

/// The two figures against their limits.
pub fn figures(r: &FreeReport, limits: &FreeLimits) -> [Figure; 2] {
    let f = &r.figures;
    let mg = 1e3 / crate::calib::plan::STANDARD_GRAVITY;
    let mrad = std::f64::consts::PI / 180.0 * 1e3;
    [
        Figure {
            title: format!(
                "norm residual (rms |g| error over {} still windows)",
                f.windows
            ),
            value: f.norm_rms_mps2 * mg,
            limit: limits.norm_rms_mps2 * mg,
            unit: "mg",
        },
        Figure {
            title: format!(
                "move residual (rms gravity-direction error over {} moves)",
                f.moves
            ),
            value: f.move_rms_deg * mrad,
            limit: limits.move_rms_deg * mrad,
            unit: "mrad",
        },
    ]
}

/// PASS or FAIL first, in large type, as the fixture's Results: the two judged figures against
/// their limits (or the sanity limit broken), what they rest on, and the way on.
fn card(ui: &mut egui::Ui, r: &FreeReport, limits: &FreeLimits) -> Option<Action> {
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
            egui::Grid::new("free card").striped(true).show(ui, |ui| {
                for f in &figs {
                    ui.label(&f.title);
                    ui.monospace(format!(
                        "{} (limit {} {})",
                        crate::gui::pages::results::against(f.value, f.limit, f.unit),
                        crate::gui::pages::results::to_two(f.limit),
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
                "{} still windows, {} distinct orientations; {} moves used for the gyroscope, {} dropped.",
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
                    crate::gui::pages::results::technician(triad, k, p[k], est.std[k]);
                ui.label(PARAM_NAMES[k]);
                if est.std[k] == 0.0 {
                    ui.monospace(format!("{v:+.0} {unit}"));
                    ui.label("(0 by the frame)");
                } else {
                    let d = crate::gui::pages::results::digits(sd);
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
            "Residual per still window, |T a + c| - g, mg",
        );
        let mg = 1e3 / crate::calib::plan::STANDARD_GRAVITY;
        let mm: Vec<f64> = r.accel.norm_errors.iter().map(|v| v * mg).collect();
        crate::gui::widgets::plots::plot("free window residuals", 150.0, reset)
            .x_axis_label("window")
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
        crate::gui::widgets::plots::plot("free move residuals", 150.0, reset)
            .x_axis_label("move")
            .show(&mut cols[1], |p| {
                p.bar_chart(BarChart::new("mrad", bars(&mrad)));
            });
    });
}

/// Every window and every move, in numbers.
fn tables(ui: &mut egui::Ui, samples: &[Sample], r: &FreeReport) {
    let time = |i: usize| samples.get(i).map_or(f64::NAN, |s| s.t_s);
    egui::CollapsingHeader::new(format!("Each still window ({})", r.windows.len())).show(
        ui,
        |ui| {
            egui::Grid::new("free windows")
                .striped(true)
                .show(ui, |ui| {
                    for h in [
                        "window",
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
        },
    );
    egui::CollapsingHeader::new(format!("Each move ({})", r.gyro.moves.len())).show(ui, |ui| {
        egui::Grid::new("free moves").striped(true).show(ui, |ui| {
            for h in ["windows", "time", "turn", "gyro against gravity's turn"] {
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
