//! The thermal solve: each corrected axis one weighted regression over every plateau's segment
//! means and the ramps' still windows, with the drift between them as an error component.

use super::noise::{self, RowErrors};
use crate::calib::core::axis::SignedAxis;
use crate::calib::core::model::{Triad, TriadCalibration, PARAM_NAMES};
use crate::calib::core::samples::{Sample, Samples};
use crate::calib::estimate::uncertainty::DriftModel;
use crate::calib::plan::segments::SegmentKind;
use crate::calib::plan::thermal::*;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// One segment's means for the thermal regression of one triad.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThermalObs {
    /// The segment's kind (a ramp window is a pose).
    pub kind: SegmentKind,
    /// The plateau it belongs to; `None` for a ramp window.
    pub plateau: Option<usize>,
    /// Samples averaged.
    pub n: usize,
    /// Mean temperature, °C.
    pub temp_c: f64,
    /// Mean reading `ū`.
    pub u: Vector3<f64>,
    /// Mean of `u ΔT`.
    pub u_dt: Vector3<f64>,
    /// Means of `ΔT^k`, k = 0 … 3.
    pub dt_pow: [f64; 4],
    /// `Σ (u − ū)(u − ū)ᵀ`.
    pub scatter: Matrix3<f64>,
    /// What a perfect triad reads there, on the corrected axes (m/s² or rad/s).
    pub reference: Vector3<f64>,
    /// Start and end of its samples, s (what the drift between two means depends on).
    pub span_s: (f64, f64),
}

impl ThermalObs {
    /// The means over samples `range` of `all` (every one with a finite temperature; others
    /// take `t_ref`).
    pub fn of(
        all: &Samples,
        range: std::ops::Range<usize>,
        triad: Triad,
        t_ref: f64,
    ) -> ThermalObs {
        let samples = &all[range.clone()];
        let n = samples.len().max(1) as f64;
        let mut u = Vector3::zeros();
        let mut u_dt = Vector3::zeros();
        let mut dt_pow = [0.0; 4];
        let mut temp = 0.0;
        for (s, t) in samples.iter().zip(all.temps(range)) {
            let t = if t.is_finite() { f64::from(t) } else { t_ref };
            let dt = t - t_ref;
            let r = s.reading(triad);
            u += r;
            u_dt += r * dt;
            temp += t;
            for (k, p) in dt_pow.iter_mut().enumerate() {
                *p += dt.powi(k as i32);
            }
        }
        let (u, u_dt) = (u / n, u_dt / n);
        let scatter = samples
            .iter()
            .map(|s| (s.reading(triad) - u) * (s.reading(triad) - u).transpose())
            .sum();
        ThermalObs {
            kind: SegmentKind::Pose {
                pose: SignedAxis::new(2, true),
            },
            plateau: None,
            n: samples.len(),
            temp_c: temp / n,
            u,
            u_dt,
            dt_pow: dt_pow.map(|p| p / n),
            scatter,
            reference: Vector3::zeros(),
            span_s: span_of(samples),
        }
    }
}

/// The time a run of samples covers, s: first sample to one period past the last.
pub(super) fn span_of(samples: &[Sample]) -> (f64, f64) {
    match (samples.first(), samples.last()) {
        (Some(a), Some(b)) if samples.len() > 1 => {
            let dt = (b.t_s - a.t_s) / (samples.len() - 1) as f64;
            (a.t_s, b.t_s + dt)
        }
        (Some(a), _) => (a.t_s, a.t_s),
        _ => (0.0, 0.0),
    }
}

/// One triad's model: `T(ΔT) = t0 + t1 ΔT`, `c(ΔT) = Σ offset[k] ΔT^k`, each with its 1σ.
#[derive(Clone, Debug, PartialEq)]
pub struct ThermalTriad {
    /// The polynomial orders fitted.
    pub orders: Orders,
    /// Whether `T` was fitted (else `T = I`: a gyroscope without rate steps).
    pub full: bool,
    /// `T` at the reference temperature (`ΔT = 0`), rows the corrected axes, columns the raw ones.
    pub t0: Matrix3<f64>,
    /// `dT/dΔT`, per °C: the scale and misalignment slopes (zero beyond the orders).
    pub t1: Matrix3<f64>,
    /// `c_k` of `c(ΔT) = Σ c_k ΔT^k`, k = 0 … 3, reading units per °C^k (zero beyond the order).
    pub offset: [Vector3<f64>; 4],
    /// 1σ of each entry of `t0` (zero where it is held fixed).
    pub std_t0: Matrix3<f64>,
    /// 1σ of each entry of `t1` (zero where it is held fixed).
    pub std_t1: Matrix3<f64>,
    /// 1σ of each `c_k` (zero where it is held fixed).
    pub std_offset: [Vector3<f64>; 4],
    /// Per corrected axis, χ²/dof of the segment means about the model (1σ widened by its
    /// root where significant).
    pub misfit: Vector3<f64>,
}

impl ThermalTriad {
    /// The correction at `dt` °C from the reference.
    pub fn at(&self, dt: f64) -> TriadCalibration {
        let offset = (0..4).map(|k| self.offset[k] * dt.powi(k as i32)).sum();
        TriadCalibration {
            corrected_from_raw: self.t0 + self.t1 * dt,
            offset,
        }
    }

    /// The correction of one observation, from its means (exact for the linear model).
    pub(super) fn predict(&self, o: &ThermalObs) -> Vector3<f64> {
        let c: Vector3<f64> = (0..4).map(|k| self.offset[k] * o.dt_pow[k]).sum();
        self.t0 * o.u + self.t1 * o.u_dt + c
    }

    /// Polynomial coefficients (ascending powers of ΔT) of each parameter, named as
    /// [`PARAM_NAMES`], with their 1σ.
    pub fn coefficients(&self) -> Vec<(&'static str, Vec<f64>, Vec<f64>)> {
        PARAM_NAMES
            .iter()
            .enumerate()
            .map(|(p, &name)| {
                let (values, stds) = match p {
                    0..=8 => {
                        let (i, j) = param_cell(p);
                        let order = if i == j {
                            self.orders.scale
                        } else {
                            self.orders.misalignment
                        };
                        let v = [self.t0[(i, j)], self.t1[(i, j)]];
                        let s = [self.std_t0[(i, j)], self.std_t1[(i, j)]];
                        (v[..=order].to_vec(), s[..=order].to_vec())
                    }
                    _ => {
                        let i = p - 9;
                        let o = self.orders.offset;
                        let v: Vec<f64> = (0..=o).map(|k| self.offset[k][i]).collect();
                        let s: Vec<f64> = (0..=o).map(|k| self.std_offset[k][i]).collect();
                        (v, s)
                    }
                };
                (name, values, stds)
            })
            .collect()
    }
}

/// `(row, column)` of parameter `p` (< 9) of [`PARAM_NAMES`].
pub(super) fn param_cell(p: usize) -> (usize, usize) {
    if p < 3 {
        (p, p)
    } else {
        crate::calib::core::model::MISALIGNMENT_CELLS[p - 3]
    }
}

/// Where a coefficient sits in one row's regression.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Term {
    /// `T₀[i][j]`, regressor `ū_j`.
    Matrix(usize),
    /// `T₁[i][j]`, regressor mean of `u_j ΔT`.
    Slope(usize),
    /// `c_k[i]`, regressor mean of `ΔT^k`.
    Offset(usize),
}

pub(super) fn terms(row: usize, orders: Orders, full: bool) -> Vec<Term> {
    let mut t = Vec::new();
    if full {
        t.extend((0..3).map(Term::Matrix));
        for j in 0..3 {
            let order = if j == row {
                orders.scale
            } else {
                orders.misalignment
            };
            if order >= 1 {
                t.push(Term::Slope(j));
            }
        }
    }
    t.extend((0..=orders.offset).map(Term::Offset));
    t
}

pub(super) fn regressor(o: &ThermalObs, term: Term) -> f64 {
    match term {
        Term::Matrix(j) => o.u[j],
        Term::Slope(j) => o.u_dt[j],
        Term::Offset(k) => o.dt_pow[k],
    }
}

/// Solve one row by equilibrated Cholesky: the coefficients and `G⁻¹`, or the rank.
pub(super) fn solve_row(
    h: &DMatrix<f64>,
    w: &DVector<f64>,
    r: &DVector<f64>,
) -> Result<(DVector<f64>, DMatrix<f64>), usize> {
    let hw = DMatrix::from_fn(h.nrows(), h.ncols(), |a, b| h[(a, b)] * w[a]);
    let gram = hw.transpose() * h;
    let rhs = hw.transpose() * r;
    let d = DVector::from_iterator(
        gram.nrows(),
        gram.diagonal()
            .iter()
            .map(|v| if *v > 0.0 { 1.0 / v.sqrt() } else { 1.0 }),
    );
    let dm = DMatrix::from_diagonal(&d);
    let scaled = &dm * &gram * &dm;
    let rank = |m: &DMatrix<f64>| {
        m.clone()
            .svd(false, false)
            .singular_values
            .iter()
            .filter(|s| **s > 1e-12)
            .count()
    };
    let min_eig = scaled.clone().symmetric_eigenvalues().min();
    if min_eig <= 1e-12 {
        return Err(rank(&scaled));
    }
    let chol = scaled.clone().cholesky().ok_or_else(|| rank(&scaled))?;
    let inv = &dm * chol.inverse() * &dm;
    Ok((&inv * rhs, inv))
}

/// Fit one triad's thermal model to its observations, row by row.
///
/// Each segment mean is weighted by the inverse of its variance: the reading noise over its
/// samples (the within-segment scatter through the row), and for the accelerometer's cross axes
/// a reference error. A pose placed with a small tilt θ reads `g sin θ` on the axes across
/// gravity, where the reference says 0, but `g cos θ ≈ g (1 − θ²/2)` along it: a first pass
/// estimates that variance from the cross residuals, the second weighs them by it, so the
/// offsets and scales rest on the axial readings (as each axis's ± pose pair gives them) and the
/// misalignments on the cross ones. The ramp windows then join the same solve for the offset
/// curves alone (the unit does not move, so they say nothing of `T`: their `T(ΔT) ū` is taken
/// from the plateaus), the accelerometer's along gravity only; where the model's order cannot
/// follow them, a variance estimated from their residuals weighs them down.
///
/// The 1σ are those of the resulting linear estimator under the whole error model
/// ([`crate::calib::thermal::noise`]): with `drift` (the noise record's model) the bias drift between
/// the means, and for the gyroscope the tilt of each rate-table mounting.
pub fn fit_triad(
    obs: &[ThermalObs],
    triad: Triad,
    orders: Orders,
    full: bool,
    drift: Option<&DriftModel>,
) -> Result<ThermalTriad, ThermalError> {
    let mut m = ThermalTriad {
        orders,
        full,
        t0: Matrix3::identity(),
        t1: Matrix3::zeros(),
        offset: [Vector3::zeros(); 4],
        std_t0: Matrix3::zeros(),
        std_t1: Matrix3::zeros(),
        std_offset: [Vector3::zeros(); 4],
        misfit: Vector3::zeros(),
    };
    let variogram = drift.map(|d| {
        let spans: Vec<(f64, f64)> = obs.iter().map(|o| o.span_s).collect();
        noise::sparse(d).variogram(&spans)
    });
    let rows: Vec<RowFit> = (0..3)
        .map(|i| fit_row(obs, triad, orders, full, i, variogram.as_ref()))
        .collect::<Result<_, _>>()?;
    // One fixture: the mountings' tilt variance is the same on every axis.
    let parts: Vec<(f64, f64)> = rows
        .iter()
        .map(|row| {
            let r = row.errors.residual_maker();
            noise::moment(
                &row.residuals(),
                &r,
                &row.errors.sigma(0.0),
                &row.errors.tilt,
            )
        })
        .collect();
    let tilt_var = noise::pooled(&parts);
    for (i, row) in rows.iter().enumerate() {
        let cov = row.errors.covariance(tilt_var);
        let (chi2, expected) = row.errors.chi2(&row.residuals(), &row.w, tilt_var);
        let dof = row.w.len().saturating_sub(row.ts.len());
        let misfit = if expected > 0.0 { chi2 / expected } else { 0.0 };
        let widen = if dof > 0 && misfit * dof as f64 > crate::calib::estimate::ls::chi2_q99(dof) {
            misfit
        } else {
            1.0
        };
        m.misfit[i] = misfit;
        for (b, term) in row.ts.iter().enumerate() {
            let (x, s) = (row.x[b], (widen * cov[(b, b)]).max(0.0).sqrt());
            match *term {
                Term::Matrix(j) => (m.t0[(i, j)], m.std_t0[(i, j)]) = (x, s),
                Term::Slope(j) => (m.t1[(i, j)], m.std_t1[(i, j)]) = (x, s),
                Term::Offset(k) => (m.offset[k][i], m.std_offset[k][i]) = (x, s),
            }
        }
    }
    Ok(m)
}

/// One row's solution, its weights and its estimator with the errors' make-up.
pub(super) struct RowFit {
    ts: Vec<Term>,
    x: DVector<f64>,
    /// The targets of the observations used (the ramp windows' before `T(ΔT) ū` is taken off).
    r: DVector<f64>,
    w: DVector<f64>,
    errors: RowErrors,
}

impl RowFit {
    fn residuals(&self) -> DVector<f64> {
        &self.r - &self.errors.h * &self.x
    }
}

/// The solution of a weighted design and its estimator `L` (`x = L r`).
pub(super) fn solve_l(
    h: &DMatrix<f64>,
    w: &DVector<f64>,
    r: &DVector<f64>,
) -> Result<(DVector<f64>, DMatrix<f64>), usize> {
    let (x, inv) = solve_row(h, w, r)?;
    let htw = DMatrix::from_fn(h.ncols(), h.nrows(), |b, a| h[(a, b)] * w[a]);
    Ok((x, inv * htw))
}

/// The observations row `i` uses: the plateau segments, then the ramp windows (the
/// accelerometer's along gravity only).
pub(super) fn row_observations(obs: &[ThermalObs], triad: Triad, i: usize) -> (Vec<usize>, usize) {
    let plateau = (0..obs.len()).filter(|&k| obs[k].plateau.is_some());
    let ramp = (0..obs.len()).filter(|&k| {
        obs[k].plateau.is_none() && (triad == Triad::Gyroscope || obs[k].kind.up().index == i)
    });
    let used: Vec<usize> = plateau.collect();
    let np = used.len();
    (used.into_iter().chain(ramp).collect(), np)
}

/// Per rate-table mounting at a plateau, the loading of its tilt on row `i`: each rate step
/// on a mounting across `i` reads `ω θ_i` more than its reference.
pub(super) fn tilt_loading(
    obs: &[ThermalObs],
    used: &[usize],
    triad: Triad,
    i: usize,
) -> DMatrix<f64> {
    let mut groups: Vec<(Option<usize>, SignedAxis)> = Vec::new();
    let mut cells: Vec<(usize, usize, f64)> = Vec::new();
    for (a, &k) in used.iter().enumerate() {
        let o = &obs[k];
        let SegmentKind::Rate { mounting, rate_dps } = o.kind else {
            continue;
        };
        if triad != Triad::Gyroscope || mounting.index == i {
            continue;
        }
        let key = (o.plateau, mounting);
        let g = groups.iter().position(|x| *x == key).unwrap_or_else(|| {
            groups.push(key);
            groups.len() - 1
        });
        cells.push((a, g, rate_dps.to_radians()));
    }
    let mut z = DMatrix::zeros(used.len(), groups.len());
    for (a, g, w) in cells {
        z[(a, g)] = w;
    }
    z
}

/// The drift's variogram of row `i` over the observations used: each axis's weighted by the
/// square of the row's matrix coefficient on it.
pub(super) fn row_drift(
    variogram: &[DMatrix<f64>; 3],
    used: &[usize],
    t_row: Vector3<f64>,
) -> DMatrix<f64> {
    DMatrix::from_fn(used.len(), used.len(), |a, b| {
        (0..3)
            .map(|j| t_row[j] * t_row[j] * variogram[j][(used[a], used[b])])
            .sum()
    })
}

/// The selection columns of the observations flagged.
pub(super) fn selection(flags: &[bool]) -> DMatrix<f64> {
    let picked: Vec<usize> = (0..flags.len()).filter(|&a| flags[a]).collect();
    DMatrix::from_fn(flags.len(), picked.len(), |a, c| {
        f64::from(u8::from(picked[c] == a))
    })
}

/// The variance of the flagged observations beyond the rest of the error model, by moments.
pub(super) fn excess(errors: &RowErrors, e: &DVector<f64>, flags: &[bool]) -> f64 {
    let r = errors.residual_maker();
    let part = noise::moment(e, &r, &errors.sigma(0.0), &selection(flags));
    noise::pooled(&[part])
}

pub(super) fn fit_row(
    obs: &[ThermalObs],
    triad: Triad,
    orders: Orders,
    full: bool,
    i: usize,
    variogram: Option<&[DMatrix<f64>; 3]>,
) -> Result<RowFit, ThermalError> {
    let ts = terms(i, orders, full);
    let singular = |rank| ThermalError::Singular {
        triad,
        axis: i,
        rank,
        params: ts.len(),
    };
    let (used, np) = row_observations(obs, triad, i);
    let n = used.len();
    // Without a fitted T the reading itself is moved to the left: r − u = c(ΔT).
    let target = |o: &ThermalObs| o.reference[i] - if full { 0.0 } else { o.u[i] };
    let h = DMatrix::from_fn(n, ts.len(), |a, b| regressor(&obs[used[a]], ts[b]));
    let r = DVector::from_iterator(n, used.iter().map(|&k| target(&obs[k])));
    let plateau: Vec<&ThermalObs> = used[..np].iter().map(|&k| &obs[k]).collect();
    let hp = h.rows(0, np).into_owned();
    let rp = r.rows(0, np).into_owned();
    let var = row_variance(&plateau, &hp, &rp, i, full, &ts).max(f64::MIN_POSITIVE);
    let base: Vec<f64> = used.iter().map(|&k| var / obs[k].n.max(1) as f64).collect();
    let total: f64 = used.iter().map(|&k| obs[k].n as f64).sum();
    let c0 = ts.iter().position(|t| *t == Term::Offset(0)).unwrap_or(0);
    let mut errors = RowErrors {
        h: hp.clone(),
        l: DMatrix::zeros(ts.len(), np),
        white: DVector::from_column_slice(&base[..np]),
        drift: None,
        tilt: DMatrix::zeros(np, 0),
        share: DVector::from_iterator(np, used[..np].iter().map(|&k| obs[k].n as f64 / total)),
        c0,
    };
    let mut extra = vec![0.0; n];
    let (mut x1, mut l1) = solve_l(&hp, &weights(&base[..np], &[]), &rp).map_err(singular)?;
    let t_row = Vector3::from_fn(|j, _| {
        ts.iter()
            .position(|t| *t == Term::Matrix(j))
            .map_or(f64::from(u8::from(j == i)), |b| x1[b])
    });
    let drift_all = variogram.map(|v| row_drift(v, &used, t_row));
    errors.drift = drift_all
        .as_ref()
        .map(|d| d.view((0, 0), (np, np)).into_owned());
    errors.l = l1.clone();
    if triad == Triad::Accelerometer {
        let is_cross: Vec<bool> = plateau.iter().map(|o| o.kind.up().index != i).collect();
        let v = excess(&errors, &(&rp - &hp * &x1), &is_cross);
        if v > 0.0 {
            for (e, c) in extra.iter_mut().zip(&is_cross) {
                *e = if *c { v } else { 0.0 };
            }
            (x1, l1) = solve_l(&hp, &weights(&base[..np], &extra[..np]), &rp).map_err(singular)?;
        }
    }
    let (x, l, w) = if n == np {
        let w = weights(&base, &extra);
        (x1, l1, w)
    } else {
        ramp_solve(
            &h,
            &r,
            &ts,
            np,
            &base,
            &mut extra,
            (&x1, &l1),
            drift_all.as_ref(),
        )
        .map_err(singular)?
    };
    errors.h = h;
    errors.l = l;
    errors.white = DVector::from_iterator(n, base.iter().zip(&extra).map(|(b, e)| b + e));
    errors.drift = drift_all;
    errors.tilt = tilt_loading(obs, &used, triad, i);
    errors.share = DVector::from_iterator(n, used.iter().map(|&k| obs[k].n as f64 / total));
    Ok(RowFit {
        ts,
        x,
        r,
        w,
        errors,
    })
}

/// A row's solution, its estimator `x = L r` and its weights.
pub(super) type Solved = (DVector<f64>, DMatrix<f64>, DVector<f64>);

/// The second solve, with the ramp windows: their `T(ΔT) ū` from the plateaus' solve `x1`, the
/// offset terms free; then their excess variance, and again. Returns the solution, the whole
/// estimator `x = L r` over every observation (through `x1 = L1 r_plateau`), and the weights.
#[allow(clippy::too_many_arguments)]
pub(super) fn ramp_solve(
    h: &DMatrix<f64>,
    r: &DVector<f64>,
    ts: &[Term],
    np: usize,
    base: &[f64],
    extra: &mut [f64],
    (x1, l1): (&DVector<f64>, &DMatrix<f64>),
    drift: Option<&DMatrix<f64>>,
) -> Result<Solved, usize> {
    let (n, p) = (h.nrows(), ts.len());
    // K: the ramp rows' T terms; the stacked design keeps only their offset terms.
    let k = DMatrix::from_fn(n - np, p, |a, b| match ts[b] {
        Term::Offset(_) => 0.0,
        _ => h[(np + a, b)],
    });
    let mut h2 = h.clone();
    for a in np..n {
        for (b, t) in ts.iter().enumerate() {
            if !matches!(t, Term::Offset(_)) {
                h2[(a, b)] = 0.0;
            }
        }
    }
    let mut r2 = r.clone();
    let known = &k * x1;
    for a in np..n {
        r2[a] -= known[a - np];
    }
    let whole = |l2: DMatrix<f64>| {
        let correction = l2.columns(np, n - np) * &k * l1;
        let mut l = l2;
        let mut left = l.columns_mut(0, np);
        left -= correction;
        l
    };
    let w = weights(base, extra);
    let (mut x, l2) = solve_l(&h2, &w, &r2)?;
    let mut l = whole(l2);
    let errors = RowErrors {
        h: h.clone(),
        l: l.clone(),
        white: DVector::from_iterator(n, base.iter().zip(extra.iter()).map(|(b, e)| b + e)),
        drift: drift.cloned(),
        tilt: DMatrix::zeros(n, 0),
        share: DVector::zeros(n),
        c0: 0,
    };
    let is_ramp: Vec<bool> = (0..n).map(|a| a >= np).collect();
    let v = excess(&errors, &(r - h * &x), &is_ramp);
    if v > 0.0 {
        for e in extra.iter_mut().skip(np) {
            *e = v;
        }
        let l2;
        (x, l2) = solve_l(&h2, &weights(base, extra), &r2)?;
        l = whole(l2);
    }
    Ok((x, l, weights(base, extra)))
}

/// Inverse variances: each observation's base variance plus its extra (none when shorter).
pub(super) fn weights(base: &[f64], extra: &[f64]) -> DVector<f64> {
    DVector::from_iterator(
        base.len(),
        base.iter()
            .enumerate()
            .map(|(a, b)| 1.0 / (b + extra.get(a).copied().unwrap_or(0.0))),
    )
}

/// The per-sample noise variance of row `i`: the within-segment scatter mapped through the
/// row's matrix coefficients (from an unweighted first solve), per degree of freedom.
pub(super) fn row_variance(
    rows: &[&ThermalObs],
    h: &DMatrix<f64>,
    r: &DVector<f64>,
    i: usize,
    full: bool,
    ts: &[Term],
) -> f64 {
    let mut xu = Vector3::zeros();
    xu[i] = 1.0;
    if full {
        let w = DVector::from_iterator(rows.len(), rows.iter().map(|o| o.n as f64));
        if let Ok((x, _)) = solve_row(h, &w, r) {
            for (b, t) in ts.iter().enumerate() {
                if let Term::Matrix(j) = t {
                    xu[*j] = x[b];
                }
            }
        }
    }
    let (within, dof) = rows.iter().fold((0.0, 0usize), |(s, d), o| {
        (
            s + (xu.transpose() * o.scatter * xu)[0],
            d + o.n.saturating_sub(1),
        )
    });
    within / dof.max(1) as f64
}
