//! Step 5: every parameter by LS, RLS and FT side by side, the residuals, and the verdict.

use super::app::{App, FitState, Step};
use crate::calib::fit::TriadFit;
use crate::calib::model::PARAM_NAMES;
use crate::calib::quality::agreement;
use egui::Color32;
use egui_plot::{Bar, BarChart, Line, Plot, PlotPoints, Points};

pub fn show(app: &mut App, ui: &mut egui::Ui) {
    ui.heading("Results");
    match &app.fit {
        FitState::Idle => {
            // Nothing to decide before the fit: start it on arrival.
            app.start_fit();
        }
        FitState::Running(_) => {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label("fitting…");
            });
        }
        FitState::Refused(why) => {
            ui.colored_label(
                Color32::from_rgb(220, 80, 60),
                super::plain(&format!("Calibration refused:\n{why}")),
            );
            ui.label("Redo the poses or steps it names, then fit again.");
            let rates = app.plan.gyroscope.is_some() && why.contains("rate");
            if ui.button("Back to the poses").clicked() {
                app.step = Step::Poses;
                app.fit = FitState::Idle;
            }
            if rates && ui.button("Back to the rate steps").clicked() {
                app.step = Step::Rates;
                app.fit = FitState::Idle;
            }
        }
        FitState::Done(report) => {
            let rejections = report.rejections();
            if rejections.is_empty() {
                ui.colored_label(super::poses::DONE, "Accepted: every sanity limit holds.");
            } else {
                ui.colored_label(
                    Color32::from_rgb(220, 80, 60),
                    super::plain(&format!("Rejected:\n{}", rejections.join("\n"))),
                );
            }
            for w in report
                .warnings
                .iter()
                .chain(&report.accel.warnings)
                .chain(&report.gyro.warnings)
            {
                ui.label(super::plain(&format!("warning: {w}")));
            }
            // The next step sits above the long tables, where it is always in view.
            let next = ui
                .add_enabled(rejections.is_empty(), egui::Button::new("Next: export"))
                .clicked();
            triad(ui, &report.accel, &app.samples, &app.plan);
            triad(ui, &report.gyro, &app.samples, &app.plan);
            if next {
                app.step = Step::Export;
            }
        }
    }
}

fn triad(
    ui: &mut egui::Ui,
    f: &TriadFit,
    samples: &[crate::calib::samples::Sample],
    plan: &crate::calib::plan::Plan,
) {
    ui.separator();
    ui.strong(format!("{} ({} samples)", f.triad.name(), f.ls.n));
    let methods = [&f.ls, &f.rls.estimate, &f.ft.refined];
    let ag = [
        agreement(&f.ls, &f.rls.estimate),
        agreement(&f.ls, &f.ft.refined),
    ];
    egui::Grid::new(format!("params {}", f.triad.name()))
        .striped(true)
        .show(ui, |ui| {
            for h in ["parameter", "LS ± 1σ", "RLS ± 1σ", "FT ± 1σ", "agree"] {
                ui.strong(h);
            }
            ui.end_row();
            for k in 0..12 {
                ui.label(PARAM_NAMES[k]);
                for m in methods {
                    ui.monospace(format!("{:+.7} ± {:.1e}", m.cal.params()[k], m.std[k]));
                }
                let worst = ag[0][k].max(ag[1][k]);
                let mark = if worst <= 3.0 { "agrees" } else { "DIFFERS" };
                ui.label(format!("{mark} {worst:.1}σ"));
                ui.end_row();
            }
        });
    forms(ui, f);
    let bars: Vec<Bar> = f
        .residuals
        .iter()
        .enumerate()
        .map(|(i, r)| {
            Bar::new(
                i as f64,
                (r.mean[0].powi(2) + r.mean[1].powi(2) + r.mean[2].powi(2)).sqrt(),
            )
            .name(&r.label)
        })
        .collect();
    ui.horizontal(|ui| {
        ui.vertical(|ui| {
            ui.set_width(ui.available_width() / 2.0);
            convergence(ui, f);
        });
        ui.vertical(|ui| ft_spectrum(ui, f));
    });
    per_sample(ui, f, samples, plan);
    Plot::new(format!("residuals {}", f.triad.name()))
        .height(120.0)
        .y_axis_label(format!("|mean residual|, {}", f.triad.unit()))
        .show(ui, |p| {
            p.bar_chart(BarChart::new("mean residual per segment", bars))
        });
}

/// RLS: each scale factor's distance from its final value against samples, with the ±1σ band
/// of its covariance.
fn convergence(ui: &mut egui::Ui, f: &TriadFit) {
    let tr = &f.rls.trajectory;
    let Some(last) = tr.theta.last() else { return };
    ui.label("RLS convergence: scale factors minus their final value, ±1σ band");
    Plot::new(format!("rls {}", f.triad.name()))
        .height(140.0)
        .x_axis_label("samples")
        .show(ui, |p| {
            for k in 0..3 {
                let pts = |sign: f64| -> Vec<[f64; 2]> {
                    tr.epoch
                        .iter()
                        .zip(&tr.theta)
                        .zip(&tr.p_diag)
                        .map(|((e, th), pd)| [*e as f64, th[k] - last[k] + sign * pd[k].sqrt()])
                        .collect()
                };
                p.line(Line::new(PARAM_NAMES[k], PlotPoints::new(pts(0.0))));
                p.line(
                    Line::new(format!("{} ±σ", PARAM_NAMES[k]), PlotPoints::new(pts(1.0)))
                        .style(egui_plot::LineStyle::dashed_dense()),
                );
                p.line(
                    Line::new(format!("{} ±σ", PARAM_NAMES[k]), PlotPoints::new(pts(-1.0)))
                        .style(egui_plot::LineStyle::dashed_dense()),
                );
            }
        });
}

/// The Fourier method's reference and reading spectra, with the bins it used marked.
fn ft_spectrum(ui: &mut egui::Ui, f: &TriadFit) {
    let s = &f.ft.spectrum;
    ui.label(format!(
        "FT: spectra of the concatenated segments, {} bins used (dots)",
        f.ft.bins.len()
    ));
    Plot::new(format!("ft {}", f.triad.name()))
        .height(140.0)
        .x_axis_label("bin")
        .show(ui, |p| {
            for k in 0..3 {
                let line: Vec<[f64; 2]> = s.reading[k]
                    .iter()
                    .enumerate()
                    .map(|(b, a)| [b as f64, *a])
                    .collect();
                p.line(Line::new(
                    format!("reading {}", ["x", "y", "z"][k]),
                    PlotPoints::new(line),
                ));
            }
            let height = |b: usize| {
                (0..3)
                    .map(|k| s.reading[k].get(b).copied().unwrap_or(0.0))
                    .fold(0.0, f64::max)
            };
            let used: Vec<[f64; 2]> = f.ft.bins.iter().map(|&b| [b as f64, height(b)]).collect();
            p.points(Points::new("bins used", PlotPoints::new(used)).radius(2.5));
        });
}

/// Residual of every used sample under the LS result, `r − (T u + c)` per axis, segment after
/// segment (at most 4000 points, evenly spaced).
fn per_sample(
    ui: &mut egui::Ui,
    f: &TriadFit,
    samples: &[crate::calib::samples::Sample],
    plan: &crate::calib::plan::Plan,
) {
    let total: usize = f.items.iter().map(|(_, s, _)| s.len()).sum();
    let stride = (total / 4000).max(1);
    let mut lines: [Vec<[f64; 2]>; 3] = Default::default();
    let mut k = 0usize;
    for (_, seg, _) in &f.items {
        let Some(part) = samples.get(seg.start..seg.end) else {
            continue;
        };
        let reference = seg.reference(f.triad, plan);
        for s in part.iter().step_by(stride) {
            let e = reference - f.ls.cal.apply(&s.reading(f.triad));
            for (i, line) in lines.iter_mut().enumerate() {
                line.push([k as f64, e[i]]);
            }
            k += stride;
        }
    }
    ui.label(format!(
        "residual per sample (LS), {}, used segments one after another",
        f.triad.unit()
    ));
    Plot::new(format!("per-sample {}", f.triad.name()))
        .height(120.0)
        .x_axis_label("used sample")
        .show(ui, |p| {
            for (i, pts) in lines.into_iter().enumerate() {
                p.line(Line::new(["x", "y", "z"][i], PlotPoints::new(pts)));
            }
        });
}

/// Both forms of the LS result as matrices: what firmware applies (correction form) and what
/// the sensor does (sensor form).
fn forms(ui: &mut egui::Ui, f: &TriadFit) {
    let cal = &f.ls.cal;
    let unit = f.triad.unit();
    let matrix =
        |ui: &mut egui::Ui, id: String, m: &nalgebra::Matrix3<f64>, v: &nalgebra::Vector3<f64>| {
            egui::Grid::new(id).show(ui, |ui| {
                for i in 0..3 {
                    for j in 0..3 {
                        ui.monospace(format!("{:+.6}", m[(i, j)]));
                    }
                    ui.monospace(format!("| {:+.6}", v[i]));
                    ui.end_row();
                }
            });
        };
    ui.horizontal(|ui| {
        ui.vertical(|ui| {
            ui.label(format!(
                "correction form (LS): corrected = T u + c   [T | c], c in {unit}"
            ));
            matrix(
                ui,
                format!("T {}", f.triad.name()),
                &cal.corrected_from_raw,
                &cal.offset,
            );
        });
        ui.add_space(24.0);
        ui.vertical(|ui| match (cal.raw_from_true(), cal.bias()) {
            (Some(m), Some(b)) => {
                ui.label(format!(
                    "sensor form: u = T^-1 r + b   [T^-1 | b], b in {unit}"
                ));
                let scale = m.diagonal();
                matrix(ui, format!("S {}", f.triad.name()), &m, &b);
                ui.label(format!(
                    "scale factors (raw per true) {:+.6} {:+.6} {:+.6}",
                    scale.x, scale.y, scale.z
                ));
            }
            _ => {
                ui.label("sensor form: T is singular");
            }
        });
    });
}
