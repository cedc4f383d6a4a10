//! The oscillating table's work on the session: whether it is planned, the next oscillation, the scan of the stream and the estimate.

use crate::calib::core::axis::SignedAxis;
use crate::calib::core::samples::rate_from_time;
use crate::calib::dynamic::{
    detect_oscillations, estimate_detected, DynamicInput, DynamicResult, OscillationDetection,
};
use crate::calib::plan::{DynamicPlan, Plan};
use crate::calib::sim::Command;
use crate::gui::state::dynamic::*;
use crate::gui::state::errors::PlanFormError;
use crate::gui::state::session::Session;

impl Session {
    /// Whether the capture goes through the oscillating table: the plan has one and this is a
    /// calibration (a verification captures the poses and rate steps only).
    pub fn dynamic_planned(&self) -> bool {
        self.plan.dynamic.is_some() && !self.verifying()
    }

    /// Whether the table oscillates now (as the last scan saw it).
    pub fn table_oscillating(&self) -> bool {
        self.dynstep.started && !self.dynstep.quiet
    }

    /// The first planned oscillation not captured yet: mounting and frequency.
    pub fn next_oscillation(&self) -> Option<(SignedAxis, f64)> {
        let d = self.plan.dynamic.as_ref()?;
        d.mountings.iter().find_map(|&m| {
            d.frequencies_hz
                .iter()
                .find(|&&f| !self.oscillation_captured(m, f))
                .map(|&f| (m, f))
        })
    }

    /// Whether the oscillation at `f` Hz with `m` up is captured.
    pub fn oscillation_captured(&self, m: SignedAxis, f: f64) -> bool {
        self.dynstep
            .captured
            .iter()
            .any(|c| c.mounting == m && c.planned_hz == f)
    }

    /// The table column for the estimate and the recording: only on a plan with `[dynamic]`,
    /// whole, and when the stream carried it.
    pub fn table_column(&self) -> Option<&[f64]> {
        self.plan.dynamic.as_ref()?;
        let t = &self.dynstep.table_dps;
        (t.len() == self.samples.len() && t.iter().any(|v| v.is_finite())).then_some(&t[..])
    }

    /// The dynamic estimate from the captured oscillations (none captured: `None`).
    pub fn dynamic_estimate(&self) -> Option<DynamicResult> {
        if self.dynstep.captured.is_empty() {
            return None;
        }
        let samples = self.fitted_samples();
        let input = DynamicInput {
            samples,
            table_dps: self.table_column().filter(|t| t.len() == samples.len()),
            rate_hz: rate_from_time(samples)?,
        };
        let detection = OscillationDetection {
            segments: self.dynstep.captured.clone(),
            rejected: Vec::new(),
        };
        estimate_detected(&input, &self.plan, detection).ok()
    }

    /// Oscillate the simulated table for the next oscillation still missing (remounting first
    /// when another axis is up).
    pub fn oscillate(&mut self) {
        let (Some((m, f)), Some(d)) = (self.next_oscillation(), self.plan.dynamic.clone()) else {
            return;
        };
        let up = self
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
            cycles: cycles_for(&self.plan, &d, f),
        });
        for c in &commands {
            self.command(*c);
        }
        self.dynstep.sent = Some((m, f, self.samples.len()));
        let words: Vec<String> = commands.iter().map(Command::to_string).collect();
        let n = cycles_for(&self.plan, &d, f);
        self.say(format!(
            "simulated table: {} ({:.1} s)",
            words.join(", then "),
            f64::from(n) / f
        ));
    }

    /// The work of every pass on the Dynamic page: scan the stream, run the simulated table.
    pub fn dynamic_background(&mut self) {
        let Some(d) = self.plan.dynamic.clone() else {
            return;
        };
        let captured = self.scan_oscillations(&d);
        if !captured.is_empty() {
            // As for a pose or a rate step: a new capture makes the last fit stale.
            self.fit = crate::gui::state::session::FitState::Idle;
            self.fit_started = false;
        }
        for line in captured {
            self.say(line);
        }
        if !(self.dynstep.auto && self.is_sim()) {
            return;
        }
        let Some((m, f)) = self.next_oscillation() else {
            self.dynstep.auto = false;
            return;
        };
        // A new oscillation once the last is in; the same again if it came to nothing.
        let rate = self.rate_hz();
        let stale = |at: usize| {
            let waited = (self.samples.len() - at.min(self.samples.len())) as f64 / rate;
            waited > d.hold_s + 2.0 * self.plan.detection.trim_s + 10.0
        };
        let resend = match self.dynstep.sent {
            Some((sm, sf, at)) => (sm, sf) != (m, f) || (self.dynstep.quiet && stale(at)),
            None => true,
        };
        if resend && !self.table_oscillating() {
            self.oscillate();
        }
    }

    /// Look for oscillations in the stream since the last rest; capture each one that is long
    /// enough once it has stopped (or once it has lasted the planned hold). Returns log lines.
    pub fn scan_oscillations(&mut self, d: &DynamicPlan) -> Vec<String> {
        let n = self.samples.len();
        let rate = self.rate_hz();
        let run = &mut self.dynstep;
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
        let from = from.max(self.samples.held_from());
        let part = self.samples.since(from);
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
        let detection = match detect_oscillations(&input, &self.plan) {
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
            if held_s >= d.hold_s
                || (quiet && held_s >= d.hold_s * self.plan.detection.min_hold_fraction)
            {
                // The table's measured frequency to four significant figures ("20.00 Hz"): the
                // fourth already reads the table's own drift, not the estimate's.
                let d =
                    (3.0 - seg.freq_hz.abs().max(1e-3).log10().floor()).clamp(0.0, 6.0) as usize;
                said.push(format!(
                    "captured: {} Hz with {} up, {} whole cycles ({held_s:.1} s) kept after the settling, at {:.d$} Hz, ±{:.1} °/s",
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

    /// The plan refused when the unit's sample rate cannot carry its highest frequency.
    pub fn check_dynamic_rate(&self, plan: Plan) -> Result<Plan, PlanFormError> {
        let Some(d) = &plan.dynamic else {
            return Ok(plan);
        };
        if !self.decoding() {
            return Ok(plan);
        }
        match d.check_rate(self.rate_hz()) {
            Ok(()) => Ok(plan),
            Err(source) => Err(PlanFormError::TooSlow {
                source,
                simulated: self.is_sim(),
            }),
        }
    }
}
