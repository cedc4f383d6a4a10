//! The fit of a free plan (no fixture): its report, the limits its card judges and the file it
//! writes. The page is [`crate::gui::pages::free_results`].

use crate::calib::core::samples::{rate_from_time, Samples};
use crate::calib::estimate::quality::Limits;
use crate::calib::free::still::{still_windows, StillWindow};
use crate::calib::free::{self, FreeRefusal, FreeReport};
use crate::calib::plan::Plan;
use crate::gui::state::free_mag::{fit_mag, MagOutcome};
use crate::io::calfile::{CalibrationFile, Metadata};
use crate::io::magblock::MagBlock;
use crossbeam_channel::Receiver;

/// What a free fit gave.
pub struct FreeOutcome {
    /// The samples it ran on (the first so many of the session's: the stream goes on).
    pub samples: usize,
    /// The sample rate it ran at.
    pub rate_hz: f64,
    /// The still windows found.
    pub windows: Vec<StillWindow>,
    /// The fit, or why there is none.
    pub result: Result<Box<FreeReport>, Vec<FreeRefusal>>,
    /// The magnetometer's fit, when the samples have a field and the free fit succeeded.
    pub mag: Option<MagOutcome>,
}

/// A free fit under way or done.
pub enum FreeFit {
    /// On its own thread.
    Running(Receiver<FreeOutcome>),
    /// Finished.
    Done(Box<FreeOutcome>),
}

/// Fit a free capture as `memscal fit --plan free` does: the still windows found in the
/// samples, then the 9 + 12 parameter fit.
pub fn fit_free(samples: &Samples, plan: &Plan) -> Option<FreeOutcome> {
    let free = plan.free.as_deref()?;
    let rate_hz = rate_from_time(samples)?;
    let windows = still_windows(samples, rate_hz, free, &plan.detection);
    let result = free::fit(
        samples,
        rate_hz,
        &windows,
        free,
        plan.gravity(),
        &Limits::default(),
    )
    .map(Box::new);
    let mag = result.as_ref().ok().and_then(|r| fit_mag(samples, r, plan));
    Some(FreeOutcome {
        samples: samples.len(),
        rate_hz,
        windows,
        result,
        mag,
    })
}

impl FreeFit {
    /// Collect the fit when its thread has finished.
    pub fn poll(&mut self) {
        if let FreeFit::Running(rx) = self {
            if let Ok(outcome) = rx.try_recv() {
                *self = FreeFit::Done(Box::new(outcome));
            }
        }
    }

    /// The report of a finished fit that breaks no sanity limit. A magnetometer that could not
    /// be calibrated is left out of it, as `memscal fit --plan free` leaves it out: the
    /// accelerometer and gyroscope are calibrated without it ([`FreeOutcome::mag_left_out`]).
    fn accepted_report(&self) -> Option<(&FreeOutcome, &FreeReport)> {
        match self {
            FreeFit::Done(o) => match &o.result {
                Ok(r) if r.rejections.is_empty() => Some((o, r)),
                _ => None,
            },
            FreeFit::Running(_) => None,
        }
    }

    /// How many of the session's samples a finished fit used: the recording exported with it
    /// is those, so that `memscal fit --plan free` on it gives the same calibration.
    pub fn fitted_samples(&self) -> Option<usize> {
        match self {
            FreeFit::Done(o) => Some(o.samples),
            FreeFit::Running(_) => None,
        }
    }

    /// Whether the fit gave an accepted calibration.
    pub fn accepted(&self) -> bool {
        self.accepted_report().is_some()
    }

    /// The calibration file of an accepted fit, as `memscal fit --plan free` writes it.
    pub fn file(
        &self,
        plan: &Plan,
        samples: &Samples,
        metadata: Metadata,
    ) -> Option<CalibrationFile> {
        let (outcome, report) = self.accepted_report()?;
        let mut file = CalibrationFile::new_free(report, plan, outcome.rate_hz, samples, metadata);
        // The magnetometer as `memscal fit --plan free` adds it: its warnings, its block; or,
        // when it could not be calibrated, why, in the file's warnings.
        match outcome.mag.as_ref().map(|m| &m.fit) {
            Some(Ok(fit)) => {
                file.quality.warnings.extend(fit.warnings.iter().cloned());
                file.magnetometer = Some(MagBlock::of(fit));
            }
            Some(Err(e)) => file.quality.warnings.push(left_out_words(e)),
            None => {}
        }
        Some(file)
    }
}

impl FreeOutcome {
    /// Why the magnetometer is left out of the calibration, when the samples have a field and
    /// it could not be calibrated.
    pub fn mag_left_out(&self) -> Option<&crate::calib::mag::MagError> {
        self.mag.as_ref().and_then(|m| m.fit.as_ref().err())
    }
}

/// The file's warning for a magnetometer left out, as `memscal fit --plan free` words it.
pub fn left_out_words(e: &crate::calib::mag::MagError) -> String {
    format!("{e} (the accelerometer and gyroscope are calibrated without it)")
}

/// The limits of the two figures a free calibration is judged by. The one place they are set
/// in the wizard (the defaults the tolerance file takes for them, `free_norm_rms_mps2` and
/// `free_move_rms_deg`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeLimits {
    /// Largest RMS over the still windows of `|T ū + c| − g`, m/s².
    pub norm_rms_mps2: f64,
    /// Largest RMS over the moves of the gravity-direction error, degrees.
    pub move_rms_deg: f64,
}

impl Default for FreeLimits {
    fn default() -> Self {
        FreeLimits {
            norm_rms_mps2: 0.02,
            move_rms_deg: 1.0,
        }
    }
}

/// One judged figure as the card shows it, in the fixture card's units: mg for the gravity
/// norm, mrad for an angle (as misalignments are given).
pub struct Figure {
    /// What it is, in words.
    pub title: String,
    /// The figure, in `unit`.
    pub value: f64,
    /// Its limit, in `unit`: above it the card says FAIL.
    pub limit: f64,
    /// "mg" or "mrad".
    pub unit: &'static str,
}

impl Figure {
    /// Within its limit (a figure that is not a number is not).
    pub fn pass(&self) -> bool {
        self.value.is_finite() && self.value <= self.limit
    }
}

/// The two figures against their limits.
pub fn figures(r: &FreeReport, limits: &FreeLimits) -> [Figure; 2] {
    let f = &r.figures;
    let mg = 1e3 / crate::calib::plan::STANDARD_GRAVITY;
    let mrad = std::f64::consts::PI / 180.0 * 1e3;
    [
        Figure {
            title: match &r.accel_drift {
                None => format!(
                    "Gravity in the still holds, off 1 g by (rms over {} holds)",
                    f.windows
                ),
                Some(d) => format!(
                    "Gravity in the still holds, off 1 g by (rms over {} holds, the offset's \
                     drift followed; with the file's one offset {:.2} mg)",
                    f.windows,
                    d.norm_rms_as_written * mg
                ),
            },
            value: f.norm_rms_mps2 * mg,
            limit: limits.norm_rms_mps2 * mg,
            unit: "mg",
        },
        Figure {
            title: format!(
                "Turns between holds, off the way gravity turned by (rms over {} turns)",
                f.moves
            ),
            value: f.move_rms_deg * mrad,
            limit: limits.move_rms_deg * mrad,
            unit: "mrad",
        },
    ]
}
