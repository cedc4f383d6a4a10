//! Welch-averaged amplitude spectral density: Hann window, 50 % overlap, one transform planned
//! once and reused. One-sided, in units/√Hz, so white noise of σ per sample at rate f reads
//! σ/√(f/2) flat.

use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// A Welch estimator for segments of one length: the Hann window and the transform, planned once
/// and reused for every channel (the scaling is the module's).
pub struct Welch {
    n: usize,
    fft: Arc<dyn Fft<f64>>,
    window: Vec<f64>,
    window_power: f64,
}

impl Welch {
    /// `n` samples per segment (a power of two is fastest).
    pub fn new(n: usize) -> Welch {
        let n = n.max(8);
        let fft = FftPlanner::new().plan_fft_forward(n);
        let window: Vec<f64> = (0..n)
            .map(|k| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / n as f64).cos())
            .collect();
        let window_power = window.iter().map(|w| w * w).sum();
        Welch {
            n,
            fft,
            window,
            window_power,
        }
    }

    /// Samples per segment: the `n` of [`Welch::new`], at least 8.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always `false`: a segment has at least 8 samples.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Frequencies of the bins, Hz.
    pub fn freqs(&self, rate_hz: f64) -> Vec<f64> {
        (0..=self.n / 2)
            .map(|k| k as f64 * rate_hz / self.n as f64)
            .collect()
    }

    /// ASD of `x`, bins 0 ..= n/2; `None` when `x` is shorter than one segment.
    pub fn asd(&self, x: &[f64], rate_hz: f64) -> Option<Vec<f64>> {
        if x.len() < self.n {
            return None;
        }
        let step = self.n / 2;
        let mut psd = vec![0.0; self.n / 2 + 1];
        let mut buf = vec![Complex64::new(0.0, 0.0); self.n];
        let mut segments = 0;
        for start in (0..=x.len() - self.n).step_by(step) {
            let seg = &x[start..start + self.n];
            let mean = seg.iter().sum::<f64>() / self.n as f64;
            for (b, (v, w)) in buf.iter_mut().zip(seg.iter().zip(&self.window)) {
                *b = Complex64::new((v - mean) * w, 0.0);
            }
            self.fft.process(&mut buf);
            for (p, b) in psd.iter_mut().zip(&buf) {
                *p += b.norm_sqr();
            }
            segments += 1;
        }
        let scale = 2.0 / (rate_hz * self.window_power * segments as f64);
        let last = psd.len() - 1;
        Some(
            psd.iter()
                .enumerate()
                // DC and Nyquist appear once in a one-sided spectrum.
                .map(|(k, p)| {
                    (p * if k == 0 || k == last {
                        scale / 2.0
                    } else {
                        scale
                    })
                    .sqrt()
                })
                .collect(),
        )
    }
}

/// The noise floor read off a spectrum: the median ASD over the upper half of the band, where
/// a still unit shows only white noise.
pub fn noise_floor(asd: &[f64]) -> f64 {
    let mut upper: Vec<f64> = asd[asd.len() / 2..].to_vec();
    upper.sort_by(f64::total_cmp);
    upper.get(upper.len() / 2).copied().unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    #[test]
    fn white_noise_reads_sigma_over_root_half_rate() {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
        let sigma = 0.02;
        let rate = 1000.0;
        let x: Vec<f64> = (0..200_000)
            .map(|_| {
                sigma * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, &mut rng)
            })
            .collect();
        let w = Welch::new(1024);
        let asd = w.asd(&x, rate).unwrap();
        let expect = sigma / (rate / 2.0f64).sqrt();
        let floor = noise_floor(&asd);
        assert!((floor / expect - 1.0).abs() < 0.03, "{floor} vs {expect}");
    }

    #[test]
    fn a_tone_shows_at_its_frequency() {
        let rate = 500.0;
        let x: Vec<f64> = (0..20_000)
            .map(|k| (2.0 * std::f64::consts::PI * 60.0 * k as f64 / rate).sin())
            .collect();
        let w = Welch::new(512);
        let asd = w.asd(&x, rate).unwrap();
        let peak = (0..asd.len())
            .max_by(|&a, &b| asd[a].total_cmp(&asd[b]))
            .unwrap();
        assert!((w.freqs(rate)[peak] - 60.0).abs() <= rate / 512.0);
    }
}
