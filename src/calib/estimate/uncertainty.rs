//! What each segment mean is worth: the error model behind the LS fit's weights and 1σ.
//!
//! A segment mean of a still (or steadily turning) triad is off by the sensor's noise averaged
//! over the segment, which is white only over short times: bias instability and random walk make
//! the mean of a long hold worse than `σ/√n`, and two means far apart differ by more than two
//! adjacent ones. From an Allan curve — a noise record (`memscal noise`), or a hold of the
//! session long enough to read one — [`DriftModel`] gives any two segment means the variance of
//! their difference; without one, each segment's own block means give a white level. Readings quantised in steps `q` coarser than their noise carry a rounding error
//! that does not average away (up to `q/√12`); it is added. A hand-held pose's reference is off
//! by its tilt; [`handheld`] models it.

use crate::calib::core::model::Triad;
use crate::calib::core::samples::Sample;
pub use crate::calib::estimate::holds::{HoldCurve, HoldCurves};
use crate::calib::estimate::ls::{
    self, Estimate, LsError, MeanError, ModelScope, Observation, Weighting,
};
use crate::calib::noise::allan;
use crate::calib::plan::segments::{Segment, SegmentStats};
use nalgebra::Vector3;
use std::f64::consts::PI;

/// One triad's Allan deviation curve, as `noise.json` carries it.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct AllanCurve {
    /// Cluster times, seconds, rising.
    pub tau_s: Vec<f64>,
    /// Allan deviation of each axis at those times.
    pub adev: [Vec<f64>; 3],
}

/// A noise record of both triads (`fit --noise noise.json`).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct NoiseRecord {
    /// The accelerometer's curves, m/s².
    pub accelerometer: AllanCurve,
    /// The gyroscope's curves, rad/s.
    pub gyroscope: AllanCurve,
}

impl NoiseRecord {
    /// The curves of one triad.
    pub fn of(&self, triad: Triad) -> &AllanCurve {
        match triad {
            Triad::Accelerometer => &self.accelerometer,
            Triad::Gyroscope => &self.gyroscope,
        }
    }
}

impl AllanCurve {
    /// From the points `allan::allan_deviation` returns for each axis.
    pub fn from_points(axes: &[Vec<allan::AllanPoint>; 3]) -> AllanCurve {
        AllanCurve {
            tau_s: axes[0].iter().map(|p| p.tau_s).collect(),
            adev: std::array::from_fn(|i| axes[i].iter().map(|p| p.adev).collect()),
        }
    }
}

/// Where the segment means' noise came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NoiseSource {
    /// A noise record's Allan curves, through [`DriftModel`].
    Record,
    /// The Allan curves of one long still hold of the session, through [`DriftModel`].
    LongHold {
        /// The hold (index into the fit's segments).
        segment: usize,
        /// Its length, s.
        seconds: f64,
    },
    /// Each segment's own block means (white beyond a block), pooled over the segments.
    BlockMeans,
}

/// A hold is long enough to read an Allan curve over the others' lengths when it is this many
/// times the median segment (a curve reaches a tenth of its record).
const LONG_HOLD_FACTOR: usize = 10;
/// Blocks per segment for the block-mean scatter (at most; each at least
/// [`MIN_BLOCK`] samples).
const BLOCKS: usize = 32;
const MIN_BLOCK: usize = 8;
/// The hand-held model takes over where the poses scatter at least this many times more than
/// the noise explains (and significantly so): a 0.2° tilt is hundreds, and an exact fixture's
/// figure, read against a noise estimate of its own, stays well below.
const HANDHELD_MISFIT: f64 = 10.0;

/// What [`segment_errors`] found, for the report.
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseSummary {
    /// Where the noise came from.
    pub source: NoiseSource,
    /// Quantisation step detected on each raw axis (`None`: not quantised, or not seen).
    pub step: [Option<f64>; 3],
    /// Per axis, the largest share of a segment mean's variance that is quantisation floor.
    pub floor_share: [f64; 3],
}

/// Each used segment's [`MeanError`] (reading part only) and how it was found.
/// With a curve, the white part is in the [`MeanError`]s and the drifting part in the
/// variogram (see [`DriftModel`]).
pub fn segment_errors(
    samples: &[Sample],
    rate_hz: f64,
    items: &[(usize, Segment, SegmentStats)],
    triad: Triad,
    record: Option<&AllanCurve>,
    holds: &HoldCurves,
) -> (Vec<MeanError>, Option<ls::Variogram>, NoiseSummary) {
    let (curve, source) = match record {
        Some(c) if !c.tau_s.is_empty() => (Some(c.clone()), NoiseSource::Record),
        _ => match long_hold(samples, rate_hz, items, triad, holds) {
            Some((c, segment, seconds)) => (Some(c), NoiseSource::LongHold { segment, seconds }),
            None => (None, NoiseSource::BlockMeans),
        },
    };
    let pooled = pooled_block_variance(samples, items, triad);
    let model = curve.as_ref().and_then(DriftModel::from_curve);
    let spans: Vec<(f64, f64)> = items
        .iter()
        .map(|(_, s, _)| (s.start as f64 / rate_hz, s.end as f64 / rate_hz))
        .collect();
    let variogram = model.as_ref().map(|m| m.variogram(&spans));
    let step: [Option<f64>; 3] = std::array::from_fn(|j| {
        let values = items
            .iter()
            .flat_map(|(_, s, _)| samples[s.start..s.end].iter())
            .map(|s| s.reading(triad)[j]);
        quantisation_step(values)
    });
    let mut floor_share = [0.0f64; 3];
    let errors = items
        .iter()
        .map(|(_, _, st)| {
            let n = st.n.max(1) as f64;
            let tau = n / rate_hz;
            let sd = st.std();
            let reading_var = Vector3::from_fn(|j, _| {
                let noise = match &model {
                    Some(m) => m.white[j] / tau,
                    None => pooled[j] / n,
                };
                let floor = step[j].map_or(0.0, |q| {
                    let sigma2 = (sd[j] * sd[j] - q * q / 12.0).max(0.0);
                    quantisation_floor(q, sigma2.sqrt())
                });
                if noise + floor > 0.0 {
                    floor_share[j] = floor_share[j].max(floor / (noise + floor));
                }
                noise + floor
            });
            MeanError {
                reading_var,
                reference_var: Vector3::zeros(),
            }
        })
        .collect();
    let summary = NoiseSummary {
        source,
        step,
        floor_share,
    };
    (errors, variogram, summary)
}

/// The longest used segment, when it is at least [`LONG_HOLD_FACTOR`] times the median: its
/// Allan curve.
fn long_hold(
    samples: &[Sample],
    rate_hz: f64,
    items: &[(usize, Segment, SegmentStats)],
    triad: Triad,
    holds: &HoldCurves,
) -> Option<(AllanCurve, usize, f64)> {
    let mut lens: Vec<usize> = items.iter().map(|(_, s, _)| s.len()).collect();
    lens.sort_unstable();
    let median = *lens.get(lens.len() / 2)?;
    let (k, seg, _) = items.iter().max_by_key(|(_, s, _)| s.len())?;
    if seg.len() < LONG_HOLD_FACTOR * median.max(1) || !seg.kind.is_pose() {
        return None;
    }
    let axes = holds.get(samples, rate_hz, triad, (seg.start, seg.end))?;
    Some((
        AllanCurve::from_points(&axes),
        *k,
        seg.len() as f64 / rate_hz,
    ))
}

/// Per axis, the per-sample variance that the block means of the segments show, pooled over the
/// still ones:
/// `L · ½⟨(m_{b+1} − m_b)²⟩` over blocks of `L` samples (white noise: σ², whatever drifts
/// slower than a block is not in it).
fn pooled_block_variance(
    samples: &[Sample],
    items: &[(usize, Segment, SegmentStats)],
    triad: Triad,
) -> Vector3<f64> {
    let mut sum = Vector3::zeros();
    let mut dof = 0.0;
    // A turn's rate varies within it (a hand turn, a table spinning up): that is signal, not
    // noise. The still segments, when there are two or more, say what the sensor's noise is.
    let still = items.iter().filter(|(_, s, _)| s.kind.is_pose()).count() >= 2;
    for (_, seg, _) in items.iter().filter(|(_, s, _)| s.kind.is_pose() || !still) {
        let seg_samples = &samples[seg.start..seg.end];
        let blocks = BLOCKS.min(seg_samples.len() / MIN_BLOCK);
        if blocks < 2 {
            continue;
        }
        let len = seg_samples.len() / blocks;
        let means: Vec<Vector3<f64>> = seg_samples
            .chunks_exact(len)
            .take(blocks)
            .map(|c| c.iter().map(|s| s.reading(triad)).sum::<Vector3<f64>>() / len as f64)
            .collect();
        let d2: Vector3<f64> = means.windows(2).map(|w| (w[1] - w[0]).map(|v| v * v)).sum();
        let k = (blocks - 1) as f64;
        sum += d2 / 2.0 * len as f64;
        dof += k;
    }
    if dof > 0.0 {
        sum / dof
    } else {
        Vector3::zeros()
    }
}

/// Distinct values [`quantisation_step`] looks at, at most: every one of a 16-bit sensor's.
const DISTINCT: usize = 1 << 16;

/// At most this many readings are looked at for the grid.
const GRID_SAMPLES: usize = 1 << 18;

/// The step of readings that are whole multiples of one (the smallest gap between distinct
/// values, when at least 99 % of the values lie on its grid); `None` for unquantised data.
/// The distinct values are collected in one pass, up to `DISTINCT` of them (the first ones
/// met): a quantised sensor has few, and an unquantised one shows it in that many. Sorting
/// millions of readings to find them was a fifth of a 1 kHz session's fit.
pub fn quantisation_step(values: impl Iterator<Item = f64>) -> Option<f64> {
    // Sized for all it may hold: grown from nothing, the set was rehashed a dozen times a call.
    let mut seen: std::collections::HashSet<u64, BitsHash> =
        std::collections::HashSet::with_capacity_and_hasher(DISTINCT, BitsHash);
    // A grid shows in a million readings as well as in all of them: a long session's tens of
    // millions were a tenth of the fit's time.
    for x in values.filter(|x| x.is_finite()).take(GRID_SAMPLES) {
        // One key for 0.0 and −0.0, as `dedup` had.
        seen.insert((x + 0.0).to_bits());
        if seen.len() >= DISTINCT {
            break;
        }
    }
    let mut v: Vec<f64> = seen.into_iter().map(f64::from_bits).collect();
    v.sort_unstable_by(f64::total_cmp);
    let scale = v
        .iter()
        .fold(0.0f64, |a, x| a.max(x.abs()))
        .max(f64::MIN_POSITIVE);
    let q = v
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > scale * 1e-12)
        .reduce(f64::min)?;
    let origin = v[0];
    let on_grid = v
        .iter()
        .filter(|x| {
            let k = (*x - origin) / q;
            (k - k.round()).abs() < 0.02
        })
        .count();
    // Many distinct values on one grid: quantised. Two or three values always "fit" a grid.
    (v.len() >= 3 && on_grid as f64 >= 0.99 * v.len() as f64).then_some(q)
}

/// A hasher for the bits of one `f64`: SplitMix64's finaliser (the default SipHash made the
/// set slower than the sort it replaces).
#[derive(Clone, Copy, Default)]
struct BitsHash;

struct BitsHasher(u64);

impl std::hash::BuildHasher for BitsHash {
    type Hasher = BitsHasher;
    fn build_hasher(&self) -> BitsHasher {
        BitsHasher(0)
    }
}

impl std::hash::Hasher for BitsHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(self.0 ^ u64::from(b));
        }
    }

    fn write_u64(&mut self, v: u64) {
        let mut z = v.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        self.0 = z ^ (z >> 31);
    }

    fn finish(&self) -> u64 {
        self.0
    }
}

/// Mean square rounding error of a mean of many readings quantised in steps `q` with Gaussian
/// noise `sigma` beneath, over a true value uniform within a step: the rounding error's
/// sawtooth has harmonics `q/(πh)`, each damped by the noise as `exp(−2π²h²σ²/q²)`, so
/// `Σ_h q²/(2π²h²) · exp(−4π²h²σ²/q²)` — `q²/12` without noise, nothing once `σ ≳ q/2`.
pub fn quantisation_floor(q: f64, sigma: f64) -> f64 {
    if q <= 0.0 {
        return 0.0;
    }
    let r = sigma / q;
    let mut total = 0.0;
    for h in 1..=2000 {
        let h = h as f64;
        let damp = (-4.0 * PI * PI * h * h * r * r).exp();
        if damp < 1e-12 {
            break;
        }
        total += damp / (h * h);
    }
    // The undamped tail beyond the last harmonic: Σ_{h>H} 1/h² ≈ 1/H.
    if r == 0.0 {
        total += 1.0 / 2000.0;
    }
    q * q / (2.0 * PI * PI) * total
}

/// The reference error of hand-held poses: a tilt θ puts `±g cos θ` on the axial component
/// (off to second order) and `g sin θ` on each cross one (first order).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HandHeld {
    /// 1σ of each pose's tilt about each horizontal axis, degrees (from the cross residuals).
    pub tilt_deg: f64,
}

/// Iterations of the hand-held fit: the axial references and the tilt settle in two or three.
const HANDHELD_ITERATIONS: usize = 5;

/// The generalised fit of six-pose accelerometer data whose poses are not exact: each cross
/// component's reference carries `(g σθ)²`, each axial one `(g σθ²)²`, and the axial
/// reference is `±√(g² − |cross|²)` with the cross components as the fit corrects them (known
/// to first order, so the axial one to second). `σθ` is read from the cross residuals. With
/// these weights a scale and an offset come from their own axis's pair of poses, a misalignment
/// from the cross poses; a noise record's drift (`drift`) is in the 1σ as in
/// [`ls::fit_with_drift`]. `None` unless every observation is a pose (one axis up).
pub fn handheld(
    obs: &[Observation],
    reading: &[MeanError],
    drift: Option<&ls::Variogram>,
    g: f64,
) -> Option<Result<(Estimate, HandHeld), LsError>> {
    let axial = pose_axes(obs, g)?;
    let run = || -> Result<(Estimate, HandHeld), LsError> {
        let mut est = ls::fit_with_errors(obs, reading, ModelScope::Full, Weighting::Counts)?;
        let mut tilt = hand_tilt(obs, &axial, reading, drift, g)?;
        let mut refs: Vec<Observation> = obs.to_vec();
        for _ in 0..HANDHELD_ITERATIONS {
            let errors = tilted_errors(reading, &axial, tilt, g);
            est = ls::fit_with_drift(
                &refs,
                &errors,
                drift,
                ModelScope::Full,
                Weighting::InverseVariance,
            )?;
            for (o, &(i, sign)) in refs.iter_mut().zip(&axial) {
                let corrected = est.cal.apply(&o.stats.mean);
                let cross = corrected.norm_squared() - corrected[i].powi(2);
                o.reference[i] = sign * (g * g - cross).max(0.0).sqrt();
            }
            tilt = hand_tilt(&refs, &axial, reading, drift, g)?;
        }
        Ok((
            est,
            HandHeld {
                tilt_deg: tilt.to_degrees(),
            },
        ))
    };
    Some(run())
}

/// Each observation's axial component and its sign, `None` unless every one is a pose (one
/// axis up).
fn pose_axes(obs: &[Observation], g: f64) -> Option<Vec<(usize, f64)>> {
    obs.iter()
        .map(|o| {
            let i = o.reference.iamax();
            let cross = o.reference.norm_squared() - o.reference[i].powi(2);
            (cross < 1e-12 * g * g && o.reference[i] != 0.0).then(|| (i, o.reference[i].signum()))
        })
        .collect()
}

/// The readings' errors with each pose's reference tilted by `tilt` (1σ about each horizontal
/// axis, radians): `(g tilt)²` on each cross component, `(g tilt²)²` on the axial one.
fn tilted_errors(
    reading: &[MeanError],
    axial: &[(usize, f64)],
    tilt: f64,
    g: f64,
) -> Vec<MeanError> {
    reading
        .iter()
        .zip(axial)
        .map(|(e, &(i, _))| MeanError {
            reading_var: e.reading_var,
            reference_var: Vector3::from_fn(|k, _| {
                if k == i {
                    (g * tilt * tilt).powi(2)
                } else {
                    (g * tilt).powi(2)
                }
            }),
        })
        .collect()
}

/// The fixture's tilt beside the readings' noise, by the method of moments: the `τ ≥ 0` at
/// which the count-weighted fit's residuals, each over its own variance under the error model
/// with a tilt `τ` (`ls::fit_with_drift`'s misfit), average 1 on the three rows; 0 when the
/// noise (and the drift) explain them. The residuals do not depend on `τ`, their variances rise
/// with it, so bisection finds it. Six poses leave the tilt few degrees of freedom (about 4:
/// each row's two cross pairs, less what its offset takes), so the figure is the posterior
/// mean of the variance, `ν/(ν − 2)` times the moment estimate ([`TILT_DOF`]): the 1σ are then
/// the spread of the error itself, not of the error given a lucky tilt estimate (a t-like tail).
fn fixture_tilt(
    obs: &[Observation],
    axial: &[(usize, f64)],
    reading: &[MeanError],
    drift: Option<&ls::Variogram>,
    g: f64,
) -> Result<f64, LsError> {
    let excess = |tilt: f64| -> Result<f64, LsError> {
        let errors = tilted_errors(reading, axial, tilt, g);
        let est = ls::fit_with_drift(obs, &errors, drift, ModelScope::Full, Weighting::Counts)?;
        Ok(est.misfit.sum() - 3.0)
    };
    if excess(0.0)? <= 0.0 {
        return Ok(0.0);
    }
    // A bracket in logarithm: 1e-7 rad (0.00001°) to 0.5 rad.
    let (mut lo, mut hi) = (1e-7f64.ln(), 0.5f64.ln());
    if excess(lo.exp())? <= 0.0 {
        return Ok(0.0);
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if excess(mid.exp())? > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let moment = (0.5 * (lo + hi)).exp();
    Ok(moment * (TILT_DOF / (TILT_DOF - 2.0)).sqrt())
}

/// The degrees of freedom of the tilt's estimate from six poses (see [`fixture_tilt`]): about
/// 4 by the count above, but the count is rough where the noise is not negligible beside the
/// tilt, and a unit whose tilt is read low puts its misalignments far out (a scale mixture has
/// heavy tails). 2.5 keeps every one of 40 simulated units' 960 parameters within 4.5σ at a
/// tilt of 0.02° and 0.2° (`tests/suite/coverage.rs`, both triads: the gyroscope's through the
/// mountings' axes); 3 left one accelerometer misalignment at 5.0σ at 0.2°, 4 one at 4.8σ at
/// 0.02°. The price: on an exact fixture about 78 % of the misalignments fall within 1σ.
const TILT_DOF: f64 = 2.5;

/// The hand-held tilt's 1σ (radians): [`fixture_tilt`] on the references as they stand, at
/// least 0.01°. (The cross residuals' excess over `count − 6` degrees of freedom, as before,
/// read it low: each residual keeps only a third of its pose's variance after six poses fit
/// four parameters a row.)
fn hand_tilt(
    obs: &[Observation],
    axial: &[(usize, f64)],
    reading: &[MeanError],
    drift: Option<&ls::Variogram>,
    g: f64,
) -> Result<f64, LsError> {
    Ok(fixture_tilt(obs, axial, reading, drift, g)?.max(0.01f64.to_radians()))
}

/// What the LS fit says about its error model, worded for the report.
#[derive(Clone, Debug, PartialEq)]
pub enum Note {
    /// Readings quantised coarser than their noise: the rounding does not average away.
    Quantised {
        /// The triad.
        triad: Triad,
        /// The step of each axis.
        step: [Option<f64>; 3],
        /// The largest share of a mean's variance the rounding makes, per axis.
        floor_share: [f64; 3],
    },
    /// Where the segment means' noise came from, when not from the segments alone.
    Source {
        /// The triad.
        triad: Triad,
        /// The source.
        source: NoiseSource,
    },
    /// The poses are not exact: the hand-held reference model was used.
    HandHeld {
        /// The tilt's 1σ, degrees.
        tilt_deg: f64,
        /// χ²/dof of the count-weighted fit, the worst axis.
        misfit: f64,
    },
    /// A fixture's poses tilt more than the noise: the tilt is in every parameter's 1σ.
    FixtureTilt {
        /// The tilt's 1σ, degrees.
        tilt_deg: f64,
    },
    /// The rate table's mountings' axes were read from the accelerometer: the gyroscope's
    /// references use them, and its 1σ carry the accelerometer's.
    MountingAxes {
        /// Mountings read.
        count: usize,
        /// The largest angle between a read axis and its nominal one, degrees.
        worst_off_deg: f64,
    },
}

/// A floor share above this is worth saying.
const FLOOR_NOTE: f64 = 0.1;

impl std::fmt::Display for Note {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Note::Quantised {
                triad,
                step,
                floor_share,
            } => {
                let axes: Vec<String> = (0..3)
                    .filter_map(|j| {
                        let q = step[j]?;
                        (floor_share[j] > FLOOR_NOTE).then(|| {
                            format!(
                                "{} in steps of {q:.3e} {} ({:.0} % of a mean's variance)",
                                crate::calib::core::axis::AXIS_NAMES[j],
                                triad.unit(),
                                100.0 * floor_share[j]
                            )
                        })
                    })
                    .collect();
                write!(
                    f,
                    "{}: readings quantised, {}: the noise is too small to dither the rounding, \
                     so a segment mean keeps up to q/√12 of it; the 1σ include it",
                    triad.name(),
                    axes.join(", ")
                )
            }
            Note::Source { triad, source } => match source {
                NoiseSource::Record => write!(
                    f,
                    "{}: each segment mean's 1σ is from the noise record's Allan curves (white \
                     noise, and the drift between segments)",
                    triad.name()
                ),
                NoiseSource::LongHold { segment, seconds } => write!(
                    f,
                    "{}: each segment mean's 1σ is from the Allan curves of segment {} \
                     ({seconds:.0} s still: white noise, and the drift between segments)",
                    triad.name(),
                    segment + 1
                ),
                NoiseSource::BlockMeans => write!(
                    f,
                    "{}: each segment mean's 1σ is from its own block means (give a noise record, \
                     `--noise noise.json`, for a drifting bias)",
                    triad.name()
                ),
            },
            Note::HandHeld { tilt_deg, misfit } => write!(
                f,
                "accelerometer: the poses are not exact (the segment means scatter {misfit:.0}× \
                 more than the noise explains): fitted as hand-held, each reference tilted by \
                 {tilt_deg:.2}° (1σ, from the cross components), so each scale and offset comes \
                 from its own axis's pair of poses"
            ),
            Note::FixtureTilt { tilt_deg } => write!(
                f,
                "accelerometer: the fixture's poses are tilted by about {tilt_deg:.3}° (1σ, from \
                 the cross components, more than the noise): the tilt is in every parameter's 1σ"
            ),
            Note::MountingAxes {
                count,
                worst_off_deg,
            } => write!(
                f,
                "gyroscope: the table's axis at each of {count} mountings is read from the \
                 accelerometer (at most {worst_off_deg:.3}° from nominal): the misalignments are \
                 relative to the accelerometer's frame, and their 1σ include the \
                 accelerometer's"
            ),
        }
    }
}

/// The LS result with its error model, and what the report should say about it.
#[derive(Clone, Debug)]
pub struct LsOutcome {
    /// The fit, its 1σ from the error model.
    pub estimate: Estimate,
    /// Where the segment means' noise came from, and their quantisation.
    pub summary: NoiseSummary,
    /// The hand-held model, when it was used.
    pub handheld: Option<HandHeld>,
    /// Otherwise, the fixture's tilt (1σ, degrees) in the error model, when the poses show one.
    pub fixture_tilt_deg: Option<f64>,
    /// With a tilt in the error model (either), the 1σ under it of a count-weighted fit that
    /// takes the poses as exact: what RLS and FT do, so their 1σ under the same error model.
    pub counts_std: Option<crate::calib::core::model::Params>,
    /// What the report should say.
    pub notes: Vec<Note>,
}

/// Inputs of [`fit_ls`] besides the observations.
pub struct LsContext<'a> {
    /// The recording.
    pub samples: &'a [Sample],
    /// Its sample rate, Hz.
    pub rate_hz: f64,
    /// The triad fitted.
    pub triad: Triad,
    /// Which parameters are estimated.
    pub scope: ModelScope,
    /// The LS settings (anything but the default keeps the method as written).
    pub settings: ls::LsSettings,
    /// A noise record, if given.
    pub record: Option<&'a NoiseRecord>,
    /// Local gravity, m/s².
    pub gravity: f64,
    /// The gyroscope's rate-table mountings as the accelerometer read them, with the errors
    /// that reading shares among each mounting's steps (`None`: nominal axes, exact).
    pub mountings: Option<(
        &'a crate::calib::estimate::mounting::Mountings,
        &'a ls::SharedErrors,
    )>,
    /// The long holds' Allan curves, shared with the fit's other readers.
    pub holds: &'a HoldCurves,
}

/// The LS fit of one triad with each segment mean's error from the noise model: the plain
/// (count-weighted) estimate with its 1σ from those errors; for accelerometer poses that scatter
/// significantly more than the noise explains, the hand-held model ([`handheld`]). The method
/// as written (`Regressor::Samples`, `NoiseModel::Pooled`) keeps [`ls::fit`] as it is.
pub fn fit_ls(
    obs: &[Observation],
    items: &[(usize, Segment, SegmentStats)],
    cx: &LsContext,
) -> Result<LsOutcome, LsError> {
    let (errors, variogram, summary) = segment_errors(
        cx.samples,
        cx.rate_hz,
        items,
        cx.triad,
        cx.record.map(|r| r.of(cx.triad)),
        cx.holds,
    );
    let mut notes = Vec::new();
    if cx.settings != ls::LsSettings::default() {
        let estimate = ls::fit(obs, cx.scope, cx.settings)?;
        return Ok(LsOutcome {
            estimate,
            summary,
            handheld: None,
            fixture_tilt_deg: None,
            counts_std: None,
            notes,
        });
    }
    let mut estimate = ls::fit_with_drift(
        obs,
        &errors,
        variogram.as_ref(),
        cx.scope,
        Weighting::Counts,
    )?;
    let dof = obs.len().saturating_sub(4);
    let worst = estimate.misfit.max();
    let scattered = dof > 0 && worst * dof as f64 > ls::chi2_q99(dof) && worst > HANDHELD_MISFIT;
    let mut hand = None;
    let mut fixture_tilt_deg = None;
    let mut counts_std = None;
    let poses = (cx.triad == Triad::Accelerometer && cx.scope == ModelScope::Full)
        .then(|| pose_axes(obs, cx.gravity))
        .flatten();
    if let Some(axial) = poses {
        if scattered {
            if let Some(Ok((est, h))) = handheld(obs, &errors, variogram.as_ref(), cx.gravity) {
                let tilted = tilted_errors(&errors, &axial, h.tilt_deg.to_radians(), cx.gravity);
                let counted = ls::fit_with_drift(
                    obs,
                    &tilted,
                    variogram.as_ref(),
                    cx.scope,
                    Weighting::Counts,
                )?;
                counts_std = Some(counted.std);
                estimate = est;
                notes.push(Note::HandHeld {
                    tilt_deg: h.tilt_deg,
                    misfit: worst,
                });
                hand = Some(h);
            }
        }
        if hand.is_none() {
            // A fixture tilts too, a little: at every level its tilt is in the error model of
            // every parameter, not only in the axis whose scatter happened to show it.
            let drift = variogram.as_ref();
            if let Some((tilted, tilt)) = fixture_fit(obs, &axial, &errors, drift, cx, &mut notes)?
            {
                estimate = tilted;
                fixture_tilt_deg = Some(tilt.to_degrees());
                counts_std = Some(estimate.std);
            }
        }
    }
    if let Some((read, shared)) = cx.mountings.filter(|(m, _)| !m.axes.is_empty()) {
        estimate = ls::fit_with_shared(
            obs,
            &errors,
            variogram.as_ref(),
            Some(shared),
            cx.scope,
            Weighting::Counts,
        )?;
        counts_std = Some(estimate.std);
        notes.push(Note::MountingAxes {
            count: read.axes.len(),
            worst_off_deg: read.worst_off_deg(),
        });
    }
    notes.extend(noise_notes(cx.triad, &summary));
    Ok(LsOutcome {
        estimate,
        summary,
        handheld: hand,
        fixture_tilt_deg,
        counts_std,
        notes,
    })
}

/// The fixture's own tilt, estimated from the poses' cross components, in the error model: the
/// fit with it and the tilt (rad), or `None` when the poses show none. Noted when the tilt
/// exceeds the noisiest reading's own scatter.
fn fixture_fit(
    obs: &[Observation],
    axial: &[(usize, f64)],
    errors: &[MeanError],
    drift: Option<&ls::Variogram>,
    cx: &LsContext,
    notes: &mut Vec<Note>,
) -> Result<Option<(ls::Estimate, f64)>, LsError> {
    let tilt = fixture_tilt(obs, axial, errors, drift, cx.gravity)?;
    if tilt <= 0.0 {
        return Ok(None);
    }
    let tilted = tilted_errors(errors, axial, tilt, cx.gravity);
    let estimate = ls::fit_with_drift(obs, &tilted, drift, cx.scope, Weighting::Counts)?;
    let noisiest = errors
        .iter()
        .map(|e| e.reading_var.max())
        .fold(0.0, f64::max);
    if (cx.gravity * tilt).powi(2) > noisiest {
        notes.push(Note::FixtureTilt {
            tilt_deg: tilt.to_degrees(),
        });
    }
    Ok(Some((estimate, tilt)))
}

/// What the noise model behind the 1σ needs said: where it came from when not the segments'
/// block means, and a quantisation floor that dominates an axis.
fn noise_notes(triad: Triad, summary: &NoiseSummary) -> Vec<Note> {
    let mut out = Vec::new();
    if summary.source != NoiseSource::BlockMeans {
        out.push(Note::Source {
            triad,
            source: summary.source,
        });
    }
    if summary.floor_share.iter().any(|s| *s > FLOOR_NOTE) {
        out.push(Note::Quantised {
            triad,
            step: summary.step,
            floor_share: summary.floor_share,
        });
    }
    out
}

/// A noise model read from an Allan curve: white noise plus a sum of Gauss–Markov processes
/// with correlation times three to a decade from the curve's shortest τ to a hundred times its
/// longest (a sum of those stands for bias instability; the longest for a random walk), fitted
/// with non-negative weights to the curve's variances in relative terms. It gives what the curve
/// alone cannot: the variance of the difference of two segment means any time apart.
#[derive(Clone, Debug, PartialEq)]
pub struct DriftModel {
    /// White noise N² (per-second variance density), per axis.
    pub white: [f64; 3],
    /// `(τc, σ²)` of each Gauss–Markov term, per axis.
    pub markov: [Vec<(f64, f64)>; 3],
}

/// Allan variance of a unit Gauss–Markov process at `tau`, correlation time `tc`.
fn gm_allan(tau: f64, tc: f64) -> f64 {
    let r = tau / tc;
    if r < 1e-3 {
        // The closed form cancels; its series.
        return 2.0 / 3.0 * r - r * r / 2.0;
    }
    (2.0 * r - 3.0 + 4.0 * (-r).exp() - (-2.0 * r).exp()) / (r * r)
}

/// Structure function `E[(x(t+u) − x(t))²]` of the integral `x` of a unit Gauss–Markov process.
fn gm_structure(u: f64, tc: f64) -> f64 {
    let r = u / tc;
    let core = if r < 1e-4 {
        r * r / 2.0 - r * r * r / 6.0
    } else {
        r + (-r).exp_m1()
    };
    2.0 * tc * tc * core
}

impl DriftModel {
    /// The fit of one triad's curves; `None` for an empty curve.
    pub fn from_curve(curve: &AllanCurve) -> Option<DriftModel> {
        let taus: Vec<f64> = curve.tau_s.iter().copied().filter(|t| *t > 0.0).collect();
        let (lo, hi) = (*taus.first()?, *taus.last()?);
        // Correlation times the curve can tell apart (up to its longest τ), and one far beyond
        // it for whatever still rises at the curve's end: a curve cannot say whether that
        // levels off past its reach, so the drift between segments further apart than it is
        // extrapolated as a random walk, not as a bias that settles (the conservative reading).
        let mut tcs = Vec::new();
        let mut tc = lo;
        while tc <= hi {
            tcs.push(tc);
            tc *= 10f64.powf(1.0 / 3.0);
        }
        tcs.push(100.0 * hi);
        let mut white = [0.0; 3];
        let mut markov: [Vec<(f64, f64)>; 3] = Default::default();
        for j in 0..3 {
            let pts: Vec<(f64, f64)> = curve
                .tau_s
                .iter()
                .zip(&curve.adev[j])
                .filter(|(t, a)| **t > 0.0 && **a > 0.0)
                .map(|(t, a)| (*t, a * a))
                .collect();
            if pts.is_empty() {
                continue;
            }
            // Relative residuals, each point weighted by √(clusters): the long-τ points have few.
            let rows: Vec<(Vec<f64>, f64)> = pts
                .iter()
                .map(|&(t, v)| {
                    let w = (hi / t).sqrt() / v;
                    let mut basis = vec![w / t];
                    basis.extend(tcs.iter().map(|&c| w * gm_allan(t, c)));
                    (basis, w * v)
                })
                .collect();
            let x = nnls(&rows, tcs.len() + 1);
            white[j] = x[0];
            markov[j] = tcs.iter().zip(&x[1..]).map(|(c, s)| (*c, *s)).collect();
        }
        Some(DriftModel { white, markov })
    }

    /// The model's Allan variance of `axis` at `tau`.
    pub fn allan(&self, axis: usize, tau: f64) -> f64 {
        self.white[axis] / tau
            + self.markov[axis]
                .iter()
                .map(|(c, s)| s * gm_allan(tau, *c))
                .sum::<f64>()
    }

    /// `E[(ε_k − ε_l)²]` of the Gauss–Markov part of the means over `[a0, a1]` and `[b0, b1]`
    /// (seconds): the four-point combination of the integral's structure function.
    fn between(&self, axis: usize, a: (f64, f64), b: (f64, f64)) -> f64 {
        let (ta, tb) = ((a.1 - a.0).max(1e-12), (b.1 - b.0).max(1e-12));
        let pts = [
            (a.1, 1.0 / ta),
            (a.0, -1.0 / ta),
            (b.1, -1.0 / tb),
            (b.0, 1.0 / tb),
        ];
        let s = |u: f64| {
            self.markov[axis]
                .iter()
                .map(|(c, v)| v * gm_structure(u, *c))
                .sum::<f64>()
        };
        let mut total = 0.0;
        for (ti, ci) in pts {
            for (tj, cj) in pts {
                total += ci * cj * s((ti - tj).abs());
            }
        }
        (-0.5 * total).max(0.0)
    }

    /// The variogram of the segments `spans` (seconds) on each axis.
    pub fn variogram(&self, spans: &[(f64, f64)]) -> ls::Variogram {
        std::array::from_fn(|j| {
            nalgebra::DMatrix::from_fn(spans.len(), spans.len(), |k, l| {
                if k == l {
                    0.0
                } else {
                    self.between(j, spans[k], spans[l])
                }
            })
        })
    }
}

/// Non-negative least squares `min |A x − b|², x ≥ 0` by cyclic coordinate descent on the
/// normal equations (a few dozen unknowns, well within a millisecond).
fn nnls(rows: &[(Vec<f64>, f64)], n: usize) -> Vec<f64> {
    let mut q = vec![vec![0.0; n]; n];
    let mut c = vec![0.0; n];
    for (a, b) in rows {
        for i in 0..n {
            c[i] += a[i] * b;
            for k in 0..n {
                q[i][k] += a[i] * a[k];
            }
        }
    }
    let mut x = vec![0.0; n];
    for _ in 0..5000 {
        let mut change = 0.0f64;
        for i in 0..n {
            if q[i][i] <= 0.0 {
                continue;
            }
            let grad: f64 = (0..n).map(|k| q[i][k] * x[k]).sum::<f64>() - c[i];
            let new = (x[i] - grad / q[i][i]).max(0.0);
            change = change.max((new - x[i]).abs() * q[i][i].sqrt());
            x[i] = new;
        }
        if change < 1e-13 {
            break;
        }
    }
    x
}

#[cfg(test)]
#[path = "tests_uncertainty.rs"]
mod tests;
