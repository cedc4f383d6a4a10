//! The FT method on an oscillating table: each oscillation found in a recording, the
//! complex response of every gyro channel at the excitation frequency over the table's own
//! (encoder) rate, and from those the 12 gyro parameters, each axis's frequency response, a
//! fitted delay-plus-low-pass model, the −3 dB bandwidth and the low-frequency group delay.
//!
//! Per segment the DFT coefficient at the exact excitation frequency is taken by a sine fit
//! ([`freqresp::sine_fit`]): on a whole number of cycles that is the DFT at that frequency, with
//! no leakage for any record length. The frequency is read from the data (the table's column,
//! else the driven gyro axis) by a fine search around the detected one.
//!
//! Model: raw channel `j` reads `u_j = H_j(f) (G ω)_j + b_j` with `G = T⁻¹`, `H_j` its dynamic
//! response (`H_j(0) = 1`) and `ω` the body rate. Driving axis `i` with the table rate `W`
//! (mounting sign `s`), the ratio `D_ji = U_j / (s W) = H_j(f) G_ji`. The diagonal ratios over
//! frequency give each `H_i` and `G_ii` (the model's static gain); the cross ratios divided by
//! the fitted `H_j`, averaged where the response is flat, give `G_ji` with their signs. Then
//! `T = G⁻¹`, and the offsets `c = r − T ū` from the still parts and the oscillations (whose
//! whole cycles have a zero-mean table rate), combined by inverse variance.

mod detect;
pub mod freqresp;
mod still;
pub use detect::detect_oscillations;

use crate::calib::core::axis::{SignedAxis, AXIS_NAMES};
use crate::calib::core::model::{offset_index, param_index, Params, TriadCalibration};
use crate::calib::core::samples::Sample;
use crate::calib::plan::{DynamicPlan, Plan, PlanError, MAX_HOLD_S};
use freqresp::{FreqRespError, ModelFit, ResponsePoint};
use nalgebra::{Matrix3, Vector3};
use rustfft::num_complex::Complex64;

/// The most frequencies a dynamic plan may list.
pub const MAX_FREQUENCIES: usize = 100;
/// Samples per cycle a planned frequency needs in the wizard ([`DynamicPlan::check_rate`];
/// `fit` refuses only above Nyquist): the zero-crossing detector interpolates linearly between
/// samples, and 8 per cycle is the fewest at which the estimate is tested against the issue's
/// tolerances (`dynsim`'s `the_highest_frequency_the_wizard_allows_meets_the_tolerances`).
pub const MIN_SAMPLES_PER_CYCLE: f64 = 8.0;
/// Cross ratios are averaged over the frequencies where the fitted response is this flat.
const FLAT_GAIN: f64 = 0.95;

impl DynamicPlan {
    /// The issue's example: each axis up, 0.5–80 Hz, 100 °/s, 8 s per frequency.
    pub fn example() -> DynamicPlan {
        DynamicPlan {
            mountings: ["+x", "+y", "+z"]
                .iter()
                .filter_map(|a| a.parse().ok())
                .collect(),
            frequencies_hz: vec![0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 40.0, 80.0],
            amplitude_dps: 100.0,
            hold_s: 8.0,
        }
    }

    /// All oscillations, seconds (without the moves and rests).
    pub fn duration_s(&self) -> f64 {
        (self.mountings.len() * self.frequencies_hz.len()) as f64 * self.hold_s
    }

    /// Whether a unit sending `rate_hz` samples a second supports every planned frequency with
    /// [`MIN_SAMPLES_PER_CYCLE`] samples per cycle; the first one it does not, refused.
    pub fn check_rate(&self, rate_hz: f64) -> Result<(), DynamicError> {
        let too_fast = self
            .frequencies_hz
            .iter()
            .copied()
            .filter(|f| f * MIN_SAMPLES_PER_CYCLE > rate_hz)
            .reduce(f64::max);
        match too_fast {
            Some(freq_hz) => Err(DynamicError::TooFewSamplesPerCycle { freq_hz, rate_hz }),
            None => Ok(()),
        }
    }

    /// Counts, frequencies, amplitude and hold within bounds.
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |key, value: String, why| Err(PlanError::Invalid { key, value, why });
        if self.mountings.is_empty() {
            return bad("dynamic.mountings", "[]".into(), "at least one mounting");
        }
        let n = self.frequencies_hz.len();
        if n == 0 || n > MAX_FREQUENCIES {
            return bad(
                "dynamic.frequencies_hz",
                format!("{n} frequencies"),
                "1 to 100 frequencies",
            );
        }
        if let Some(f) = self
            .frequencies_hz
            .iter()
            .find(|f| !(f.is_finite() && **f > 0.0 && **f <= 10_000.0))
        {
            return bad(
                "dynamic.frequencies_hz",
                f.to_string(),
                "a frequency is more than 0 and at most 10 kHz",
            );
        }
        let a = self.amplitude_dps;
        if !(a.is_finite() && a > 0.0 && a <= crate::calib::plan::MAX_RATE_DPS) {
            return bad(
                "dynamic.amplitude_dps",
                a.to_string(),
                "more than 0 and at most 50000 °/s",
            );
        }
        if !(self.hold_s > 0.0 && self.hold_s <= MAX_HOLD_S) {
            return bad(
                "dynamic.hold_s",
                self.hold_s.to_string(),
                "a hold is more than 0 s and at most 86400 s (24 h)",
            );
        }
        Ok(())
    }
}

/// One oscillation found in a recording, trimmed to a whole number of cycles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OscillationSegment {
    /// The axis up along the table's spin axis (from gravity).
    pub mounting: SignedAxis,
    /// The planned frequency it was found as, Hz.
    pub planned_hz: f64,
    /// The excitation's exact frequency, read from the data.
    pub freq_hz: f64,
    /// The table's amplitude (from its column; else the driven gyro axis's), °/s.
    pub amplitude_dps: f64,
    /// Samples `start..end`, whole cycles after the settling.
    pub start: usize,
    /// One past its last sample.
    pub end: usize,
    /// Whole cycles in `start..end` (at least 2).
    pub cycles: usize,
}

/// Why an oscillation was not used, with the figures that say so.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OscillationIssue {
    /// Fewer whole cycles after the settling than a response needs.
    TooShort {
        /// The planned frequency, Hz.
        planned_hz: f64,
        /// Whole cycles after the settling (fewer than 2).
        cycles: usize,
    },
    /// The oscillating gyro axis is not the one gravity says is up.
    AxisMismatch {
        /// The gyro axis (0 = x, 1 = y, 2 = z) that oscillates most.
        driven: usize,
        /// The axis gravity says is up.
        up: SignedAxis,
    },
    /// Gravity is not along one axis: the unit is not mounted on an axis.
    NoMounting {
        /// The planned frequency, Hz.
        planned_hz: f64,
    },
    /// A mounting the plan does not list.
    UnplannedMounting {
        /// The axis up.
        up: SignedAxis,
    },
}

impl std::fmt::Display for OscillationIssue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            OscillationIssue::TooShort { planned_hz, cycles } => write!(
                f,
                "oscillation at {planned_hz} Hz: {cycles} whole cycle(s) after the settling, 2 needed"
            ),
            OscillationIssue::AxisMismatch { driven, up } => write!(
                f,
                "gyro {} oscillates, but {up} is up: the table turns about the vertical",
                AXIS_NAMES[driven]
            ),
            OscillationIssue::NoMounting { planned_hz } => write!(
                f,
                "oscillation at {planned_hz} Hz with no axis up: not mounted on an axis"
            ),
            OscillationIssue::UnplannedMounting { up } => {
                write!(f, "oscillation with {up} up, a mounting the plan does not list")
            }
        }
    }
}

/// A rejected oscillation: samples `start..end` and why.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RejectedOscillation {
    /// First sample of the oscillation found (before the trim), an index into the recording.
    pub start: usize,
    /// One past its last sample.
    pub end: usize,
    /// Why it is not used.
    pub issue: OscillationIssue,
}

/// Why the dynamic estimate could not be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DynamicError {
    /// The plan has no `[dynamic]` section.
    #[error("the plan has no [dynamic] section")]
    NotPlanned,
    /// The table column and the samples differ in length.
    #[error("table_dps has {table} values for {samples} samples")]
    TableLength {
        /// Values in the table column.
        table: usize,
        /// Samples in the recording.
        samples: usize,
    },
    /// No usable oscillation in the recording.
    #[error("no oscillation of a planned frequency found")]
    NoOscillation,
    /// A planned frequency is above the Nyquist frequency of the recording.
    #[error("{freq_hz} Hz is above half the sample rate ({rate_hz} Hz)")]
    AboveNyquist {
        /// The planned frequency, Hz.
        freq_hz: f64,
        /// The recording's sample rate, Hz.
        rate_hz: f64,
    },
    /// Too few samples per cycle at a planned frequency for a live capture.
    #[error("{freq_hz} Hz needs at least {needed_hz} Hz samples ({MIN_SAMPLES_PER_CYCLE} per cycle), and the unit sends {rate_hz:.0} Hz: plan frequencies up to {max_hz:.1} Hz", needed_hz = freq_hz * MIN_SAMPLES_PER_CYCLE, max_hz = rate_hz / MIN_SAMPLES_PER_CYCLE)]
    TooFewSamplesPerCycle {
        /// The highest planned frequency the rate does not support, Hz.
        freq_hz: f64,
        /// The unit's sample rate, Hz.
        rate_hz: f64,
    },
    /// A response computation failed.
    #[error("axis {}: {error}", AXIS_NAMES[*.axis])]
    Response {
        /// The driven axis (0 = x, 1 = y, 2 = z).
        axis: usize,
        /// What failed.
        error: FreqRespError,
    },
}

/// The recording as the dynamic estimate reads it.
#[derive(Clone, Copy, Debug)]
pub struct DynamicInput<'a> {
    /// The recording: the oscillations and the still parts between them.
    pub samples: &'a [Sample],
    /// The table's rate about its spin axis, °/s, one per sample; `None` when not recorded.
    pub table_dps: Option<&'a [f64]>,
    /// The recording's sample rate, Hz.
    pub rate_hz: f64,
}

/// The found oscillations and the rejected ones.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OscillationDetection {
    /// The oscillations used, each trimmed to whole cycles.
    pub segments: Vec<OscillationSegment>,
    /// The oscillations not used, with why.
    pub rejected: Vec<RejectedOscillation>,
}

/// One frequency of one driven axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResponseSample {
    /// The planned frequency the oscillation was found as, Hz.
    pub planned_hz: f64,
    /// The excitation's exact frequency, read from the data, Hz.
    pub freq_hz: f64,
    /// `|H|`, the gain relative to the static gain.
    pub gain: f64,
    /// 1σ of `gain`.
    pub gain_std: f64,
    /// Phase of `H` in degrees (continuous from 0 at low frequency); `None` without the table.
    pub phase_deg: Option<f64>,
    /// 1σ of the phase, degrees.
    pub phase_std_deg: f64,
    /// Index of the segment.
    pub segment: usize,
}

/// The response of one driven axis over frequency and its fitted model.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisResponse {
    /// The driven axis (0 = x, 1 = y, 2 = z): its mounting's, and the gyro channel read.
    pub axis: usize,
    /// Its response at each oscillation of that mounting, in the order they were found.
    pub samples: Vec<ResponseSample>,
    /// `None` when too few frequencies were found.
    pub model: Option<ModelFit>,
}

/// Everything the oscillating table says about the gyro.
#[derive(Clone, Debug, PartialEq)]
pub struct DynamicResult {
    /// The oscillations found and the ones not used.
    pub detection: OscillationDetection,
    /// Whether the table's rate was recorded: without it only the gain is measured.
    pub with_reference: bool,
    /// Each axis's response (index 0 = x); `None` for an axis no usable oscillation drove.
    pub axes: [Option<AxisResponse>; 3],
    /// The 12 gyro parameters, when all three axes were driven.
    pub calibration: Option<TriadCalibration>,
    /// 1σ of the 12 parameters in [`Params`] order (NaN without a calibration); the scale
    /// factors' and misalignments' from the weighted means of the ratios, the offsets' from
    /// their combination over the still runs and the oscillations ([`combine`]).
    pub std: Params,
    /// Still samples the offsets came from (beside the oscillations).
    pub still_samples: usize,
    /// RMS per axis of the still readings corrected with the result (rad/s).
    pub still_residual_rms: [f64; 3],
    /// Each still run's and oscillation's reading of the offsets, which `calibration`'s
    /// offsets combine.
    pub offset_parts: Vec<OffsetPart>,
    /// Per axis, the still runs' offset against the oscillations' ([`OffsetAgreement`]); `None`
    /// for an axis that lacks either.
    pub offset_agreement: [Option<OffsetAgreement>; 3],
}

/// Beyond this many σ apart, the stills' and the oscillations' offsets disagree.
pub const OFFSET_AGREEMENT_SIGMA: f64 = 3.0;

/// One axis's offset read by the still runs alone and by the oscillations' levels alone (each
/// combined as [`combine`] does), and how far apart they are.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OffsetAgreement {
    /// The still runs' offset and its 1σ, rad/s.
    pub still: (f64, f64),
    /// The oscillations' offset and its 1σ, rad/s.
    pub oscillations: (f64, f64),
    /// `(still − oscillations) / √(σ_still² + σ_osc²)`.
    pub z: f64,
    /// The part whose reading lies farthest from the combined offset, in its own σ:
    /// an index into [`DynamicResult::offset_parts`], and that distance.
    pub farthest: (usize, f64),
}

impl DynamicResult {
    /// One line per axis whose stills and oscillations disagree beyond
    /// [`OFFSET_AGREEMENT_SIGMA`], saying by how much and which part lies farthest off.
    pub fn offset_disagreements(&self, samples: &[Sample]) -> Vec<String> {
        let time = |k: usize| samples.get(k).map_or(f64::NAN, |s| s.t_s);
        (0..3)
            .filter_map(|i| {
                let a = self.offset_agreement[i]?;
                if a.z.abs() <= OFFSET_AGREEMENT_SIGMA {
                    return None;
                }
                let p = self.offset_parts.get(a.farthest.0)?;
                let what = if p.still { "the still run" } else { "the oscillation" };
                Some(format!(
                    "gyro offset {}: the still runs read {:.5} ± {:.5} rad/s, the oscillations' levels {:.5} ± {:.5} rad/s ({:.1}σ apart); {what} at {:.1}–{:.1} s lies farthest off ({:.1}σ): check that the unit stood still there and that the table's rate averages zero over its cycles",
                    AXIS_NAMES[i],
                    a.still.0,
                    a.still.1,
                    a.oscillations.0,
                    a.oscillations.1,
                    a.z,
                    time(p.start),
                    time(p.end.saturating_sub(1)),
                    a.farthest.1
                ))
            })
            .collect()
    }
}

/// Per axis, the stills' offset against the oscillations' over `parts`.
fn agreement(parts: &[OffsetPart]) -> [Option<OffsetAgreement>; 3] {
    std::array::from_fn(|i| {
        let group = |still: bool| {
            let v: Vec<(f64, f64)> = parts
                .iter()
                .filter(|p| p.still == still)
                .map(|p| (p.offset[i], p.var[i]))
                .collect();
            combine(&v)
        };
        let (s, o) = (group(true)?, group(false)?);
        let all: Vec<(f64, f64)> = parts.iter().map(|p| (p.offset[i], p.var[i])).collect();
        let (mean, _) = combine(&all)?;
        let farthest = parts
            .iter()
            .enumerate()
            .map(|(k, p)| (k, (p.offset[i] - mean).abs() / p.var[i].sqrt()))
            .filter(|(_, d)| d.is_finite())
            .max_by(|a, b| a.1.total_cmp(&b.1))?;
        Some(OffsetAgreement {
            still: (s.0, s.1.sqrt()),
            oscillations: (o.0, o.1.sqrt()),
            z: (s.0 - o.0) / (s.1 + o.1).sqrt(),
            farthest,
        })
    })
}

impl DynamicResult {
    /// A sentence on what the result rests on.
    pub fn reference_note(&self) -> &'static str {
        if self.with_reference {
            "gain and phase against the table's recorded rate (table_dps)"
        } else {
            "no table_dps column: gain only, from the planned amplitude_dps; no phase, no delay"
        }
    }
}

/// Per segment: each channel's ratio `D_j = U_j / (s W)` and its 1σ.
fn segment_ratios(
    input: &DynamicInput,
    seg: &OscillationSegment,
    amplitude_dps: f64,
) -> Result<[(Complex64, f64); 3], FreqRespError> {
    let part = &input.samples[seg.start..seg.end];
    let t: Vec<f64> = part.iter().map(|s| s.t_s).collect();
    let fit = |x: Vec<f64>| freqresp::sine_fit(&t, &x, seg.freq_hz);
    let u: Vec<freqresp::Phasor> = (0..3)
        .map(|i| fit(part.iter().map(|s| s.gyro[i]).collect()))
        .collect::<Result<_, _>>()?;
    let sign = if seg.mounting.positive { 1.0 } else { -1.0 };
    let w = match input.table_dps {
        Some(tab) => fit(tab[seg.start..seg.end]
            .iter()
            .map(|v| v.to_radians())
            .collect())?,
        // The planned amplitude, in phase with the driven axis: no phase is measured.
        None => freqresp::Phasor {
            value: Complex64::from_polar(
                amplitude_dps.to_radians(),
                u[seg.mounting.index].value.arg(),
            ),
            std: 0.0,
        },
    };
    let wn = w.value.norm().max(f64::MIN_POSITIVE);
    Ok(std::array::from_fn(|j| {
        let d = u[j].value / (w.value * sign);
        let std = (u[j].std.powi(2) + d.norm_sqr() * w.std.powi(2)).sqrt() / wn;
        (d, std)
    }))
}

/// Estimate everything from the found oscillations and the still parts.
pub fn estimate(input: &DynamicInput, plan: &Plan) -> Result<DynamicResult, DynamicError> {
    let detection = detect_oscillations(input, plan)?;
    estimate_detected(input, plan, detection)
}

/// Estimate everything from oscillations already found (e.g. captured one by one from a live
/// stream by [`detect_oscillations`] on its parts) and the still parts of `input`.
pub fn estimate_detected(
    input: &DynamicInput,
    plan: &Plan,
    detection: OscillationDetection,
) -> Result<DynamicResult, DynamicError> {
    let dy = plan.dynamic.as_ref().ok_or(DynamicError::NotPlanned)?;
    if detection.segments.is_empty() {
        return Err(DynamicError::NoOscillation);
    }
    let with_reference = input.table_dps.is_some();
    let ratios: Vec<[(Complex64, f64); 3]> = detection
        .segments
        .iter()
        .map(|s| segment_ratios(input, s, dy.amplitude_dps))
        .collect::<Result<_, _>>()
        .map_err(|error| DynamicError::Response { axis: 0, error })?;
    let mut axes: [Option<AxisResponse>; 3] = Default::default();
    for (i, slot) in axes.iter_mut().enumerate() {
        *slot = axis_response(i, &detection.segments, &ratios, with_reference)?;
    }
    let g = static_matrix(&ratios, &axes);
    let mut std = Params::repeat(f64::NAN);
    let (calibration, est) = match g.and_then(|(g, s)| Some((g.try_inverse()?, s))) {
        Some((t, g_std)) => {
            let est = offsets(input, plan, &detection.segments, &t);
            // T = G⁻¹ with G near I: to first order σ(T_ij) = σ(G_ij).
            for i in 0..3 {
                for j in 0..3 {
                    std[param_index(i, j)] = g_std[(i, j)];
                }
                std[offset_index(i)] = est.std[i];
            }
            (
                Some(TriadCalibration {
                    corrected_from_raw: t,
                    offset: est.offset,
                }),
                est,
            )
        }
        None => (
            None,
            OffsetEstimate {
                offset: Vector3::zeros(),
                std: Vector3::repeat(f64::NAN),
                still_samples: 0,
                still_rms: [0.0; 3],
                parts: Vec::new(),
            },
        ),
    };
    Ok(DynamicResult {
        detection,
        with_reference,
        axes,
        calibration,
        std,
        still_samples: est.still_samples,
        still_residual_rms: est.still_rms,
        offset_agreement: agreement(&est.parts),
        offset_parts: est.parts,
    })
}

/// The response of raw axis `i` over the segments that drive it, and its model.
fn axis_response(
    i: usize,
    segments: &[OscillationSegment],
    ratios: &[[(Complex64, f64); 3]],
    with_phase: bool,
) -> Result<Option<AxisResponse>, DynamicError> {
    let mut idx: Vec<usize> = (0..segments.len())
        .filter(|&k| segments[k].mounting.index == i)
        .collect();
    if idx.is_empty() {
        return Ok(None);
    }
    idx.sort_by(|&a, &b| segments[a].freq_hz.total_cmp(&segments[b].freq_hz));
    let points: Vec<ResponsePoint> = idx
        .iter()
        .map(|&k| ResponsePoint {
            freq_hz: segments[k].freq_hz,
            ratio: ratios[k][i].0,
            std: ratios[k][i].1,
        })
        .collect();
    let model = match freqresp::fit_model(&points, with_phase) {
        Ok(m) => Some(m),
        Err(FreqRespError::TooFewFrequencies { .. }) => None,
        Err(error) => return Err(DynamicError::Response { axis: i, error }),
    };
    let gain0 = model.map_or_else(|| points[0].ratio.norm(), |m| m.model.gain.abs());
    let samples = idx
        .iter()
        .zip(&points)
        .map(|(&k, p)| {
            let h = p.ratio / gain0;
            let phase = with_phase.then(|| match &model {
                // Unwrapped against the model: the measured phase is the model's plus a small
                // wrapped difference.
                Some(m) => {
                    let guide = m.model.phase_deg(p.freq_hz);
                    let guide_c = Complex64::from_polar(1.0, guide.to_radians());
                    guide + (h * m.model.gain.signum() / guide_c).arg().to_degrees()
                }
                None => h.arg().to_degrees(),
            });
            ResponseSample {
                planned_hz: segments[k].planned_hz,
                freq_hz: p.freq_hz,
                gain: h.norm(),
                gain_std: p.std / gain0,
                phase_deg: phase,
                phase_std_deg: (p.std / p.ratio.norm().max(f64::MIN_POSITIVE)).to_degrees(),
                segment: k,
            }
        })
        .collect();
    Ok(Some(AxisResponse {
        axis: i,
        samples,
        model,
    }))
}

/// `G = T⁻¹` from the ratios: `G_ii` the model's static gain, `G_ji` the cross ratios of
/// drive `i` over the fitted `H_j`, weighted over the frequencies where both are flat.
/// `None` unless all three axes were driven.
fn static_matrix(
    ratios: &[[(Complex64, f64); 3]],
    axes: &[Option<AxisResponse>; 3],
) -> Option<(Matrix3<f64>, Matrix3<f64>)> {
    let mut g = Matrix3::zeros();
    let mut g_std = Matrix3::zeros();
    for i in 0..3 {
        let resp = axes[i].as_ref()?;
        let lowest = resp.samples.first()?;
        for j in 0..3 {
            let rel = |j: usize, f: f64| -> Complex64 {
                match axes[j].as_ref().and_then(|a| a.model) {
                    Some(m) => m.model.response(f) / m.model.gain,
                    None => Complex64::new(1.0, 0.0),
                }
            };
            let flat = |j: usize, f: f64| rel(j, f).norm() >= FLAT_GAIN;
            let (mut sw, mut swx) = (0.0, 0.0);
            for s in &resp.samples {
                let f = s.freq_hz;
                let is_lowest = s.segment == lowest.segment;
                if !(is_lowest || (flat(i, f) && flat(j, f))) {
                    continue;
                }
                let (d, std) = ratios[s.segment][j];
                let h = rel(j, f);
                let value = if resp.samples[0].phase_deg.is_some() {
                    (d / h).re
                } else {
                    // Without phase: the magnitude, signed by the phase relative to axis i.
                    let di = ratios[s.segment][i].0;
                    d.norm() / h.norm() * (d / di).re.signum() * di.re.signum()
                };
                let w = 1.0 / (std / h.norm()).powi(2).max(1e-300);
                sw += w;
                swx += w * value;
            }
            g[(j, i)] = if sw > 0.0 { swx / sw } else { 0.0 };
            g_std[(j, i)] = if sw > 0.0 {
                sw.sqrt().recip()
            } else {
                f64::NAN
            };
        }
    }
    Some((g, g_std))
}

/// One part's reading of the offsets, `c = r − T ū`, and the variance of each axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OffsetPart {
    /// A still run (`true`) or an oscillation.
    pub still: bool,
    /// Samples `start..end`.
    pub start: usize,
    /// One past its last sample.
    pub end: usize,
    /// This part's offsets `c = r − T ū` on the corrected axes, rad/s.
    pub offset: Vector3<f64>,
    /// The variance of each offset, (rad/s)² (of the part's estimate, not per sample).
    pub var: Vector3<f64>,
}

/// Offsets `c = r − T ū` from every part that determines them, combined per axis by inverse
/// variance with a between-parts variance component (docs/estimators.md, "Gyro offsets on the
/// oscillating table"): the still runs (reference: the Earth's vertical rate when the plan
/// enables it) and each oscillation, whose whole cycles have a zero-mean table rate, so that
/// the level of a sine fit of each channel is `ū` there. Returns the offsets, their 1σ, the
/// still samples used, the RMS of the corrected still readings about their reference, and the
/// parts.
fn offsets(
    input: &DynamicInput,
    plan: &Plan,
    segments: &[OscillationSegment],
    t: &Matrix3<f64>,
) -> OffsetEstimate {
    let mut parts = still_parts(input, plan, segments, t);
    let still_samples: usize = parts.iter().map(|p| p.end - p.start).sum();
    let rms = still_rms(input, plan, t, &parts);
    parts.extend(
        segments
            .iter()
            .filter_map(|s| oscillation_part(input, plan, s, t)),
    );
    let mut c = Vector3::zeros();
    let mut c_std = Vector3::repeat(f64::NAN);
    for i in 0..3 {
        let values: Vec<(f64, f64)> = parts.iter().map(|p| (p.offset[i], p.var[i])).collect();
        if let Some((v, var)) = combine(&values) {
            c[i] = v;
            c_std[i] = var.sqrt();
        }
    }
    OffsetEstimate {
        offset: c,
        std: c_std,
        still_samples,
        still_rms: rms,
        parts,
    }
}

/// What [`offsets`] gives.
struct OffsetEstimate {
    offset: Vector3<f64>,
    std: Vector3<f64>,
    still_samples: usize,
    still_rms: [f64; 3],
    parts: Vec<OffsetPart>,
}

/// The reference rate of a still sample: the Earth's vertical rate along the up axis when the
/// plan enables it.
fn still_reference(plan: &Plan, up: Option<SignedAxis>) -> Vector3<f64> {
    up.map_or(Vector3::zeros(), |a| a.unit() * plan.earth_rate_vertical())
}

/// The still runs: consecutive still blocks of [`still::still_blocks`], each run one part with the
/// white-noise variance of its mean (the drift between parts is the variance component's).
fn still_parts(
    input: &DynamicInput,
    plan: &Plan,
    segments: &[OscillationSegment],
    t: &Matrix3<f64>,
) -> Vec<OffsetPart> {
    let len = still::block_len(input.rate_hz);
    let amplitude = plan.dynamic.as_ref().map_or(0.0, |d| d.amplitude_dps);
    let blocks = still::still_blocks(input, segments, amplitude);
    let mut runs: Vec<(usize, usize, Option<SignedAxis>)> = Vec::new();
    for b in &blocks {
        match runs.last_mut() {
            Some(r) if r.1 == b.0 && r.2 == b.2 => r.1 = b.0 + len,
            _ => runs.push((b.0, b.0 + len, b.2)),
        }
    }
    runs.into_iter()
        .filter_map(|(start, end, up)| {
            let part = &input.samples[start..end];
            let n = part.len() as f64;
            let corrected: Vec<Vector3<f64>> = part.iter().map(|s| t * s.gyro).collect();
            let mean = corrected.iter().sum::<Vector3<f64>>() / n;
            let var = corrected
                .iter()
                .map(|c| (c - mean).component_mul(&(c - mean)))
                .sum::<Vector3<f64>>()
                / (n - 1.0).max(1.0);
            (n >= 2.0).then(|| OffsetPart {
                still: true,
                start,
                end,
                offset: still_reference(plan, up) - mean,
                var: var / n,
            })
        })
        .collect()
}

/// RMS per axis of the still readings corrected with `T` and each run's own reference, about
/// the run's mean offset (the noise the still parts leave).
fn still_rms(
    input: &DynamicInput,
    plan: &Plan,
    t: &Matrix3<f64>,
    parts: &[OffsetPart],
) -> [f64; 3] {
    let (mut sum, mut n) = (Vector3::zeros(), 0usize);
    for p in parts {
        let up = SignedAxis::nearest(&input.samples[p.start].accel).map(|a| a.0);
        for s in &input.samples[p.start..p.end] {
            let r = t * s.gyro + p.offset - still_reference(plan, up);
            sum += r.component_mul(&r);
            n += 1;
        }
    }
    let rms = (sum / n.max(1) as f64).map(f64::sqrt);
    [rms[0], rms[1], rms[2]]
}

/// One oscillation's reading of the offsets: the level of a sine fit (level, trend, sine at the
/// excitation) of each raw channel is `ū` over its whole cycles, and the table's own level
/// (zero for a true sine; its column's when recorded) along the mounting, plus the Earth's
/// vertical rate, is the reference there.
fn oscillation_part(
    input: &DynamicInput,
    plan: &Plan,
    seg: &OscillationSegment,
    t: &Matrix3<f64>,
) -> Option<OffsetPart> {
    let part = &input.samples[seg.start..seg.end];
    let times: Vec<f64> = part.iter().map(|s| s.t_s).collect();
    let level = |x: Vec<f64>| freqresp::sine_fit_level(&times, &x, seg.freq_hz).ok();
    let mut u = Vector3::zeros();
    let mut u_var = Vector3::zeros();
    for j in 0..3 {
        let (v, sd) = level(part.iter().map(|s| s.gyro[j]).collect())?;
        u[j] = v;
        u_var[j] = sd * sd;
    }
    let (w, w_var) = match input.table_dps {
        Some(tab) => {
            let (v, sd) = level(
                tab[seg.start..seg.end]
                    .iter()
                    .map(|v| v.to_radians())
                    .collect(),
            )?;
            (v, sd * sd)
        }
        None => (0.0, 0.0),
    };
    // The body turns at `W` about the up axis (signed): `s W` along axis `i`.
    let axis = seg.mounting.unit();
    let r = axis * w + still_reference(plan, Some(seg.mounting));
    let t2 = t.component_mul(t);
    Some(OffsetPart {
        still: false,
        start: seg.start,
        end: seg.end,
        offset: r - t * u,
        var: t2 * u_var + axis.component_mul(&axis) * w_var,
    })
}

/// Inverse-variance mean of `(value, variance)` readings with a between-readings variance
/// component `τ²` (Paule–Mandel: the weights `1/(v + τ²)` make the χ² equal its degrees of
/// freedom; `τ² = 0` when the readings agree within their own variances). The mean and its
/// variance `1/Σw`; `None` without a reading of finite positive variance.
pub fn combine(readings: &[(f64, f64)]) -> Option<(f64, f64)> {
    let r: Vec<(f64, f64)> = readings
        .iter()
        .copied()
        .filter(|(x, v)| x.is_finite() && v.is_finite() && *v > 0.0)
        .collect();
    let mean = |tau2: f64| {
        let (sw, swx) = r.iter().fold((0.0, 0.0), |(sw, swx), (x, v)| {
            let w = 1.0 / (v + tau2);
            (sw + w, swx + w * x)
        });
        (swx / sw, 1.0 / sw)
    };
    let q = |tau2: f64| {
        let (m, _) = mean(tau2);
        r.iter()
            .map(|(x, v)| (x - m).powi(2) / (v + tau2))
            .sum::<f64>()
    };
    if r.is_empty() {
        return None;
    }
    let dof = (r.len() - 1) as f64;
    if r.len() == 1 || q(0.0) <= dof {
        return Some(mean(0.0));
    }
    // Q falls with τ²; at the readings' whole spread squared it is below one.
    let (lo_x, hi_x) = r
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (x, _)| {
            (a.min(*x), b.max(*x))
        });
    let (mut lo, mut hi) = (0.0, (hi_x - lo_x).powi(2) * r.len() as f64);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if q(mid) > dof {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(mean(hi))
}

#[cfg(test)]
mod tests;
