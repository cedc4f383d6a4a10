//! The Fourier-transform method (method.md §4.3, the seed's eqs. 9–12).
//!
//! The used segments, each cut to the same length, are concatenated into one record of
//! reference `r(t)` and reading `u(t)`. Because `r = T u + c` is linear and holds sample by
//! sample, it holds just as well for block means of both: averaging each segment in a fixed
//! number of blocks before the DFT changes no parameter (exact on noise-free data) and turns a
//! multi-million-point transform into a few hundred points. `blocks_per_segment = None` keeps
//! every sample.

use crate::calib::core::model::{offset_index, param_index, Params, Triad, TriadCalibration};
use crate::calib::core::samples::Sample;
use crate::calib::estimate::ls::{Estimate, LsError, ModelScope};
use crate::calib::estimate::rls::Span;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;

/// Settings of the Fourier method.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FtSettings {
    /// Block means each segment is averaged into before the DFT (the default 64 keeps the transform
    /// small and changes no parameter on noise-free data); `None`: every sample.
    pub blocks_per_segment: Option<usize>,
    /// A bin is used when its reference power is at least this fraction of the strongest bin's.
    pub power_threshold: f64,
}

impl Default for FtSettings {
    fn default() -> Self {
        FtSettings {
            blocks_per_segment: Some(64),
            power_threshold: 1e-4,
        }
    }
}

/// Amplitude spectra of the concatenated record, bins 0 ..= N/2.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FtSpectrum {
    /// Frequency of each bin in Hz of the concatenated (block-mean) record.
    pub freq_hz: Vec<f64>,
    /// Amplitude `|F_f(r_i)| / N` of the reference on each corrected axis (index 0 = x), one value
    /// per bin, reading units.
    pub reference: [Vec<f64>; 3],
    /// Amplitude `|F_f(u_i)| / N` of the readings on each raw axis, one value per bin.
    pub reading: [Vec<f64>; 3],
}

/// What the Fourier method gives: the seed's single pass and the refined variant, the bins they
/// used, and the spectrum to plot.
#[derive(Clone, Debug, PartialEq)]
pub struct FtResult {
    /// The single pass of the seed: scale from the peak bin, then misalignment.
    pub seed: Estimate,
    /// Scale and misalignment solved jointly over the used bins: exact on noise-free data.
    pub refined: Estimate,
    /// Bins used for misalignment (and the refined fit), DC excluded.
    pub bins: Vec<usize>,
    /// The bin where the reference of each axis has the most power (scale, eq. 9).
    pub peak_bins: [usize; 3],
    /// The amplitude spectra of the concatenated record (plotted with the used bins marked).
    pub spectrum: FtSpectrum,
    /// Samples per segment actually used, and the block length they were averaged over.
    pub segment_len: usize,
    /// Samples averaged into each block mean (1 when every sample is kept).
    pub block_len: usize,
}

struct Series {
    r: [Vec<Complex64>; 3],
    u: [Vec<Complex64>; 3],
    n_samples: usize,
    segment_len: usize,
    block_len: usize,
}

fn build_series(samples: &[Sample], triad: Triad, spans: &[Span], settings: &FtSettings) -> Series {
    let len = spans.iter().map(|s| s.range.len()).min().unwrap_or(0);
    let blocks = settings
        .blocks_per_segment
        .map_or(len, |b| b.clamp(1, len.max(1)));
    let block_len = (len / blocks.max(1)).max(1);
    let used = block_len * blocks;
    let mut series = Series {
        r: Default::default(),
        u: Default::default(),
        n_samples: 0,
        segment_len: used,
        block_len,
    };
    for span in spans {
        // The middle of the segment, furthest from handling at either end.
        let start = span.range.start + (span.range.len() - used) / 2;
        for b in 0..blocks {
            let block = &samples[start + b * block_len..start + (b + 1) * block_len];
            let mean =
                block.iter().map(|s| s.reading(triad)).sum::<Vector3<f64>>() / block_len as f64;
            for i in 0..3 {
                series.u[i].push(Complex64::new(mean[i], 0.0));
                series.r[i].push(Complex64::new(span.reference[i], 0.0));
            }
        }
        series.n_samples += used;
    }
    series
}

/// Run both variants of the Fourier method. `rate_hz` labels the spectrum's bins.
pub fn fit(
    samples: &[Sample],
    triad: Triad,
    spans: &[Span],
    scope: ModelScope,
    rate_hz: f64,
    settings: &FtSettings,
) -> Result<FtResult, LsError> {
    let mut s = build_series(samples, triad, spans, settings);
    let n = s.r[0].len();
    if n < 2 {
        return Err(LsError::NoData);
    }
    let fft = FftPlanner::new().plan_fft_forward(n);
    for ch in s.r.iter_mut().chain(s.u.iter_mut()) {
        fft.process(ch);
    }
    let dc = |x: &[Vec<Complex64>; 3]| Vector3::from_fn(|i, _| x[i][0].re / n as f64);
    let (r0, u0) = (dc(&s.r), dc(&s.u));
    let half = n / 2;
    let power: Vec<f64> = (0..=half)
        .map(|f| (0..3).map(|i| s.r[i][f].norm_sqr()).sum())
        .collect();
    let max_power = power[1..].iter().cloned().fold(0.0, f64::max);
    let bins: Vec<usize> = (1..=half)
        .filter(|&f| max_power > 0.0 && power[f] >= settings.power_threshold * max_power)
        .collect();
    let peak_bins: [usize; 3] = std::array::from_fn(|i| {
        (1..=half)
            .max_by(|&a, &b| s.r[i][a].norm_sqr().total_cmp(&s.r[i][b].norm_sqr()))
            .unwrap_or(1)
    });
    let spectrum = spectrum_of(&s, rate_hz / s.block_len as f64);
    let (seed, refined) = match scope {
        ModelScope::OffsetOnly => {
            let est = offset_only(&s, r0, u0);
            (est.clone(), est)
        }
        ModelScope::Full => {
            if bins.len() < 2 {
                return Err(LsError::RankDeficient {
                    rank: bins.len(),
                    detail: "the reference has power in fewer than two frequency bins".into(),
                });
            }
            let refined = refined_pass(&s, &bins, r0, u0)?;
            let mut seed = seed_pass(&s, &bins, &peak_bins, r0, u0)?;
            // The seed's scale ratio carries no covariance of its own: report the refined one's.
            for i in 0..3 {
                seed.std[i] = refined.std[i];
            }
            (seed, refined)
        }
    };
    Ok(FtResult {
        seed,
        refined,
        bins,
        peak_bins,
        spectrum,
        segment_len: s.segment_len,
        block_len: s.block_len,
    })
}

fn spectrum_of(s: &Series, series_rate_hz: f64) -> FtSpectrum {
    let n = s.r[0].len();
    let half = n / 2;
    let amp = |x: &Vec<Complex64>| {
        (0..=half)
            .map(|f| x[f].norm() / n as f64)
            .collect::<Vec<_>>()
    };
    FtSpectrum {
        freq_hz: (0..=half)
            .map(|f| f as f64 * series_rate_hz / n as f64)
            .collect(),
        reference: std::array::from_fn(|i| amp(&s.r[i])),
        reading: std::array::from_fn(|i| amp(&s.u[i])),
    }
}

/// Real least squares on complex equations `Σ_j a_j(f) x_j = y(f)`, real and imaginary parts
/// stacked. Returns the solution, `(AᵀA)⁻¹` and the residual sum of squares.
fn complex_ls(
    cols: &[&[Complex64]],
    y: &[Complex64],
    bins: &[usize],
) -> Option<(DVector<f64>, DMatrix<f64>, f64)> {
    let m = 2 * bins.len();
    let a = DMatrix::from_fn(m, cols.len(), |row, j| {
        let z = cols[j][bins[row / 2]];
        if row % 2 == 0 {
            z.re
        } else {
            z.im
        }
    });
    let b = DVector::from_fn(m, |row, _| {
        let z = y[bins[row / 2]];
        if row % 2 == 0 {
            z.re
        } else {
            z.im
        }
    });
    let ata = a.transpose() * &a;
    let inv = ata.clone().cholesky()?.inverse();
    let x = &inv * (a.transpose() * &b);
    let rss = (a * &x - b).norm_squared();
    Some((x, inv, rss))
}

fn others(i: usize) -> (usize, usize) {
    ((i + 1) % 3, (i + 2) % 3)
}

fn seed_pass(
    s: &Series,
    bins: &[usize],
    peak: &[usize; 3],
    r0: Vector3<f64>,
    u0: Vector3<f64>,
) -> Result<Estimate, LsError> {
    let mut t = Matrix3::zeros();
    let mut std = Params::zeros();
    let mut noise = Vector3::zeros();
    for i in 0..3 {
        let f = peak[i];
        let ui = s.u[i][f].norm();
        if ui == 0.0 {
            return Err(singular(i));
        }
        t[(i, i)] = s.r[i][f].norm() / ui;
        let (j, l) = others(i);
        let y: Vec<Complex64> = (0..s.r[i].len())
            .map(|f| s.r[i][f] - s.u[i][f] * t[(i, i)])
            .collect();
        let (x, inv, rss) = complex_ls(&[&s.u[j], &s.u[l]], &y, bins).ok_or_else(|| singular(i))?;
        t[(i, j)] = x[0];
        t[(i, l)] = x[1];
        let var = rss / (2 * bins.len()).saturating_sub(2).max(1) as f64;
        std[param_index(i, j)] = (var * inv[(0, 0)]).sqrt();
        std[param_index(i, l)] = (var * inv[(1, 1)]).sqrt();
        // The seed pass gives no covariance for the scale: take the refined pass's form.
        std[param_index(i, i)] = f64::NAN;
        noise[i] = var;
    }
    Ok(finish(s, t, r0, u0, std, noise))
}

fn refined_pass(
    s: &Series,
    bins: &[usize],
    r0: Vector3<f64>,
    u0: Vector3<f64>,
) -> Result<Estimate, LsError> {
    let mut t = Matrix3::zeros();
    let mut std = Params::zeros();
    let mut noise = Vector3::zeros();
    for i in 0..3 {
        let cols = [&s.u[0][..], &s.u[1][..], &s.u[2][..]];
        let (x, inv, rss) = complex_ls(&cols, &s.r[i], bins).ok_or_else(|| singular(i))?;
        let var = rss / (2 * bins.len()).saturating_sub(3).max(1) as f64;
        for j in 0..3 {
            t[(i, j)] = x[j];
            std[param_index(i, j)] = (var * inv[(j, j)]).sqrt();
        }
        noise[i] = var;
    }
    Ok(finish(s, t, r0, u0, std, noise))
}

fn singular(row: usize) -> LsError {
    LsError::RankDeficient {
        rank: 0,
        detail: format!(
            "the spectra give no solution for row {}",
            crate::calib::core::axis::AXIS_NAMES[row]
        ),
    }
}

/// Offset from the DC bins (eq. 10): `c = F₀(r) − T F₀(u)`, and its 1σ from the frequency-domain
/// residual variance (each DFT coefficient carries `N/2` times the block noise per component).
fn finish(
    s: &Series,
    t: Matrix3<f64>,
    r0: Vector3<f64>,
    u0: Vector3<f64>,
    mut std: Params,
    noise: Vector3<f64>,
) -> Estimate {
    let n = s.r[0].len() as f64;
    let c = r0 - t * u0;
    for i in 0..3 {
        let block_var = 2.0 * noise[i] / n;
        let row = t.row(i);
        let from_t: f64 = (0..3)
            .map(|j| (u0[j] * std[param_index(i, j)]).powi(2))
            .filter(|v| v.is_finite())
            .sum();
        std[offset_index(i)] = (block_var / n * row.norm_squared() + from_t).sqrt();
    }
    Estimate {
        cal: TriadCalibration {
            corrected_from_raw: t,
            offset: c,
        },
        std,
        scope: ModelScope::Full,
        noise_var: noise * 2.0 / n * s.block_len as f64,
        misfit: Vector3::zeros(),
        n: s.n_samples,
    }
}

fn offset_only(s: &Series, r0: Vector3<f64>, u0: Vector3<f64>) -> Estimate {
    let n = s.r[0].len();
    let c = r0 - u0;
    let mut std = Params::zeros();
    let mut noise = Vector3::zeros();
    // Spread of the block means of r − u about their mean: the offset's noise.
    let mut planner = FftPlanner::<f64>::new();
    let ifft = planner.plan_fft_inverse(n);
    for i in 0..3 {
        let mut d: Vec<Complex64> = (0..n).map(|f| s.r[i][f] - s.u[i][f]).collect();
        ifft.process(&mut d);
        let mean = c[i];
        let var = d
            .iter()
            .map(|z| (z.re / n as f64 - mean).powi(2))
            .sum::<f64>()
            / (n.max(2) - 1) as f64;
        std[offset_index(i)] = (var / n as f64).sqrt();
        noise[i] = var * s.block_len as f64;
    }
    Estimate {
        cal: TriadCalibration {
            corrected_from_raw: Matrix3::identity(),
            offset: c,
        },
        std,
        scope: ModelScope::OffsetOnly,
        noise_var: noise,
        misfit: Vector3::zeros(),
        n: s.n_samples,
    }
}
