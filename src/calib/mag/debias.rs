//! The norm fit without its errors-in-variables bias: adjusted least squares of the squared norm.
//!
//! Each raw reading is `x = x₀ + n`, the noise `n` of covariance `Σ = s² I` (µT², per axis). The
//! norm fit treats `x` as exact, and on a cloud with gaps that leaves it a bias of order `s²/F`
//! times the cloud's ill-conditioning: with `y = W (x − b)` and `q = |y|² − F²`, the noise's own
//! share of `|y|²` is `tr C` (`C = W Σ Wᵀ`), and at the truth the least-squares gradient
//! `Σ q ∂q/∂b = −2 Σ q A d` keeps the mean `−2 s² A (2A + tr A) Σ d₀` (`A = WᵀW`, `d₀ = x₀ − b`):
//! a full sphere cancels it (`Σ d₀ ≈ 0`), a cloud on one side of the sphere does not.
//!
//! The cure (the adjusted least squares of Kukush, Markovsky and Van Huffel for implicit quadratic
//! models) is an objective whose expectation over the noise is the noise-free one for every
//! parameter: with `q = |y|² − tr C − F²` (the noise's share subtracted),
//! `E q = q₀` and `E q² = q₀² + 4 y₀ᵀ C y₀ + 2 tr C²` (Gaussian noise), and since
//! `E yᵀ C y = y₀ᵀ C y₀ + tr C²`,
//!
//! `J(θ) = Σᵢ [qᵢ² − 4 yᵢᵀ C yᵢ + 2 tr C²]`
//!
//! has `E J(θ) = Σᵢ q₀ᵢ(θ)²` at every `θ`: its minimum tends to the truth as the samples grow
//! (consistent), whatever the cloud's shape. With `Σ = s² I`: `tr C = s² tr A`,
//! `yᵀ C y = s² |A d|²`, `tr C² = s⁴ tr A²`. Weighted by `1/(2Fσ)²` (`q ≈ 2F (|y| − F)`) it
//! stands beside the windows' dip residuals as the norm's residuals do in [`super::lm`].
//!
//! `s²` is read from the data ([`noise_variance`]): the corrected norm's scatter about its own
//! mean within each still window (a rotation does not move the norm, so the hand's tremor is not
//! counted; a misfit that changes slowly with attitude or time is not either), or, without
//! windows, the norm residual's robust σ. Both through the radial gain `uᵀ W Wᵀ u` of each
//! reading's direction `u`.

use super::lm::{self, DipObs, Problem, Shape};
use super::robust::integrated_autocorrelation;
use levenberg_marquardt::LeastSquaresProblem;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Still windows with fewer samples than this say nothing of the noise (their scatter about
/// their own mean has too few degrees of freedom to pool).
pub const MIN_WINDOW_SAMPLES: usize = 5;
/// Windows fewer than this: the noise is read from the whole session's residual instead.
pub const MIN_NOISE_WINDOWS: usize = 3;
/// Gauss–Newton steps at most: the start (the plain norm fit) is within `O(s²/F)` of the
/// adjusted minimum, and each step shrinks the distance by a factor of order `s²/F²` times the
/// cloud's conditioning, so two or three suffice; the rest is a margin.
const MAX_STEPS: usize = 20;
/// A step smaller than this (relative to the parameters' size, 1 µT or 1 for `W`) ends the
/// iteration: far below any 1σ reported, and above the sums' rounding over 10⁵ samples.
const STEP_TOL: f64 = 1e-11;

/// The raw readings' noise variance per axis, µT², isotropic: pooled from the corrected norm's
/// scatter about its mean within each still window of `groups` (the inlier raw readings of each),
/// each window's sum of squares over `(n − τ)` times its mean radial gain `uᵀ W Wᵀ u`, `τ` the
/// deviations' integrated autocorrelation (a chip's filter makes neighbours agree, and the
/// window's own mean then takes `τ` samples' worth of the noise, not one); with fewer than
/// [`MIN_NOISE_WINDOWS`] usable windows, `robust_sigma²` (the norm residual's, µT) over the mean
/// radial gain of `all`.
pub fn noise_variance(
    w: &Matrix3<f64>,
    b: &Vector3<f64>,
    groups: &[Vec<Vector3<f64>>],
    all: &[Vector3<f64>],
    robust_sigma: f64,
) -> f64 {
    let wwt = w * w.transpose();
    let gain = |y: &Vector3<f64>| {
        let u = y.normalize();
        u.dot(&(wwt * u))
    };
    // Each usable window's deviations from its mean norm and its mean radial gain.
    let mut windows: Vec<(Vec<f64>, f64)> = Vec::new();
    for g in groups.iter().filter(|g| g.len() >= MIN_WINDOW_SAMPLES) {
        let ys: Vec<Vector3<f64>> = g.iter().map(|x| w * (x - b)).collect();
        let n = ys.len() as f64;
        let mean = ys.iter().map(|y| y.norm()).sum::<f64>() / n;
        let dev = ys.iter().map(|y| y.norm() - mean).collect();
        windows.push((dev, ys.iter().map(gain).sum::<f64>() / n));
    }
    if windows.len() >= MIN_NOISE_WINDOWS {
        let all_dev: Vec<f64> = windows
            .iter()
            .flat_map(|(d, _)| d.iter().copied())
            .collect();
        let tau = integrated_autocorrelation(&all_dev);
        let (mut ss, mut dof_gain) = (0.0, 0.0);
        for (dev, g) in windows.iter().filter(|(d, _)| d.len() as f64 > 2.0 * tau) {
            ss += dev.iter().map(|v| v * v).sum::<f64>();
            dof_gain += (dev.len() as f64 - tau) * g;
        }
        if dof_gain > 0.0 {
            return ss / dof_gain;
        }
    }
    let g = all.iter().map(|x| gain(&(w * (x - b)))).sum::<f64>() / all.len().max(1) as f64;
    if g > 0.0 {
        robust_sigma * robust_sigma / g
    } else {
        0.0
    }
}

/// The adjusted objective's pieces at `(W, b)` for readings `points`, field `f` and noise `s2`:
/// the residuals `qᵢ` and their Jacobian rows (by `W`'s numbers as `shape` has them, then `b`,
/// then the drift `d` when the hard iron drifts: `b`'s times `tᵢ − t̄`), and the gradient of the
/// correction `P = −4 s² Σ |A dᵢ|² + 2 N s⁴ tr A²` (`dᵢ = xᵢ − b(tᵢ)`).
struct Adjusted {
    q: Vec<f64>,
    rows: Vec<Vec<f64>>,
    grad_p: Vec<f64>,
}

fn adjusted(
    (w, p): (&Matrix3<f64>, &DVector<f64>),
    (points, drift): (&[Vector3<f64>], Option<&[f64]>),
    (f, s2): (f64, f64),
    shape: Shape,
) -> Adjusted {
    let (_, b, _) = lm::unpack(p, shape);
    let rate = lm::drift_of(p, shape);
    let nw = lm::w_len(shape);
    let width = nw + 3 + if drift.is_some() { 3 } else { 0 };
    let a = w.transpose() * w;
    let tr_c = s2 * a.trace();
    let (mut q, mut rows) = (
        Vec::with_capacity(points.len()),
        Vec::with_capacity(points.len()),
    );
    let (mut scatter, mut sum, mut sum_t) = (Matrix3::zeros(), Vector3::zeros(), Vector3::zeros());
    for (k, x) in points.iter().enumerate() {
        let dt = drift.map_or(0.0, |t| t[k]);
        let d = x - b - rate * dt;
        let y = w * d;
        q.push(y.norm_squared() - tr_c - f * f);
        // ∂q/∂W = 2 y dᵀ − 2 s² W; ∂q/∂b = −2 A d; ∂q/∂d = ∂q/∂b (t − t̄).
        let mut row = vec![0.0; width];
        lm::w_grad(
            &(2.0 * y * d.transpose() - 2.0 * s2 * w),
            shape,
            &mut row[..nw],
        );
        let db = -2.0 * a * d;
        row[nw..nw + 3].copy_from_slice(db.as_slice());
        if drift.is_some() {
            row[nw + 3..].copy_from_slice((db * dt).as_slice());
        }
        rows.push(row);
        scatter += d * d.transpose();
        sum += d;
        sum_t += d * dt;
    }
    // ∂P/∂W = −8 s² W (A S + S A) + 8 N s⁴ W A, ∂P/∂b = 8 s² A² Σ d (S = Σ d dᵀ),
    // ∂P/∂d = 8 s² A² Σ d (t − t̄).
    let n = points.len() as f64;
    let gw = -8.0 * s2 * w * (a * scatter + scatter * a) + 8.0 * n * s2 * s2 * w * a;
    let mut grad_p = vec![0.0; width];
    lm::w_grad(&gw, shape, &mut grad_p[..nw]);
    grad_p[nw..nw + 3].copy_from_slice((8.0 * s2 * a * a * sum).as_slice());
    if drift.is_some() {
        grad_p[nw + 3..].copy_from_slice((8.0 * s2 * a * a * sum_t).as_slice());
    }
    Adjusted { q, rows, grad_p }
}

/// Where the adjusted objective's row `k` (of [`adjusted`]'s width) goes in the parameters (`W`,
/// `b`, then `s` with windows, then `d` when the hard iron drifts): its `W` and `b` first, its
/// drift last.
fn column(k: usize, nw: usize, np: usize) -> usize {
    if k < nw + 3 {
        k
    } else {
        np - 3 + (k - nw - 3)
    }
}

/// The parameters `p` (`W`, `b`, with `dips` `s`, and with `drift` the hard iron's drift, as
/// [`lm::pack`] and [`lm::with_drift`] have them) moved from the plain norm fit's minimum to the
/// adjusted one: Gauss–Newton on `J/(2Fσ)² + Σ (dip residual / σ_w)²`, the Hessian that of the
/// residuals alone (the correction's own is `O(s²)` smaller and only slows the step, never moves
/// the minimum). `p` unchanged when `s2` is 0, or when a step is singular or does not stay
/// finite (the plain fit then stands).
pub fn adjusted_minimum(
    (points, dips, drift): (&[Vector3<f64>], &[DipObs], Option<lm::DriftTimes<'_>>),
    p: &DVector<f64>,
    shape: Shape,
    (target, sigma): (f64, f64),
    s2: f64,
) -> DVector<f64> {
    if s2.is_nan() || s2 <= 0.0 || points.is_empty() {
        return p.clone();
    }
    let weight = 1.0 / (2.0 * target * sigma);
    let nw = lm::w_len(shape);
    let mut p = p.clone();
    for _ in 0..MAX_STEPS {
        let (w, _, _) = lm::unpack(&p, shape);
        let adj = adjusted(
            (&w, &p),
            (points, drift.map(|d| d.points)),
            (target, s2),
            shape,
        );
        let np = p.len();
        let mut h = DMatrix::<f64>::zeros(np, np);
        let mut g = DVector::<f64>::zeros(np);
        let mut full = DVector::zeros(np);
        for (row, q) in adj.rows.iter().zip(&adj.q) {
            for (k, v) in row.iter().enumerate() {
                full[column(k, nw, np)] = v * weight;
            }
            h += &full * full.transpose();
            g += &full * (q * weight);
        }
        for (k, v) in adj.grad_p.iter().enumerate() {
            g[column(k, nw, np)] += 0.5 * v * weight * weight;
        }
        if !dips.is_empty() {
            let dip_only = Problem {
                points: &[],
                sigma,
                target,
                dips,
                shape,
                p: p.clone(),
                drift: drift.map(|d| lm::DriftTimes {
                    points: &[],
                    dips: d.dips,
                }),
            };
            let (Some(jd), Some(rd)) = (dip_only.jacobian(), dip_only.residuals()) else {
                return p;
            };
            h += jd.transpose() * &jd;
            g += jd.transpose() * rd;
        }
        let Some(step) = h.cholesky().map(|c| -c.solve(&g)) else {
            return p;
        };
        if step.iter().any(|v| !v.is_finite()) {
            return p;
        }
        p += &step;
        let scale = p.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        if step.amax() < STEP_TOL * scale {
            break;
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The correction's gradient is the derivative of `P` (central differences).
    #[test]
    fn the_corrections_gradient_is_its_derivative() {
        let points = vec![
            Vector3::new(30.0, 10.0, -20.0),
            Vector3::new(-5.0, 40.0, 8.0),
            Vector3::new(12.0, -30.0, 25.0),
        ];
        let s2 = 0.3;
        let dt = [-30.0, 5.0, 25.0];
        let p_of = |p: &DVector<f64>, shape: Shape, drift: bool| {
            let (w, b, _) = lm::unpack(p, shape);
            let d = if drift {
                lm::drift_of(p, shape)
            } else {
                Vector3::zeros()
            };
            let a = w.transpose() * w;
            let n = points.len() as f64;
            -4.0 * s2
                * points
                    .iter()
                    .zip(&dt)
                    .map(|(x, t)| (a * (x - b - d * *t)).norm_squared())
                    .sum::<f64>()
                + 2.0 * n * s2 * s2 * (a * a).trace()
        };
        let cases = [
            Shape::Scalar,
            Shape::Diagonal,
            Shape::Symmetric,
            Shape::General,
        ]
        .into_iter()
        .flat_map(|s| [(s, false), (s, true)]);
        for (shape, drift) in cases {
            let w = Matrix3::new(1.05, 0.02, 0.01, 0.03, 0.97, -0.02, 0.0, 0.01, 1.01);
            let w = if shape == Shape::General {
                w
            } else {
                (w + w.transpose()) / 2.0
            };
            let p = lm::pack(&w, &Vector3::new(3.0, -2.0, 1.0), None, shape);
            let p = if drift {
                lm::with_drift(&p, &Vector3::new(0.02, -0.01, 0.03))
            } else {
                p
            };
            let (w, _, _) = lm::unpack(&p, shape);
            let times = drift.then_some(&dt[..]);
            let adj = adjusted((&w, &p), (&points, times), (48.0, s2), shape);
            for c in 0..p.len() {
                let h = 1e-5;
                let (mut up, mut down) = (p.clone(), p.clone());
                up[c] += h;
                down[c] -= h;
                let num = (p_of(&up, shape, drift) - p_of(&down, shape, drift)) / (2.0 * h);
                let tol = 1e-6 * (1.0 + num.abs());
                assert!(
                    (num - adj.grad_p[c]).abs() < tol,
                    "{shape:?} drift {drift} {c}: {num} vs {}",
                    adj.grad_p[c]
                );
            }
        }
    }

    /// Readings of a field `F = 48` µT through soft iron `D` (`W = D⁻¹`) and hard iron `b`, their
    /// directions within 110° of one pole only (the cloud's gaps a third of the sphere), white
    /// noise of `s`.
    fn capped_cloud(
        seed: u64,
        n: usize,
        s: f64,
    ) -> (Vec<Vector3<f64>>, Matrix3<f64>, Vector3<f64>) {
        use rand::{Rng, SeedableRng};
        use rand_distr::StandardNormal;
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
        let d = Matrix3::new(1.06, 0.03, -0.02, 0.03, 0.95, 0.01, -0.02, 0.01, 1.02);
        let b = Vector3::new(12.0, -7.0, 20.0);
        let cos_max = 110f64.to_radians().cos();
        let mut pts = Vec::with_capacity(n);
        while pts.len() < n {
            let u = Vector3::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal)).normalize();
            if u.z < cos_max {
                continue;
            }
            let noise = Vector3::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal)) * s;
            pts.push(b + d * u * 48.0 + noise);
        }
        (pts, d.try_inverse().unwrap(), b)
    }

    /// On a cloud with a large gap the plain norm fit's hard iron is biased (its mean error over
    /// 96 clouds several standard errors from zero); the adjusted least squares' is not, and is
    /// no further from the truth on average.
    #[test]
    fn the_adjusted_fit_removes_the_norm_fits_bias_on_a_capped_cloud() {
        let (s, shape) = (1.0, Shape::Symmetric);
        let (mut plain, mut adjusted) = (Vec::new(), Vec::new());
        for seed in 0..96u64 {
            let (pts, w, b) = capped_cloud(seed, 3000, s);
            let problem = Problem {
                points: &pts,
                sigma: s,
                target: 48.0,
                dips: &[],
                shape,
                p: lm::pack(&w, &b, None, shape),
                drift: None,
            };
            let solved = lm::minimise(problem).unwrap();
            let (_, b_plain, _) = lm::unpack(&solved.p, shape);
            let s2 = noise_variance(&w, &b, &[], &pts, s);
            let q = adjusted_minimum((&pts, &[], None), &solved.p, shape, (48.0, s), s2);
            let (_, b_adj, _) = lm::unpack(&q, shape);
            plain.push(b_plain - b);
            adjusted.push(b_adj - b);
        }
        // The mean error and its standard error, per axis, µT.
        let stats = |e: &[Vector3<f64>]| {
            let n = e.len() as f64;
            let mean = e.iter().sum::<Vector3<f64>>() / n;
            let var = e
                .iter()
                .map(|v| (v - mean).component_mul(&(v - mean)))
                .sum::<Vector3<f64>>()
                / (n - 1.0);
            (mean, var.map(|v| (v / n).sqrt()))
        };
        let ((mp, sp), (ma, sa)) = (stats(&plain), stats(&adjusted));
        println!("plain: mean error {mp:?} ± {sp:?}; adjusted: {ma:?} ± {sa:?}");
        assert!(
            mp.component_div(&sp).amax() > 5.0,
            "the plain fit shows no bias: {mp:?} ± {sp:?}"
        );
        assert!(
            ma.component_div(&sa).amax() < 3.0,
            "the adjusted fit's bias: {ma:?} ± {sa:?}"
        );
        let rms = |e: &[Vector3<f64>]| {
            (e.iter().map(|v| v.norm_squared()).sum::<f64>() / e.len() as f64).sqrt()
        };
        assert!(
            rms(&adjusted) < rms(&plain),
            "{} vs {}",
            rms(&adjusted),
            rms(&plain)
        );
    }
}
