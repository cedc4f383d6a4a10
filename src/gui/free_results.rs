//! Results of a free session (no fixture, no rate table): the fit on its own thread, the
//! parameters with 1σ in the accelerometer's frame, the residual of each still window and each
//! move, the handedness verdict and the two figures a free calibration is judged by; and the
//! file Export writes, the one `memscal fit --plan free` writes.

use super::poses::{DONE, REJECTED};
use super::session::{FitState, ResultsView, Session};
use super::wizard::{Action, Step};
use crate::calib::free::still::{still_windows, StillWindow};
use crate::calib::free::{self, FreeRefusal, FreeReport};
use crate::calib::ls::Estimate;
use crate::calib::model::{Triad, PARAM_NAMES};
use crate::calib::plan::Plan;
use crate::calib::quality::Limits;
use crate::calib::samples::{rate_from_time, Sample};
use crate::io::calfile::{CalibrationFile, Metadata};
use crossbeam_channel::Receiver;
use egui_plot::{Bar, BarChart, Plot};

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
    let lines: Vec<String> = why.iter().map(|r| super::plain(&r.to_string())).collect();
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
    let accepted = r.rejections.is_empty();
    if accepted {
        ui.colored_label(DONE, "Accepted: within every sanity limit.");
    } else {
        let lines: Vec<String> = r.rejections.iter().map(|x| x.to_string()).collect();
        ui.colored_label(
            REJECTED,
            super::plain(&format!("Rejected:\n{}", lines.join("\n"))),
        );
    }
    figures(ui, r);
    let wired = r.handedness.reversed().is_empty();
    ui.colored_label(
        if wired { DONE } else { REJECTED },
        super::plain(&r.handedness.to_string()),
    );
    for w in &r.warnings {
        ui.label(super::plain(&format!("warning: {w}")));
    }
    let out = back_buttons(ui, accepted);
    ui.separator();
    ui.columns(2, |cols| {
        params(&mut cols[0], Triad::Accelerometer, &r.accel_estimate);
        params(&mut cols[1], Triad::Gyroscope, &r.gyro_estimate);
    });
    residual_plots(ui, r);
    tables(ui, view.samples, r);
    out
}

/// The two judged figures.
fn figures(ui: &mut egui::Ui, r: &FreeReport) {
    let f = &r.figures;
    ui.strong(format!(
        "Norm residual: rms of |corrected mean accel| - g over {} still windows: {:.5} m/s²",
        f.windows, f.norm_rms_mps2
    ));
    ui.strong(format!(
        "Move residual: rms angle between gravity after each move and the gyroscope's prediction over {} moves: {:.3}°",
        f.moves, f.move_rms_deg
    ));
    ui.label(format!(
        "{} still windows, {} distinct orientations; {} moves used for the gyroscope, {} dropped.",
        r.windows.len(),
        r.orientations,
        r.gyro.moves.len(),
        r.dropped.len()
    ));
}

/// One triad's 12 parameters with their 1σ.
fn params(ui: &mut egui::Ui, triad: Triad, est: &Estimate) {
    ui.strong(format!("{} (accelerometer frame)", triad.name()));
    let p = est.cal.params();
    egui::Grid::new(("free params", triad.name()))
        .striped(true)
        .show(ui, |ui| {
            for k in 0..12 {
                let (f, unit) = match (k, triad) {
                    (0..=8, _) => (1.0, ""),
                    (_, Triad::Accelerometer) => (1.0, "m/s²"),
                    (_, Triad::Gyroscope) => (180.0 / std::f64::consts::PI, "°/s"),
                };
                ui.label(PARAM_NAMES[k]);
                ui.monospace(format!("{:+.6}", p[k] * f));
                if est.std[k] == 0.0 {
                    ui.label("(0 by the frame)");
                } else {
                    ui.monospace(format!("±{:.1e}", est.std[k] * f));
                }
                ui.label(unit);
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
        // In mm/s²: a good fit's residuals are tenths of one, which m/s² labels print as "0.00".
        cols[0].label("Residual per still window, |T a + c| - g, mm/s²");
        let mm: Vec<f64> = r.accel.norm_errors.iter().map(|v| v * 1e3).collect();
        Plot::new("free window residuals")
            .height(150.0)
            .x_axis_label("window")
            .y_grid_spacer(super::plots::nice_grid)
            .show(&mut cols[0], |p| {
                p.bar_chart(BarChart::new("mm/s²", bars(&mm)));
            });
        cols[1].label("Residual per move: gravity after it against the gyroscope, degrees");
        Plot::new("free move residuals")
            .height(150.0)
            .x_axis_label("move")
            .y_grid_spacer(super::plots::nice_grid)
            .show(&mut cols[1], |p| {
                p.bar_chart(BarChart::new("°", bars(&r.gyro.move_errors_deg)));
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
                    for (k, (w, e)) in r.windows.iter().zip(&r.accel.norm_errors).enumerate() {
                        let d = r.accel.cal.apply(&w.accel.mean).normalize();
                        ui.label(format!("{}", k + 1));
                        ui.label(format!("{:.1}–{:.1} s", time(w.start), time(w.end - 1)));
                        ui.monospace(format!("({:+.3} {:+.3} {:+.3})", d.x, d.y, d.z));
                        ui.monospace(format!("{e:+.5} m/s²"));
                        ui.end_row();
                    }
                });
        },
    );
    egui::CollapsingHeader::new(format!("Each move ({})", r.gyro.moves.len())).show(ui, |ui| {
        egui::Grid::new("free moves").striped(true).show(ui, |ui| {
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
