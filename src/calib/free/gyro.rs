//! The gyroscope's 12 parameters from the moves between still windows.
//!
//! The offset is the still windows' mean reading (sensor form `b`), so `c = −T b`. For each move
//! from window `a` to window `b`, the corrected rate `ω = T (u − b)` is integrated sample by
//! sample with the exact rotation of a rate held over each sample interval
//! (`q ← q · exp(ω Δt)`, Δt from the time column), and the gravity direction measured at `a`
//! (the calibrated accelerometer's) is carried through it: `ĝ_pred = q⁻¹ ĝ_a`. Levenberg–Marquardt
//! over the nine entries of `T` minimises `Σ |ĝ_pred − ĝ_b|²`; the result is the gyroscope in the
//! accelerometer's frame. The start is `s · I` with the scale `s` searched from the data (the
//! integrated readings against the turns the accelerometer saw), so a gyroscope read in raw
//! counts needs no nominal sensitivity.

use super::still::StillWindow;
use crate::calib::core::model::TriadCalibration;
use crate::calib::core::samples::Sample;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::storage::Owned;
use nalgebra::{DVector, Dyn, Matrix3, OMatrix, SMatrix, UnitQuaternion, Vector3, U9};

/// One move between consecutive still windows: its samples, from the last still sample before
/// it to the first still one after.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MoveSpan {
    /// Index of the window before.
    pub from: usize,
    /// Index of the window after.
    pub to: usize,
    /// Samples `start..end` integrated.
    pub start: usize,
    /// See `start`.
    pub end: usize,
    /// Gravity turned this much, degrees (calibrated accelerometer).
    pub turned_deg: f64,
}

/// A move the gyroscope fit does not use, and why.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum Dropped {
    /// Longer than the plan's `max_move_s`.
    #[error("move {number} (windows {from}→{to}, {start_s:.1}–{end_s:.1} s) lasts {seconds:.1} s, over the {max_s:.1} s allowed: not used for the gyroscope")]
    TooLong {
        /// The move's number, counting from 1 (move k joins windows k and k + 1).
        number: usize,
        /// The window before it, counting from 1.
        from: usize,
        /// The window after it, counting from 1.
        to: usize,
        /// Time of the last sample of the window before, s.
        start_s: f64,
        /// Time of the first sample of the window after, s.
        end_s: f64,
        /// How long the move took, `end_s − start_s`, s.
        seconds: f64,
        /// The plan's `max_move_s`, s.
        max_s: f64,
    },
    /// A gyroscope channel sits at its largest (or smallest) value during it.
    #[error("move {number} (windows {from}→{to}, {start_s:.1}–{end_s:.1} s): gyroscope {axis} clips (sits at its full-scale value for {samples} sample(s)): dropped")]
    Clipped {
        /// The move's number, counting from 1 (move k joins windows k and k + 1).
        number: usize,
        /// The window before it, counting from 1.
        from: usize,
        /// The window after it, counting from 1.
        to: usize,
        /// Time of the last sample of the window before, s.
        start_s: f64,
        /// Time of the first sample of the window after, s.
        end_s: f64,
        /// The gyroscope axis that clips: `x`, `y` or `z`.
        axis: char,
        /// How many of the move's samples it sits at its full-scale value for.
        samples: usize,
    },
}

/// The gyroscope's result.
#[derive(Clone, Debug, PartialEq)]
pub struct GyroFit {
    /// `T` (full) and `c = −T b`, in the accelerometer's frame.
    pub cal: TriadCalibration,
    /// The still reading `b` (sensor-form offset) and its 1σ.
    pub bias: Vector3<f64>,
    /// See `bias`.
    pub bias_std: Vector3<f64>,
    /// 1σ of `T`'s entries, row by row, from the Jacobian and the moves' residual scatter.
    pub t_std: Matrix3<f64>,
    /// 1σ of `c`.
    pub offset_std: Vector3<f64>,
    /// The scale the search started from.
    pub start_scale: f64,
    /// The moves used.
    pub moves: Vec<MoveSpan>,
    /// The angle between predicted and measured gravity after each used move, degrees.
    pub move_errors_deg: Vec<f64>,
}

/// Why the gyroscope cannot be fitted.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GyroError {
    /// Too few usable moves that turn gravity.
    #[error("only {found} usable move(s) between still windows, at least {needed} are needed for the gyroscope's 9 scale and misalignment terms")]
    TooFewMoves {
        /// Usable moves found.
        found: usize,
        /// The fewest the fit takes, [`MIN_MOVES`].
        needed: usize,
    },
    /// The moves do not determine `T`.
    #[error(
        "the moves do not determine the gyroscope's matrix (turn the unit about all three axes)"
    )]
    Undetermined,
    /// Levenberg–Marquardt did not converge.
    #[error("the gyroscope fit did not converge ({0})")]
    NotConverged(String),
}

/// The fewest moves (each gives two equations; nine unknowns, and a residual).
pub const MIN_MOVES: usize = 6;

/// A stretch where one gyroscope channel sits at its largest (or smallest) value: samples
/// `start..end`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ClipRun {
    /// 0, 1, 2 for x, y, z.
    pub axis: usize,
    /// First sample.
    pub start: usize,
    /// One past the last.
    pub end: usize,
}

/// Where a gyroscope channel clips. A channel clips where it stays at least three samples within
/// a thin band (0.2 % of its span) at its extreme and arrives there (or leaves) by a step of
/// more than five bands: a converter at full scale, noisy or not. A smooth peak that happens to
/// be the extreme crosses the band in a sample or two and with steps no larger than the band.
pub fn clip_runs(samples: &[Sample]) -> Vec<ClipRun> {
    let mut out = Vec::new();
    for axis in 0..3 {
        let v = |i: usize| samples[i].gyro[axis];
        let (lo, hi) = samples
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), s| {
                (l.min(s.gyro[axis]), h.max(s.gyro[axis]))
            });
        let band = 0.002 * (hi - lo);
        if band.is_nan() || band <= 0.0 {
            continue;
        }
        for extreme in [lo, hi] {
            let inside = |i: usize| (v(i) - extreme).abs() <= band;
            let mut i = 0;
            while i < samples.len() {
                if !inside(i) {
                    i += 1;
                    continue;
                }
                let start = i;
                while i < samples.len() && inside(i) {
                    i += 1;
                }
                let step_in = start
                    .checked_sub(1)
                    .map_or(0.0, |p| (v(start) - v(p)).abs());
                let step_out = if i < samples.len() {
                    (v(i) - v(i - 1)).abs()
                } else {
                    0.0
                };
                if i - start >= 3 && step_in.max(step_out) > 5.0 * band {
                    out.push(ClipRun {
                        axis,
                        start,
                        end: i,
                    });
                }
            }
        }
    }
    out.sort_by_key(|r| r.start);
    out
}

/// The moves between consecutive windows, and those dropped (too long, or clipping).
pub fn moves(
    samples: &[Sample],
    windows: &[StillWindow],
    directions: &[Vector3<f64>],
    max_move_s: f64,
) -> (Vec<MoveSpan>, Vec<Dropped>) {
    let clips = clip_runs(samples);
    let (mut used, mut dropped) = (Vec::new(), Vec::new());
    for (k, pair) in windows.windows(2).enumerate() {
        let (a, b) = (&pair[0], &pair[1]);
        if b.start < a.end || a.end == 0 {
            continue;
        }
        let (start_s, end_s) = (samples[a.end - 1].t_s, samples[b.start].t_s);
        let (number, from, to) = (k + 1, k + 1, k + 2);
        if end_s - start_s > max_move_s {
            dropped.push(Dropped::TooLong {
                number,
                from,
                to,
                start_s,
                end_s,
                seconds: end_s - start_s,
                max_s: max_move_s,
            });
            continue;
        }
        let (lo, hi) = (a.end - 1, b.start);
        let clipped = clips
            .iter()
            .find(|r| r.start < hi && r.end > lo)
            .map(|r| (r.axis, r.end.min(hi) - r.start.max(lo)));
        if let Some((axis, n)) = clipped {
            dropped.push(Dropped::Clipped {
                number,
                from,
                to,
                start_s,
                end_s,
                axis: ['x', 'y', 'z'][axis],
                samples: n,
            });
            continue;
        }
        used.push(MoveSpan {
            from: k,
            to: k + 1,
            start: a.end - 1,
            end: b.start,
            turned_deg: directions[k].angle(&directions[k + 1]).to_degrees(),
        });
    }
    (used, dropped)
}

/// The nominal interval, for a time step that is missing or absurd.
fn step(samples: &[Sample], k: usize, nominal: f64) -> f64 {
    samples
        .get(k + 1)
        .map(|n| n.t_s - samples[k].t_s)
        .filter(|d| d.is_finite() && *d > 0.0 && *d < 10.0 * nominal)
        .unwrap_or(nominal)
}

/// One move prepared: each sample's `(u − b) Δt`, so an integration is a matrix product and an
/// exponential per sample.
#[derive(Clone, Debug)]
struct Prepared {
    increments: Vec<Vector3<f64>>,
    before: Vector3<f64>,
    after: Vector3<f64>,
}

fn prepare(
    samples: &[Sample],
    m: &MoveSpan,
    bias: &Vector3<f64>,
    directions: &[Vector3<f64>],
    rate_hz: f64,
) -> Prepared {
    let nominal = 1.0 / rate_hz;
    let increments = (m.start..m.end)
        .map(|k| (samples[k].gyro - bias) * step(samples, k, nominal))
        .collect();
    Prepared {
        increments,
        before: directions[m.from],
        after: directions[m.to],
    }
}

/// Gravity's direction after the move as the gyroscope `t` predicts it.
fn predict(p: &Prepared, t: &Matrix3<f64>) -> Vector3<f64> {
    let q = p
        .increments
        .iter()
        .fold(UnitQuaternion::identity(), |q, d| {
            q * UnitQuaternion::from_scaled_axis(t * d)
        });
    q.inverse() * p.before
}

fn angle_deg(p: &Prepared, t: &Matrix3<f64>) -> f64 {
    predict(p, t).angle(&p.after).to_degrees()
}

/// The start scale: the `s` for which `s · I` predicts the moves best, searched over twelve
/// decades on a grid of 25 % steps, then refined by golden section. The moves that turn
/// gravity most are used (at most 20), the rest add little to a single number.
fn search_scale(moves: &[Prepared]) -> f64 {
    let cost = |log_s: f64| -> f64 {
        let t = Matrix3::identity() * log_s.exp();
        moves.iter().map(|p| angle_deg(p, &t).powi(2)).sum()
    };
    let step = 1.25f64.ln();
    let grid: Vec<f64> = (0..)
        .map(|k| (1e-6f64).ln() + k as f64 * step)
        .take_while(|&l| l <= (1e6f64).ln())
        .collect();
    let best = grid
        .iter()
        .copied()
        .min_by(|a, b| cost(*a).total_cmp(&cost(*b)))
        .unwrap_or(0.0);
    let (mut lo, mut hi) = (best - step, best + step);
    let r = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..40 {
        let (a, b) = (hi - r * (hi - lo), lo + r * (hi - lo));
        if cost(a) < cost(b) {
            hi = b;
        } else {
            lo = a;
        }
    }
    ((lo + hi) / 2.0).exp()
}

struct MoveProblem<'a> {
    moves: &'a [Prepared],
    t: Matrix3<f64>,
}

fn residuals_at(moves: &[Prepared], t: &Matrix3<f64>) -> DVector<f64> {
    let mut r = DVector::zeros(3 * moves.len());
    for (k, p) in moves.iter().enumerate() {
        let d = predict(p, t) - p.after;
        r.fixed_rows_mut::<3>(3 * k).copy_from(&d);
    }
    r
}

fn to_vec(t: &Matrix3<f64>) -> SMatrix<f64, 9, 1> {
    SMatrix::<f64, 9, 1>::from_fn(|k, _| t[(k / 3, k % 3)])
}

fn to_mat(p: &SMatrix<f64, 9, 1>) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| p[3 * i + j])
}

impl MoveProblem<'_> {
    /// Central differences: the integration has no closed-form derivative worth the code, and
    /// nine parameters cost eighteen integrations of a few thousand samples.
    fn jacobian_at(&self, t: &Matrix3<f64>) -> OMatrix<f64, Dyn, U9> {
        let scale = t.norm().max(1e-300);
        let h = 1e-6 * scale;
        let mut j = OMatrix::<f64, Dyn, U9>::zeros(3 * self.moves.len());
        for k in 0..9 {
            let (mut up, mut down) = (*t, *t);
            up[(k / 3, k % 3)] += h;
            down[(k / 3, k % 3)] -= h;
            let d = (residuals_at(self.moves, &up) - residuals_at(self.moves, &down)) / (2.0 * h);
            j.set_column(k, &d);
        }
        j
    }
}

impl LeastSquaresProblem<f64, Dyn, U9> for MoveProblem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U9>;
    type ParameterStorage = Owned<f64, U9>;

    fn set_params(&mut self, x: &SMatrix<f64, 9, 1>) {
        self.t = to_mat(x);
    }

    fn params(&self) -> SMatrix<f64, 9, 1> {
        to_vec(&self.t)
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        Some(residuals_at(self.moves, &self.t))
    }

    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U9>> {
        Some(self.jacobian_at(&self.t))
    }
}

/// The inputs of the gyroscope fit.
pub struct GyroInput<'a> {
    /// The whole recording.
    pub samples: &'a [Sample],
    /// Its rate, for missing time steps.
    pub rate_hz: f64,
    /// The still windows.
    pub windows: &'a [StillWindow],
    /// Each window's gravity direction from the calibrated accelerometer.
    pub directions: &'a [Vector3<f64>],
    /// The moves to use.
    pub moves: &'a [MoveSpan],
}

/// Fit `T` and `c` of the gyroscope.
pub fn fit(input: &GyroInput) -> Result<GyroFit, GyroError> {
    let (bias, bias_std) = super::still::still_gyro(input.windows);
    let prepared: Vec<Prepared> = input
        .moves
        .iter()
        .map(|m| prepare(input.samples, m, &bias, input.directions, input.rate_hz))
        .collect();
    if prepared.len() < MIN_MOVES {
        return Err(GyroError::TooFewMoves {
            found: prepared.len(),
            needed: MIN_MOVES,
        });
    }
    let mut order: Vec<usize> = (0..prepared.len()).collect();
    order.sort_by(|&a, &b| {
        input.moves[b]
            .turned_deg
            .total_cmp(&input.moves[a].turned_deg)
    });
    let strongest: Vec<Prepared> = order
        .iter()
        .take(20)
        .map(|&k| prepared[k].clone())
        .collect();
    let start_scale = search_scale(&strongest);
    // LM works on `T / s` from the identity: the readings scaled by the start scale, so a
    // gyroscope in raw counts (s ≈ 2·10⁻⁴) is the same problem as one in rad/s (in counts, a
    // start at s·I once ended in a local minimum twenty times worse).
    let scaled: Vec<Prepared> = prepared
        .iter()
        .map(|p| Prepared {
            increments: p.increments.iter().map(|d| d * start_scale).collect(),
            ..p.clone()
        })
        .collect();
    let problem = MoveProblem {
        moves: &scaled,
        t: Matrix3::identity(),
    };
    let (problem, report) = LevenbergMarquardt::new().minimize(problem);
    if !report.termination.was_successful() {
        return Err(GyroError::NotConverged(format!("{:?}", report.termination)));
    }
    let j = problem.jacobian_at(&problem.t);
    let t = problem.t * start_scale;
    // Each move's residual is a difference of unit vectors: two degrees of freedom, not three.
    let dof = (2 * prepared.len()).saturating_sub(9).max(1);
    let sigma2 = residuals_at(&prepared, &t).norm_squared() / dof as f64;
    let cov = super::accel::covariance_of(&j)
        .ok_or(GyroError::Undetermined)?
        .0
        * sigma2;
    let t_std = Matrix3::from_fn(|i, k| cov[(3 * i + k, 3 * i + k)].max(0.0).sqrt() * start_scale);
    let offset_std = Vector3::from_fn(|i, _| {
        let from_t: f64 = (0..3).map(|k| (t_std[(i, k)] * bias[k]).powi(2)).sum();
        let from_b: f64 = (0..3).map(|k| (t[(i, k)] * bias_std[k]).powi(2)).sum();
        (from_t + from_b).sqrt()
    });
    let move_errors_deg = prepared.iter().map(|p| angle_deg(p, &t)).collect();
    Ok(GyroFit {
        cal: TriadCalibration {
            corrected_from_raw: t,
            offset: -(t * bias),
        },
        bias,
        bias_std,
        t_std,
        offset_std,
        start_scale,
        moves: input.moves.to_vec(),
        move_errors_deg,
    })
}

/// The angle between the gravity direction after each move and the one `gyro` predicts through
/// it from the direction before (both from `accel`), degrees: the second judging figure of a
/// free calibration, for any calibration (memscal's, or another tool's).
pub fn move_errors_deg(
    samples: &[Sample],
    rate_hz: f64,
    windows: &[StillWindow],
    moves: &[MoveSpan],
    accel: &TriadCalibration,
    gyro: &TriadCalibration,
) -> Vec<f64> {
    let directions: Vec<Vector3<f64>> = windows
        .iter()
        .map(|w| accel.apply(&w.accel.mean).normalize())
        .collect();
    // The corrected rate is T u + c = T (u − b) with b = −T⁻¹ c.
    let bias = gyro.bias().unwrap_or_else(Vector3::zeros);
    moves
        .iter()
        .map(|m| {
            let p = prepare(samples, m, &bias, &directions, rate_hz);
            angle_deg(&p, &gyro.corrected_from_raw)
        })
        .collect()
}
