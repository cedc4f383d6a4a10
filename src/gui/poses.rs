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
pub const REJECTED: Color32 = Color32::from_rgb(200, 70, 50);
pub const INTERRUPTED: Color32 = Color32::from_rgb(200, 120, 40);

/// Whether a detector's reason speaks of this pose ("pose +x held 1.9 s …", "tilted 12° from
/// +x up").
fn mentions(reason: &str, pose: SignedAxis) -> bool {
    reason.contains(&format!("pose {pose} ")) || reason.contains(&format!("from {pose} up"))
}

/// The unit in its pose (a drawn picture from assets/), framed in the tile's state colour.
fn picture(ui: &mut egui::Ui, pose: SignedAxis, fill: Color32) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(168.0, 119.0), egui::Sense::hover());
    let p = ui.painter();
    p.rect_filled(rect, 6.0, fill.gamma_multiply(0.35));
    match super::assets::pose(ui.ctx(), pose) {
        Some(t) => {
            let uv = egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0));
            p.image(t.id(), rect.shrink(3.0), uv, Color32::WHITE);
        }
        None => {
            p.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                format!("{pose} up"),
                egui::FontId::proportional(16.0),
                Color32::WHITE,
            );
        }
    }
    p.rect_stroke(rect, 6.0, Stroke::new(3.0, fill), egui::StrokeKind::Inside);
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
            let interrupted = app.interrupted.as_deref() == Some(kind.label().as_str());
            let rejected = app.last_rejection.as_deref().filter(|r| mentions(r, *pose));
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
                _ if interrupted => (INTERRUPTED, "interrupted (port lost): hold it again".into()),
                _ => match rejected {
                    Some(r) => (REJECTED, format!("rejected: {r}")),
                    None => (TODO, "to do".into()),
                },
            };
            ui.vertical(|ui| {
                picture(ui, *pose, fill);
                ui.add(egui::Label::new(status).wrap());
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
                    app.redo(kind);
                }
            });
            if k % 3 == 2 {
                ui.end_row();
            }
        }
    });
    if let Some((label, f, left)) = &app.holding {
        ui.add(
            egui::ProgressBar::new(*f as f32)
                .fill(HOLDING)
                .text(format!("{label}: {:.0} %, {left:.0} s left", f * 100.0)),
        );
    }
    live_attitude(app, ui);
    if let Some(s) = wrong_pose(app) {
        ui.colored_label(REJECTED, s);
    }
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

/// Motion over the detector's own window against the detector's own limit: the larger of the
/// accelerometer's and the gyroscope's summed variance over their thresholds (below 1 is still),
/// and which triad it is.
pub fn stillness(app: &App) -> Option<(f64, &'static str)> {
    let (thr_a, thr_g) = app.tracker.thresholds?;
    let n = ((app.plan.detection.window_s * app.rate_hz()) as usize).clamp(8, app.samples.len());
    let tail = app.samples.get(app.samples.len().checked_sub(n)?..)?;
    let var = |f: &dyn Fn(&crate::calib::samples::Sample) -> nalgebra::Vector3<f64>| {
        let mean = tail.iter().map(f).sum::<nalgebra::Vector3<f64>>() / n as f64;
        tail.iter()
            .map(|s| (f(s) - mean).norm_squared())
            .sum::<f64>()
            / n as f64
    };
    let a = var(&|s| s.accel) / thr_a.max(1e-30);
    let g = var(&|s| s.gyro) / thr_g.max(1e-30);
    Some(if a >= g {
        (a, "accelerometer")
    } else {
        (g, "gyroscope")
    })
}

/// The pose the unit is in now, its gravity vector, and how still it is.
pub fn live_attitude(app: &App, ui: &mut egui::Ui) {
    let Some(mean) = recent_mean(app, 200) else {
        ui.label("waiting for data…");
        return;
    };
    let g = crate::calib::plan::STANDARD_GRAVITY;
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
        match stillness(app) {
            // The bar is the detector's own test: full is its limit, beyond it a hold restarts.
            Some((ratio, which)) => {
                let (text, colour) = if ratio < 1.0 {
                    (format!("still: motion {ratio:.2}× the limit"), DONE)
                } else {
                    (
                        format!("moving ({which}): {ratio:.1}× the still limit, a hold restarts"),
                        REJECTED,
                    )
                };
                ui.add(
                    egui::ProgressBar::new(ratio.min(1.0) as f32)
                        .fill(colour)
                        .text(text)
                        .desired_width(340.0),
                );
            }
            None => {
                ui.label("stillness: measuring the noise floor…");
            }
        }
    });
}

/// Mean specific force of the last `n` samples (at most), or `None` with too few.
fn recent_mean(app: &App, n: usize) -> Option<nalgebra::Vector3<f64>> {
    let n = app.samples.len().min(n);
    (n >= 10).then(|| {
        app.samples[app.samples.len() - n..]
            .iter()
            .map(|s| s.accel)
            .sum::<nalgebra::Vector3<f64>>()
            / n as f64
    })
}

/// A sentence when the unit rests in a pose that is not what is asked for: one already done
/// while others remain, or too far from any axis.
pub fn wrong_pose(app: &App) -> Option<String> {
    let mean = recent_mean(app, 200)?;
    let (now, angle) = SignedAxis::nearest(&mean)?;
    let missing: Vec<SignedAxis> = app
        .tracker
        .missing()
        .iter()
        .filter_map(|k| match k {
            SegmentKind::Pose { pose } => Some(*pose),
            _ => None,
        })
        .collect();
    let still = stillness(app).is_some_and(|(r, _)| r < 1.0);
    if missing.is_empty() || app.holding.is_some() || !still {
        return None;
    }
    let expected = missing
        .iter()
        .map(|p| format!("{p} up"))
        .collect::<Vec<_>>()
        .join(" or ");
    let tolerance = app.plan.detection.pose_tolerance_deg;
    if angle.to_degrees() > tolerance {
        return Some(format!(
            "This reads {:.0}° from {now} up, more than the {tolerance}° a pose allows: expected {expected}",
            angle.to_degrees()
        ));
    }
    (!missing.contains(&now))
        .then(|| format!("This reads {now} up (already done), expected {expected}"))
}
