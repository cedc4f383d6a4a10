//! Outliers of the field norm: a tool or a magnet passing by bends the field for a second or two,
//! far more than the noise. A sample whose norm residual is over [`SEED_SIGMAS`] robust 1σ starts
//! a span; the span grows on each side while the residual, averaged over [`SMOOTH`] samples,
//! stays over [`GROW_SIGMAS`] of that average's 1σ (the magnet's approach and departure, under the
//! seed's threshold); spans closer than [`MERGE_S`] are one. Five sigmas leave a Gaussian
//! recording of 10⁵ samples about one false seed in twenty recordings.

/// A residual over this many robust 1σ starts an outlier span.
pub const SEED_SIGMAS: f64 = 5.0;
/// A span grows while its smoothed residual is over this many of the average's 1σ.
pub const GROW_SIGMAS: f64 = 3.0;
/// Samples in the moving average a span grows by.
pub const SMOOTH: usize = 11;
/// Spans closer than this, seconds, are merged.
pub const MERGE_S: f64 = 0.25;

/// The median of `v` (NaN when empty).
pub fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The robust 1σ of residuals: 1.4826 × the median absolute deviation from their median.
pub fn robust_sigma(r: &[f64]) -> f64 {
    let mut v = r.to_vec();
    let m = median(&mut v);
    let mut d: Vec<f64> = r.iter().map(|x| (x - m).abs()).collect();
    1.4826 * median(&mut d)
}

/// Which samples are outliers, from their norm residuals `r` (µT), their robust 1σ `sigma` and
/// their times `t_s`, as runs `start..end` of indices into `r`.
pub fn outlier_runs(r: &[f64], sigma: f64, t_s: &[f64]) -> Vec<(usize, usize)> {
    let n = r.len();
    let h = SMOOTH / 2;
    let mut prefix = vec![0.0; n + 1];
    for (k, v) in r.iter().enumerate() {
        prefix[k + 1] = prefix[k] + v;
    }
    let smoothed = |k: usize| {
        let (a, b) = (k.saturating_sub(h), (k + h + 1).min(n));
        (prefix[b] - prefix[a]) / (b - a) as f64
    };
    let grow = GROW_SIGMAS * sigma / (SMOOTH as f64).sqrt();
    let mut runs: Vec<(usize, usize)> = Vec::new();
    let mut k = 0;
    while k < n {
        if r[k].abs() <= SEED_SIGMAS * sigma {
            k += 1;
            continue;
        }
        let mut start = k;
        while start > 0 && smoothed(start - 1).abs() > grow {
            start -= 1;
        }
        let mut end = k + 1;
        while end < n && (r[end].abs() > SEED_SIGMAS * sigma || smoothed(end).abs() > grow) {
            end += 1;
        }
        match runs.last_mut() {
            Some(last) if start <= last.1 || t_s[start] - t_s[last.1 - 1] < MERGE_S => last.1 = end,
            _ => runs.push((start, end)),
        }
        k = end;
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bump_is_one_span_from_its_approach_to_its_departure() {
        // Gaussian residuals of 0.15 µT and a smooth 30 µT bump over samples 500–700.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(1);
        let t: Vec<f64> = (0..2000).map(|k| k as f64 / 100.0).collect();
        let r: Vec<f64> = (0..2000)
            .map(|k| {
                let noise = 0.15 * rng.sample::<f64, _>(rand_distr::StandardNormal);
                let x = (k as f64 - 500.0) / 200.0;
                let bump = if (0.0..1.0).contains(&x) {
                    30.0 * (std::f64::consts::PI * x).sin().powi(2)
                } else {
                    0.0
                };
                noise + bump
            })
            .collect();
        let sigma = robust_sigma(&r);
        // The bump is a tenth of the samples: the median absolute deviation moves a little.
        assert!((0.14..0.19).contains(&sigma), "{sigma}");
        let runs = outlier_runs(&r, sigma, &t);
        assert_eq!(runs.len(), 1, "{runs:?}");
        let (a, b) = runs[0];
        // The bump is over 0.45 µT (3σ) from about sample 507 to 693.
        assert!(
            (495..=515).contains(&a) && (685..=705).contains(&b),
            "{runs:?}"
        );
    }
}

/// How many samples' worth of noise one sample of `r` (in time order) carries: the integrated
/// autocorrelation `1 + 2 Σ ρ_k`, summed until the first lag whose correlation is no longer
/// positive (at most a quarter of the samples). 1 for white residuals; a slow hand move along
/// which the norm's misfit changes little makes neighbours agree, and `n` samples then hold only
/// `n / τ` independent ones.
pub fn integrated_autocorrelation(r: &[f64]) -> f64 {
    let n = r.len();
    if n < 8 {
        return 1.0;
    }
    let mean = r.iter().sum::<f64>() / n as f64;
    let d: Vec<f64> = r.iter().map(|v| v - mean).collect();
    let var = d.iter().map(|v| v * v).sum::<f64>();
    if var.is_nan() || var <= 0.0 {
        return 1.0;
    }
    let mut tau = 1.0f64;
    let mut lag = 1;
    while lag < n / 4 {
        let lags = LAGS_AT_ONCE.min(n / 4 - lag);
        for sum in lagged_sums(&d, lag, lags).iter().take(lags) {
            let rho = sum / var;
            if rho <= 0.0 {
                return tau.clamp(1.0, n as f64);
            }
            tau += 2.0 * rho;
        }
        lag += lags;
    }
    tau.clamp(1.0, n as f64)
}

/// Lags summed in one pass over the residuals.
const LAGS_AT_ONCE: usize = 16;

/// `Σ_i d[i]·d[i + lag]` for the `lags` (at most [`LAGS_AT_ONCE`]) lags from `first`, each summed
/// in index order from -0.0 as `Iterator::sum` does, so bit for bit the sum one lag at a time
/// gives. Why together: one lag's sum waits on each addition before the next (a long hand-held
/// session's slow residuals run to thousands of lags, most of a free fit's time); sixteen
/// independent sums share the loads and keep the adders busy.
fn lagged_sums(d: &[f64], first: usize, lags: usize) -> [f64; LAGS_AT_ONCE] {
    let n = d.len();
    let mut acc = [-0.0f64; LAGS_AT_ONCE];
    // Every lag of the group has the indices below `common`.
    let common = n.saturating_sub(first + LAGS_AT_ONCE - 1);
    if lags == LAGS_AT_ONCE {
        let ahead = &d[first..];
        for (i, &a) in d[..common].iter().enumerate() {
            let w = &ahead[i..i + LAGS_AT_ONCE];
            for (s, &b) in acc.iter_mut().zip(w) {
                *s += a * b;
            }
        }
    }
    let from = if lags == LAGS_AT_ONCE { common } else { 0 };
    for (j, s) in acc.iter_mut().enumerate().take(lags) {
        let lag = first + j;
        for i in from..n - lag {
            *s += d[i] * d[i + lag];
        }
    }
    acc
}

#[cfg(test)]
mod autocorrelation_tests {
    use super::integrated_autocorrelation;

    #[test]
    fn white_residuals_count_once_and_a_slow_walk_many_times() {
        // An AR(1) with coefficient a has τ = (1 + a) / (1 − a): 1 for a = 0, 19 for a = 0.9.
        let mut x: u64 = 0x9E37_79B9;
        let mut uniform = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let white: Vec<f64> = (0..20000).map(|_| uniform()).collect();
        let t = integrated_autocorrelation(&white);
        assert!((0.9..1.2).contains(&t), "{t}");
        let mut v = 0.0;
        let slow: Vec<f64> = white
            .iter()
            .map(|e| {
                v = 0.9 * v + e;
                v
            })
            .collect();
        let t = integrated_autocorrelation(&slow);
        assert!((15.0..23.0).contains(&t), "{t}");
    }

    /// The definition, one lag at a time: `1 + 2 Σ ρ_k` to the first lag not positive.
    fn one_lag_at_a_time(r: &[f64]) -> f64 {
        let n = r.len();
        let mean = r.iter().sum::<f64>() / n as f64;
        let d: Vec<f64> = r.iter().map(|v| v - mean).collect();
        let var = d.iter().map(|v| v * v).sum::<f64>();
        let mut tau = 1.0;
        for lag in 1..n / 4 {
            let rho = d[..n - lag]
                .iter()
                .zip(&d[lag..])
                .map(|(a, b)| a * b)
                .sum::<f64>()
                / var;
            if rho <= 0.0 {
                break;
            }
            tau += 2.0 * rho;
        }
        tau.clamp(1.0, n as f64)
    }

    #[test]
    fn lags_summed_together_are_the_definition_bit_for_bit() {
        let mut x: u64 = 0x2545_F491_4F6C_DD1D;
        let mut uniform = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        // Lengths about the groups' edges, from white to slow enough that the sum runs past
        // a quarter of the samples (its end, a group cut short).
        for n in [8, 9, 31, 32, 33, 40, 41, 47, 100, 257, 1000, 4099] {
            for a in [0.0, 0.5, 0.9, 0.99, 0.9999] {
                let mut v = 0.0;
                let r: Vec<f64> = (0..n)
                    .map(|_| {
                        v = a * v + uniform();
                        v + 3.0
                    })
                    .collect();
                let (got, want) = (integrated_autocorrelation(&r), one_lag_at_a_time(&r));
                assert_eq!(
                    got.to_bits(),
                    want.to_bits(),
                    "n {n}, a {a}: {got} against {want}"
                );
            }
        }
    }
}
