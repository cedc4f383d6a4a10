//! The oscillating table's live capture (a plan with `[dynamic]`): the table column beside the
//! session's samples, the oscillations captured so far, the simulated unit's rates and dynamics.
//! The page that shows it is [`crate::gui::pages::dynamic_step`].

use crate::calib::core::axis::SignedAxis;
use crate::calib::core::samples::rate_from_time;
use crate::calib::dynamic::{
    detect_oscillations, estimate_detected, DynamicInput, DynamicResult, OscillationDetection,
    OscillationSegment,
};
use crate::calib::plan::{DynamicPlan, Plan};
use crate::calib::sim::dynamic::GyroDynamics;
use crate::calib::sim::Command;
use crate::gui::state::session::Session;
use crate::gui::state::settings::Settings;

/// New data between two scans of the stream, seconds.
const SCAN_EVERY_S: f64 = 0.25;

/// The table counts as stopped when its rate stayed under the detector's hysteresis (a tenth
/// of the amplitude) this long, seconds.
const QUIET_S: f64 = 0.3;

/// The longest stretch scanned at once, seconds: a table left oscillating costs no more.
const SCAN_MAX_S: f64 = 120.0;

/// The simulated unit's sample rates offered on the Connect page, Hz.
pub const SIM_RATES_HZ: [f64; 4] = [200.0, 400.0, 1000.0, 2000.0];

/// An oscillation seen under way: what, and how long so far.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnderWay {
    pub mounting: SignedAxis,
    pub planned_hz: f64,
    pub held_s: f64,
}

/// The oscillating table's live capture: the table column beside the session's samples, the
/// oscillations captured so far, and where the next scan starts.
#[derive(Clone, Debug, Default)]
pub struct DynamicRun {
    /// The table's rate per sample of the session, °/s (NaN where the stream had none).
    pub table_dps: Vec<f64>,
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
    sent: Option<(SignedAxis, f64, usize)>,
    started: bool,
    scan_from: usize,
    scanned_to: usize,
}

impl DynamicRun {
    /// Keep the table column beside the samples: `before` samples were there before a drain
    /// brought `new` table values (shorter than the drained samples where they had none), and
    /// there are `len` now.
    pub fn sync_table(&mut self, before: usize, new: &[f64], len: usize) {
        self.table_dps.resize(before, f64::NAN);
        self.table_dps.extend_from_slice(new);
        self.table_dps.resize(len, f64::NAN);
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

/// Whether the capture goes through the oscillating table: the plan has one and this is a
/// calibration (a verification captures the poses and rate steps only).
pub fn planned(s: &Session) -> bool {
    s.plan.dynamic.is_some() && s.verify.is_none()
}

/// Whether the table oscillates now (as the last scan saw it).
pub fn oscillating(s: &Session) -> bool {
    s.dynstep.started && !s.dynstep.quiet
}

/// The first planned oscillation not captured yet: mounting and frequency.
pub fn next_missing(s: &Session) -> Option<(SignedAxis, f64)> {
    let d = s.plan.dynamic.as_ref()?;
    d.mountings.iter().find_map(|&m| {
        d.frequencies_hz
            .iter()
            .find(|&&f| !captured(s, m, f))
            .map(|&f| (m, f))
    })
}

/// Whether the oscillation at `f` Hz with `m` up is captured.
pub fn captured(s: &Session, m: SignedAxis, f: f64) -> bool {
    s.dynstep
        .captured
        .iter()
        .any(|c| c.mounting == m && c.planned_hz == f)
}

/// The table column for the estimate and the recording: only on a plan with `[dynamic]`,
/// whole, and when the stream carried it.
pub fn table_column(s: &Session) -> Option<&[f64]> {
    s.plan.dynamic.as_ref()?;
    let t = &s.dynstep.table_dps;
    (t.len() == s.samples.len() && t.iter().any(|v| v.is_finite())).then_some(&t[..])
}

/// The dynamic estimate from the captured oscillations (none captured: `None`).
pub fn estimate(s: &Session) -> Option<DynamicResult> {
    if s.dynstep.captured.is_empty() {
        return None;
    }
    let input = DynamicInput {
        samples: &s.samples,
        table_dps: table_column(s),
        rate_hz: rate_from_time(&s.samples)?,
    };
    let detection = OscillationDetection {
        segments: s.dynstep.captured.clone(),
        rejected: Vec::new(),
    };
    estimate_detected(&input, &s.plan, detection).ok()
}

/// Cycles the simulated table runs for one oscillation: the hold and both trims, whole.
fn cycles_for(plan: &Plan, d: &DynamicPlan, freq_hz: f64) -> u32 {
    let seconds = d.hold_s + 2.0 * plan.detection.trim_s;
    (seconds * freq_hz).ceil().max(3.0) as u32 + 1
}

/// Oscillate the simulated table for the next oscillation still missing (remounting first
/// when another axis is up).
pub fn oscillate(s: &mut Session) {
    let (Some((m, f)), Some(d)) = (next_missing(s), s.plan.dynamic.clone()) else {
        return;
    };
    let up = s
        .samples
        .last()
        .and_then(|x| SignedAxis::nearest(&x.accel))
        .map(|(a, _)| a);
    let mut commands = Vec::new();
    if up != Some(m) {
        commands.push(Command::Mount(m));
    }
    commands.push(Command::Oscillate {
        freq_hz: f,
        amplitude_dps: d.amplitude_dps,
        cycles: cycles_for(&s.plan, &d, f),
    });
    for c in &commands {
        s.command(*c);
    }
    s.dynstep.sent = Some((m, f, s.samples.len()));
    let words: Vec<String> = commands.iter().map(Command::to_string).collect();
    s.say(format!("simulated table: {}", words.join(", then ")));
}

/// The work of every pass on the Dynamic page: scan the stream, run the simulated table.
pub fn background(s: &mut Session) {
    let Some(d) = s.plan.dynamic.clone() else {
        return;
    };
    let captured = scan(s, &d);
    if !captured.is_empty() {
        // As for a pose or a rate step: a new capture makes the last fit stale.
        s.fit = crate::gui::state::session::FitState::Idle;
        s.fit_started = false;
    }
    for line in captured {
        s.say(line);
    }
    if !(s.dynstep.auto && s.is_sim()) {
        return;
    }
    let Some((m, f)) = next_missing(s) else {
        s.dynstep.auto = false;
        return;
    };
    // A new oscillation once the last is in; the same again if it came to nothing.
    let rate = s.rate_hz();
    let stale = |at: usize| {
        let waited = (s.samples.len() - at.min(s.samples.len())) as f64 / rate;
        waited > d.hold_s + 2.0 * s.plan.detection.trim_s + 10.0
    };
    let resend = match s.dynstep.sent {
        Some((sm, sf, at)) => (sm, sf) != (m, f) || (s.dynstep.quiet && stale(at)),
        None => true,
    };
    if resend && !oscillating(s) {
        oscillate(s);
    }
}

/// Look for oscillations in the stream since the last rest; capture each one that is long
/// enough once it has stopped (or once it has lasted the planned hold). Returns log lines.
fn scan(s: &mut Session, d: &DynamicPlan) -> Vec<String> {
    let n = s.samples.len();
    let rate = s.rate_hz();
    let run = &mut s.dynstep;
    if !run.started {
        // The oscillations start on this page: what came before is the poses and rate steps.
        run.started = true;
        run.quiet = true;
        run.scan_from = n.saturating_sub(rate as usize);
    }
    if n < run.scanned_to + (SCAN_EVERY_S * rate) as usize {
        return Vec::new();
    }
    run.scanned_to = n;
    let from = run
        .scan_from
        .max(n.saturating_sub((SCAN_MAX_S * rate) as usize));
    let part = &s.samples[from..n];
    let table = run
        .table_dps
        .get(from..n)
        .filter(|t| t.iter().any(|v| v.is_finite()));
    let input = DynamicInput {
        samples: part,
        table_dps: table,
        rate_hz: rate,
    };
    let quiet = tail_quiet(&input, d);
    run.quiet = quiet;
    let detection = match detect_oscillations(&input, &s.plan) {
        Ok(x) => x,
        Err(e) => {
            run.rejection = Some(e.to_string());
            return Vec::new();
        }
    };
    let mut said = Vec::new();
    run.under_way = None;
    for mut seg in detection.segments {
        seg.start += from;
        seg.end += from;
        let held_s = (seg.end - seg.start) as f64 / rate;
        let key = (seg.mounting, seg.planned_hz);
        if run
            .captured
            .iter()
            .any(|c| (c.mounting, c.planned_hz) == key)
        {
            continue;
        }
        if held_s >= d.hold_s || (quiet && held_s >= d.hold_s * s.plan.detection.min_hold_fraction)
        {
            // The table's measured frequency to four significant figures ("20.00 Hz"): the
            // fourth already reads the table's own drift, not the estimate's.
            let d = (3.0 - seg.freq_hz.abs().max(1e-3).log10().floor()).clamp(0.0, 6.0) as usize;
            said.push(format!(
                "captured: {} Hz with {} up, {} whole cycles ({held_s:.1} s) at {:.d$} Hz, ±{:.1} °/s",
                seg.planned_hz, seg.mounting, seg.cycles, seg.freq_hz, seg.amplitude_dps
            ));
            run.captured.push(seg);
            run.rejection = None;
        } else if quiet {
            run.rejection = Some(format!(
                "{} Hz with {} up lasted {held_s:.1} s of whole cycles, {} s needed: oscillate again",
                seg.planned_hz, seg.mounting, d.hold_s
            ));
        } else {
            run.under_way = Some(UnderWay {
                mounting: seg.mounting,
                planned_hz: seg.planned_hz,
                held_s,
            });
        }
    }
    if quiet {
        if let Some(r) = detection.rejected.last() {
            run.rejection = Some(r.issue.to_string());
        }
        // The next oscillation is looked for after this rest, half a second of it kept.
        run.scan_from = n.saturating_sub((0.5 * rate) as usize).max(run.scan_from);
    }
    said
}

/// Whether the table (or, without its column, the gyro) stayed under a tenth of the planned
/// amplitude over the last [`QUIET_S`].
fn tail_quiet(input: &DynamicInput, d: &DynamicPlan) -> bool {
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

/// The plan refused when the unit's sample rate cannot carry its highest frequency.
pub fn check_rate(plan: Plan, s: &Session) -> Result<Plan, String> {
    let Some(d) = &plan.dynamic else {
        return Ok(plan);
    };
    if !s.decoding() {
        return Ok(plan);
    }
    match d.check_rate(s.rate_hz()) {
        Ok(()) => Ok(plan),
        Err(e) if s.is_sim() => Err(format!(
            "oscillating table: {e}; or Disconnect and choose a faster simulated sample rate on the Connect page"
        )),
        Err(e) => Err(format!("oscillating table: {e}")),
    }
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
                "    oscillate ±{} °/s at {f} Hz for {} s, then stop and rest",
                d.amplitude_dps, d.hold_s
            ));
        }
    }
    out
}
