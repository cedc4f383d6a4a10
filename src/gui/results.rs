//! Step 5: every parameter by LS, RLS and FT side by side, the residuals, and the verdict.

use super::app::{App, FitState, Step};
use crate::calib::fit::TriadFit;
use crate::calib::model::PARAM_NAMES;
use crate::calib::quality::agreement;
use egui::Color32;
use egui_plot::{Bar, BarChart, Plot};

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
            if ui.button("Back to the poses").clicked() {
                app.step = Step::Poses;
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
            triad(ui, &report.accel);
            triad(ui, &report.gyro);
            if next {
                app.step = Step::Export;
            }
        }
    }
}

fn triad(ui: &mut egui::Ui, f: &TriadFit) {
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
    if let Some(b) = f.ls.cal.bias() {
        ui.label(format!(
            "sensor form: bias b = −T^-1 c = [{:+.5} {:+.5} {:+.5}] {}",
            b.x,
            b.y,
            b.z,
            f.triad.unit()
        ));
    }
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
    Plot::new(format!("residuals {}", f.triad.name()))
        .height(120.0)
        .y_axis_label(format!("|mean residual|, {}", f.triad.unit()))
        .show(ui, |p| {
            p.bar_chart(BarChart::new("mean residual per segment", bars))
        });
}
