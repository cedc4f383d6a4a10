//! Frequency response of a gyro axis: the complex amplitude of a sinusoid at one exact frequency,
//! the ratio of two such amplitudes, and the model `K e^{−sτ} ωn² / (s² + 2ζωn s + ωn²)` fitted
//! to the ratios over frequency.
//!
//! The complex amplitude comes from a least-squares sine fit at the exact frequency,
//! `x(t) ≈ a cos ωt + b sin ωt + c₀ + c₁ (t − t̄)`: on a whole number of cycles it is the DFT
//! coefficient at that frequency, but it is exact for any record length (no leakage) and the
//! constant and linear terms take the offset and a drifting bias out of it.

use nalgebra::{DMatrix, DVector, Matrix4, Vector4};
use rustfft::num_complex::Complex64;
use std::f64::consts::PI;

/// The complex amplitude of one channel at one frequency.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Phasor {
    /// `A e^{iφ}` for `x = A sin(ωt + φ)`, `t` from the record's first sample.
    pub value: Complex64,
    /// 1σ of the real and of the imaginary part, from the fit's residual.
    pub std: f64,
}

/// Why a response or a model could not be computed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FreqRespError {
    /// Fewer samples than the sine fit has unknowns, or a singular fit.
    #[error("{samples} samples cannot carry a sine fit at {freq_hz} Hz")]
    TooShort {
        /// Samples in the record.
        samples: usize,
        /// The frequency fitted, Hz.
        freq_hz: f64,
    },
    /// Fewer frequencies than the model has parameters.
    #[error("{have} frequencies, the model needs at least {need}")]
    TooFewFrequencies {
        /// Frequencies measured.
        have: usize,
        /// Frequencies the model needs: 2 with the phase, 3 with the gain alone.
        need: usize,
    },
    /// The model fit did not reach a finite minimum.
    #[error("the response model does not converge")]
    NoConvergence,
}

/// Least-squares sine fit of `x` at `freq_hz` (times `t_s`, seconds).
pub fn sine_fit(t_s: &[f64], x: &[f64], freq_hz: f64) -> Result<Phasor, FreqRespError> {
    sine_fit_rss(t_s, x, freq_hz).map(|(p, _)| p)
}

/// The level (constant term) of the same fit as [`sine_fit`], at the record's middle, and its
/// 1σ from the fit's residual: on whole cycles of the excitation, the record's mean with the
/// sine taken out exactly.
pub fn sine_fit_level(t_s: &[f64], x: &[f64], freq_hz: f64) -> Result<(f64, f64), FreqRespError> {
    let (p, inv, rss, n) = sine_fit_solve(t_s, x, freq_hz)?;
    let var = rss / (n - 4) as f64;
    Ok((p[2], (var * inv[(2, 2)]).sqrt()))
}

/// The residual variance of the sine fit of [`sine_fit_level`] (level, trend and the sine at
/// `freq_hz`): what is left of `x` beside the excitation, per sample.
pub fn sine_fit_residual_var(t_s: &[f64], x: &[f64], freq_hz: f64) -> Result<f64, FreqRespError> {
    let (_, _, rss, n) = sine_fit_solve(t_s, x, freq_hz)?;
    Ok(rss / (n - 4) as f64)
}

/// The least-squares fit of `x ≈ a cos ωt + b sin ωt + level + trend (t − t_mid)`: the
/// coefficients, the inverse normal matrix, the residual sum of squares and the count.
fn sine_fit_solve(
    t_s: &[f64],
    x: &[f64],
    freq_hz: f64,
) -> Result<(Vector4<f64>, Matrix4<f64>, f64, usize), FreqRespError> {
    let n = t_s.len().min(x.len());
    let short = FreqRespError::TooShort {
        samples: n,
        freq_hz,
    };
    if n < 6 {
        return Err(short);
    }
    let (t0, tm) = (t_s[0], (t_s[0] + t_s[n - 1]) / 2.0);
    let w = 2.0 * PI * freq_hz;
    let mut ata = Matrix4::zeros();
    let mut aty = Vector4::zeros();
    for k in 0..n {
        let (s, c) = (w * (t_s[k] - t0)).sin_cos();
        let h = Vector4::new(c, s, 1.0, t_s[k] - tm);
        ata += h * h.transpose();
        aty += h * x[k];
    }
    let inv = ata.try_inverse().ok_or(short)?;
    let p = inv * aty;
    let mut rss = 0.0;
    for k in 0..n {
        let (s, c) = (w * (t_s[k] - t0)).sin_cos();
        let h = Vector4::new(c, s, 1.0, t_s[k] - tm);
        rss += (x[k] - h.dot(&p)).powi(2);
    }
    Ok((p, inv, rss, n))
}

/// The sine fit and its residual sum of squares.
fn sine_fit_rss(t_s: &[f64], x: &[f64], freq_hz: f64) -> Result<(Phasor, f64), FreqRespError> {
    let (p, inv, rss, n) = sine_fit_solve(t_s, x, freq_hz)?;
    let var = rss / (n - 4) as f64;
    let std = (var * (inv[(0, 0)] + inv[(1, 1)]) / 2.0).sqrt();
    let phasor = Phasor {
        value: Complex64::new(p[1], p[0]),
        std,
    };
    Ok((phasor, rss))
}

/// The frequency near `guess_hz` (within ± `span` relative) where the sine fit of `x` leaves
/// the least residual: the excitation's exact frequency, by golden-section search. (Not the
/// largest amplitude: with the offset and trend terms a fit off the frequency can read more.)
pub fn peak_frequency(t_s: &[f64], x: &[f64], guess_hz: f64, span: f64) -> f64 {
    let amp = |f: f64| sine_fit_rss(t_s, x, f).map_or(f64::NEG_INFINITY, |p| -p.1);
    let (mut lo, mut hi) = (guess_hz * (1.0 - span), guess_hz * (1.0 + span));
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut fa, mut fb) = (amp(a), amp(b));
    // 40 steps shrink the interval by 0.618⁴⁰ ≈ 4e-9: far below any frequency error that matters.
    for _ in 0..40 {
        if fa > fb {
            hi = b;
            b = a;
            fb = fa;
            a = hi - g * (hi - lo);
            fa = amp(a);
        } else {
            lo = a;
            a = b;
            fa = fb;
            b = lo + g * (hi - lo);
            fb = amp(b);
        }
    }
    (lo + hi) / 2.0
}

/// A pure delay and a second-order low-pass with static gain `gain`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LowPassModel {
    /// Static (zero-frequency) gain.
    pub gain: f64,
    /// Pure delay τ, seconds.
    pub delay_s: f64,
    /// Natural frequency fn, Hz.
    pub natural_hz: f64,
    /// Damping ratio ζ.
    pub damping: f64,
}

impl LowPassModel {
    /// The response at `freq_hz`.
    pub fn response(&self, freq_hz: f64) -> Complex64 {
        let r = freq_hz / self.natural_hz;
        let lp = Complex64::new(1.0, 0.0) / Complex64::new(1.0 - r * r, 2.0 * self.damping * r);
        let delay = Complex64::from_polar(1.0, -2.0 * PI * freq_hz * self.delay_s);
        lp * delay * self.gain
    }

    /// The response's phase in degrees, continuous from 0 at zero frequency.
    pub fn phase_deg(&self, freq_hz: f64) -> f64 {
        let r = freq_hz / self.natural_hz;
        let lp = (2.0 * self.damping * r).atan2(1.0 - r * r);
        -(360.0 * freq_hz * self.delay_s + lp.to_degrees())
    }

    /// |response| over the static gain.
    pub fn relative_gain(&self, freq_hz: f64) -> f64 {
        self.response(freq_hz).norm() / self.gain.abs()
    }

    /// The −3 dB frequency of the low-pass (the delay does not change the gain), Hz.
    pub fn bandwidth_hz(&self) -> f64 {
        let a = 1.0 - 2.0 * self.damping * self.damping;
        self.natural_hz * (a + (a * a + 1.0).sqrt()).sqrt()
    }

    /// The group delay at zero frequency, `τ + 2ζ/ωn`, seconds.
    pub fn group_delay_s(&self) -> f64 {
        self.delay_s + 2.0 * self.damping / (2.0 * PI * self.natural_hz)
    }
}

/// One measured point of a response: the complex ratio at a frequency and its 1σ per component.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResponsePoint {
    /// The excitation frequency, Hz.
    pub freq_hz: f64,
    /// The output's phasor over the input's: for the table, a gyro channel's over the table
    /// rate's, `H_j(f) G_ji` (dimensionless).
    pub ratio: Complex64,
    /// 1σ of its real and of its imaginary part.
    pub std: f64,
}

/// A fitted model and the 1σ of each parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelFit {
    /// The fitted delay-plus-low-pass model.
    pub model: LowPassModel,
    /// 1σ of gain, delay (s), natural frequency (Hz), damping.
    pub std: [f64; 4],
    /// 1σ of the bandwidth (Hz) and of the low-frequency group delay (s).
    pub bandwidth_std_hz: f64,
    /// 1σ of the low-frequency group delay ([`LowPassModel::group_delay_s`]), s.
    pub group_delay_std_s: f64,
    /// Whether the phase was fitted (a reference was recorded); else gain only, delay unknown.
    pub with_phase: bool,
    /// χ² per degree of freedom of the fit.
    pub chi2_dof: f64,
}

fn model_of(p: &[f64]) -> LowPassModel {
    LowPassModel {
        gain: p[0],
        delay_s: p[1],
        natural_hz: p[2].exp(),
        damping: p[3],
    }
}

/// Residuals of the full (complex) or the gain-only fit, each over its 1σ.
fn residuals(points: &[ResponsePoint], p: &[f64], with_phase: bool) -> Vec<f64> {
    let m = model_of(p);
    let mut out = Vec::with_capacity(points.len() * 2);
    for pt in points {
        let s = pt.std.max(f64::MIN_POSITIVE);
        if with_phase {
            let d = pt.ratio - m.response(pt.freq_hz);
            out.push(d.re / s);
            out.push(d.im / s);
        } else {
            out.push((pt.ratio.norm() - m.response(pt.freq_hz).norm()) / s);
        }
    }
    out
}

/// Levenberg–Marquardt on `residuals` over the parameters flagged `free`; returns the
/// parameters and `(JᵀJ)⁻¹` over the free ones.
fn levenberg_marquardt(
    f: &dyn Fn(&[f64]) -> Vec<f64>,
    mut p: Vec<f64>,
    free: &[bool],
) -> Option<(Vec<f64>, DMatrix<f64>, f64, usize)> {
    let idx: Vec<usize> = (0..p.len()).filter(|&k| free[k]).collect();
    let jacobian = |p: &[f64]| {
        let r0 = f(p);
        let mut j = DMatrix::zeros(r0.len(), idx.len());
        for (c, &k) in idx.iter().enumerate() {
            let h = 1e-6 * p[k].abs().max(1e-3);
            let (mut a, mut b) = (p.to_vec(), p.to_vec());
            a[k] += h;
            b[k] -= h;
            let (ra, rb) = (f(&a), f(&b));
            for r in 0..r0.len() {
                j[(r, c)] = (ra[r] - rb[r]) / (2.0 * h);
            }
        }
        (DVector::from_vec(r0), j)
    };
    let mut lambda = 1e-3;
    let (mut r, mut j) = jacobian(&p);
    let mut cost = r.norm_squared();
    for _ in 0..200 {
        let jtj = j.transpose() * &j;
        let g = j.transpose() * &r;
        let damped = &jtj + DMatrix::from_diagonal(&jtj.diagonal().map(|d| d.max(1e-12))) * lambda;
        let step = damped.cholesky()?.solve(&(-g));
        let mut trial = p.clone();
        for (c, &k) in idx.iter().enumerate() {
            trial[k] += step[c];
        }
        let rt = DVector::from_vec(f(&trial));
        let ct = rt.norm_squared();
        if ct.is_finite() && ct < cost {
            let done = (cost - ct) <= 1e-12 * cost.max(1e-300);
            p = trial;
            cost = ct;
            (r, j) = jacobian(&p);
            lambda = (lambda / 3.0).max(1e-12);
            if done {
                break;
            }
        } else {
            lambda *= 4.0;
            if lambda > 1e12 {
                break;
            }
        }
    }
    let inv = (j.transpose() * &j).try_inverse()?;
    Some((p, inv, cost, r.len()))
}

/// Starting values: the gain from the lowest frequency, and for each trial damping the natural
/// frequency that puts the model's gain through the measured gain at the highest frequency.
fn starts(points: &[ResponsePoint]) -> Vec<Vec<f64>> {
    let first = points[0];
    let gain = first.ratio.norm() * first.ratio.re.signum();
    let last = points[points.len() - 1];
    let rel = (last.ratio.norm() / gain.abs()).clamp(0.05, 0.999);
    let mut out = Vec::new();
    for zeta in [0.3, 0.5, 0.7, 0.9] {
        // Bisect fn on the relative gain at the top frequency (it rises with fn).
        let (mut lo, mut hi) = (last.freq_hz * 0.1, last.freq_hz * 100.0);
        for _ in 0..60 {
            let mid = (lo * hi).sqrt();
            let m = LowPassModel {
                gain: 1.0,
                delay_s: 0.0,
                natural_hz: mid,
                damping: zeta,
            };
            if m.relative_gain(last.freq_hz) < rel {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        out.push(vec![gain, 0.0, (lo * hi).sqrt().ln(), zeta]);
    }
    out
}

/// The low-frequency slope of the measured phase: the group delay, seconds.
fn phase_slope(points: &[ResponsePoint], gain: f64) -> f64 {
    let low: Vec<&ResponsePoint> = points.iter().take(3).collect();
    let (mut sw, mut swp) = (0.0, 0.0);
    for p in low {
        let w = 2.0 * PI * p.freq_hz;
        let phase = (p.ratio / gain).arg();
        sw += w * w;
        swp += w * phase;
    }
    -swp / sw
}

/// Fit the model to points sorted by frequency. With `with_phase` the complex ratios are
/// fitted (gain, delay, fn, ζ); without, their magnitudes (gain, fn, ζ; the delay is unknown).
pub fn fit_model(points: &[ResponsePoint], with_phase: bool) -> Result<ModelFit, FreqRespError> {
    let need = if with_phase { 2 } else { 3 };
    if points.len() < need {
        return Err(FreqRespError::TooFewFrequencies {
            have: points.len(),
            need,
        });
    }
    // Stage 1: the gain alone (the delay does not change it), from several dampings.
    let gain_only = |p: &[f64]| residuals(points, p, false);
    let mut best: Option<(Vec<f64>, DMatrix<f64>, f64, usize)> = None;
    for p0 in starts(points) {
        if let Some(fit) = levenberg_marquardt(&gain_only, p0, &[true, false, true, true]) {
            if best.as_ref().is_none_or(|b| fit.2 < b.2) {
                best = Some(fit);
            }
        }
    }
    let (mut p, _, _, _) = best.ok_or(FreqRespError::NoConvergence)?;
    let free: [bool; 4] = if with_phase {
        // Stage 2: the delay from the low-frequency phase slope, then everything together.
        let m = model_of(&p);
        p[1] = phase_slope(points, p[0]) - (m.group_delay_s() - m.delay_s);
        [true, true, true, true]
    } else {
        [true, false, true, true]
    };
    let full = |q: &[f64]| residuals(points, q, with_phase);
    let (p, inv, cost, m) =
        levenberg_marquardt(&full, p, &free).ok_or(FreqRespError::NoConvergence)?;
    finish_fit(&p, &inv, cost, m, &free, with_phase)
}

/// Covariance of the free parameters (scaled by χ²/dof when above 1) and of the derived figures.
fn finish_fit(
    p: &[f64],
    inv: &DMatrix<f64>,
    cost: f64,
    residuals: usize,
    free: &[bool; 4],
    with_phase: bool,
) -> Result<ModelFit, FreqRespError> {
    let n_free = free.iter().filter(|f| **f).count();
    let dof = residuals.saturating_sub(n_free).max(1);
    let chi2_dof = cost / dof as f64;
    let scale = chi2_dof.max(1.0);
    let idx: Vec<usize> = (0..4).filter(|&k| free[k]).collect();
    let mut cov = DMatrix::zeros(4, 4);
    for (a, &i) in idx.iter().enumerate() {
        for (b, &j) in idx.iter().enumerate() {
            cov[(i, j)] = inv[(a, b)] * scale;
        }
    }
    let model = model_of(p);
    if !(model.natural_hz.is_finite() && model.damping > 0.0 && model.gain.is_finite()) {
        return Err(FreqRespError::NoConvergence);
    }
    // Derived figures by linear propagation over numeric gradients (in the fitted parameters).
    let spread = |g: &dyn Fn(&LowPassModel) -> f64| {
        let grad: Vec<f64> = (0..4)
            .map(|k| {
                let h = 1e-6 * p[k].abs().max(1e-3);
                let (mut a, mut b) = (p.to_vec(), p.to_vec());
                a[k] += h;
                b[k] -= h;
                (g(&model_of(&a)) - g(&model_of(&b))) / (2.0 * h)
            })
            .collect();
        let gv = DVector::from_vec(grad);
        (gv.transpose() * &cov * &gv)[(0, 0)].max(0.0).sqrt()
    };
    let std = [
        spread(&|m| m.gain),
        spread(&|m| m.delay_s),
        spread(&|m| m.natural_hz),
        spread(&|m| m.damping),
    ];
    Ok(ModelFit {
        model,
        std,
        bandwidth_std_hz: spread(&|m| m.bandwidth_hz()),
        group_delay_std_s: spread(&|m| m.group_delay_s()),
        with_phase,
        chi2_dof,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sine_fit_reads_amplitude_and_phase_off_a_partial_cycle() {
        let (a, phi, f) = (2.5, 0.7, 3.3);
        let t: Vec<f64> = (0..1234).map(|k| k as f64 / 500.0).collect();
        let x: Vec<f64> = t
            .iter()
            .map(|t| a * (2.0 * PI * f * t + phi).sin() + 0.3 + 0.01 * t)
            .collect();
        let p = sine_fit(&t, &x, f).unwrap();
        assert!((p.value.norm() - a).abs() < 1e-12, "{p:?}");
        assert!((p.value.arg() - phi).abs() < 1e-12);
        let found = peak_frequency(&t, &x, 3.25, 0.05);
        assert!((found - f).abs() < 1e-7, "{found}");
    }

    #[test]
    fn bandwidth_of_a_butterworth_is_its_natural_frequency() {
        let m = LowPassModel {
            gain: 1.0,
            delay_s: 0.0,
            natural_hz: 70.0,
            damping: std::f64::consts::FRAC_1_SQRT_2,
        };
        assert!((m.bandwidth_hz() - 70.0).abs() < 1e-9);
        assert!((m.relative_gain(70.0) - 0.5f64.sqrt()).abs() < 1e-12);
        // Phase of a second-order section at its natural frequency: −90°.
        assert!((m.phase_deg(70.0) + 90.0).abs() < 1e-9);
    }

    #[test]
    fn model_fit_recovers_exact_points() {
        let truth = LowPassModel {
            gain: 0.98,
            delay_s: 0.003,
            natural_hz: 62.0,
            damping: 0.6,
        };
        let points: Vec<ResponsePoint> = [0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 40.0, 80.0]
            .iter()
            .map(|&f| ResponsePoint {
                freq_hz: f,
                ratio: truth.response(f),
                std: 1e-6,
            })
            .collect();
        let fit = fit_model(&points, true).unwrap();
        assert!((fit.model.delay_s - truth.delay_s).abs() < 1e-9, "{fit:?}");
        assert!((fit.model.natural_hz - truth.natural_hz).abs() < 1e-6);
        let gain_only = fit_model(&points, false).unwrap();
        assert!((gain_only.model.bandwidth_hz() - truth.bandwidth_hz()).abs() < 1e-5);
    }
}
