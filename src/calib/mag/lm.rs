//! The least-squares problem of the magnetometer, minimised by Levenberg–Marquardt (the
//! `levenberg-marquardt` crate, MINPACK's algorithm, as the free accelerometer fit uses).
//!
//! Parameters: the soft iron `W` (symmetric, 6 numbers, or general, 9), the hard iron `b` (µT)
//! and, with still windows, `s = ĝ·m̂`, the sine of minus the inclination. Residuals:
//! - for every sample used, `(|W (x − b)| − F) / σ`: the corrected field's norm against the
//!   field `F`, over the norm's noise `σ`;
//! - for every still window, `(ĝ · W (x̄ − b)/|W (x̄ − b)| − s) / σ_w`: the cosine of the angle
//!   between gravity (up, from the calibrated accelerometer) and the field is the same in every
//!   attitude, over the noise of that cosine in the window.
//!
//! The norm residuals fix `WᵀW` and `b` (9 numbers); a rotation `R` of `W` leaves them unchanged,
//! and only the windows' dip residuals see it: that is why `W` is symmetric without windows (the
//! one symmetric `W` with that `WᵀW`) and general with them (`W = R W_sym`).

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::storage::Owned;
use nalgebra::{DMatrix, DVector, Dyn, Matrix3, Vector3};

/// `(row, column)` of the six numbers of a symmetric `W`, in parameter order.
pub const SYM_CELLS: [(usize, usize); 6] = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];

/// What `W` may be: the fewer numbers, the less a thin cloud has to determine.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    /// `W = k I`: the hard iron alone (1 number).
    Scalar,
    /// `W` diagonal: the hard iron and each axis's gain (3).
    Diagonal,
    /// `W` symmetric (6): the ellipsoid.
    Symmetric,
    /// `W` general (9): the ellipsoid and its rotation into the accelerometer's frame.
    General,
}

impl Shape {
    /// How many numbers `W` has.
    pub fn params(self) -> usize {
        match self {
            Shape::Scalar => 1,
            Shape::Diagonal => 3,
            Shape::Symmetric => 6,
            Shape::General => 9,
        }
    }

    /// Said to the operator.
    pub fn name(self) -> &'static str {
        match self {
            Shape::Scalar => "hard iron alone",
            Shape::Diagonal => "hard iron and the soft iron's diagonal",
            Shape::Symmetric => "the ellipsoid (symmetric soft iron)",
            Shape::General => "the ellipsoid aligned to the accelerometer",
        }
    }
}

/// One still window as the dip residual sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DipObs {
    /// The window's mean raw field, µT.
    pub mean: Vector3<f64>,
    /// Gravity's direction (up, unit), in the accelerometer's frame.
    pub up: Vector3<f64>,
    /// The 1σ of `ĝ · m̂` over the window.
    pub sigma: f64,
}

/// The times of the rows, s from the session's mean `t̄`, when the hard iron drifts in the
/// model: `b(t) = b + d (t − t̄)`, the three numbers of `d` (µT/s) the parameters' last.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriftTimes<'a> {
    /// Each sample's, as `points` has them.
    pub points: &'a [f64],
    /// Each still window's (its samples' mean time), as `dips` has them.
    pub dips: &'a [f64],
}

/// The problem at one parameter vector.
pub struct Problem<'a> {
    /// The samples used (outliers left out), raw µT.
    pub points: &'a [Vector3<f64>],
    /// The norm residual's 1σ, µT.
    pub sigma: f64,
    /// The field the corrected norm should read, µT.
    pub target: f64,
    /// The still windows (none: no dip parameter).
    pub dips: &'a [DipObs],
    /// What `W` may be.
    pub shape: Shape,
    /// The parameters: `W`'s, then `b`, then `s` when there are windows, then `d` when the
    /// hard iron drifts.
    pub p: DVector<f64>,
    /// The rows' times when the hard iron drifts (none: a fixed hard iron).
    pub drift: Option<DriftTimes<'a>>,
}

/// How many numbers `W` has.
pub fn w_len(shape: Shape) -> usize {
    shape.params()
}

/// The parameter vector of `W`, `b` and (with windows) `s`: `W`'s numbers as `shape` has them
/// (the mean of the diagonal for `Scalar`).
pub fn pack(w: &Matrix3<f64>, b: &Vector3<f64>, s: Option<f64>, shape: Shape) -> DVector<f64> {
    let mut v: Vec<f64> = match shape {
        Shape::General => (0..9).map(|k| w[(k / 3, k % 3)]).collect(),
        Shape::Symmetric => SYM_CELLS.iter().map(|&c| w[c]).collect(),
        Shape::Diagonal => (0..3).map(|k| w[(k, k)]).collect(),
        Shape::Scalar => vec![w.trace() / 3.0],
    };
    v.extend(b.iter());
    v.extend(s);
    DVector::from_vec(v)
}

/// `W`, `b` and `s` (NaN without windows) of a parameter vector.
pub fn unpack(p: &DVector<f64>, shape: Shape) -> (Matrix3<f64>, Vector3<f64>, f64) {
    let mut w = Matrix3::zeros();
    match shape {
        Shape::General => {
            for k in 0..9 {
                w[(k / 3, k % 3)] = p[k];
            }
        }
        Shape::Symmetric => {
            for (k, &(i, j)) in SYM_CELLS.iter().enumerate() {
                w[(i, j)] = p[k];
                w[(j, i)] = p[k];
            }
        }
        Shape::Diagonal => {
            for k in 0..3 {
                w[(k, k)] = p[k];
            }
        }
        Shape::Scalar => w = Matrix3::identity() * p[0],
    }
    let n = w_len(shape);
    let b = Vector3::new(p[n], p[n + 1], p[n + 2]);
    // After `b`: `s` alone (1), `d` alone (3), or both (4).
    let extra = p.len().saturating_sub(n + 3);
    let s = if extra == 1 || extra == 4 {
        p[n + 3]
    } else {
        f64::NAN
    };
    (w, b, s)
}

/// The hard iron's drift `d` of a parameter vector, µT/s: its last three numbers when it has
/// them ([`with_drift`]), else zero.
pub fn drift_of(p: &DVector<f64>, shape: Shape) -> Vector3<f64> {
    let extra = p.len().saturating_sub(w_len(shape) + 3);
    if extra >= 3 {
        let k = p.len() - 3;
        Vector3::new(p[k], p[k + 1], p[k + 2])
    } else {
        Vector3::zeros()
    }
}

/// `p` with the drift `d` (µT/s) appended: the parameters of a problem whose hard iron drifts.
pub fn with_drift(p: &DVector<f64>, d: &Vector3<f64>) -> DVector<f64> {
    let mut v: Vec<f64> = p.iter().copied().collect();
    v.extend(d.iter());
    DVector::from_vec(v)
}

/// The derivative by `W`'s parameters (as `shape` has them) of a function whose derivative by
/// each cell of `W` is `g`.
pub fn w_grad(g: &Matrix3<f64>, shape: Shape, row: &mut [f64]) {
    match shape {
        Shape::General => {
            for k in 0..9 {
                row[k] = g[(k / 3, k % 3)];
            }
        }
        Shape::Symmetric => {
            for (k, &(i, j)) in SYM_CELLS.iter().enumerate() {
                row[k] = if i == j {
                    g[(i, i)]
                } else {
                    g[(i, j)] + g[(j, i)]
                };
            }
        }
        Shape::Diagonal => {
            for k in 0..3 {
                row[k] = g[(k, k)];
            }
        }
        Shape::Scalar => row[0] = g.trace(),
    }
}

impl Problem<'_> {
    fn rows(&self) -> usize {
        self.points.len() + self.dips.len()
    }

    /// The residuals, unweighted: the norm's in µT, then the dip's cosines.
    pub fn raw_residuals(&self) -> (Vec<f64>, Vec<f64>) {
        let (w, _, s) = unpack(&self.p, self.shape);
        let norms = (0..self.points.len())
            .map(|k| (w * (self.points[k] - self.point_iron(k))).norm() - self.target)
            .collect();
        let dips = self
            .dips
            .iter()
            .enumerate()
            .map(|(k, d)| d.up.dot(&(w * (d.mean - self.dip_iron(k))).normalize()) - s)
            .collect();
        (norms, dips)
    }

    /// Whether the hard iron drifts in this problem (its last three parameters `d`).
    pub fn drifts(&self) -> bool {
        self.drift.is_some()
    }

    /// The hard iron at time `dt` from the session's mean, µT.
    fn iron_at(&self, dt: f64) -> Vector3<f64> {
        let (_, b, _) = unpack(&self.p, self.shape);
        if self.drifts() {
            b + drift_of(&self.p, self.shape) * dt
        } else {
            b
        }
    }

    /// Each sample's time from the session's mean (0 without a drift), s.
    pub fn point_dt(&self, k: usize) -> f64 {
        self.drift.map_or(0.0, |d| d.points[k])
    }

    fn dip_dt(&self, k: usize) -> f64 {
        self.drift.map_or(0.0, |d| d.dips[k])
    }

    /// The hard iron at sample `k`'s time, µT.
    pub fn point_iron(&self, k: usize) -> Vector3<f64> {
        self.iron_at(self.point_dt(k))
    }

    /// The hard iron at still window `k`'s time, µT.
    pub fn dip_iron(&self, k: usize) -> Vector3<f64> {
        self.iron_at(self.dip_dt(k))
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.p.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.p.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let (norms, dips) = self.raw_residuals();
        let mut r = DVector::zeros(self.rows());
        for (k, v) in norms.iter().enumerate() {
            r[k] = v / self.sigma;
        }
        for (k, (v, d)) in dips.iter().zip(self.dips).enumerate() {
            r[self.points.len() + k] = v / d.sigma;
        }
        Some(r)
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let (w, _, _) = unpack(&self.p, self.shape);
        let nw = w_len(self.shape);
        let np = self.p.len();
        let mut j = DMatrix::zeros(self.rows(), np);
        let mut row = vec![0.0; np];
        for (k, x) in self.points.iter().enumerate() {
            // n = |W y|, y = x − b(t): ∂n/∂W_jk = u_j y_k, ∂n/∂b = −Wᵀ u (u = W y / n),
            // ∂n/∂d = ∂n/∂b (t − t̄).
            let y = x - self.point_iron(k);
            let u = (w * y).normalize();
            w_grad(&(u * y.transpose()), self.shape, &mut row[..nw]);
            let db = -(w.transpose() * u);
            row[nw..nw + 3].copy_from_slice(db.as_slice());
            if self.drifts() {
                row[np - 3..].copy_from_slice((db * self.point_dt(k)).as_slice());
            }
            for (c, v) in row.iter().enumerate() {
                j[(k, c)] = v / self.sigma;
            }
        }
        for (k, d) in self.dips.iter().enumerate() {
            // c = ĝ · v/|v|, v = W y: ∂c/∂v = p = (I − m̂ m̂ᵀ) ĝ / |v|.
            let y = d.mean - self.dip_iron(k);
            let v = w * y;
            let m = v.normalize();
            let p = (d.up - m * m.dot(&d.up)) / v.norm();
            w_grad(&(p * y.transpose()), self.shape, &mut row[..nw]);
            let db = -(w.transpose() * p);
            row[nw..nw + 3].copy_from_slice(db.as_slice());
            row[nw + 3] = -1.0;
            if self.drifts() {
                row[np - 3..].copy_from_slice((db * self.dip_dt(k)).as_slice());
            }
            let r = self.points.len() + k;
            for (c, v) in row.iter().enumerate() {
                j[(r, c)] = v / d.sigma;
            }
        }
        Some(j)
    }
}

/// Restarts from where the minimiser ran out of evaluations, at most.
const RESTARTS: usize = 3;

/// Minimise `problem` from its parameters; the problem at the minimum, or why it stopped. A run
/// that uses up its evaluations (a long, flat valley: a field that is not one ellipsoid, or a
/// cloud that leaves a direction loose) is restarted from where it got to, with a fresh trust
/// region, a few times before it is given up.
pub fn minimise(problem: Problem<'_>) -> Result<Problem<'_>, String> {
    let mut problem = problem;
    for _ in 0..=RESTARTS {
        let (next, report) = LevenbergMarquardt::new()
            .with_patience(400)
            .minimize(problem);
        problem = next;
        if report.termination.was_successful() {
            return Ok(problem);
        }
        if !matches!(
            report.termination,
            levenberg_marquardt::TerminationReason::LostPatience
        ) {
            return Err(format!("{:?}", report.termination));
        }
    }
    Err("no minimum after repeated restarts".into())
}

/// `(JᵀJ)⁻¹` of the weighted Jacobian at the problem's parameters: the covariance of the
/// parameters when the residuals' 1σ are right. `None` when singular.
pub fn covariance(problem: &Problem<'_>) -> Option<DMatrix<f64>> {
    let j = problem.jacobian()?;
    (j.transpose() * j).try_inverse()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_jacobian_is_the_residuals_derivative() {
        let points = vec![
            Vector3::new(30.0, 10.0, -20.0),
            Vector3::new(-5.0, 40.0, 8.0),
        ];
        let dips = vec![DipObs {
            mean: Vector3::new(12.0, -30.0, 25.0),
            up: Vector3::new(0.3, 0.4, 0.866).normalize(),
            sigma: 1e-3,
        }];
        let times = DriftTimes {
            points: &[-40.0, 25.0],
            dips: &[12.0],
        };
        let cases = [
            Shape::Scalar,
            Shape::Diagonal,
            Shape::Symmetric,
            Shape::General,
        ]
        .into_iter()
        .flat_map(|s| [(s, None), (s, Some(times))]);
        for (shape, drift) in cases {
            let general = shape == Shape::General;
            let w = Matrix3::new(1.05, 0.02, 0.01, 0.03, 0.97, -0.02, 0.0, 0.01, 1.01);
            let w = if general {
                w
            } else {
                (w + w.transpose()) / 2.0
            };
            let p = pack(&w, &Vector3::new(3.0, -2.0, 1.0), Some(-0.8), shape);
            let p = match drift {
                Some(_) => with_drift(&p, &Vector3::new(0.01, -0.02, 0.015)),
                None => p,
            };
            let mut prob = Problem {
                points: &points,
                sigma: 0.15,
                target: 48.0,
                dips: &dips,
                shape,
                p: p.clone(),
                drift,
            };
            let j = prob.jacobian().unwrap();
            for c in 0..p.len() {
                let h = 1e-6;
                let mut q = p.clone();
                q[c] += h;
                prob.set_params(&q);
                let up = prob.residuals().unwrap();
                q[c] -= 2.0 * h;
                prob.set_params(&q);
                let down = prob.residuals().unwrap();
                prob.set_params(&p);
                let num = (up - down) / (2.0 * h);
                for r in 0..num.len() {
                    let tol = 1e-5 * (1.0 + num[r].abs());
                    assert!(
                        (num[r] - j[(r, c)]).abs() < tol,
                        "{shape:?} drift {} ({r},{c})",
                        drift.is_some()
                    );
                }
            }
        }
    }
}
