//! Overlapping Allan deviation of a rate signal (one channel: an accelerometer or gyroscope
//! axis, held still), at log-spaced cluster times, each point with its 95 % interval.
//!
//! The estimator is allantools' `oadev` with `data_type="freq"`: the samples `y` are read as
//! the increments of a phase `x` (`x₀ = 0`, `x_{k+1} = x_k + y_k/rate`), and for a cluster of
//! `m` samples
//!
//! ```text
//! σ²(m/rate) = Σᵢ (x_{i+2m} − 2x_{i+m} + x_i)² / (2 (N − 2m) (m/rate)²),   N = n + 1 phase points
//! ```
//!
//! which is the mean square difference of adjacent `m`-sample means, halved, over every start.
//! The phase is a prefix sum of the samples, so each cluster time costs O(n).

use thiserror::Error;

/// One point of the curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AllanPoint {
    /// Samples per cluster.
    pub m: usize,
    /// Samples in the record (for the edf of another noise type at this point).
    pub samples: usize,
    /// Cluster time, seconds (`m / rate`).
    pub tau_s: f64,
    /// Overlapping Allan deviation, in the unit of the samples.
    pub adev: f64,
    /// Equivalent degrees of freedom of the variance estimate.
    pub edf: f64,
    /// The noise the curve's local slope says dominates here (it picks the edf formula).
    pub noise: NoiseType,
    /// 95 % confidence interval of `adev`, `[low, high]`.
    pub ci95: [f64; 2],
}

/// The power-law rate noises an Allan curve tells apart by its slope.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoiseType {
    /// White rate noise: slope −½ (angle or velocity random walk).
    White,
    /// Flicker rate noise: slope 0 (bias instability).
    Flicker,
    /// Random walk of the rate: slope +½ (bias random walk).
    RandomWalk,
}

/// Why a curve cannot be computed.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum AllanError {
    /// Too few samples for even one cluster time (a tenth of the record must hold a sample).
    #[error("{samples} samples: at least {needed} are needed for an Allan deviation")]
    TooShort {
        /// Samples in the record.
        samples: usize,
        /// The fewest a curve is computed from ([`MIN_SAMPLES`]).
        needed: usize,
    },
    /// The sample rate is not a positive finite number.
    #[error("sample rate {0} Hz: must be positive and finite")]
    BadRate(f64),
    /// A sample is NaN or infinite.
    #[error("sample {index} is not a finite number ({value})")]
    NotFinite {
        /// Index of the first sample that is not finite.
        index: usize,
        /// Its value (NaN or ±∞).
        value: f64,
    },
    /// A cluster size the record cannot hold (it needs 2m + 1 phase points).
    #[error("cluster of {m} samples: the record of {samples} samples holds at most {max}")]
    ClusterTooLong {
        /// The cluster size asked for, samples (0, or more than half the record).
        m: usize,
        /// Samples in the record.
        samples: usize,
        /// The longest cluster the record holds, `samples / 2`.
        max: usize,
    },
}

/// Fewest samples a curve is computed from: ten, so that a tenth of the record is one sample.
pub const MIN_SAMPLES: usize = 10;

/// Cluster sizes about `per_decade` to a decade, from one sample to a tenth of `n` samples,
/// whole numbers, rising, without repeats.
pub fn cluster_sizes(n: usize, per_decade: usize) -> Vec<usize> {
    let longest = n / 10;
    let step = 1.0 / per_decade.max(1) as f64;
    let mut out: Vec<usize> = Vec::new();
    for k in 0.. {
        let m = 10f64.powf(k as f64 * step).round() as usize;
        if m > longest {
            break;
        }
        if out.last() != Some(&m) {
            out.push(m);
        }
    }
    out
}

/// The curve at about ten cluster times a decade (see [`cluster_sizes`]).
pub fn allan_deviation(y: &[f64], rate_hz: f64) -> Result<Vec<AllanPoint>, AllanError> {
    if y.len() < MIN_SAMPLES {
        return Err(AllanError::TooShort {
            samples: y.len(),
            needed: MIN_SAMPLES,
        });
    }
    allan_deviation_at(y, rate_hz, &cluster_sizes(y.len(), 10))
}

/// [`allan_deviation`] of a record read from `y` where it lies (a hold's axis read straight
/// from the samples), not from a copy: for a long hold the copy beside the phase was a third of
/// a curve's memory (4.6 MiB of 13.8 for the seed plan's ten-minute hold at 1 kHz, two curves
/// at once on two threads). The same curve, bit for bit, as [`allan_deviation`] of the copy.
pub fn allan_deviation_of<I>(y: I, rate_hz: f64) -> Result<Vec<AllanPoint>, AllanError>
where
    I: ExactSizeIterator<Item = f64> + Clone,
{
    let n = y.len();
    if n < MIN_SAMPLES {
        return Err(AllanError::TooShort {
            samples: n,
            needed: MIN_SAMPLES,
        });
    }
    curve_at(y, n, rate_hz, &cluster_sizes(n, 10))
}

/// The curve at the given cluster sizes (each needs `2m ≤ n`).
pub fn allan_deviation_at(
    y: &[f64],
    rate_hz: f64,
    ms: &[usize],
) -> Result<Vec<AllanPoint>, AllanError> {
    curve_at(y.iter().copied(), y.len(), rate_hz, ms)
}

/// [`allan_deviation_at`] of the `n` values `y` gives (read twice: checked, then summed).
fn curve_at(
    y: impl Iterator<Item = f64> + Clone,
    n: usize,
    rate_hz: f64,
    ms: &[usize],
) -> Result<Vec<AllanPoint>, AllanError> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(AllanError::BadRate(rate_hz));
    }
    if let Some((index, value)) = y.clone().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(AllanError::NotFinite { index, value });
    }
    if let Some(&m) = ms.iter().find(|&&m| m == 0 || 2 * m > n) {
        return Err(AllanError::ClusterTooLong {
            m,
            samples: n,
            max: n / 2,
        });
    }
    let phase = Phase::new(y, n);
    let adev: Vec<f64> = ms.iter().map(|&m| phase.adev(m)).collect();
    let taus: Vec<f64> = ms.iter().map(|&m| m as f64 / rate_hz).collect();
    Ok((0..ms.len())
        .map(|k| {
            let noise = noise_at(&taus, &adev, k);
            let edf = edf(n + 1, ms[k], noise);
            AllanPoint {
                m: ms[k],
                samples: n,
                tau_s: taus[k],
                adev: adev[k],
                edf,
                noise,
                ci95: interval(adev[k], edf),
            }
        })
        .collect())
}

/// The prefix sums of the samples (the phase, in sample units), each kept as an unevaluated
/// sum `hi + lo` of two doubles.
///
/// Why compensated prefix sums and a removed offset: three hours at 200 Hz is 2.2 M samples, and
/// an accelerometer axis reads up to 9.8 m/s² with a noise of 10⁻³ of that. A plain running sum
/// reaches 2·10⁷ and carries a rounding error of ~10⁻⁹ per step that never averages out, while
/// the second difference it must resolve at m = 1 is ~10⁻². Subtracting the first sample first
/// keeps the sums near the noise's own size (the offset cancels exactly in a second
/// difference), and Neumaier's compensation keeps each prefix exact to about one rounding of its
/// final value, so a second difference of prefixes is exact to ~10⁻¹⁶ of its own size however
/// long the record. Blocked summation would bound the error too, but the prefixes would still
/// be rounded to one double each; the pair costs one more array and no more passes.
struct Phase {
    hi: Vec<f64>,
    lo: Vec<f64>,
}

/// `a + b` as the rounded sum and its exact rounding error (Knuth's two-sum).
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

impl Phase {
    /// The prefix sums of the `n` values `y` gives.
    fn new(y: impl Iterator<Item = f64> + Clone, n: usize) -> Phase {
        let offset = y.clone().next().unwrap_or(0.0);
        let mut hi = Vec::with_capacity(n + 1);
        let mut lo = Vec::with_capacity(n + 1);
        let (mut s, mut c) = (0.0, 0.0);
        hi.push(0.0);
        lo.push(0.0);
        for v in y {
            let (t, e) = two_sum(s, v - offset);
            s = t;
            c += e;
            hi.push(s);
            lo.push(c);
        }
        Phase { hi, lo }
    }

    /// Allan deviation at cluster size `m`, in the samples' unit.
    ///
    /// Each term is `x_{i+2m} − 2x_{i+m} + x_i`, from the hi parts and the lo parts. The sum of squares needs no compensation: its terms are all positive, so its
    /// relative error is at most n·ε (2·10⁻¹⁰ for 2 M samples), far below the 10⁻⁶ asked of
    /// it. It runs in four lanes over aligned slices so the compiler can vectorise it: the pass
    /// is most of the time `memscal noise` takes.
    fn adev(&self, m: usize) -> f64 {
        let count = self.hi.len() - 2 * m;
        fn lanes(v: &[f64], from: usize, count: usize) -> &[f64] {
            &v[from..from + count]
        }
        let (hi, lo) = (&self.hi, &self.lo);
        let (ha, hb, hc) = (
            lanes(hi, 2 * m, count),
            lanes(hi, m, count),
            lanes(hi, 0, count),
        );
        let (la, lb, lc) = (
            lanes(lo, 2 * m, count),
            lanes(lo, m, count),
            lanes(lo, 0, count),
        );
        // A difference of two doubles is exact to ε of its own size (not of the prefixes'),
        // and each is a block sum of offset-free samples, ~√m σ: the whole term is good to
        // ~ε√m of itself with no further two-sums.
        let term = |k: usize| {
            let d = ((ha[k] - hb[k]) - (hb[k] - hc[k])) + (la[k] - 2.0 * lb[k] + lc[k]);
            d * d
        };
        let mut acc = [0.0f64; 4];
        let whole = count / 4 * 4;
        for k in (0..whole).step_by(4) {
            for (l, a) in acc.iter_mut().enumerate() {
                *a += term(k + l);
            }
        }
        let tail: f64 = (whole..count).map(term).sum();
        let sum = (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail;
        (sum / (2.0 * count as f64)).sqrt() / m as f64
    }
}

/// The dominant noise at point `k`, from the curve's log-log slope over two points each side:
/// below −¼ white, above +¼ random walk, else flicker.
fn noise_at(taus: &[f64], adev: &[f64], k: usize) -> NoiseType {
    let lo = k.saturating_sub(2);
    let hi = (k + 2).min(taus.len() - 1);
    let slope = log_slope(&taus[lo..=hi], &adev[lo..=hi]);
    match slope {
        Some(s) if s < -0.25 => NoiseType::White,
        Some(s) if s > 0.25 => NoiseType::RandomWalk,
        Some(_) => NoiseType::Flicker,
        // One point alone: assume the commonest case, white noise at short cluster times.
        None => NoiseType::White,
    }
}

/// Least-squares slope of log(adev) against log(τ); `None` for fewer than two points or a zero.
pub fn log_slope(taus: &[f64], adev: &[f64]) -> Option<f64> {
    if taus.len() < 2 || adev.iter().any(|&a| a <= 0.0) {
        return None;
    }
    let xs: Vec<f64> = taus.iter().map(|t| t.ln()).collect();
    let ys: Vec<f64> = adev.iter().map(|a| a.ln()).collect();
    let k = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / k, ys.iter().sum::<f64>() / k);
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// Equivalent degrees of freedom of the overlapping Allan variance at cluster size `m` from
/// `n_phase` phase points: the simple approximations of Howe, Allan and Barnes (1981), as
/// tabulated in Riley, *Handbook of Frequency Stability Analysis*, NIST SP 1065 (2008), §5.3.3
/// (allantools' `edf_simple`), for white, flicker and random-walk frequency (here rate) noise.
/// At least 1.
pub fn edf(n_phase: usize, m: usize, noise: NoiseType) -> f64 {
    let n = n_phase as f64;
    let m = m as f64;
    let v = match noise {
        NoiseType::White => {
            (3.0 * (n - 1.0) / (2.0 * m) - 2.0 * (n - 2.0) / n)
                * (4.0 * m * m / (4.0 * m * m + 5.0))
        }
        NoiseType::Flicker if m == 1.0 => 2.0 * (n - 2.0) / (2.3 * n - 4.9),
        NoiseType::Flicker => 5.0 * n * n / (4.0 * m * (n + 3.0 * m)),
        NoiseType::RandomWalk => {
            (n - 2.0) / m * ((n - 1.0).powi(2) - 3.0 * m * (n - 1.0) + 4.0 * m * m)
                / (n - 3.0).powi(2)
        }
    };
    if v.is_finite() {
        v.max(1.0)
    } else {
        1.0
    }
}

/// The 95 % interval of a deviation whose variance has `edf` degrees of freedom:
/// `σ̂ √(edf / χ²_{0.975})` to `σ̂ √(edf / χ²_{0.025})`.
pub fn interval(adev: f64, edf: f64) -> [f64; 2] {
    [
        adev * (edf / chi2_quantile(0.975, edf)).sqrt(),
        adev * (edf / chi2_quantile(0.025, edf)).sqrt(),
    ]
}

/// The `p` quantile of the χ² distribution with `k` degrees of freedom, by bisection on its
/// distribution function (to about 1e-12 relative).
pub fn chi2_quantile(p: f64, k: f64) -> f64 {
    let cdf = |x: f64| lower_gamma_regularized(k / 2.0, x / 2.0);
    let (mut lo, mut hi) = (0.0, k.max(1.0));
    while cdf(hi) < p {
        lo = hi;
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if cdf(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-13 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// P(a, x), the regularized lower incomplete gamma function: its series below `x = a + 1`, the
/// continued fraction of its complement above (Press et al., *Numerical Recipes*, §6.2).
fn lower_gamma_regularized(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let front = (a * x.ln() - x - ln_gamma(a)).exp();
    if x < a + 1.0 {
        let (mut term, mut sum, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..10_000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (sum * front).min(1.0)
    } else {
        // Lentz's method for the continued fraction of Q(a, x).
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (1.0 - front * h).max(0.0)
    }
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, nine terms: ~1e-15 relative).
fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1 − x) = π / sin(πx).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    #[test]
    fn a_tiny_array_by_hand() {
        // y = 1 3 2 5 4. m = 1: second differences of the phase are the first differences of y,
        // 2 −1 3 −1: σ² = 15 / (2·4). m = 2: the pair-mean differences 3.5 − 2 and 4.5 − 2.5:
        // σ² = (1.5² + 2²) / (2·2) / 1 (the /m² is in the means).
        let y = [1.0, 3.0, 2.0, 5.0, 4.0];
        let c = allan_deviation_at(&y, 1.0, &[1, 2]).unwrap();
        assert!((c[0].adev - (15.0f64 / 8.0).sqrt()).abs() < 1e-15);
        assert!((c[1].adev - 1.25).abs() < 1e-15);
        // At 4 Hz the clusters are four times shorter and the deviation the same (rate unit).
        let c4 = allan_deviation_at(&y, 4.0, &[2]).unwrap();
        assert_eq!(c4[0].tau_s, 0.5);
        assert!((c4[0].adev - 1.25).abs() < 1e-15);
    }

    #[test]
    fn a_curve_read_where_the_values_lie_is_the_curve_of_a_copy() {
        // Ten values: one cluster size (m = 1), the first differences 2 −1 3 −1 −3 2 −1 3 −1,
        // σ² = 39 / (2·9) by hand.
        let y = [1.0, 3.0, 2.0, 5.0, 4.0, 1.0, 3.0, 2.0, 5.0, 4.0];
        let c = allan_deviation_of(y.iter().copied(), 1.0).unwrap();
        assert_eq!(c.len(), 1);
        assert!((c[0].adev - (39.0f64 / 18.0).sqrt()).abs() < 1e-15);
        // Bit for bit the curve of the copy, on a record long enough for many cluster sizes.
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
        let long: Vec<f64> = (0..5_000)
            .map(|_| 9.8 + 1e-3 * Distribution::<f64>::sample(&StandardNormal, &mut rng))
            .collect();
        let pairs: Vec<(f64, u8)> = long.iter().map(|&v| (v, 0)).collect();
        let read = allan_deviation_of(pairs.iter().map(|p| p.0), 200.0).unwrap();
        assert_eq!(read, allan_deviation(&long, 200.0).unwrap());
        // The same refusals, the bad value found by its place.
        let mut bad = long.clone();
        bad[1234] = f64::NAN;
        match allan_deviation_of(bad.iter().copied(), 200.0) {
            Err(AllanError::NotFinite { index: 1234, .. }) => {}
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            allan_deviation_of(y[..9].iter().copied(), 1.0),
            Err(AllanError::TooShort { samples: 9, .. })
        ));
    }

    #[test]
    fn cluster_sizes_are_log_spaced_whole_and_distinct() {
        let ms = cluster_sizes(100_000, 10);
        assert_eq!(&ms[..8], &[1, 2, 3, 4, 5, 6, 8, 10]);
        assert_eq!(*ms.last().unwrap(), 10_000);
        assert!(ms.windows(2).all(|w| w[0] < w[1]));
        // From 10 to 10 000 is three decades at ten a decade.
        assert_eq!(ms.iter().filter(|&&m| m > 10).count(), 30);
        assert!(cluster_sizes(9, 10).is_empty());
    }

    #[test]
    fn white_noise_falls_as_one_over_root_tau_inside_its_intervals() {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
        let (sigma, rate) = (0.3, 50.0);
        let y: Vec<f64> = (0..200_000)
            .map(|_| 9.8 + sigma * Distribution::<f64>::sample(&StandardNormal, &mut rng))
            .collect();
        let c = allan_deviation(&y, rate).unwrap();
        let inside = c
            .iter()
            .filter(|p| {
                let truth = sigma / (p.m as f64).sqrt();
                p.ci95[0] <= truth && truth <= p.ci95[1]
            })
            .count();
        // 95 % each: with ~40 points, at most a few may fall outside.
        assert!(
            inside as f64 >= 0.9 * c.len() as f64,
            "{inside} of {}",
            c.len()
        );
        assert!(c.iter().all(|p| p.noise != NoiseType::RandomWalk));
        assert!((c[0].adev / sigma - 1.0).abs() < 0.01);
    }

    #[test]
    fn a_large_offset_costs_no_precision() {
        // The same noise on 0 and on 1e6: identical deviations to rounding of the data.
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
        let y: Vec<f64> = (0..100_000)
            .map(|_| StandardNormal.sample(&mut rng))
            .map(|v: f64| (v * 1024.0).round() / 1024.0)
            .collect();
        let far: Vec<f64> = y.iter().map(|v| v + 1e6).collect();
        let (a, b) = (
            allan_deviation(&y, 1.0).unwrap(),
            allan_deviation(&far, 1.0).unwrap(),
        );
        for (p, q) in a.iter().zip(&b) {
            assert!((p.adev / q.adev - 1.0).abs() < 1e-12, "{p:?} {q:?}");
        }
    }

    #[test]
    fn chi_square_quantiles_match_tables() {
        // Abramowitz & Stegun table 26.8 / any χ² table.
        for (p, k, q) in [
            (0.975, 1.0, 5.023_886),
            (0.025, 1.0, 0.000_982_069),
            (0.975, 10.0, 20.483_18),
            (0.025, 10.0, 3.246_973),
            (0.5, 2.0, 1.386_294),
            (0.975, 100.0, 129.561_2),
        ] {
            let got = chi2_quantile(p, k);
            assert!(
                (got / q - 1.0).abs() < 1e-5,
                "χ²({p}, {k}) = {got}, table {q}"
            );
        }
    }

    #[test]
    fn bad_input_is_a_typed_error() {
        assert_eq!(
            allan_deviation(&[1.0; 5], 1.0),
            Err(AllanError::TooShort {
                samples: 5,
                needed: 10
            })
        );
        let mut y = vec![0.0; 20];
        y[4] = f64::NAN;
        assert!(matches!(
            allan_deviation(&y, 1.0),
            Err(AllanError::NotFinite { index: 4, .. })
        ));
        assert_eq!(
            allan_deviation(&[0.0; 20], 0.0),
            Err(AllanError::BadRate(0.0))
        );
        assert!(matches!(
            allan_deviation_at(&[0.0; 20], 1.0, &[11]),
            Err(AllanError::ClusterTooLong { m: 11, .. })
        ));
    }
}
