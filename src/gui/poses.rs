//! Step 3: the six accelerometer poses, in any order, with the unit's live attitude.

use super::app::{App, Step};
use super::plots;
use crate::calib::axis::SignedAxis;
use crate::calib::segments::SegmentKind;
use crate::calib::sim::Command;
use egui::{Color32, Stroke};

pub const DONE: Color32 = Color32::from_rgb(60, 160, 90);
pub const HOLDING: Color32 = Color32::from_rgb(220, 170, 40);
pub const TODO: Color32 = Color32::from_rgb(90, 90, 100);

/// The unit drawn as a box with its up axis as an arrow.
fn picture(ui: &mut egui::Ui, pose: SignedAxis, fill: Color32) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(120.0, 80.0), egui::Sense::hover());
    let p = ui.painter();
    let body = egui::Rect::from_center_size(
        rect.center() + egui::vec2(0.0, 12.0),
        egui::vec2(70.0, 34.0),
    );
    p.rect_filled(body, 4.0, fill);
    p.text(
        body.center(),
        egui::Align2::CENTER_CENTER,
        "IMU",
        egui::FontId::proportional(13.0),
        Color32::WHITE,
    );
    let top = egui::pos2(rect.center().x, rect.top() + 4.0);
    p.arrow(
        egui::pos2(top.x, body.top() - 2.0),
        top - egui::pos2(top.x, body.top() - 2.0),
        Stroke::new(2.5, Color32::WHITE),
    );
    p.text(
        top + egui::vec2(10.0, 6.0),
        egui::Align2::LEFT_TOP,
        format!("{pose} up"),
        egui::FontId::proportional(13.0),
        Color32::WHITE,
    );
}

pub fn show(app: &mut App, ui: &mut egui::Ui) {
    if let Some(v) = &app.verify {
        ui.colored_label(
            egui::Color32::from_rgb(40, 110, 200),
            format!("Verification capture of {}: hold each pose again", v.source),
        );
    }
    ui.heading("Accelerometer: hold the unit still in each pose");
    ui.label("Any order. A pose counts once the unit has been still long enough; move it to the next one when its tile turns green.");
    let poses = app.plan.accelerometer.poses.clone();
    egui::Grid::new("pose tiles").show(ui, |ui| {
        for (k, pose) in poses.iter().enumerate() {
            let kind = SegmentKind::Pose { pose: *pose };
            let done = app
                .tracker
                .captured
                .iter()
                .filter(|s| s.kind == kind)
                .count();
            let holding = app.holding.as_ref().filter(|(l, _, _)| *l == kind.label());
            let (fill, status) = match (done, holding) {
                (n, _) if n > 0 => (
                    DONE,
                    if n > 1 {
                        format!("done ({n}×)")
                    } else {
                        "done".into()
                    },
                ),
                (_, Some((_, f, left))) => (
                    HOLDING,
                    format!("holding {:.0} %, {left:.0} s left", f * 100.0),
                ),
                _ => (TODO, "to do".into()),
            };
            ui.vertical(|ui| {
                picture(ui, *pose, fill);
                ui.label(status);
                // Fixed ids: the tiles' contents change, which would renumber their buttons.
                let is_sim = app.source.as_ref().is_some_and(|s| s.is_sim());
                let place = ui
                    .push_id(("place", k), |ui| {
                        is_sim && ui.button(format!("Place {pose} up")).clicked()
                    })
                    .inner;
                if place {
                    if let Some(s) = &app.source {
                        s.command(Command::Pose(*pose));
                    }
                }
                if done > 0
                    && ui
                        .push_id(("redo", k), |ui| {
                            ui.button(format!("Redo {pose}")).clicked()
                        })
                        .inner
                {
                    app.tracker.captured.retain(|s| s.kind != kind);
                }
            });
            if k % 3 == 2 {
                ui.end_row();
            }
        }
    });
    live_attitude(app, ui);
    if let Some(r) = &app.last_rejection {
        ui.colored_label(
            Color32::from_rgb(220, 80, 60),
            format!("last rejected: {r}"),
        );
    }
    let all = poses.iter().all(|p| {
        app.tracker
            .captured
            .iter()
            .any(|s| s.kind == SegmentKind::Pose { pose: *p })
    });
    if ui
        .add_enabled(all, egui::Button::new("Next: gyroscope"))
        .clicked()
    {
        if app.plan.gyroscope.is_some() {
            app.step = Step::Rates;
        } else if app.verify.is_some() {
            super::verify::finish(app);
        } else {
            app.step = Step::Results;
        }
    }
    plots::time_series(
        ui,
        &app.samples,
        &mut app.settings.plots,
        &mut app.frozen_end,
    );
    let rate = app.rate_hz();
    plots::spectrum(ui, &app.samples, rate, &app.welch, &app.settings.plots);
}

/// The pose the unit is in now, its gravity vector, and how still it is.
pub fn live_attitude(app: &App, ui: &mut egui::Ui) {
    let n = app.samples.len().min(200);
    if n < 10 {
        ui.label("waiting for data…");
        return;
    }
    let tail = &app.samples[app.samples.len() - n..];
    let g = crate::calib::plan::STANDARD_GRAVITY;
    let mean = tail.iter().map(|s| s.accel).sum::<nalgebra::Vector3<f64>>() / n as f64;
    let spread = (tail
        .iter()
        .map(|s| (s.accel - mean).norm_squared())
        .sum::<f64>()
        / n as f64)
        .sqrt();
    let now = SignedAxis::nearest(&mean)
        .map(|(a, ang)| format!("{a} up ({:.1}° off)", ang.to_degrees()))
        .unwrap_or_default();
    ui.horizontal(|ui| {
        ui.label(format!(
            "now: {now}   gravity [{:+.3} {:+.3} {:+.3}] g",
            mean.x / g,
            mean.y / g,
            mean.z / g
        ));
        // The meter reads spread over 0.2 g: a still unit stays near the left.
        let still = 1.0 - (spread / (0.2 * g)).min(1.0);
        ui.add(
            egui::ProgressBar::new(still as f32)
                .text(format!("stillness (spread {:.1} mg)", spread / g * 1000.0))
                .desired_width(260.0),
        );
    });
}
