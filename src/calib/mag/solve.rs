//! The fit itself ([`fit`]): the algebraic start, the robust norm fit, the alignment from the
//! still windows, the 1σ figures and what is said.

use super::blocks;
use super::debias;
use super::drift::{self, IronDrift, Times};
use super::ellipsoid::{self, sqrt_spd, Ellipsoid};
use super::lm::{self, DipObs, Problem, Shape};
use super::robust::{integrated_autocorrelation, outlier_runs, robust_sigma};
use super::*;
use crate::calib::core::samples::{Sample, Samples};
use levenberg_marquardt::LeastSquaresProblem;
use nalgebra::DVector;

/// Rounds of outlier rejection and refitting, at most.
const ROUNDS: usize = 6;
/// Rounds of the windows' misfit estimate.
const MISFIT_ROUNDS: usize = 3;

/// The samples with a field: their indices, times and raw readings.
struct Points {
    index: Vec<usize>,
    t_s: Vec<f64>,
    raw: Vec<Vector3<f64>>,
}

impl Points {
    /// The points without those `out` marks.
    fn without(self, out: &[bool]) -> Points {
        let keep = |k: &usize| !out[*k];
        let idx: Vec<usize> = (0..self.raw.len()).filter(keep).collect();
        Points {
            index: idx.iter().map(|&k| self.index[k]).collect(),
            t_s: idx.iter().map(|&k| self.t_s[k]).collect(),
            raw: idx.iter().map(|&k| self.raw[k]).collect(),
        }
    }
}

fn points_of(samples: &Samples) -> Points {
    let mut p = Points {
        index: Vec::new(),
        t_s: Vec::new(),
        raw: Vec::new(),
    };
    for (k, s) in samples.iter().enumerate() {
        if let Some(m) = samples
            .mag(k)
            .get()
            .filter(|m| m.iter().all(|v| v.is_finite()))
        {
            p.index.push(k);
            p.t_s.push(s.t_s);
            p.raw.push(m);
        }
    }
    p
}

/// The robust norm fit (`W` symmetric): the fit on the inliers, the inlier mask, the spans.
struct NormFit {
    w: Matrix3<f64>,
    b: Vector3<f64>,
    sigma: f64,
    inlier: Vec<bool>,
    runs: Vec<(usize, usize)>,
}

fn norm_residuals(w: &Matrix3<f64>, b: &Vector3<f64>, pts: &[Vector3<f64>], f: f64) -> Vec<f64> {
    pts.iter().map(|x| (w * (x - b)).norm() - f).collect()
}

fn robust_norm_fit(
    pts: &Points,
    start: &Ellipsoid,
    target: f64,
    shape: Shape,
) -> Result<NormFit, MagError> {
    let (mut w, mut b) = (start.w * target, start.b);
    let mut inlier = vec![true; pts.raw.len()];
    let mut runs = Vec::new();
    let mut sigma = robust_sigma(&norm_residuals(&w, &b, &pts.raw, target)).max(1e-9);
    for _ in 0..ROUNDS {
        let used: Vec<Vector3<f64>> = used_points(&pts.raw, &inlier);
        let problem = Problem {
            points: &used,
            sigma,
            target,
            dips: &[],
            shape,
            p: lm::pack(&w, &b, None, shape),
            drift: None,
        };
        let solved = lm::minimise(problem).map_err(MagError::NotConverged)?;
        (w, b, _) = lm::unpack(&solved.p, shape);
        let r = norm_residuals(&w, &b, &pts.raw, target);
        let kept: Vec<f64> = r
            .iter()
            .zip(&inlier)
            .filter(|(_, &i)| i)
            .map(|(v, _)| *v)
            .collect();
        sigma = robust_sigma(&kept).max(1e-9);
        runs = outlier_runs(&r, sigma, &pts.t_s);
        let mut next = vec![true; r.len()];
        for &(a, e) in &runs {
            next[a..e].iter_mut().for_each(|v| *v = false);
        }
        if next == inlier {
            break;
        }
        inlier = next;
    }
    Ok(NormFit {
        w,
        b,
        sigma,
        inlier,
        runs,
    })
}

fn used_points(raw: &[Vector3<f64>], inlier: &[bool]) -> Vec<Vector3<f64>> {
    raw.iter()
        .zip(inlier)
        .filter(|(_, &i)| i)
        .map(|(x, _)| *x)
        .collect()
}

/// Each window's mean raw field over its inlier samples and gravity, with the dip cosine's 1σ
/// from the norm's noise `sigma` at field `f` and gravity's own noise (`cos² dip` of each: only
/// the components across the field and across gravity move the cosine).
fn dip_observations(
    windows: &[MagWindow],
    samples: &Samples,
    mask: &[Option<bool>],
    sigma: f64,
    f: f64,
    cos2: f64,
) -> Vec<(usize, DipObs)> {
    windows
        .iter()
        .enumerate()
        .filter_map(|(k, w)| {
            let xs: Vec<Vector3<f64>> = (w.start..w.end.min(samples.len()))
                .filter(|&i| mask[i] == Some(true))
                .filter_map(|i| samples.mag(i).get())
                .collect();
            if xs.len() < 2 || 2 * xs.len() < w.end - w.start {
                return None;
            }
            let n = xs.len() as f64;
            let var = cos2 * ((sigma / f).powi(2) / n + w.up_var);
            Some((
                k,
                DipObs {
                    mean: xs.iter().sum::<Vector3<f64>>() / n,
                    up: w.up,
                    sigma: var.sqrt().max(1e-12),
                },
            ))
        })
        .collect()
}

/// The start of the alignment: `M` (`≈ α R`) and `s` from `ĝᵀ M v = s` over the windows, by the
/// smallest singular vector; `R` the nearest rotation, `s` its mean over the windows.
fn rotation_start(dips: &[DipObs], w: &Matrix3<f64>, b: &Vector3<f64>) -> Option<Matrix3<f64>> {
    let mut a = DMatrix::zeros(dips.len(), 10);
    for (k, d) in dips.iter().enumerate() {
        let v = (w * (d.mean - b)).normalize();
        for i in 0..3 {
            for j in 0..3 {
                a[(k, 3 * i + j)] = d.up[i] * v[j];
            }
        }
        a[(k, 9)] = -1.0;
    }
    let svd = (a.transpose() * &a).symmetric_eigen();
    let (k, _) = svd
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.total_cmp(y.1))?;
    let v = svd.eigenvectors.column(k);
    let m = Matrix3::from_fn(|i, j| v[3 * i + j]);
    let s = m.svd(true, true);
    let (u, vt) = (s.u?, s.v_t?);
    let mut r = u * vt;
    if r.determinant() < 0.0 {
        // −M is the same solution: a right-handed magnetometer is a rotation, not a mirror.
        let neg = (-m).svd(true, true);
        r = neg.u? * neg.v_t?;
    }
    (r.determinant() > 0.0).then_some(r)
}

/// The joint fit with the windows: general `W`, `b`, `s`, the windows' misfit estimated by the
/// method of moments (their χ² made their degrees of freedom). The problem at the minimum, the
/// misfit variance and χ² per degree of freedom against the noise alone.
fn aligned_fit<'a>(
    used: &'a [Vector3<f64>],
    dips: &'a mut Vec<DipObs>,
    start: (Matrix3<f64>, Vector3<f64>),
    sigma: f64,
    target: f64,
) -> Result<(DVector<f64>, f64), MagError> {
    let r = rotation_start(dips, &start.0, &start.1).ok_or(MagError::Singular)?;
    let w = r * start.0;
    let s0 = dips
        .iter()
        .map(|d| d.up.dot(&(w * (d.mean - start.1)).normalize()))
        .sum::<f64>()
        / dips.len() as f64;
    let noise: Vec<f64> = dips.iter().map(|d| d.sigma).collect();
    let mut p = lm::pack(&w, &start.1, Some(s0), Shape::General);
    let dof = dips.len().saturating_sub(4).max(1) as f64;
    let mut chi2_noise = f64::NAN;
    for round in 0..MISFIT_ROUNDS {
        let problem = Problem {
            points: used,
            sigma,
            target,
            dips,
            shape: Shape::General,
            p: p.clone(),
            drift: None,
        };
        let solved = lm::minimise(problem).map_err(MagError::NotConverged)?;
        p = solved.p.clone();
        let (_, res) = solved.raw_residuals();
        let chi2 = |tau2: f64| -> f64 {
            res.iter()
                .zip(&noise)
                .map(|(r, s)| r * r / (s * s + tau2))
                .sum::<f64>()
                / dof
        };
        if round == 0 {
            chi2_noise = chi2(0.0);
        }
        let tau2 = if chi2(0.0) <= 1.0 {
            0.0
        } else {
            let (mut lo, mut hi) = (0.0, res.iter().map(|r| r * r).fold(0.0, f64::max));
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if chi2(mid) > 1.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            hi
        };
        for (d, s) in dips.iter_mut().zip(&noise) {
            d.sigma = (s * s + tau2).sqrt();
        }
    }
    Ok((p, chi2_noise))
}

/// Fit the magnetometer of `samples` (those with `mag`), aligned to the accelerometer's frame
/// when at least [`MIN_DIP_WINDOWS`] still `windows` keep enough samples.
pub fn fit(
    samples: &Samples,
    windows: &[MagWindow],
    settings: &MagSettings,
) -> Result<MagFit, MagError> {
    fit_shape(samples, windows, settings, Shape::Symmetric)
}

/// The sphere through `points` by linear least squares (`|x|² = 2 x·c + d`): the start of a
/// reduced fit where the cloud is too thin for an ellipsoid.
fn sphere_start(points: &[Vector3<f64>]) -> Option<Ellipsoid> {
    let mut a = nalgebra::Matrix4::zeros();
    let mut y = nalgebra::Vector4::zeros();
    for x in points {
        let row = nalgebra::Vector4::new(2.0 * x.x, 2.0 * x.y, 2.0 * x.z, 1.0);
        a += row * row.transpose();
        y += row * x.norm_squared();
    }
    let v = a.try_inverse()? * y;
    let c = Vector3::new(v[0], v[1], v[2]);
    let r2 = v[3] + c.norm_squared();
    (r2 > 0.0).then(|| Ellipsoid {
        w: Matrix3::identity() / r2.sqrt(),
        b: c,
    })
}

/// [`fit`] with `W` of `shape`: `Symmetric` is the ellipsoid (aligned, and so general, with the
/// windows), `Diagonal` and `Scalar` fit fewer numbers on the magnetometer's own axes, for a
/// cloud too thin to determine the ellipsoid.
pub fn fit_shape(
    samples: &Samples,
    windows: &[MagWindow],
    settings: &MagSettings,
    shape: Shape,
) -> Result<MagFit, MagError> {
    let pts = points_of(samples);
    let levels = clip::levels(&pts.raw);
    let at_level = clip::mask(&pts.raw, &levels);
    let clipped = at_level.iter().filter(|&&v| v).count();
    let all = pts.raw.len();
    match fit_points((pts, &levels, &at_level), samples, windows, settings, shape) {
        Err(e) if clipped > 0 && !matches!(e, MagError::Clipped { .. }) => Err(MagError::Clipped {
            levels,
            clipped,
            samples: all,
            why: ClipWhy::NoFit(Box::new(e)),
        }),
        r => r,
    }
}

/// [`fit_shape`] of the points with a field, the full-scale levels and the samples at them.
fn fit_points(
    (pts, levels, at_level): (Points, &[clip::ClipLevel], &[bool]),
    samples: &Samples,
    windows: &[MagWindow],
    settings: &MagSettings,
    shape: Shape,
) -> Result<MagFit, MagError> {
    if pts.raw.len() < MIN_SAMPLES {
        return Err(MagError::TooFew {
            found: pts.raw.len(),
            needed: MIN_SAMPLES,
        });
    }
    // The chip's full scale: its samples are not the field.
    let clipped = at_level.iter().filter(|&&v| v).count();
    let all = pts.raw.len();
    let pts = pts.without(at_level);
    let refuse = |why: ClipWhy| MagError::Clipped {
        levels: levels.to_vec(),
        clipped,
        samples: all,
        why,
    };
    if clipped > 0 && pts.raw.len() < MIN_SAMPLES {
        return Err(refuse(ClipWhy::TooFewLeft {
            left: pts.raw.len(),
            needed: MIN_SAMPLES,
        }));
    }
    let reduced = matches!(shape, Shape::Scalar | Shape::Diagonal);
    let start = match ellipsoid::fit(&pts.raw) {
        Some(e) => e,
        None if reduced => sphere_start(&pts.raw).ok_or(MagError::NoEllipsoid)?,
        None => return Err(MagError::NoEllipsoid),
    };
    let start = if reduced {
        // The ellipsoid's own shape is not to be trusted here: its mean scale and centre only.
        Ellipsoid {
            w: Matrix3::identity() * start.w.determinant().cbrt(),
            b: start.b,
        }
    } else {
        start
    };
    // Without a given field, `det W = 1`: the sensor's own mean scale.
    let target = settings
        .field_ut
        .unwrap_or_else(|| start.w.determinant().cbrt().recip());
    let norm = robust_norm_fit(&pts, &start, target, shape)?;
    let mut mask: Vec<Option<bool>> = vec![None; samples.len()];
    for (k, &i) in pts.index.iter().enumerate() {
        mask[i] = Some(norm.inlier[k]);
    }
    let used = used_points(&pts.raw, &norm.inlier);
    // The norm's misfit along slow hand moves is correlated: `n` samples hold `n / τ`
    // independent ones, for every 1σ the norm gives (the estimate is the same).
    let tau = integrated_autocorrelation(&norm_residuals(&norm.w, &norm.b, &used, target));
    let noise_sigma = norm.sigma * tau.sqrt();
    let (mut dips, dip_t, dip_mid) = if windows.len() >= MIN_DIP_WINDOWS && !reduced {
        window_dips((windows, samples, &mask), &norm, noise_sigma, target)
    } else {
        (Vec::new(), Vec::new(), Vec::new())
    };
    let aligned = dips.len() >= MIN_DIP_WINDOWS;
    let (p, dip_chi2) = if aligned {
        aligned_fit(&used, &mut dips, (norm.w, norm.b), norm.sigma, target)?
    } else {
        (lm::pack(&norm.w, &norm.b, None, shape), f64::NAN)
    };
    let shape = if aligned { Shape::General } else { shape };
    let (dips, dip_t, dip_mid) = if aligned {
        (dips, dip_t, dip_mid)
    } else {
        Default::default()
    };
    let times = drift_times(!reduced, &pts, &norm, &dip_mid);
    let ctx = Finish {
        pts: &pts,
        all,
        levels,
        clipped,
        shape,
        samples,
        norm: &norm,
        used: &used,
        dips: &dips,
        target,
        settings,
        start: &start,
        tau,
        dip_t: &dip_t,
        drift: None,
    };
    let fit = ctx.conclude((windows, times.as_ref()), p, dip_chi2)?;
    match clip_check(&fit) {
        Some(why) => Err(refuse(why)),
        None => Ok(fit),
    }
}

/// The rows' times for the hard iron's drift: the inlier samples' and the windows' `dip_mid`;
/// none when the fit does not `model` it (the reduced shapes).
fn drift_times(model: bool, pts: &Points, norm: &NormFit, dip_mid: &[f64]) -> Option<Times> {
    if !model {
        return None;
    }
    let t: Vec<f64> = (pts.t_s.iter().zip(&norm.inlier))
        .filter(|(_, &i)| i)
        .map(|(t, _)| *t)
        .collect();
    Times::of(&t, dip_mid)
}

/// The still windows' dip observations (the norm's noise `noise_sigma` at field `target`, the
/// inclination's cosine² from gravity and the field as the norm fit has them), each one's time,
/// s (its first sample's), and its mid time.
fn window_dips(
    (windows, samples, mask): (&[MagWindow], &Samples, &[Option<bool>]),
    norm: &NormFit,
    noise_sigma: f64,
    target: f64,
) -> (Vec<DipObs>, Vec<f64>, Vec<f64>) {
    let pre = dip_observations(windows, samples, mask, noise_sigma, target, 1.0);
    let s = pre
        .iter()
        .map(|(_, d)| d.up.dot(&(norm.w * (d.mean - norm.b)).normalize()))
        .sum::<f64>()
        / pre.len().max(1) as f64;
    let obs = dip_observations(windows, samples, mask, noise_sigma, target, 1.0 - s * s);
    let dip_t = obs
        .iter()
        .map(|(k, _)| samples[windows[*k].start].t_s)
        .collect();
    let dip_mid = obs
        .iter()
        .map(|(k, _)| {
            let w = &windows[*k];
            let last = w.end.clamp(w.start + 1, samples.len()) - 1;
            0.5 * (samples[w.start].t_s + samples[last].t_s)
        })
        .collect();
    (obs.into_iter().map(|(_, d)| d).collect(), dip_t, dip_mid)
}

/// The parameters `p` of the plain fit (`shape`, with the windows' `dips` when aligned, the hard
/// iron drifting at `drift`'s times when given) moved to the adjusted least squares' minimum
/// ([`debias`]), the readings' noise read from the corrected norm's scatter within each still
/// window (their inlier samples), or from the norm's robust σ.
fn debiased(
    (pts, norm, used): (&Points, &NormFit, &[Vector3<f64>]),
    windows: &[MagWindow],
    (dips, shape, drift): (&[DipObs], Shape, Option<lm::DriftTimes<'_>>),
    p: DVector<f64>,
    target: f64,
) -> DVector<f64> {
    let groups: Vec<Vec<Vector3<f64>>> = windows
        .iter()
        .map(|w| {
            let a = pts.index.partition_point(|&i| i < w.start);
            let e = pts.index.partition_point(|&i| i < w.end);
            (a..e)
                .filter(|&k| norm.inlier[k])
                .map(|k| pts.raw[k])
                .collect()
        })
        .collect();
    let s2 = debias::noise_variance(&norm.w, &norm.b, &groups, used, norm.sigma);
    debias::adjusted_minimum((used, dips, drift), &p, shape, (target, norm.sigma), s2)
}

/// The largest 1σ of the hard iron a clipped magnetometer's fit may leave, as a fraction of the
/// field: beyond it the rest of the cloud does not determine the centre.
pub const CLIPPED_IRON_STD_MAX: f64 = 0.01;

/// Whether the fit of a clipped magnetometer's rest holds: it reaches past every level the chip
/// sat at (within its noise), and it leaves the hard iron determined.
fn clip_check(fit: &MagFit) -> Option<ClipWhy> {
    if fit.clip_levels.is_empty() {
        return None;
    }
    let inv = fit.soft_iron.try_inverse()?;
    for c in &fit.clip_levels {
        // The raw axis over the ellipsoid `|W (x − b)| = F`: b ± F |row of W⁻¹|.
        let half = fit.field_ut * inv.row(c.axis).norm();
        let reach = if c.high {
            fit.hard_iron[c.axis] + half
        } else {
            fit.hard_iron[c.axis] - half
        };
        let margin = 3.0 * fit.norm_rms_ut;
        let short = if c.high {
            reach < c.level - margin
        } else {
            reach > c.level + margin
        };
        if short {
            return Some(ClipWhy::NotReached {
                axis: c.axis_name(),
                level: c.level,
                reach,
            });
        }
    }
    let limit = CLIPPED_IRON_STD_MAX * fit.field_ut;
    (0..3)
        .find(|&k| fit.hard_iron_std[k].is_nan() || fit.hard_iron_std[k] > limit)
        .map(|k| ClipWhy::Undetermined {
            axis: ['x', 'y', 'z'][k],
            std_ut: fit.hard_iron_std[k],
            limit_ut: limit,
        })
}

/// What the result is made from.
#[derive(Clone, Copy)]
struct Finish<'a> {
    pts: &'a Points,
    all: usize,
    levels: &'a [clip::ClipLevel],
    clipped: usize,
    shape: Shape,
    samples: &'a [Sample],
    norm: &'a NormFit,
    used: &'a [Vector3<f64>],
    dips: &'a [DipObs],
    target: f64,
    settings: &'a MagSettings,
    start: &'a Ellipsoid,
    /// The norm residuals' integrated autocorrelation: each 1σ the norm gives is `√τ` wider.
    tau: f64,
    /// Each still window's time (its first sample's), s, as `dips` has them.
    dip_t: &'a [f64],
    /// The rows' times when the hard iron drifts in the model.
    drift: Option<&'a Times>,
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    (s / n.max(1) as f64).sqrt()
}

impl<'a> Finish<'a> {
    /// The fit from the plain minimum `plain` (fixed hard iron): with `times` the hard iron's
    /// drift fitted jointly ([`drift`]), else (or where that fails) a fixed hard iron; the
    /// adjusted least squares' minimum; the result.
    fn conclude(
        &self,
        (windows, times): (&[MagWindow], Option<&'a Times>),
        plain: DVector<f64>,
        dip_chi2: f64,
    ) -> Result<MagFit, MagError> {
        if let Some(times) = times {
            let with = Finish {
                drift: Some(times),
                ..*self
            };
            if let Some((p, f_stat, tau)) = with.drift_candidate(windows, &plain) {
                return Finish { tau, ..with }.finish(p, dip_chi2, f_stat);
            }
        }
        let data = (self.pts, self.norm, self.used);
        let fixed = debiased(
            data,
            windows,
            (self.dips, self.shape, None),
            plain,
            self.target,
        );
        self.finish(fixed, dip_chi2, f64::NAN)
    }

    /// The joint fit with the drift (from `plain` and no drift), its F statistic and its norm
    /// residuals' integrated autocorrelation (a drift left out of the model is a slow misfit
    /// that correlates them: `τ` is the drift model's own), `None` where it does not converge or
    /// its covariance is singular.
    fn drift_candidate(
        &self,
        windows: &[MagWindow],
        plain: &DVector<f64>,
    ) -> Option<(DVector<f64>, f64, f64)> {
        let times = self.drift?.view();
        let problem = Problem {
            points: self.used,
            sigma: self.norm.sigma,
            target: self.target,
            dips: self.dips,
            shape: self.shape,
            p: lm::with_drift(plain, &Vector3::zeros()),
            drift: Some(times),
        };
        let solved = lm::minimise(problem).ok()?.p;
        let data = (self.pts, self.norm, self.used);
        let p = debiased(
            data,
            windows,
            (self.dips, self.shape, Some(times)),
            solved,
            self.target,
        );
        let tau = integrated_autocorrelation(&self.problem(&p).raw_residuals().0);
        let (cov, _, _) = Finish { tau, ..*self }.joint_covariance(&p).ok()?;
        let f = drift::f_stat(&p, &cov);
        f.is_finite().then_some((p, f, tau))
    }

    /// The problem at `p`, as the fit has it (the norm's weight its robust σ).
    fn problem(&self, p: &DVector<f64>) -> Problem<'a> {
        Problem {
            points: self.used,
            sigma: self.norm.sigma,
            target: self.target,
            dips: self.dips,
            shape: self.shape,
            p: p.clone(),
            drift: self.drift.map(Times::view),
        }
    }

    /// The covariance of the parameters `p` (before the scale's convention), the norm's rms
    /// residual and the windows' dip residuals: `(JᵀJ)⁻¹` with the norm's σ as its residuals
    /// say it and the residuals' correlation in time, or the blocks' sandwich where larger.
    fn joint_covariance(
        &self,
        p: &DVector<f64>,
    ) -> Result<(DMatrix<f64>, f64, Vec<f64>), MagError> {
        let problem = self.problem(p);
        let (norms, dip_res) = problem.raw_residuals();
        // The norm's 1σ as the residuals say it: the covariance then has χ² = its dof.
        let sigma = rms(norms.iter().copied());
        // The windows in time order: where a hand goes on from the face it holds, neighbouring
        // windows' attitudes are near and an error that moves slowly (the chip warming) leaves
        // them the same residual; `N` windows then hold `N / τ` independent ones.
        let widened = self.widened_dips(&dip_res);
        let problem = Problem {
            sigma: sigma * self.tau.sqrt(),
            dips: &widened,
            ..problem
        };
        let cov = lm::covariance(&problem).ok_or(MagError::Singular)?;
        if cov.iter().any(|v| !v.is_finite()) {
            return Err(MagError::Singular);
        }
        Ok((self.with_blocks(cov, &problem), sigma, dip_res))
    }

    fn finish(&self, p: DVector<f64>, dip_chi2: f64, f_stat: f64) -> Result<MagFit, MagError> {
        let shape = self.shape;
        let general = shape == Shape::General;
        let (w0, b, s) = lm::unpack(&p, shape);
        let (mut cov, sigma, dip_res) = self.joint_covariance(&p)?;
        // Without a given field: W to det 1 (the convention that fixes the scale the data
        // leave free), the field it reads reported without a 1σ. `W = k(W₀) W₀` with
        // `k = det W₀^(−1/3)`: `dW = k (dW₀ − W₀ (∂ ln det W₀ · dW₀) / 3)`, the direction of
        // scale projected out.
        let given = self.settings.field_ut.is_some();
        let k = if given {
            1.0
        } else {
            w0.determinant().cbrt().recip()
        };
        let jac = scale_jacobian(&p, &w0, k, given, shape);
        cov = &jac * cov * jac.transpose();
        let w = w0 * k;
        let field = self.target * k;
        let std = cov.diagonal().map(|v| v.max(0.0).sqrt());
        let (soft_iron_std, hard_iron_std, s_std) = {
            let (ws, bs, ss) = lm::unpack(&std, shape);
            (ws, bs, ss)
        };
        let rotation = polar_rotation(&w);
        let incl = general.then(|| (-s).clamp(-1.0, 1.0).asin().to_degrees());
        let incl_std = general.then(|| (s_std / (1.0 - s * s).max(1e-12).sqrt()).to_degrees());
        let window_dips: Vec<f64> = self
            .dips
            .iter()
            .zip(&dip_res)
            .map(|(_, r)| (-(r + s)).clamp(-1.0, 1.0).asin().to_degrees())
            .collect();
        let dip_rms = incl.map_or(f64::NAN, |i| rms(window_dips.iter().map(|d| d - i)));
        let iron_drift = self.drift.map(|t| IronDrift {
            rate: lm::drift_of(&p, shape),
            rate_std: lm::drift_of(&std, shape),
            t_mid_s: t.t_mid_s,
            span_s: t.span_s,
            f_stat,
        });
        let corrected: Vec<Vector3<f64>> = self
            .used
            .iter()
            .enumerate()
            .map(|(i, x)| {
                let dt = self.drift.map_or(0.0, |t| t.points[i]);
                w * (x - b - iron_drift.map_or(Vector3::zeros(), |d| d.rate * dt))
            })
            .collect();
        let motioncal = figures::figures(&corrected, field);
        let algebraic = self.algebraic_rms(field);
        let outliers = self.spans(&w, &b, field);
        let mut fit = MagFit {
            soft_iron: w,
            hard_iron: b,
            field_ut: field,
            field_given: self.settings.field_ut.is_some(),
            inclination_deg: incl,
            frame: if general {
                MagFrame::Accelerometer
            } else {
                MagFrame::Magnetometer
            },
            soft_iron_std,
            hard_iron_std,
            field_std: None,
            inclination_std: incl_std,
            covariance: cov,
            rotation_deg: rotation_angle_deg(&rotation),
            rotation,
            samples: self.all,
            used: self.used.len(),
            norm_rms_ut: sigma * k,
            algebraic_norm_rms_ut: algebraic,
            motioncal,
            window_dips_deg: window_dips,
            dip_rms_deg: dip_rms,
            dip_chi2_dof: dip_chi2,
            outliers,
            shape,
            heading: None,
            clip_levels: self.levels.to_vec(),
            clipped: self.clipped,
            iron_drift,
            warnings: Vec::new(),
        };
        fit.warnings = warnings(&fit, self.start);
        Ok(fit)
    }

    /// `cov`, or the sandwich of the session's blocks in time where that is larger
    /// ([`blocks`]): a misfit that moves slowly over the session (a hard iron wandering as the
    /// chip warms) shared by a whole stretch of its residuals.
    fn with_blocks(&self, cov: DMatrix<f64>, problem: &Problem<'_>) -> DMatrix<f64> {
        let t: Vec<f64> = self
            .pts
            .t_s
            .iter()
            .zip(&self.norm.inlier)
            .filter(|(_, &i)| i)
            .map(|(t, _)| *t)
            .chain(self.dip_t.iter().copied())
            .collect();
        let (Some(j), Some(r)) = (problem.jacobian(), problem.residuals()) else {
            return cov;
        };
        match blocks::block_covariance(&j, &r, &t) {
            Some(b) if b.iter().all(|v| v.is_finite()) => blocks::larger(&cov, &b),
            _ => cov,
        }
    }

    /// The windows with their σ widened by `√τ_w`, [`Self::dip_tau`] of their residuals.
    fn widened_dips(&self, dip_res: &[f64]) -> Vec<DipObs> {
        let tau = self.dip_tau(dip_res);
        self.dips
            .iter()
            .map(|d| DipObs {
                sigma: d.sigma * tau.sqrt(),
                ..*d
            })
            .collect()
    }

    /// The windows' dip residuals' integrated autocorrelation in time order, each over its own
    /// 1σ (1 when they are white, or too few to tell).
    fn dip_tau(&self, dip_res: &[f64]) -> f64 {
        let z: Vec<f64> = dip_res
            .iter()
            .zip(self.dips)
            .map(|(r, d)| r / d.sigma)
            .collect();
        integrated_autocorrelation(&z)
    }

    /// The Li & Griffiths fit of the samples used, its norm rms at the field `field`.
    fn algebraic_rms(&self, field: f64) -> f64 {
        let e = ellipsoid::fit(self.used).unwrap_or(*self.start);
        field * rms(self.used.iter().map(|x| (e.w * (x - e.b)).norm() - 1.0))
    }

    fn spans(&self, w: &Matrix3<f64>, b: &Vector3<f64>, field: f64) -> Vec<OutlierSpan> {
        self.norm
            .runs
            .iter()
            .map(|&(a, e)| {
                let peak = self.pts.raw[a..e]
                    .iter()
                    .map(|x| (w * (x - b)).norm() - field)
                    .fold(0.0f64, |m, r| if r.abs() > m.abs() { r } else { m });
                OutlierSpan {
                    start: self.pts.index[a],
                    end: self.pts.index[e - 1] + 1,
                    start_s: self.samples[self.pts.index[a]].t_s,
                    end_s: self.samples[self.pts.index[e - 1]].t_s,
                    peak_ut: peak,
                }
            })
            .collect()
    }
}

/// The Jacobian of the parameters after `W = k W₀` (`k` fixed when the field is `given`, else
/// `det W₀^(−1/3)`, the direction of scale projected out) against those before.
fn scale_jacobian(
    p: &DVector<f64>,
    w0: &Matrix3<f64>,
    k: f64,
    given: bool,
    shape: Shape,
) -> DMatrix<f64> {
    let nw = lm::w_len(shape);
    let mut jac = DMatrix::identity(p.len(), p.len());
    let g = ln_det_grad(w0, p.len(), shape);
    for i in 0..nw {
        for j in 0..nw {
            let scale = if given { 0.0 } else { p[i] * g[j] / 3.0 };
            jac[(i, j)] = k * (f64::from(u8::from(i == j)) - scale);
        }
    }
    jac
}

/// `∂ ln det W / ∂p` over the parameters `p` (`n` of them, `W`'s first): `W⁻ᵀ` cell by cell,
/// through the numbers `shape` gives `W`. Zero where `W` is singular.
fn ln_det_grad(w: &Matrix3<f64>, n: usize, shape: Shape) -> DVector<f64> {
    let mut g = DVector::zeros(n);
    if let Some(inv) = w.try_inverse() {
        lm::w_grad(
            &inv.transpose(),
            shape,
            &mut g.as_mut_slice()[..shape.params()],
        );
    }
    g
}

/// The rotation of `W`'s polar decomposition `W = R P` (`P` symmetric positive definite).
pub fn polar_rotation(w: &Matrix3<f64>) -> Matrix3<f64> {
    match sqrt_spd(&(w.transpose() * w)).and_then(|p| p.try_inverse()) {
        Some(p_inv) => w * p_inv,
        None => Matrix3::identity(),
    }
}

/// The angle of a rotation matrix, degrees.
pub fn rotation_angle_deg(r: &Matrix3<f64>) -> f64 {
    ((r.trace() - 1.0) / 2.0)
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

fn warnings(fit: &MagFit, start: &Ellipsoid) -> Vec<String> {
    let mut out: Vec<String> = fit.outliers.iter().map(|o| o.to_string()).collect();
    for c in &fit.clip_levels {
        out.push(format!(
            "magnetometer {} sits at {:+.1} (its full scale) in {} samples: left out; the rest determines the correction",
            c.axis_name(),
            c.level,
            c.samples
        ));
    }
    let (lo, hi) = FIELD_RANGE_UT;
    if !fit.field_given && !(lo..=hi).contains(&fit.field_ut) {
        out.push(format!(
            "magnetometer: the field reads {:.1} µT, outside the Earth's {lo}–{hi} µT: a magnet or iron near, or the readings in another unit (--mag-unit)",
            fit.field_ut
        ));
    }
    if fit.field_given {
        // The raw readings' own scale against the field given: a factor far from 1 is a unit.
        let raw_scale = start.w.determinant().cbrt().recip();
        let ratio = raw_scale / fit.field_ut;
        if !(0.5..=2.0).contains(&ratio) {
            out.push(format!(
                "magnetometer: the raw readings' field is {raw_scale:.1} in their unit, {ratio:.2}× the {:.1} µT given: readings in another unit (--mag-unit), or a magnet near",
                fit.field_ut
            ));
        }
    }
    out.extend(fit.iron_drift.filter(|d| d.found()).map(|d| d.said()));
    if fit.dip_chi2_dof > DIP_SCATTER_MAX {
        out.push(format!(
            "magnetometer: the dip between gravity and the field scatters over the still windows {:.1}× beyond its noise (rms {:.3}°): a magnetised fixture, iron moving with the unit, or a window not still; the alignment's 1σ is widened for it",
            fit.dip_chi2_dof.sqrt(),
            fit.dip_rms_deg
        ));
    }
    out.extend(
        fit.motioncal
            .breaks()
            .into_iter()
            .map(|b| format!("magnetometer: {b}")),
    );
    out
}
