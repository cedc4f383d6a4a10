//! Recursive least squares (method.md §4.2: the seed's eqs. 6–8, corrected).
//!
//! The state is a plain value: the three row parameter vectors and one covariance. With
//! `R = σ² I₃` and `P₀ = p₀ I` every row sees the same regressor `h = [u; 1]` and the same noise,
//! so the three rows' covariances stay identical and one 4×4 `P` serves them all: the filter
//! is exactly the 12-state filter of the method at a ninth of the cost.

use crate::calib::core::model::Triad;
use crate::calib::core::model::{offset_index, param_index, Params, TriadCalibration};
use crate::calib::core::samples::Sample;
use crate::calib::estimate::ls::{Estimate, ModelScope, Normal, Observation, Regressor};
use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};
use std::ops::Range;

/// Where the measurement variance `σ²` of `R = σ² I₃` comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RlsNoise {
    /// The pooled within-segment variance of the readings (the static noise).
    FromData,
    /// This σ², (reading units)²: (m/s²)² or (rad/s)².
    Fixed(f64),
}

/// Settings of the recursive least squares.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RlsSettings {
    /// `P₀ = p₀ I`.
    pub p0: f64,
    /// Where `σ²` of `R = σ² I₃` comes from (the readings' static noise by default).
    pub noise: RlsNoise,
    /// λ ≤ 1; `P` is divided by λ before each update. 1 keeps the exact batch equivalence.
    pub forgetting: f64,
    /// How many points of the trajectory to keep (evenly spaced in samples).
    pub trajectory_points: usize,
}

impl Default for RlsSettings {
    fn default() -> Self {
        RlsSettings {
            p0: 1e6,
            noise: RlsNoise::FromData,
            forgetting: 1.0,
            trajectory_points: 2000,
        }
    }
}

/// The variance never drops below `p₀` times this: with `R ≪ p₀ ε` the first updates cancel
/// `P` down to rounding noise and it loses definiteness (noise-free data gives `R = 0`). The
/// prior's relative weight stays at 1e-12 per sample, far below any figure reported.
const MIN_NOISE_RATIO: f64 = 1e-12;

fn floored(noise_var: f64, p0: f64) -> f64 {
    noise_var.max(p0 * MIN_NOISE_RATIO).max(f64::MIN_POSITIVE)
}

/// The filter state after some number of epochs.
#[derive(Clone, Debug, PartialEq)]
pub struct RlsState {
    /// Row `i` holds `[T_i0 T_i1 T_i2 c_i]`.
    pub rows: [[f64; 4]; 3],
    /// Shared covariance of each row, symmetric.
    pub p: [[f64; 4]; 4],
    /// `σ²` of `R = σ² I₃`, (reading units)², floored at `p₀ · 1e-12` so that `P` stays definite.
    pub noise_var: f64,
    /// λ ≤ 1: `P` is divided by λ before each update (1: no forgetting).
    pub forgetting: f64,
    /// Regressor mask: `[1 1 1 1]` for the full model, `[0 0 0 1]` for the offset alone.
    pub mask: [f64; 4],
    /// Samples processed so far.
    pub epochs: usize,
}

impl RlsState {
    /// `θ₀ = [1 1 1 | 0 … | 0 0 0]`, `P₀ = p₀ I`.
    pub fn new(p0: f64, noise_var: f64, forgetting: f64, scope: ModelScope) -> RlsState {
        let mut p = [[0.0; 4]; 4];
        for (k, row) in p.iter_mut().enumerate() {
            row[k] = p0;
        }
        let mut rows = [[0.0; 4]; 3];
        for (i, r) in rows.iter_mut().enumerate() {
            r[i] = 1.0;
        }
        let mask = match scope {
            ModelScope::Full => [1.0; 4],
            ModelScope::OffsetOnly => [0.0, 0.0, 0.0, 1.0],
        };
        RlsState {
            rows,
            p,
            noise_var: floored(noise_var, p0),
            forgetting,
            mask,
            epochs: 0,
        }
    }

    /// One epoch: reading `u`, reference `z`.
    #[inline]
    pub fn update(&mut self, u: &Vector3<f64>, z: &Vector3<f64>) {
        let m = self.mask;
        let h = [u.x * m[0], u.y * m[1], u.z * m[2], m[3]];
        // With T fixed at I the measurement of the offset is z − u.
        let z = if m[0] == 0.0 { z - u } else { *z };
        let r = self.noise_var;
        let p = &mut self.p;
        if self.forgetting != 1.0 {
            let inv = 1.0 / self.forgetting;
            p.iter_mut().flatten().for_each(|x| *x *= inv);
        }
        let v: [f64; 4] = std::array::from_fn(|a| dot4(&p[a], &h));
        let s = dot4(&h, &v) + r;
        let s_inv = 1.0 / s;
        let k: [f64; 4] = std::array::from_fn(|a| v[a] * s_inv);
        // Joseph form P⁺ = (I − k hᵀ) P (I − k hᵀ)ᵀ + k r kᵀ, multiplied out with P symmetric
        // (hᵀP = vᵀ): P⁺ = P − k vᵀ − v kᵀ + s k kᵀ. The identity holds for any gain k, so the
        // rounding in k enters P only to second order, unlike the short form P − k vᵀ; and
        // forming the upper triangle and mirroring keeps P exactly symmetric, where an
        // asymmetry left to grow over millions of epochs drags θ away (≈1e-4).
        for a in 0..4 {
            for b in a..4 {
                let x = p[a][b] - k[a] * v[b] - v[a] * k[b] + s * k[a] * k[b];
                p[a][b] = x;
                p[b][a] = x;
            }
        }
        for (i, row) in self.rows.iter_mut().enumerate() {
            let e = z[i] - dot4(row, &h);
            for a in 0..4 {
                row[a] += k[a] * e;
            }
        }
        self.epochs += 1;
    }

    /// The correction the rows hold now.
    pub fn calibration(&self) -> TriadCalibration {
        let t = Matrix3::from_fn(|i, j| self.rows[i][j]);
        let c = Vector3::from_fn(|i, _| self.rows[i][3]);
        TriadCalibration {
            corrected_from_raw: t,
            offset: c,
        }
    }

    /// 1σ of every parameter, `√diag P` (P is the covariance when σ² is the true noise).
    pub fn std(&self) -> Params {
        let mut std = Params::zeros();
        for i in 0..3 {
            for j in 0..3 {
                std[param_index(i, j)] = self.p[j][j].max(0.0).sqrt() * self.mask[j];
            }
            std[offset_index(i)] = self.p[3][3].max(0.0).sqrt();
        }
        std
    }

    /// Each parameter's variance, [`RlsState::std`] squared, in [`Params`] order (zero where the
    /// mask holds `T` fixed).
    pub fn p_diag(&self) -> Params {
        let s = self.std();
        s.component_mul(&s)
    }
}

#[inline]
fn dot4(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
}

/// Every `stride`-th state, for the convergence plot.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    /// Epoch (samples processed so far) of each point.
    pub epoch: Vec<usize>,
    /// The parameters θ at each point, in [`Params`] order.
    pub theta: Vec<Params>,
    /// Diagonal of `P` for each parameter (its variance).
    pub p_diag: Vec<Params>,
}

/// What one filter run gives: the final estimate, the trajectory and the final state.
#[derive(Clone, Debug, PartialEq)]
pub struct RlsResult {
    /// The final estimate: 1σ `√diag P`, `misfit` not assessed (zero), `n` the samples processed.
    pub estimate: Estimate,
    /// θ and `diag P` along the run, for the convergence plot.
    pub trajectory: Trajectory,
    /// The filter's state after the last sample.
    pub final_state: RlsState,
}

/// A used stretch of samples with its reference.
#[derive(Clone, Debug)]
pub struct Span {
    /// The samples, indices into the recording (end exclusive).
    pub range: Range<usize>,
    /// The reference over them, on the corrected axes (m/s² or rad/s).
    pub reference: Vector3<f64>,
}

/// The pooled within-segment variance of the readings, per axis averaged over the triad.
pub fn static_noise_var(obs: &[Observation]) -> f64 {
    let (sum, dof) = obs.iter().fold((0.0, 0usize), |(s, d), o| {
        (
            s + o.stats.scatter.trace(),
            d + 3 * o.stats.n.saturating_sub(1),
        )
    });
    if dof == 0 {
        1.0
    } else {
        sum / dof as f64
    }
}

/// One filter to run: a triad over its spans.
#[derive(Clone, Debug)]
pub struct Job {
    /// The triad the filter fits.
    pub triad: Triad,
    /// Its spans; they must not overlap (they are taken in time order).
    pub spans: Vec<Span>,
    /// `σ²` of `R = σ² I₃`, (reading units)².
    pub noise_var: f64,
    /// Which parameters it estimates.
    pub scope: ModelScope,
}

/// A filter under way with its trajectory.
struct Running {
    triad: Triad,
    state: RlsState,
    traj: Trajectory,
    stride: usize,
    next_mark: usize,
}

impl Running {
    #[inline]
    fn step(&mut self, s: &Sample, reference: &Vector3<f64>) {
        self.state.update(&s.reading(self.triad), reference);
        if self.state.epochs == self.next_mark {
            self.traj.epoch.push(self.state.epochs);
            self.traj.theta.push(self.state.calibration().params());
            self.traj.p_diag.push(self.state.p_diag());
            self.next_mark += self.stride;
        }
    }

    fn finish(self, scope: ModelScope) -> RlsResult {
        let state = self.state;
        let estimate = Estimate {
            cal: state.calibration(),
            std: state.std(),
            scope,
            noise_var: Vector3::repeat(state.noise_var),
            misfit: Vector3::zeros(),
            n: state.epochs,
        };
        RlsResult {
            estimate,
            trajectory: self.traj,
            final_state: state,
        }
    }
}

/// Run one filter over its spans (taken in time order).
pub fn run(
    samples: &[Sample],
    triad: Triad,
    spans: &[Span],
    noise_var: f64,
    scope: ModelScope,
    settings: &RlsSettings,
) -> RlsResult {
    let job = Job {
        triad,
        spans: spans.to_vec(),
        noise_var,
        scope,
    };
    let mut out = run_many(samples, std::slice::from_ref(&job), settings);
    out.remove(0)
}

/// Run several filters (the two triads) in one pass over the samples.
///
/// Each filter is one long chain of dependent arithmetic, so a single one leaves most of the
/// processor idle waiting on latency; stepping two independent filters on the same sample lets
/// them overlap, nearly halving the time of the parts they share. Spans of one job must not
/// overlap; each job sees its samples in time order.
pub fn run_many(samples: &[Sample], jobs: &[Job], settings: &RlsSettings) -> Vec<RlsResult> {
    let mut running: Vec<Running> = jobs
        .iter()
        .map(|j| {
            let total: usize = j.spans.iter().map(|s| s.range.len()).sum();
            let stride = (total / settings.trajectory_points.max(1)).max(1);
            Running {
                triad: j.triad,
                state: RlsState::new(settings.p0, j.noise_var, settings.forgetting, j.scope),
                traj: Trajectory::default(),
                stride,
                next_mark: stride,
            }
        })
        .collect();
    let mut spans: Vec<Vec<Span>> = jobs.iter().map(|j| j.spans.clone()).collect();
    for s in &mut spans {
        s.sort_by_key(|x| x.range.start);
    }
    let mut cuts: Vec<usize> = spans
        .iter()
        .flatten()
        .flat_map(|s| [s.range.start, s.range.end])
        .collect();
    cuts.sort_unstable();
    cuts.dedup();
    let mut cursor = vec![0usize; jobs.len()];
    for w in cuts.windows(2) {
        let (lo, hi) = (w[0], w[1]);
        let mut active: Vec<(usize, Vector3<f64>)> = Vec::with_capacity(jobs.len());
        for (j, js) in spans.iter().enumerate() {
            while cursor[j] < js.len() && js[cursor[j]].range.end <= lo {
                cursor[j] += 1;
            }
            if let Some(sp) = js.get(cursor[j]) {
                if sp.range.start <= lo {
                    active.push((j, sp.reference));
                }
            }
        }
        let part = &samples[lo..hi];
        match active.as_slice() {
            [] => {}
            &[(a, ra), (b, rb)] => {
                let (ja, jb) = two_mut(&mut running, a, b);
                for s in part {
                    ja.step(s, &ra);
                    jb.step(s, &rb);
                }
            }
            many => {
                for &(j, r) in many {
                    for s in part {
                        running[j].step(s, &r);
                    }
                }
            }
        }
    }
    running
        .into_iter()
        .zip(jobs)
        .map(|(r, j)| r.finish(j.scope))
        .collect()
}

fn two_mut<T>(v: &mut [T], a: usize, b: usize) -> (&mut T, &mut T) {
    debug_assert!(a < b);
    let (lo, hi) = v.split_at_mut(b);
    (&mut lo[a], &mut hi[0])
}

/// The batch minimiser of `Σ |z − Hθ|²/σ² + (θ − θ₀)ᵀ P₀⁻¹ (θ − θ₀)`: what RLS with λ = 1 must
/// equal (method.md §4.2). Full model only.
pub fn regularised_batch(obs: &[Observation], noise_var: f64, p0: f64) -> Option<TriadCalibration> {
    let normal = Normal::from_observations(obs, Regressor::Samples);
    let r = floored(noise_var, p0);
    let a: Matrix4<f64> = normal.gram / r + Matrix4::identity() / p0;
    let inv = a.cholesky()?.inverse();
    let mut t = Matrix3::zeros();
    let mut c = Vector3::zeros();
    for i in 0..3 {
        let mut theta0 = Vector4::zeros();
        theta0[i] = 1.0;
        let x = inv * (normal.cross.column(i) / r + theta0 / p0);
        for j in 0..3 {
            t[(i, j)] = x[j];
        }
        c[i] = x[3];
    }
    Some(TriadCalibration {
        corrected_from_raw: t,
        offset: c,
    })
}
