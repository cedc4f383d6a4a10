//! Step 3 of a free plan (no fixture, no rate table): hold the unit still, then turn it by hand
//! to one new face after another. The page shows the faces captured on a globe, the count
//! against the plan, how well they determine the accelerometer (the worst parameter named),
//! the norm residual, what to do now, and a warning when a move clipped the gyroscope.

use crate::calib::plan::{FreePlan, Plan, MIN_FREE_POSES};
use crate::calib::sim::Command;
use crate::gui::state::free_live::{FreeWorker, Live};
use crate::gui::state::session::Session;
use crate::gui::state::settings::Settings;
use crate::gui::state::wizard::Action;
use crate::gui::widgets::globe::{self, Dot};
use crate::gui::widgets::palette::{DONE, HOLDING, REJECTED, TODO};

/// The capture step's tab on a free plan.
pub const TAB: &str = "3 Orientations by hand";

/// The plan choice's tooltip.
pub const PRESET_TIP: &str = "No fixture and no rate table: hold the unit still for the still \
    start, then turn it by hand to many different faces (any attitude, not only an axis up), \
    holding each still for a moment. The accelerometer is fitted from the still faces, the \
    gyroscope from the turns between them; the parameters come in the accelerometer's own frame.";

/// A still start held for less than this fraction of the plan's is said to be cut short.
const START_KEPT: f64 = 0.8;

/// The free page's own state: the live worker and what it last said.
#[derive(Default)]
pub struct Form {
    worker: Option<FreeWorker>,
    /// Samples sent to the worker so far.
    fed: usize,
    /// The first sample's time and the plan when the worker was last reset: a change means a
    /// new capture.
    capture: Option<(f64, Plan)>,
    /// The worker's latest answer.
    pub live: Option<Live>,
    /// Why there is no worker.
    error: Option<String>,
    /// A hand-held session's recording, fitted in place of this capture.
    pub hand_held: crate::gui::widgets::hand_held_log::HandHeldLog,
}

impl Form {
    /// Wait until the live worker has analysed every sample it was sent (the UI tests' pace).
    #[cfg(test)]
    pub(crate) fn settle(&self) {
        let limit = crate::gui::state::session::HANG;
        if let Some(w) = &self.worker {
            assert!(
                w.sync(limit),
                "the free capture's worker did not answer in {limit:?}"
            );
        }
    }

    /// Send the worker the samples it has not seen, starting over on a new capture, and keep
    /// its latest answer.
    fn feed(&mut self, s: &Session) {
        let first = s.samples.first().map_or(f64::NAN, |x| x.t_s);
        let same = self
            .capture
            .as_ref()
            .is_some_and(|(t, p)| (*t == first || t.is_nan()) && *p == s.plan);
        if !same || s.samples.len() < self.fed {
            self.fed = 0;
            self.live = None;
            match &self.worker {
                Some(w) => w.reset(&s.plan),
                None => match FreeWorker::spawn(&s.plan) {
                    Ok(w) => self.worker = Some(w),
                    Err(e) => self.error = Some(format!("the live detector could not start: {e}")),
                },
            }
        }
        self.capture = Some((first, s.plan.clone()));
        let Some(w) = &self.worker else { return };
        w.samples(s.samples.since_readings(self.fed));
        self.fed = s.samples.len();
        if let Some(live) = w.latest() {
            self.live = Some(live);
        }
    }
}

/// The Plan page's fields for a free plan: what will be asked, and each hold's length.
pub fn plan_fields(ui: &mut egui::Ui, st: &mut Settings) {
    ui.label(format!(
        "Hold the unit still for {:.0} s first, then turn it by hand to {} different faces, \
         holding each still for {:.0} s or more (at least {MIN_FREE_POSES} faces are needed).",
        st.free_init_s, st.free_poses, st.pose_hold_s
    ));
    crate::gui::widgets::form::labelled(ui, "Still start, s", |ui| {
        ui.add(egui::DragValue::new(&mut st.free_init_s).range(5.0..=600.0))
            .on_hover_text("still at the start: the gyroscope's offset and the noise floor")
    });
    crate::gui::widgets::form::labelled(ui, "Faces", |ui| {
        ui.add(egui::DragValue::new(&mut st.free_poses).range(MIN_FREE_POSES..=200))
            .on_hover_text("distinct still orientations wanted after the still start")
    });
    crate::gui::widgets::form::labelled(ui, "Hold per face, s", |ui| {
        ui.add(egui::DragValue::new(&mut st.pose_hold_s).range(1.0..=60.0))
            .on_hover_text("how long the unit stays still in each face")
    });
}

/// Turn the simulated unit to a new face (nothing for a real one).
pub fn turn(s: &mut Session, clip_gyro: bool) {
    if !s.is_sim() {
        return;
    }
    let c = Command::FreeMove { clip_gyro };
    s.command(c);
    s.say(format!("simulated unit: {}", c));
}

/// What to do now, and its colour.
fn prompt(live: &Live, free: &FreePlan) -> (String, egui::Color32) {
    if live.duration_s < free.init_s {
        if live.still_since_start {
            return (
                format!(
                    "Keep it still for the still start: {:.1} s of {:.0} s (the gyroscope's offset and the noise floor)",
                    live.duration_s, free.init_s
                ),
                HOLDING,
            );
        }
        return (
            "It moved during the still start: put it down, keep it still and press \"Start the still start again\"".into(),
            REJECTED,
        );
    }
    match live.hold {
        Some(h) if h.same_as.is_some() => (
            format!(
                "This face was held already (hold {}): turn it to a new face, then hold still",
                h.same_as.unwrap_or(0)
            ),
            REJECTED,
        ),
        Some(h) if h.held_s < free.hold_s => (
            format!("Hold still: {:.1} s of {:.1} s", h.held_s, free.hold_s),
            HOLDING,
        ),
        // Every planned face in (the still start is one of the orientations counted).
        Some(_) if live.status.orientations > free.poses => (
            "Captured: every planned orientation is in, go on to the results".into(),
            DONE,
        ),
        Some(_) => (
            "Captured: turn it to a new face, then hold still".into(),
            DONE,
        ),
        None => ("Turn it to a new face, then hold still".into(), TODO),
    }
}

/// Distinct orientations (the still start among them), against what the plan wants.
fn count_line(live: &Live, free: &FreePlan) -> String {
    format!(
        "Distinct orientations: {} of {} wanted (the still start and {} faces); at least {MIN_FREE_POSES} for a fit. {} hold{} so far.",
        live.status.orientations,
        free.poses + 1,
        free.poses,
        live.status.windows,
        if live.status.windows == 1 { "" } else { "s" }
    )
}

/// A parameter's relative 1σ in the units the fixture results use: ppm for a scale error,
/// mrad for a misalignment, mg for an offset (a fraction of g), to two figures.
fn relative_sigma_text(name: &str, sigma: f64) -> String {
    let (value, unit) = match name.chars().next() {
        Some('k') => (sigma * 1e6, "ppm"),
        Some('m') => (sigma * 1e3, "mrad"),
        _ => (sigma * 1e3, "mg"),
    };
    let decimals = (1.0 - value.abs().log10().floor()).clamp(0.0, 6.0) as usize;
    format!("{value:.decimals$} {unit}")
}

fn determination_line(live: &Live) -> (String, egui::Color32) {
    let st = &live.status;
    match st.worst {
        None => (
            "Not all 9 accelerometer parameters are determined yet: more faces".into(),
            TODO,
        ),
        Some((name, sigma)) => (
            format!(
                "Worst-determined accelerometer parameter: {name} (1σ {}){}",
                relative_sigma_text(name, sigma),
                match (st.determined, st.norm_rms_mps2) {
                    (true, _) => ": every parameter determined",
                    (false, None) => ": more faces before a fit",
                    (false, Some(_)) => ": turn it to faces unlike those so far",
                }
            ),
            if st.determined { DONE } else { HOLDING },
        ),
    }
}

fn clip_lines(live: &Live) -> Vec<String> {
    live.clips
        .iter()
        .map(|c| {
            format!(
                "Gyroscope {} saturated {:.1} s into the capture ({} samples at its full scale): that move is not used for the gyroscope; turn more slowly",
                ['x', 'y', 'z'][c.axis],
                c.t_s,
                c.samples
            )
        })
        .collect()
}

fn dots(live: &Live) -> Vec<Dot> {
    let mut out: Vec<Dot> = live
        .windows
        .iter()
        .map(|w| Dot {
            direction: w.direction,
            colour: if w.distinct { DONE } else { TODO },
            ring: false,
        })
        .collect();
    if let Some(d) = live.now {
        let colour = if live.hold.is_some() {
            HOLDING
        } else {
            REJECTED
        };
        out.push(Dot {
            direction: d,
            colour,
            ring: true,
        });
    }
    out
}

/// Whether the captured faces allow a fit.
fn enough(live: &Live) -> bool {
    live.status.orientations >= MIN_FREE_POSES && live.status.determined
}

/// The simulated unit's buttons.
fn sim_buttons(ui: &mut egui::Ui) -> Option<Action> {
    let mut out = None;
    ui.horizontal(|ui| {
        if ui.button("Turn the simulated unit to a new face").clicked() {
            out = Some(Action::TurnFree { clip_gyro: false });
        }
        if ui
            .button("Flip it too fast")
            .on_hover_text("a flip fast enough to saturate the simulated gyroscope: the move is dropped and the page warns")
            .clicked()
        {
            out = Some(Action::TurnFree { clip_gyro: true });
        }
    });
    out
}

/// What to do now, the count, the determination, the residual and the warnings.
fn status_lines(ui: &mut egui::Ui, live: &Live, free: &FreePlan) {
    let (text, colour) = prompt(live, free);
    ui.colored_label(colour, egui::RichText::new(text).size(18.0));
    ui.label(count_line(live, free));
    let (text, colour) = determination_line(live);
    ui.colored_label(colour, crate::gui::plain(&text));
    match live.status.norm_rms_mps2 {
        Some(r) => ui.label(format!(
            "Gravity in the holds so far: off 1 g by {:.3} mg rms over {} holds",
            r / crate::calib::plan::STANDARD_GRAVITY * 1e3,
            live.status.windows
        )),
        None => ui.label("Gravity in the holds: once the 9 parameters can be fitted"),
    };
    if live.duration_s >= free.init_s && live.start_held_s < START_KEPT * free.init_s {
        ui.colored_label(
            HOLDING,
            format!(
                "The still start was cut short: held {:.1} s of {:.0} s. The gyroscope's offset and the noise floor rest on less; \"Start the still start again\" for the whole of it.",
                live.start_held_s, free.init_s
            ),
        );
    }
    for line in clip_lines(live) {
        ui.colored_label(REJECTED, line);
    }
}

/// On to the results once the faces allow a fit, or the still start again.
fn way_on(ui: &mut egui::Ui, live: &Live, plan: &Plan) -> Option<Action> {
    let mut out = None;
    ui.horizontal(|ui| {
        let go = ui
            .add_enabled(enough(live), egui::Button::new("Next: results"))
            .on_disabled_hover_text(format!(
                "at least {MIN_FREE_POSES} distinct orientations that determine every parameter"
            ));
        if go.clicked() {
            out = Some(Action::PosesDone);
        }
        if ui.button("Start the still start again").clicked() {
            out = Some(Action::StartPoses(Box::new(plan.clone())));
        }
    });
    if plan
        .free
        .as_ref()
        .is_some_and(|f| live.status.orientations > f.poses)
    {
        ui.colored_label(
            DONE,
            "Every planned orientation is captured: go on to the results.",
        );
    }
    out
}

/// The page.
pub fn ui(ui: &mut egui::Ui, s: &Session, form: &mut Form) -> Option<Action> {
    if s.held_pending() {
        return crate::gui::pages::held::ui(ui, s);
    }
    ui.heading("Orientations by hand (no fixture)");
    form.feed(s);
    if let Some(e) = &form.error {
        ui.colored_label(REJECTED, e);
    }
    let free = s.plan.free.as_deref()?;
    let sim = if s.is_sim() { sim_buttons(ui) } else { None };
    let Some(live) = &form.live else {
        ui.label("Waiting for samples…");
        return form.hand_held.ui(ui, Some(&s.plan)).or(sim);
    };
    status_lines(ui, live, free);
    // The way on above the spheres: in view whatever their height.
    let on = way_on(ui, live, &s.plan);
    // The magnetometer's sphere beside the accelerometer's, when the unit has one.
    ui.horizontal_top(|ui| {
        globe::ui(ui, 130.0, &dots(live)).on_hover_text(
            "where the still accelerometer pointed (up, in the sensor frame): green a new face, grey one held before, the ring where it points now",
        );
        if let Some(m) = &live.mag {
            ui.add_space(24.0);
            ui.vertical(|ui| crate::gui::pages::free_mag::live_panel(ui, m));
        }
    });
    let file = form.hand_held.ui(ui, Some(&s.plan));
    on.or(file).or(sim)
}

#[cfg(test)]
mod tests {
    use super::relative_sigma_text;

    #[test]
    fn a_relative_sigma_reads_in_the_fixture_results_units() {
        // m_xy 4.8e-5 rad is 0.048 mrad; k 3e-5 is 30 ppm; an offset 2.1e-4 of g is 0.21 mg.
        assert_eq!(relative_sigma_text("m_xy", 4.8e-5), "0.048 mrad");
        assert_eq!(relative_sigma_text("k_x", 3.0e-5), "30 ppm");
        assert_eq!(relative_sigma_text("c_z", 2.1e-4), "0.21 mg");
    }
}
