//! The oscillating table's live capture (a plan with `[dynamic]`): the table column beside the
//! session's samples, the oscillations captured so far, the simulated unit's rates and dynamics.
//! The page that shows it is [`crate::gui::pages::dynamic_step`].

use crate::calib::core::axis::SignedAxis;
use crate::calib::dynamic::{DynamicInput, OscillationSegment};
use crate::calib::plan::{DynamicPlan, Plan};
use crate::calib::sim::dynamic::GyroDynamics;
use crate::gui::state::settings::Settings;

/// New data between two scans of the stream, seconds.
pub(in crate::gui::state) const SCAN_EVERY_S: f64 = 0.25;

/// The table counts as stopped when its rate stayed under the detector's hysteresis (a tenth
/// of the amplitude) this long, seconds.
pub(in crate::gui::state) const QUIET_S: f64 = 0.3;

/// The longest stretch scanned at once, seconds: a table left oscillating costs no more.
pub(in crate::gui::state) const SCAN_MAX_S: f64 = 120.0;

/// The simulated unit's sample rates offered on the Connect page, Hz.
pub const SIM_RATES_HZ: [f64; 4] = [200.0, 400.0, 1000.0, 2000.0];

/// An oscillation seen under way: what, and how long so far.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnderWay {
    /// The axis up on the table.
    pub mounting: SignedAxis,
    /// The planned frequency it is nearest, Hz.
    pub planned_hz: f64,
    /// Whole cycles so far, in seconds.
    pub held_s: f64,
}

/// The oscillating table's live capture: the table column beside the session's samples, the
/// oscillations captured so far, and where the next scan starts.
#[derive(Clone, Debug, Default)]
pub struct DynamicRun {
    /// The table's rate per sample of the session, °/s (NaN where the stream had none), from
    /// sample [`DynamicRun::table_from`] on: the whole session on a plan with `[dynamic]` (its
    /// estimate and its recording take the column whole), else the samples memory holds.
    pub table_dps: Vec<f64>,
    /// The sample `table_dps[0]` is of: 0 on a plan with `[dynamic]`.
    pub table_from: usize,
    /// The captured oscillations (indices into the session's samples), one per mounting and
    /// planned frequency.
    pub captured: Vec<OscillationSegment>,
    /// The oscillation the last scan saw under way.
    pub under_way: Option<UnderWay>,
    /// Whether the table was at rest at the end of the last scan.
    pub quiet: bool,
    /// Why the last oscillation was not captured, in words.
    pub rejection: Option<String>,
    /// The simulated table runs the remaining oscillations by itself.
    pub auto: bool,
    /// The oscillation last sent to the simulated table, and how many samples there were.
    pub(in crate::gui::state) sent: Option<(SignedAxis, f64, usize)>,
    pub(in crate::gui::state) started: bool,
    pub(in crate::gui::state) scan_from: usize,
    pub(in crate::gui::state) scanned_to: usize,
}

impl DynamicRun {
    /// Keep the table column beside the samples: `before` samples were there before a drain
    /// brought `new` table values (shorter than the drained samples where they had none), and
    /// there are `len` now.
    pub fn sync_table(&mut self, before: usize, new: &[f64], len: usize) {
        let from = self.table_from;
        let skip = from.saturating_sub(before).min(new.len());
        self.table_dps.resize(before.saturating_sub(from), f64::NAN);
        self.table_dps.extend_from_slice(&new[skip..]);
        self.table_dps.resize(len.saturating_sub(from), f64::NAN);
    }

    /// Let the column's values before sample `held_from` go (the samples memory no longer
    /// holds): a plan without `[dynamic]` never reads them, and a long session keeps no column
    /// of its whole length.
    pub fn follow(&mut self, held_from: usize) {
        if held_from > self.table_from {
            let cut = (held_from - self.table_from).min(self.table_dps.len());
            self.table_dps.drain(..cut);
            self.table_from += cut;
        }
    }
}

/// The simulated unit's sample rate from the settings, Hz.
pub fn sim_rate_hz(st: &Settings) -> f64 {
    if st.sim_rate_hz.is_finite() {
        st.sim_rate_hz.clamp(50.0, 4000.0)
    } else {
        200.0
    }
}

/// The simulated unit's gyro dynamics (delay and low-pass per axis): the test's known truth.
pub fn sim_dynamics() -> GyroDynamics {
    GyroDynamics::random(1)
}

/// Cycles the table is to run for one oscillation (the simulated one runs them): the hold and
/// both trims, whole. The page, the log and the capture say this one number.
pub fn cycles_for(plan: &Plan, d: &DynamicPlan, freq_hz: f64) -> u32 {
    let seconds = d.hold_s + 2.0 * plan.detection.trim_s;
    (seconds * freq_hz).ceil().max(3.0) as u32 + 1
}

/// Whether the table (or, without its column, the gyro) stayed under a tenth of the planned
/// amplitude over the last [`QUIET_S`].
pub(in crate::gui::state) fn tail_quiet(input: &DynamicInput, d: &DynamicPlan) -> bool {
    let k = ((QUIET_S * input.rate_hz) as usize).max(4);
    let n = input.samples.len();
    if n < k {
        return false;
    }
    let limit = 0.1 * d.amplitude_dps;
    match input.table_dps {
        Some(t) => t[n - k..].iter().all(|v| v.is_nan() || v.abs() < limit),
        None => input.samples[n - k..]
            .iter()
            .all(|x| x.gyro.norm().to_degrees() < limit),
    }
}

/// How long one oscillation is to run, in cycles and seconds, and what of it is kept: "6 cycles
/// (4.8 s; 4 s of whole cycles kept after the settling)".
pub fn oscillation_length(plan: &Plan, d: &DynamicPlan, freq_hz: f64) -> String {
    let n = cycles_for(plan, d, freq_hz);
    format!(
        "{n} cycles ({:.1} s; {} s of whole cycles kept after the settling)",
        f64::from(n) / freq_hz,
        d.hold_s
    )
}

/// The whole sequence, one line per mounting and frequency.
pub fn instructions(plan: &Plan) -> Vec<String> {
    let Some(d) = &plan.dynamic else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for m in &d.mountings {
        out.push(format!(
            "Mount the unit with {m} up on the table's axis, let it rest {:.0} s, then:",
            crate::calib::sim::dynamic::STILL_S
        ));
        for f in &d.frequencies_hz {
            out.push(format!(
                "    oscillate ±{} °/s at {f} Hz for {}, then stop and rest",
                d.amplitude_dps,
                oscillation_length(plan, d, *f)
            ));
        }
    }
    out
}
