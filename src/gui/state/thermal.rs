//! A chamber session's plateaus (a plan with `[thermal]`): the segments of the plateaus done,
//! the chamber's reading. The page is [`crate::gui::pages::thermal_step`].

use crate::calib::core::samples::Samples;
use crate::calib::plan::segments::Segment;
use crate::calib::plan::Plan;
use crate::calib::thermal::{PlateauPoint, ThermalModel};
use crossbeam_channel::Receiver;

/// Within this of its plateau, °C, and changing slower than [`SETTLED_C_PER_MIN`], the
/// chamber has settled.
pub const SETTLED_WITHIN_C: f64 = 0.5;

/// The largest rate of change of a settled chamber, °C/min.
pub const SETTLED_C_PER_MIN: f64 = 1.0;

/// The temperature rate is taken over this much of the newest data, seconds.
const RATE_WINDOW_S: f64 = 20.0;

/// A chamber session in the wizard: the plateaus done, the one under way, the fitted model.
#[derive(Default)]
pub struct ThermalRun {
    /// The captures of each finished plateau.
    pub done: Vec<(f64, Vec<Segment>)>,
    /// The index of the plateau under way.
    pub current: usize,
    /// The fitted model and each plateau's own fit, once the fit is done.
    pub model: Option<(ThermalModel, Vec<PlateauPoint>)>,
    /// The fit thread's answer, while it runs.
    pub pending: Option<Receiver<(ThermalModel, Vec<PlateauPoint>)>>,
    /// The sample count up to which the tracker was held back while the chamber moved.
    pub held_back_at: usize,
}

impl ThermalRun {
    /// Every capture: the finished plateaus' and the current one's.
    pub fn all_segments(&self, current: &[Segment]) -> Vec<Segment> {
        let mut all: Vec<Segment> = self.done.iter().flat_map(|d| d.1.clone()).collect();
        all.extend_from_slice(current);
        all
    }

    /// Take a finished fit's model.
    pub fn poll(&mut self) {
        if let Some(m) = self.pending.as_ref().and_then(|rx| rx.try_recv().ok()) {
            self.model = Some(m);
            self.pending = None;
        }
    }

    /// The plateau under way, °C.
    pub fn plateau_c(&self, plan: &Plan) -> Option<f64> {
        plan.thermal
            .as_ref()?
            .temperatures_c
            .get(self.current)
            .copied()
    }
}

/// The newest temperature and its rate of change (°C/min), from the samples' temp_c.
pub fn chamber_reading(samples: &Samples) -> Option<(f64, f64)> {
    samples.temp_c.as_ref()?;
    let last = samples.readings().rev().find(|s| s.temp_c.is_finite())?;
    let from = samples
        .readings()
        .rev()
        .take_while(|s| last.t_s - s.t_s <= RATE_WINDOW_S)
        .filter(|s| s.temp_c.is_finite())
        .last()?;
    let dt = last.t_s - from.t_s;
    let rate = if dt > 1.0 {
        f64::from(last.temp_c - from.temp_c) / dt * 60.0
    } else {
        0.0
    };
    Some((f64::from(last.temp_c), rate))
}

/// The plan page's total for a chamber plan: the plan is held at every plateau.
pub fn hold_time_text(plan: &Plan) -> Option<String> {
    let n = plan.thermal.as_ref()?.temperatures_c.len();
    let once = crate::gui::state::settings::hold_time_s(plan);
    Some(format!(
        "Total hold time: {}: {} at each of {n} chamber plateaus (moving the unit, the chamber's ramps and settling not counted).",
        crate::gui::state::settings::duration_text(once * n as f64),
        crate::gui::state::settings::duration_text(once)
    ))
}
