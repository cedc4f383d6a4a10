//! Step 3: the six accelerometer poses, in any order, with the unit's live attitude.

use crate::calib::core::axis::SignedAxis;
use crate::calib::plan::detect::Unusable;
use crate::calib::plan::segments::SegmentKind;
use crate::calib::plan::Plan;
use crate::gui::state::session::{Session, Stillness};
use crate::gui::state::settings::Settings;
use crate::gui::state::wizard::Action;
use crate::gui::widgets::palette::{DONE, HOLDING, INTERRUPTED, REJECTED, ROW, TODO};
use crate::gui::widgets::plots;
use egui::{Color32, Stroke};

/// The capture pages' own state (poses and rate steps share the plots).
pub struct Form {
    /// The end of the time plots while paused.
    pub frozen_end: f64,
    /// The spectra, recomputed twice a second of the stream.
    pub spectra: plots::Spectra,
}

impl Default for Form {
    fn default() -> Self {
        Form {
            frozen_end: 0.0,
            spectra: plots::Spectra::default(),
        }
    }
}

/// The unit in its pose (a drawn picture from assets/), framed in the tile's state colour.
fn picture(ui: &mut egui::Ui, pose: SignedAxis, fill: Color32) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(168.0, 119.0), egui::Sense::hover());
    let p = ui.painter();
    p.rect_filled(rect, 6.0, fill.gamma_multiply(0.35));
    match crate::gui::widgets::assets::pose(ui.ctx(), pose) {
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

/// A reason in the wizard's words: the planned hold time, not only the detector's minimum.
pub fn words(r: &Unusable, plan: &Plan) -> String {
    match *r {
        Unusable::TooShort { kind, held_s, .. } => {
            let planned = match kind {
                SegmentKind::Pose { .. } => plan.accelerometer.hold_s,
                SegmentKind::Rate { .. } => plan.gyroscope.as_ref().map_or(0.0, |g| g.hold_s),
            };
            format!(
                "{} held {held_s:.1} s of the {planned:.0} s planned: hold it again, longer",
                kind.label()
            )
        }
        _ => r.to_string(),
    }
}

/// A reason short enough for a tile's two lines: a tilt by how much and what to do.
pub fn tile_words(r: &Unusable, plan: &Plan) -> String {
    match *r {
        Unusable::Tilted {
            angle_deg,
            tolerance_deg,
            ..
        } => format!("tilted {angle_deg:.0}°, over the {tolerance_deg:.0}° allowed: square it up"),
        Unusable::TooShort { held_s, .. } => format!("held {held_s:.1} s only: hold it longer"),
        _ => words(r, plan),
    }
}

/// The state of one pose's tile: its colour and its one line of status.
fn tile_state(s: &Session, pose: SignedAxis) -> (Color32, String) {
    let kind = SegmentKind::Pose { pose };
    let done = s.tracker.captured.iter().filter(|c| c.kind == kind).count();
    let holding = s.holding.filter(|h| h.kind == kind);
    // Only reasons about a pose go on a pose's tile (not a turn with that axis up).
    let rejected = s.rejection.filter(|r| match *r {
        Unusable::Tilted { up, .. } => up == pose,
        Unusable::TooShort { kind: k, .. } => k == kind,
        Unusable::UnplannedPose { .. } | Unusable::NotStatic { .. } => false,
        _ => false,
    });
    if s.held_again == Some(kind) {
        (HOLDING, "held again: capture it again?".into())
    } else if let Some(h) = holding {
        let status = format!(
            "holding {:.0} %, {:.0} s left",
            h.fraction * 100.0,
            h.left_s
        );
        (HOLDING, status)
    } else if done > 1 {
        (DONE, format!("done ({done}×)"))
    } else if done == 1 {
        (DONE, "done".into())
    } else if s.interrupted == Some(kind) {
        (INTERRUPTED, "interrupted (port lost): hold it again".into())
    } else if let Some(r) = rejected {
        (REJECTED, format!("rejected: {}", tile_words(&r, &s.plan)))
    } else {
        (TODO, "to do".into())
    }
}

/// The state of a pose's tile with several units: filled only when every unit holds it
/// captured; while not, how many do and each unit that does not hold it, named with what it
/// reads. One unit alone: its own state ([`tile_state`]).
fn tile_over(s: &Session, others: &[&Session], pose: SignedAxis, first: &str) -> (Color32, String) {
    let own = tile_state(s, pose);
    if others.is_empty() {
        return own;
    }
    let all: Vec<&Session> = std::iter::once(s).chain(others.iter().copied()).collect();
    let over = crate::gui::state::units::pose_over(&all, pose, first);
    if over.filled() {
        let by = match over.of {
            2 => "both units".to_string(),
            n => format!("all {n} units"),
        };
        return (DONE, format!("done by {by}"));
    }
    if over.done == 0 && over.holding == 0 {
        return own;
    }
    let mut words = vec![format!("{} of {} done", over.done, over.of)];
    if over.holding > 0 {
        words.push(format!("{} holding", over.holding));
    }
    words.extend(over.off);
    let fill = if own.0 == REJECTED || own.0 == INTERRUPTED {
        own.0
    } else {
        HOLDING
    };
    (fill, words.join("; "))
}

/// One pose's tile: picture, status, and its buttons in a row that is always there.
fn tile(
    ui: &mut egui::Ui,
    s: &Session,
    others: &[&Session],
    k: usize,
    pose: SignedAxis,
    first: &str,
) -> Option<Action> {
    let kind = SegmentKind::Pose { pose };
    let (fill, status) = tile_over(s, others, pose, first);
    let done = std::iter::once(s)
        .chain(others.iter().copied())
        .any(|u| u.tracker.captured.iter().any(|c| c.kind == kind));
    let mut out = None;
    ui.vertical(|ui| {
        ui.set_width(168.0);
        picture(ui, pose, fill);
        // Two lines always, the reason wrapped in them: the buttons stay where they are, and
        // the tile's short words fit (the whole reason is under the tiles).
        ui.add_sized([168.0, 2.0 * ROW], egui::Label::new(status.clone()).wrap())
            .on_hover_text(status);
        // Fixed ids: the tiles' contents change, which would renumber their buttons.
        ui.push_id(("buttons", k), |ui| {
            ui.horizontal(|ui| {
                if s.is_sim() && ui.button(format!("Place {pose} up")).clicked() {
                    out = Some(Action::Place(pose));
                }
                let redo = ui
                    .add_enabled(done, egui::Button::new(format!("Redo {pose}")))
                    .on_hover_text(
                        "discard this pose's capture and hold it again (Undo brings it back)",
                    )
                    .on_disabled_hover_text("nothing to redo: this pose is not captured yet");
                if redo.clicked() {
                    out = Some(Action::Redo(kind));
                }
            });
        });
    });
    out
}

/// The Accelerometer page; `others` the units beside the selected one `s` on the fixture.
pub fn ui(
    ui: &mut egui::Ui,
    s: &Session,
    others: &[&Session],
    st: &mut Settings,
    form: &mut Form,
) -> Option<Action> {
    if s.held_pending() {
        return crate::gui::pages::held::ui(ui, s);
    }
    let mut out = None;
    if let Some(v) = &s.verify {
        ui.colored_label(
            Color32::from_rgb(40, 110, 200),
            format!("Verification capture of {}: hold each pose again", v.source),
        );
    }
    out = crate::gui::pages::thermal_step::panel(ui, s).or(out);
    ui.horizontal(|ui| {
        ui.heading("Accelerometer: hold the unit still in each pose");
        out = next_button(ui, s, others).or(out.take());
    });
    ui.label("Any order. A pose counts once the unit has been still long enough; move it to the next one when its tile turns green.");
    out = left_column(ui, s, others, &st.unit_serial).or(out);
    plots::time_series(ui, s.samples.held(), &mut st.plots, &mut form.frozen_end);
    plots::spectrum(
        ui,
        s.samples.held(),
        s.rate_hz(),
        &mut form.spectra,
        &st.plots,
    );
    out
}

/// The width a tile takes in its row, with the grid's spacing, points.
const TILE_SPAN: f32 = 180.0;

/// The tiles, the hold under way, the unit's attitude, what to do and the way on.
fn left_column(ui: &mut egui::Ui, s: &Session, others: &[&Session], first: &str) -> Option<Action> {
    let mut out = None;
    let poses = s.plan.accelerometer.poses.clone();
    // Six tiles in one row where the window is wide enough (1280 points): the live plots
    // under them then start on the first screen at 1280×800.
    let per_row = if ui.available_width() >= 6.0 * TILE_SPAN {
        6
    } else {
        3
    };
    egui::Grid::new("pose tiles").show(ui, |ui| {
        for (k, pose) in poses.iter().enumerate() {
            out = tile(ui, s, others, k, *pose, first).or(out.take());
            if k % per_row == per_row - 1 {
                ui.end_row();
            }
        }
    });
    progress_row(ui, s, true);
    live_attitude(ui, s);
    out = message_row(ui, s).or(out);
    undo_row(ui, s).or(out)
}

/// The way on, beside the page's heading so that it is on the first screen at 1280×800 (the
/// tiles, the unit cards and the plots below would push it under the fold).
fn next_button(ui: &mut egui::Ui, s: &Session, others: &[&Session]) -> Option<Action> {
    let next = if s.plan.gyroscope.is_some() {
        "Next: gyroscope"
    } else if s.verifying() {
        "Next: verification"
    } else {
        "Next: results"
    };
    let complete = s.poses_complete() && others.iter().all(|o| o.poses_complete());
    ui.add_enabled(complete, egui::Button::new(next))
        .on_disabled_hover_text("every pose first, by every unit")
        .clicked()
        .then_some(Action::PosesDone)
}

/// The hold under way as a bar, or an empty bar: the row is always there.
pub fn progress_row(ui: &mut egui::Ui, s: &Session, poses_page: bool) {
    // Only a hold of this page's kind is asked about (its question and button are on the
    // page): on the rate table, a pose lying still is no question.
    let held_again = s.held_again.filter(|k| k.is_pose() == poses_page);
    let fill = if s.holding.is_some() { HOLDING } else { TODO };
    let (f, text) = match &s.holding {
        Some(h) => (
            h.fraction as f32,
            format!(
                "{}: {:.0} %, {:.0} s left",
                h.kind.label(),
                h.fraction * 100.0,
                h.left_s
            ),
        ),
        None => match held_again {
            Some(kind) => (
                0.0,
                format!(
                    "{} is held again: capture it again? (see below)",
                    kind.label()
                ),
            ),
            None => (0.0, "no planned pose or step held now".to_string()),
        },
    };
    ui.add(egui::ProgressBar::new(f).fill(fill).text(text));
}

/// The stillness meter's words and colour: bounded, and about the steady rate on a rate step.
pub fn stillness_text(st: &Stillness) -> (String, Color32) {
    let times = if st.ratio >= Stillness::MAX {
        format!("over {:.0}×", Stillness::MAX)
    } else {
        format!("{:.1}×", st.ratio)
    };
    let which = if st.accelerometer {
        "accelerometer"
    } else {
        "gyroscope"
    };
    match st.turning_dps {
        // The uncalibrated gyro's reading (its scale error is in it), not the table's rate.
        Some(w) if st.ratio < 1.0 => (
            format!("turning steadily: the gyro reads {w:+.0} °/s (uncalibrated)"),
            DONE,
        ),
        Some(w) => (
            format!("turning at {w:+.0} °/s, not steady ({which} {times} the limit)"),
            REJECTED,
        ),
        None if st.ratio < 1.0 => (
            format!(
                "still (its motion is {:.0} % of the limit)",
                st.ratio * 100.0
            ),
            DONE,
        ),
        None => (
            format!("moving ({which}): {times} the still limit, a hold restarts"),
            REJECTED,
        ),
    }
}

/// The pose the unit is in now, its gravity vector, and how still it is, in one row.
pub fn live_attitude(ui: &mut egui::Ui, s: &Session) {
    ui.horizontal(|ui| {
        ui.set_min_height(ROW);
        let Some(mean) = s.recent_mean(200) else {
            ui.label("waiting for data…");
            return;
        };
        let g = crate::calib::plan::STANDARD_GRAVITY;
        let now = SignedAxis::nearest(&mean)
            .map(|(a, ang)| format!("{a} up ({:.1}° off)", ang.to_degrees()))
            .unwrap_or_default();
        ui.add_sized(
            [330.0, ROW],
            egui::Label::new(format!(
                "now: {now}   gravity [{:+.3} {:+.3} {:+.3}] g",
                mean.x / g,
                mean.y / g,
                mean.z / g
            )),
        );
        match s.stillness() {
            // The bar is the detector's own test: full is its limit, beyond it a hold restarts.
            Some(st) => {
                let (text, colour) = stillness_text(&st);
                ui.add(
                    egui::ProgressBar::new(st.ratio.min(1.0) as f32)
                        .fill(colour)
                        .text(text)
                        .desired_width(420.0),
                );
            }
            None => {
                ui.label("stillness: measuring the noise floor…");
            }
        }
    });
}

/// The question about a captured pose or step held again, and its button.
pub fn held_again_row(ui: &mut egui::Ui, s: &Session) -> Option<Action> {
    let kind = s.held_again?;
    let mut out = None;
    ui.horizontal(|ui| {
        ui.set_min_height(ROW);
        ui.colored_label(
            HOLDING,
            format!("{} is captured already: capture it again?", kind.label()),
        );
        let what = if kind.is_pose() {
            kind.up().to_string()
        } else {
            kind.label()
        };
        if ui.button(format!("Capture {what} again")).clicked() {
            out = Some(Action::CaptureAgain(kind));
        }
    });
    out
}

/// One row for the one message that matters now: a question about a pose held again, a
/// tilt, what is next after a pose is done, or the last rejection.
fn message_row(ui: &mut egui::Ui, s: &Session) -> Option<Action> {
    if s.held_again.is_some_and(|k| k.is_pose()) {
        return held_again_row(ui, s);
    }
    ui.horizontal(|ui| {
        ui.set_min_height(ROW);
        match pose_hint(s) {
            Some(Hint::Tilted(t)) => {
                ui.colored_label(REJECTED, t);
            }
            Some(Hint::Next(t)) => {
                ui.label(t);
            }
            None => {
                if let Some(r) = &s.rejection {
                    ui.colored_label(REJECTED, format!("last rejected: {}", words(r, &s.plan)));
                }
            }
        }
    });
    None
}

/// Undo for the last Redo, in a row of its own.
fn undo_row(ui: &mut egui::Ui, s: &Session) -> Option<Action> {
    let what = s
        .undo
        .as_ref()
        .and_then(|u| u.first())
        .map(|seg| seg.kind.label());
    let mut out = None;
    ui.horizontal(|ui| {
        ui.set_min_height(ROW);
        if let Some(w) = what {
            if ui.button(format!("Undo: bring back {w}")).clicked() {
                out = Some(Action::UndoRedo);
            }
        }
    });
    out
}

/// What the live attitude says about the poses.
#[derive(Clone, Debug, PartialEq)]
pub enum Hint {
    /// Too far from any axis for a pose (a warning).
    Tilted(String),
    /// Resting in a pose that is done: which ones are left (neutral).
    Next(String),
}

/// A sentence when the unit rests still in a pose that is not a new one: too far from any axis,
/// or one already done while others remain.
pub fn pose_hint(s: &Session) -> Option<Hint> {
    let mean = s.recent_mean(200)?;
    let (now, angle) = SignedAxis::nearest(&mean)?;
    let missing: Vec<SignedAxis> = s
        .tracker
        .missing()
        .iter()
        .filter_map(|k| match k {
            SegmentKind::Pose { pose } => Some(*pose),
            _ => None,
        })
        .collect();
    let still = s
        .stillness()
        .is_some_and(|st| st.ratio < 1.0 && st.turning_dps.is_none());
    if missing.is_empty() || s.holding.is_some() || !still {
        return None;
    }
    let names: Vec<String> = missing.iter().map(|p| p.to_string()).collect();
    let expected = match names.split_last() {
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => String::new(),
    };
    let tolerance = s.plan.detection.pose_tolerance_deg;
    if angle.to_degrees() > tolerance {
        return Some(Hint::Tilted(format!(
            "This reads {:.0}° from {now} up, more than the {tolerance}° a pose allows: expected {expected} up",
            angle.to_degrees()
        )));
    }
    (!missing.contains(&now)).then(|| Hint::Next(format!("Done: next {expected}")))
}
