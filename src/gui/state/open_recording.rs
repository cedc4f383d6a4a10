//! A recording opened in place of a live capture (memscal's CSV, a flight log or a bag, as the
//! page's opener reads it, the widget `open_log`): a calibration checked on it, as
//! `memscal verify CAL --recording LOG` checks it and as a live capture is checked; or a
//! hand-held session fitted from it, as `memscal fit LOG --plan free` fits it.

use crate::calib::plan::detect::detect;
use crate::calib::plan::Plan;
use crate::calib::verify::{verify, Verification};
use crate::gui::state::errors::{SaveError, VerifyLoadError};
use crate::gui::state::session::{FitState, Session};
use crate::gui::state::verify::VerifyState;
use crate::io::recording::Recording;

/// A calibration checked on a recording: what was checked, the checks, and where they went.
pub struct Checked {
    /// The recording's name, as typed.
    pub recording: String,
    /// The calibration, its tolerances and (set) its checks.
    pub state: VerifyState,
    /// The plan's segments found in the recording.
    pub segments: usize,
    /// What the magnetometer's check left out, in words.
    pub said: Vec<String>,
}

/// Why a recording could not be checked.
#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    /// The calibration or the tolerance file.
    #[error(transparent)]
    Load(#[from] VerifyLoadError),
    /// The recording's times give no sample rate (the plan's segments are found by time).
    #[error("{name}: its times give no sample rate (too few samples, or times that do not increase): record it again with its times")]
    NoRate {
        /// The recording.
        name: String,
    },
}

/// The checks of `v` on `samples` cut into `segments` of `plan`: the calibration's (its
/// magnetometer's block too, as `memscal verify` checks it), with what the magnetometer's check
/// left out.
pub fn judge(
    samples: &crate::calib::core::samples::Samples,
    segments: &[crate::calib::plan::segments::Segment],
    plan: &Plan,
    v: &VerifyState,
) -> (Verification, Vec<String>) {
    let mut result = verify(samples, segments, plan, &v.correction, &v.tolerances);
    let mut said = Vec::new();
    if let (Some(file), false) = (&v.file, v.on_unit) {
        let (checks, left_out) = crate::io::magverify::checks(samples, file, plan, &v.tolerances);
        result.checks.extend(checks);
        said = left_out;
    }
    (result, said)
}

/// Check `calibration` (with `tolerance`, empty for the defaults) on `recording` captured on
/// `plan`: the plan's poses and rate steps found in it by time, as `memscal verify --recording`
/// finds them, then the same checks as a live capture's. Saved beside the calibration as a live
/// check is (`NAME.verify.json`).
pub fn check_recording(
    calibration: &str,
    tolerance: &str,
    plan: &Plan,
    name: &str,
    recording: &Recording,
) -> Result<Checked, CheckError> {
    let mut state = VerifyState::load(calibration, tolerance)?;
    let rate = recording.rate_hz(None).ok_or_else(|| CheckError::NoRate {
        name: name.to_string(),
    })?;
    let samples = &recording.samples;
    let segments = detect(samples, rate, plan).segments;
    let (result, said) = judge(samples, &segments, plan, &state);
    let path = state.saved_to();
    let text = crate::io::report::verification::to_json(&result, &state.binding);
    state.saved = Some(
        crate::io::files::write_bytes(&path, text.as_bytes())
            .map_err(|source| SaveError {
                path: path.clone(),
                source,
            })
            .map(|_| path),
    );
    state.calibration_plan = Some(plan.clone());
    state.result = Some(result);
    Ok(Checked {
        recording: name.to_string(),
        state,
        segments: segments.len(),
        said,
    })
}

/// A hand-held session's recording, to be fitted in place of a capture.
#[derive(Clone)]
pub struct HandHeld {
    /// The recording's name, as typed.
    pub name: String,
    /// Its samples.
    pub samples: crate::calib::core::samples::Samples,
    /// The free plan it is fitted on.
    pub plan: Plan,
    /// What the reader said of it (a log's topics, a board's corrections), said again in the
    /// session's log.
    pub told: Vec<String>,
}

impl std::fmt::Debug for HandHeld {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "HandHeld({}, {} samples)", self.name, self.samples.len())
    }
}

impl PartialEq for HandHeld {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name && self.samples.len() == other.samples.len()
    }
}

impl Session {
    /// Fit a hand-held session from a recording: its samples take the capture's place (a
    /// capture under way is replaced, as a new capture replaces it), and the free fit starts
    /// as it starts on a capture.
    pub fn fit_hand_held(&mut self, h: &HandHeld) {
        self.restart_capture(h.plan.clone());
        self.opened = Some(h.name.clone());
        self.verify = None;
        self.push_samples(&h.samples);
        self.capture_started = true;
        self.fit = FitState::Idle;
        for l in &h.told {
            self.say(format!("{}: {l}", h.name));
        }
        self.say(format!(
            "{}: {} samples fitted as a hand-held session (as memscal fit {} --plan free)",
            h.name,
            h.samples.len(),
            h.name
        ));
        self.start_free_fit();
    }
}
