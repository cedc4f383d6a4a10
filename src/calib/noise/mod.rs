//! A channel's noise figures from its Allan deviation: white-noise density N, bias instability
//! B and rate random walk K, each with a 95 % interval and the cluster times it was read from.
//!
//! Conventions (IEEE Std 952 and 1293, and Kalibr's): σ²(τ) = N²/τ + (2 ln 2/π) B² + K²τ/3, so
//! N is the curve's −½ line read at τ = 1 s, K its +½ line read at τ = 3 s and B the flat
//! minimum divided by √(2 ln 2/π) = 0.664. N and K are then continuous-time (two-sided)
//! densities: a discrete sample has σ = N √rate, a bias step σ = K √(1/rate), as Kalibr wants.
//! A datasheet's one-sided density is N √2.
//!
//! How the regions are found: the three-term model above is fitted to the whole curve
//! (least squares in relative variance, each point weighted by its degrees of freedom, the
//! coefficients kept non-negative). A term's region is where it makes at least [`SHARE`] of the
//! fitted variance. Each figure is then the fixed-slope line through its region's points, each
//! point first cleared of the other terms' fitted part, so the edges of a region do not bias
//! it. The 95 % interval is a χ² interval whose degrees of freedom bound the line's scatter
//! whatever the correlation between its points (see `line`), with each point's edf that of the
//! term's own noise type (white for N, random walk for K, flicker for B).

pub mod allan;
pub mod spectra;
pub mod still_span;

use crate::calib::noise::allan::{edf, interval, AllanPoint, NoiseType};
use nalgebra::{DMatrix, DVector};
use thiserror::Error;

/// A term's region: where it makes at least this share of the fitted Allan variance.
pub const SHARE: f64 = 0.7;

/// √(2 ln 2 / π): the flat floor of flicker noise's Allan deviation per unit B.
pub const FLICKER_FLOOR: f64 = 0.664;

/// A figure read off the curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Figure {
    /// The value, SI (per √Hz for densities).
    pub value: f64,
    /// Its 95 % interval.
    pub ci95: [f64; 2],
    /// The cluster times the figure was read from, seconds: first and last.
    pub tau_s: [f64; 2],
    /// How many points of the curve lie in that range.
    pub points: usize,
}

/// Why a figure could not be read.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum NoFigure {
    /// The curve does not rise at its longest cluster times: the record is too short for K (or
    /// the sensor's random walk too small to show in it). What the last point does say is an
    /// upper bound: the walk makes at most all of the variance there.
    #[error("the curve does not rise as τ^½ up to τ = {longest_tau_s:.4} s (a tenth of the record): K ≤ {upper_95:.4e} (95 % upper bound, from that point); record longer to read K")]
    TooShortForRandomWalk {
        /// The longest cluster time of the curve.
        longest_tau_s: f64,
        /// The one-sided 95 % upper bound on K from the last point, SI.
        upper_95: f64,
    },
    /// No cluster time where the curve falls as τ^−½ (white noise hidden, e.g. by
    /// quantisation or a filter).
    #[error(
        "the curve never falls as τ^−½ (from τ = {shortest_tau_s:.4} s): no white-noise region"
    )]
    NoWhiteRegion {
        /// The shortest cluster time of the curve.
        shortest_tau_s: f64,
    },
}

/// Why a channel cannot be characterised at all.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum NoiseError {
    /// The curve has fewer than three points (the record holds under
    /// [`MIN_SAMPLES_FOR_FIGURES`] samples).
    #[error("{}", too_few(*.points, *.rate_hz))]
    TooFewPoints {
        /// The points the curve has.
        points: usize,
        /// The sample rate, Hz (from the curve), to say the duration needed.
        rate_hz: f64,
    },
    /// The curve is zero (a constant channel): there is no noise to fit.
    #[error("the channel is constant: its Allan deviation is zero")]
    Constant,
}

/// The fewest samples whose curve has the three points the figures need (cluster sizes 1, 2
/// and 3, each at most a tenth of the record).
pub const MIN_SAMPLES_FOR_FIGURES: usize = 30;

fn too_few(points: usize, rate_hz: f64) -> String {
    let need = MIN_SAMPLES_FOR_FIGURES;
    let at = if rate_hz.is_finite() && rate_hz > 0.0 {
        format!(" ({:.3} s at {rate_hz:.6} Hz)", need as f64 / rate_hz)
    } else {
        String::new()
    };
    format!(
        "the Allan curve has {points} point(s): at least 3 are needed, from a still record of at least {need} samples{at}; a useful N needs about a minute, K an hour or more"
    )
}

/// How many of the curve's last points K is read from when the walk does not dominate them.
pub const TAIL_POINTS: usize = 4;
/// The tail rises (K is read from it) when its log-log slope is at least this.
pub const TAIL_RISE: f64 = 0.15;

/// One channel's figures.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelNoise {
    /// White-noise density N (m/s²/√Hz or rad/s/√Hz), σ at τ = 1 s on the −½ line.
    pub white: Result<Figure, NoFigure>,
    /// Bias instability B (m/s² or rad/s): the curve's minimum / 0.664.
    pub bias_instability: Figure,
    /// True when the minimum is the longest cluster time: the curve is still falling, and B
    /// is only an upper bound.
    pub bias_at_longest: bool,
    /// Rate random walk K (m/s³/√Hz or rad/s²/√Hz), σ at τ = 3 s on the +½ line.
    pub random_walk: Result<Figure, NoFigure>,
    /// True when K was read from the curve's last points, which rise but where the walk does
    /// not yet dominate the fitted model: its interval then spans what the other terms may
    /// take of them.
    pub random_walk_from_tail: bool,
}

/// The three figures of one channel's curve.
pub fn characterise(curve: &[AllanPoint]) -> Result<ChannelNoise, NoiseError> {
    if curve.len() < 3 {
        let rate_hz = curve.first().map_or(f64::NAN, |p| p.m as f64 / p.tau_s);
        return Err(NoiseError::TooFewPoints {
            points: curve.len(),
            rate_hz,
        });
    }
    if curve.iter().any(|p| p.adev <= 0.0) {
        return Err(NoiseError::Constant);
    }
    let model = fit_model(curve);
    let white = line(curve, &model, Term::White).ok_or(NoFigure::NoWhiteRegion {
        shortest_tau_s: curve[0].tau_s,
    });
    let (random_walk, random_walk_from_tail) = match line(curve, &model, Term::Walk) {
        Some(f) => (Ok(f), false),
        None => match tail_walk(curve) {
            Ok(f) => (Ok(f), true),
            Err(e) => (Err(e), false),
        },
    };
    let (k, min) = curve
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.adev.total_cmp(&b.1.adev))
        .map(|(k, p)| (k, *p))
        .unwrap_or((0, curve[0]));
    let [lo, hi] = interval(
        min.adev / FLICKER_FLOOR,
        edf(min.samples + 1, min.m, NoiseType::Flicker),
    );
    let bias_instability = Figure {
        value: min.adev / FLICKER_FLOOR,
        ci95: [lo, hi],
        tau_s: [min.tau_s, min.tau_s],
        points: 1,
    };
    Ok(ChannelNoise {
        white,
        bias_instability,
        bias_at_longest: k == curve.len() - 1,
        random_walk,
        random_walk_from_tail,
    })
}

/// K from the curve's last [`TAIL_POINTS`] points when no region of the model is the walk's:
/// read where they rise (slope `s` ≥ [`TAIL_RISE`]), else the last point's upper bound.
///
/// A rising tail is mostly walk, but how much is not known: with the rest white the walk's
/// share of the variance is `s + ½` (the slope of `W/τ + Cτ`), with the rest flat it is `2s`,
/// and at most it is all. The value takes `s + ½`; the 95 % interval runs from the `2s` share
/// at the χ² interval's low end to the whole at its high end. Where the tail does not rise,
/// the walk makes at most all of the last point's variance, `K²τ/3 ≤ σ²(τ)`: with the one-sided
/// χ² bound on that point, a 95 % upper bound.
fn tail_walk(curve: &[AllanPoint]) -> Result<Figure, NoFigure> {
    let last = curve[curve.len() - 1];
    let dof = |p: &AllanPoint| edf(p.samples + 1, p.m, NoiseType::RandomWalk);
    let tail = &curve[curve.len().saturating_sub(TAIL_POINTS)..];
    let taus: Vec<f64> = tail.iter().map(|p| p.tau_s).collect();
    let adev: Vec<f64> = tail.iter().map(|p| p.adev).collect();
    let slope = crate::calib::noise::allan::log_slope(&taus, &adev).unwrap_or(f64::NEG_INFINITY);
    if tail.len() < 3 || slope < TAIL_RISE {
        let e = dof(&last);
        let upper = last.adev
            * (3.0 / last.tau_s).sqrt()
            * (e / crate::calib::noise::allan::chi2_quantile(0.05, e)).sqrt();
        return Err(NoFigure::TooShortForRandomWalk {
            longest_tau_s: last.tau_s,
            upper_95: upper,
        });
    }
    let at = |share: f64| -> f64 {
        let (mut sum, mut weight) = (0.0, 0.0);
        for p in tail {
            sum += dof(p) * (p.adev * share.sqrt() * (3.0 / p.tau_s).sqrt()).ln();
            weight += dof(p);
        }
        (sum / weight).exp()
    };
    let weight: f64 = tail.iter().map(dof).sum();
    let sd_bound: f64 = tail
        .iter()
        .map(|p| dof(p) / (2.0 * dof(p)).sqrt())
        .sum::<f64>()
        / weight;
    let [lo, hi] = interval(1.0, 1.0 / (2.0 * sd_bound * sd_bound));
    Ok(Figure {
        value: at((slope + 0.5).min(1.0)),
        ci95: [at((2.0 * slope).min(1.0)) * lo, at(1.0) * hi],
        tau_s: [tail[0].tau_s, last.tau_s],
        points: tail.len(),
    })
}

/// The fitted Allan variance model: `white/τ + flat + walk·τ` (so N² = white, K² = 3 walk).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Model {
    /// N², per second.
    pub white: f64,
    /// The flat term, (2 ln 2/π) B².
    pub flat: f64,
    /// K²/3, per second³.
    pub walk: f64,
}

#[derive(Clone, Copy, PartialEq)]
enum Term {
    White,
    Walk,
}

impl Model {
    fn parts(&self, tau: f64) -> [f64; 3] {
        [self.white / tau, self.flat, self.walk * tau]
    }

    fn total(&self, tau: f64) -> f64 {
        self.parts(tau).iter().sum()
    }
}

/// The non-negative least-squares fit of the model to the curve's variances, in relative
/// terms weighted by each point's edf (the variance of σ̂²/σ² is 2/edf): every subset of the
/// three terms is solved and the best all-non-negative one kept (seven small solves).
pub fn fit_model(curve: &[AllanPoint]) -> Model {
    let mut best: Option<(f64, Model)> = None;
    for mask in 1u8..8 {
        let Some(m) = solve_subset(curve, mask) else {
            continue;
        };
        let cost: f64 = curve
            .iter()
            .map(|p| p.edf * (m.total(p.tau_s) / p.adev.powi(2) - 1.0).powi(2))
            .sum();
        if best.is_none_or(|(c, _)| cost < c) {
            best = Some((cost, m));
        }
    }
    best.map_or(
        Model {
            white: 0.0,
            flat: 0.0,
            walk: 0.0,
        },
        |(_, m)| m,
    )
}

fn solve_subset(curve: &[AllanPoint], mask: u8) -> Option<Model> {
    let cols: Vec<usize> = (0..3).filter(|i| mask & (1 << i) != 0).collect();
    let basis = |tau: f64, i: usize| [1.0 / tau, 1.0, tau][i];
    let a = DMatrix::from_fn(curve.len(), cols.len(), |r, c| {
        let p = &curve[r];
        p.edf.sqrt() * basis(p.tau_s, cols[c]) / p.adev.powi(2)
    });
    let b = DVector::from_fn(curve.len(), |r, _| curve[r].edf.sqrt());
    let x = a.svd(true, true).solve(&b, 1e-14).ok()?;
    if x.iter().any(|v| !v.is_finite() || *v < 0.0) {
        return None;
    }
    let mut c = [0.0; 3];
    for (k, &i) in cols.iter().enumerate() {
        c[i] = x[k];
    }
    Some(Model {
        white: c[0],
        flat: c[1],
        walk: c[2],
    })
}

/// The fixed-slope line of one term through the points where it dominates, read at its
/// reference τ (1 s for white noise, 3 s for the random walk); `None` without such points.
fn line(curve: &[AllanPoint], model: &Model, term: Term) -> Option<Figure> {
    let (index, tau_ref, slope, noise) = match term {
        Term::White => (0, 1.0, -0.5, NoiseType::White),
        Term::Walk => (2, 3.0, 0.5, NoiseType::RandomWalk),
    };
    // The term's own share of a point varies with the term's noise type, whatever dominates
    // the curve there: its degrees of freedom are those of that type.
    let dof = |p: &AllanPoint| edf(p.samples + 1, p.m, noise);
    // Each point in the region, cleared of the other terms: (τ, its share, the point).
    let region: Vec<(f64, &AllanPoint)> = curve
        .iter()
        .filter_map(|p| {
            let share = model.parts(p.tau_s)[index] / model.total(p.tau_s);
            (share >= SHARE).then_some((share, p))
        })
        .collect();
    if region.is_empty() {
        return None;
    }
    // Weighted mean of log(value at τ_ref) over the region, weights = edf.
    let (mut sum, mut weight) = (0.0, 0.0);
    for (share, p) in &region {
        let own = p.adev * share.sqrt();
        let at_ref = own * (tau_ref / p.tau_s).powf(slope);
        sum += dof(p) * at_ref.ln();
        weight += dof(p);
    }
    let value = (sum / weight).exp();
    // The points share most of their data, so their errors are correlated in ways the edf
    // formulas do not give. Whatever the correlation, the standard deviation of a weighted mean
    // is at most the weighted mean of the standard deviations (Minkowski); with sd(ln σ̂) ≈
    // 1/√(2 edf) that bound is an effective edf for the line's χ² interval.
    let sd_bound: f64 = region
        .iter()
        .map(|(_, p)| dof(p) / (2.0 * dof(p)).sqrt())
        .sum::<f64>()
        / weight;
    let [lo, hi] = interval(1.0, 1.0 / (2.0 * sd_bound * sd_bound));
    Some(Figure {
        value,
        ci95: [value * lo, value * hi],
        tau_s: [region[0].1.tau_s, region[region.len() - 1].1.tau_s],
        points: region.len(),
    })
}

/// Which triad a channel belongs to: it decides the datasheet units.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sensor {
    /// Accelerometer (SI: m/s²).
    Accelerometer,
    /// Gyroscope (SI: rad/s).
    Gyroscope,
}

/// The three figures a channel gives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// N.
    NoiseDensity,
    /// B.
    BiasInstability,
    /// K.
    RandomWalk,
}

/// Standard gravity, for µg.
const G0: f64 = 9.806_65;

impl Sensor {
    /// The SI unit of a figure.
    pub fn si_unit(self, q: Quantity) -> &'static str {
        match (self, q) {
            (Sensor::Accelerometer, Quantity::NoiseDensity) => "m/s²/√Hz",
            (Sensor::Accelerometer, Quantity::BiasInstability) => "m/s²",
            (Sensor::Accelerometer, Quantity::RandomWalk) => "m/s³/√Hz",
            (Sensor::Gyroscope, Quantity::NoiseDensity) => "rad/s/√Hz",
            (Sensor::Gyroscope, Quantity::BiasInstability) => "rad/s",
            (Sensor::Gyroscope, Quantity::RandomWalk) => "rad/s²/√Hz",
        }
    }

    /// A figure in datasheet units, and their name: µg/√Hz, µg, µg/√s for an accelerometer;
    /// °/√h (angle random walk), °/h, °/h/√h for a gyroscope.
    pub fn datasheet(self, q: Quantity, si: f64) -> (f64, &'static str) {
        let deg = 180.0 / std::f64::consts::PI;
        match (self, q) {
            (Sensor::Accelerometer, Quantity::NoiseDensity) => (si / G0 * 1e6, "µg/√Hz"),
            (Sensor::Accelerometer, Quantity::BiasInstability) => (si / G0 * 1e6, "µg"),
            (Sensor::Accelerometer, Quantity::RandomWalk) => (si / G0 * 1e6, "µg/√s"),
            // rad/s/√Hz = rad/√s; ×60 for √h.
            (Sensor::Gyroscope, Quantity::NoiseDensity) => (si * deg * 60.0, "°/√h"),
            (Sensor::Gyroscope, Quantity::BiasInstability) => (si * deg * 3600.0, "°/h"),
            // rad/s²/√Hz = rad/s/√s; ×3600 for /h, ×60 for √h.
            (Sensor::Gyroscope, Quantity::RandomWalk) => (si * deg * 3600.0 * 60.0, "°/h/√h"),
        }
    }
}

/// Why one channel of a recording cannot be characterised.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum ChannelError {
    /// The Allan deviation cannot be computed.
    #[error(transparent)]
    Allan(#[from] crate::calib::noise::allan::AllanError),
    /// The curve gives no figures.
    #[error(transparent)]
    Noise(#[from] NoiseError),
}

/// The six channels' names, accelerometer x y z then gyroscope x y z.
pub const CHANNELS: [&str; 6] = ["ax", "ay", "az", "gx", "gy", "gz"];

/// Channel `ch` (0–2 accelerometer x y z, 3–5 gyroscope) of `samples`: its Allan curve and
/// figures. Each channel is independent, so callers may run the six on threads.
pub fn channel(
    samples: &[crate::calib::core::samples::Sample],
    rate_hz: f64,
    ch: usize,
) -> Result<(Vec<AllanPoint>, ChannelNoise), ChannelError> {
    let y: Vec<f64> = samples
        .iter()
        .map(|s| {
            if ch < 3 {
                s.accel[ch % 3]
            } else {
                s.gyro[ch % 3]
            }
        })
        .collect();
    let curve = crate::calib::noise::allan::allan_deviation(&y, rate_hz)?;
    let figures = characterise(&curve)?;
    Ok((curve, figures))
}

/// A noise record and a session apart by more than this factor in Allan deviation, at the same
/// cluster time, are not of one unit held still (the estimates of one unit agree to tens of
/// per cent).
pub const AGREE_FACTOR: f64 = 3.0;

/// Where a noise record and a session's own still segments disagree.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contradiction {
    /// The triad.
    pub sensor: Sensor,
    /// The axis, 0–2.
    pub axis: usize,
    /// The cluster time compared, seconds.
    pub tau_s: f64,
    /// The record's Allan deviation there.
    pub record: f64,
    /// The session's, pooled over its still segments.
    pub session: f64,
}

/// The record's curves against the Allan deviation the session's still segments show, at the
/// record's cluster time nearest 0.1 s that the segments hold eight times over: every axis
/// apart by more than [`AGREE_FACTOR`]. Nothing is compared without still segments.
pub fn contradictions(
    samples: &[crate::calib::core::samples::Sample],
    rate_hz: f64,
    segments: &[crate::calib::plan::segments::Segment],
    record: &crate::calib::estimate::uncertainty::NoiseRecord,
) -> Vec<Contradiction> {
    use crate::calib::core::model::Triad;
    let still: Vec<&crate::calib::plan::segments::Segment> =
        segments.iter().filter(|s| s.kind.is_pose()).collect();
    let mut lens: Vec<usize> = still.iter().map(|s| s.len()).collect();
    lens.sort_unstable();
    let Some(&median) = lens.get(lens.len() / 2) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for (triad, sensor) in [
        (Triad::Accelerometer, Sensor::Accelerometer),
        (Triad::Gyroscope, Sensor::Gyroscope),
    ] {
        let curve = record.of(triad);
        // A cluster time both hold: whole samples at this rate, at most an eighth of a segment.
        let pick = curve
            .tau_s
            .iter()
            .enumerate()
            .filter_map(|(k, &tau)| {
                let m = (tau * rate_hz).round() as usize;
                let exact = m >= 1 && ((m as f64 / rate_hz) / tau - 1.0).abs() < 0.1;
                (exact && 8 * m <= median).then_some((k, m, tau))
            })
            .min_by(|a, b| (a.2 / 0.1).ln().abs().total_cmp(&(b.2 / 0.1).ln().abs()));
        let Some((k, m, tau)) = pick else {
            continue;
        };
        for axis in 0..3 {
            let (mut var, mut weight) = (0.0, 0.0);
            for seg in still.iter().filter(|s| s.len() >= 4 * m) {
                let y: Vec<f64> = samples[seg.start..seg.end]
                    .iter()
                    .map(|s| s.reading(triad)[axis])
                    .collect();
                if let Ok(p) = crate::calib::noise::allan::allan_deviation_at(&y, rate_hz, &[m]) {
                    let w = (y.len() - 2 * m) as f64;
                    var += w * p[0].adev * p[0].adev;
                    weight += w;
                }
            }
            let Some(&rec) = curve.adev[axis].get(k) else {
                continue;
            };
            if weight <= 0.0 || rec.is_nan() || rec <= 0.0 {
                continue;
            }
            let session = (var / weight).sqrt();
            let ratio = session / rec;
            if !(1.0 / AGREE_FACTOR..=AGREE_FACTOR).contains(&ratio) {
                out.push(Contradiction {
                    sensor,
                    axis,
                    tau_s: tau,
                    record: rec,
                    session,
                });
            }
        }
    }
    out
}

/// The fitted model's Allan deviation at `tau_s` (for drawing the fit over the curve).
pub fn model_adev(model: &Model, tau_s: f64) -> f64 {
    model.total(tau_s).max(0.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::noise::allan::{edf, NoiseType};

    /// A noiseless curve of the three-term model, with white-noise edf for 10⁶ samples at 100 Hz.
    fn model_curve(n2: f64, flat: f64, k2: f64) -> Vec<AllanPoint> {
        let rate = 100.0;
        crate::calib::noise::allan::cluster_sizes(1_000_000, 10)
            .into_iter()
            .map(|m| {
                let tau = m as f64 / rate;
                let adev = (n2 / tau + flat + k2 * tau / 3.0).sqrt();
                let e = edf(1_000_001, m, NoiseType::White);
                AllanPoint {
                    m,
                    samples: 1_000_000,
                    tau_s: tau,
                    adev,
                    edf: e,
                    noise: NoiseType::White,
                    ci95: interval(adev, e),
                }
            })
            .collect()
    }

    #[test]
    fn an_exact_curve_gives_back_its_figures() {
        let (n, b, k) = (2e-3, 1e-4, 5e-5);
        let flat = b * b * FLICKER_FLOOR * FLICKER_FLOOR;
        let c = characterise(&model_curve(n * n, flat, k * k)).unwrap();
        let white = c.white.unwrap();
        let walk = c.random_walk.unwrap();
        assert!((white.value / n - 1.0).abs() < 1e-6, "{white:?}");
        assert!((walk.value / k - 1.0).abs() < 1e-6, "{walk:?}");
        assert!(white.tau_s[1] < walk.tau_s[0]);
        assert!(white.ci95[0] < n && n < white.ci95[1]);
        // The minimum of a sum of three terms lies above B·0.664: B is an upper bound.
        assert!(c.bias_instability.value > b);
    }

    #[test]
    fn white_noise_alone_has_no_random_walk() {
        let c = characterise(&model_curve(1e-6, 0.0, 0.0)).unwrap();
        assert!((c.white.unwrap().value / 1e-3 - 1.0).abs() < 1e-9);
        match c.random_walk {
            // The last point alone: σ = 1e-3/√1000 at τ = 1000 s bounds K by σ·√(3/τ), widened
            // by its one-sided χ² bound.
            Err(NoFigure::TooShortForRandomWalk {
                longest_tau_s,
                upper_95,
            }) => {
                assert_eq!(longest_tau_s, 1000.0);
                let plain = 1e-3 / 1000f64.sqrt() * (3.0 / 1000f64).sqrt();
                assert!(
                    upper_95 > plain && upper_95 < 3.0 * plain,
                    "{upper_95} {plain}"
                );
            }
            other => panic!("{other:?}"),
        }
        assert!(c.bias_at_longest);
    }

    #[test]
    fn degenerate_curves_are_typed_errors() {
        let c = model_curve(1e-6, 0.0, 0.0);
        let e = characterise(&c[..2]).unwrap_err();
        assert!(
            matches!(e, NoiseError::TooFewPoints { points: 2, .. }),
            "{e:?}"
        );
        // The curve's rate is 100 Hz: 30 samples are 0.3 s.
        assert!(
            e.to_string()
                .contains("at least 30 samples (0.300 s at 100"),
            "{e}"
        );
        let zero: Vec<AllanPoint> = c.iter().map(|p| AllanPoint { adev: 0.0, ..*p }).collect();
        assert_eq!(characterise(&zero), Err(NoiseError::Constant));
    }

    #[test]
    fn datasheet_units() {
        let (v, u) = Sensor::Gyroscope.datasheet(Quantity::NoiseDensity, 1f64.to_radians() / 60.0);
        assert!((v - 1.0).abs() < 1e-12 && u == "°/√h");
        let (v, _) =
            Sensor::Gyroscope.datasheet(Quantity::BiasInstability, 1f64.to_radians() / 3600.0);
        assert!((v - 1.0).abs() < 1e-12);
        let (v, u) = Sensor::Accelerometer.datasheet(Quantity::NoiseDensity, 9.806_65e-6);
        assert!((v - 1.0).abs() < 1e-12 && u == "µg/√Hz");
    }
}
