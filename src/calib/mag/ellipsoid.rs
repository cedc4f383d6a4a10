//! The algebraic ellipsoid fit of Li & Griffiths (2004), "Least squares ellipsoid specific
//! fitting": the start of the magnetometer fit and the reference its final fit is compared with.
//!
//! Every point `x` should lie on the quadric `a x² + b y² + c z² + 2f yz + 2g xz + 2h xy + 2p x +
//! 2q y + 2r z + d = 0`. The ten coefficients minimise the algebraic residual `Σ (Dᵢᵀ v)²` under
//! the constraint `4J − I² = 1` (`I = a + b + c`, `J = ab + bc + ca − f² − g² − h²`), which makes
//! the quadric an ellipsoid. Splitting `v` into its quadratic part `v₁` (6) and the rest `v₂` (4),
//! `v₂ = −S₂₂⁻¹ S₁₂ᵀ v₁` and `v₁` is the generalised eigenvector of `M v₁ = λ C₁ v₁`
//! (`M = S₁₁ − S₁₂ S₂₂⁻¹ S₁₂ᵀ`) with the one positive eigenvalue. `M` is positive definite, so
//! with `M = L Lᵀ` that is the symmetric problem `L⁻¹ C₁ L⁻ᵀ w = (1/λ) w`, `v₁ = L⁻ᵀ w`, whose one
//! positive eigenvalue (`C₁` has one, and congruence keeps the count) picks `v₁`.
//! The points are centred and scaled before the fit, for conditioning; `M` gets a ridge of
//! 10⁻¹² of its trace, so that points exactly on an ellipsoid (where `M` is singular) fit too.
//!
//! The fit is exact on noise-free points of an ellipsoid, but its residual is algebraic, not
//! geometric: with noise it weighs points by their place on the ellipsoid, which is why the
//! least-squares fit of the field norm ([`super::lm`]) follows it.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// An ellipsoid as a correction: `W` symmetric positive definite and the centre `b`, so that
/// `|W (x − b)| = 1` on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipsoid {
    /// Maps the ellipsoid centred at `b` onto the unit sphere.
    pub w: Matrix3<f64>,
    /// The centre: the hard iron.
    pub b: Vector3<f64>,
}

/// The symmetric square root of a symmetric positive definite matrix; `None` when it is not.
pub fn sqrt_spd(m: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let e = m.symmetric_eigen();
    if e.eigenvalues.iter().any(|&l| l.is_nan() || l <= 0.0) {
        return None;
    }
    let d = Matrix3::from_diagonal(&e.eigenvalues.map(f64::sqrt));
    Some(e.eigenvectors * d * e.eigenvectors.transpose())
}

/// The Li & Griffiths fit of `points`; `None` when they do not determine an ellipsoid (fewer
/// than ten, all in a plane, or a quadric that is not an ellipsoid).
pub fn fit(points: &[Vector3<f64>]) -> Option<Ellipsoid> {
    if points.len() < 10 {
        return None;
    }
    let n = points.len() as f64;
    let m0 = points.iter().sum::<Vector3<f64>>() / n;
    let s0 = (points.iter().map(|p| (p - m0).norm_squared()).sum::<f64>() / n).sqrt();
    if !(s0 > 0.0 && s0.is_finite()) {
        return None;
    }
    let mut s = SMatrix::<f64, 10, 10>::zeros();
    for p in points {
        let q = (p - m0) / s0;
        let d = SVector::<f64, 10>::from_column_slice(&[
            q.x * q.x,
            q.y * q.y,
            q.z * q.z,
            2.0 * q.y * q.z,
            2.0 * q.x * q.z,
            2.0 * q.x * q.y,
            2.0 * q.x,
            2.0 * q.y,
            2.0 * q.z,
            1.0,
        ]);
        s += d * d.transpose();
    }
    let s11: SMatrix<f64, 6, 6> = s.fixed_view::<6, 6>(0, 0).into_owned();
    let s12: SMatrix<f64, 6, 4> = s.fixed_view::<6, 4>(0, 6).into_owned();
    let s22: SMatrix<f64, 4, 4> = s.fixed_view::<4, 4>(6, 6).into_owned();
    let s22_inv = s22.try_inverse()?;
    let m = s11 - s12 * s22_inv * s12.transpose();
    // Points exactly on an ellipsoid make `M` singular (the quadric is its null vector): a
    // ridge of 10⁻¹² of its trace keeps it definite and moves the answer by as little.
    let m = m + SMatrix::<f64, 6, 6>::identity() * (1e-12 * m.trace());
    let l = m.cholesky()?.l();
    let l_inv = l.try_inverse()?;
    let mut c1 = SMatrix::<f64, 6, 6>::zeros();
    for i in 0..3 {
        for j in 0..3 {
            c1[(i, j)] = if i == j { -1.0 } else { 1.0 };
        }
        c1[(3 + i, 3 + i)] = -4.0;
    }
    let sym = l_inv * c1 * l_inv.transpose();
    let e = sym.symmetric_eigen();
    let (k, &mu) = e
        .eigenvalues
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))?;
    if mu.is_nan() || mu <= 0.0 {
        return None;
    }
    let v1 = l_inv.transpose() * e.eigenvectors.column(k);
    let v2 = -s22_inv * s12.transpose() * v1;
    let a = Matrix3::new(
        v1[0], v1[5], v1[4], //
        v1[5], v1[1], v1[3], //
        v1[4], v1[3], v1[2],
    );
    let p = Vector3::new(v2[0], v2[1], v2[2]);
    let d = v2[3];
    let centre = -a.try_inverse()? * p;
    let kappa = (centre.transpose() * a * centre)[0] - d;
    let q = a / kappa;
    let w = sqrt_spd(&q)? / s0;
    Some(Ellipsoid {
        w,
        b: m0 + centre * s0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_free_points_of_a_known_ellipsoid_give_it_back() {
        // A hand-made ellipsoid: W symmetric with 8 % and 4 % scale and off-diagonal terms.
        let w = Matrix3::new(1.08, 0.03, -0.02, 0.03, 0.96, 0.04, -0.02, 0.04, 1.01) / 48.0;
        let b = Vector3::new(25.0, -12.0, 7.5);
        let winv = w.try_inverse().unwrap();
        let points: Vec<Vector3<f64>> = (0..200)
            .map(|k| {
                let (u, v) = (k as f64 * 0.618_034 % 1.0, k as f64 / 200.0);
                let (th, z) = (2.0 * std::f64::consts::PI * u, 2.0 * v - 1.0);
                let r = (1.0 - z * z).sqrt();
                winv * Vector3::new(r * th.cos(), r * th.sin(), z) + b
            })
            .collect();
        let e = fit(&points).unwrap();
        assert!((e.w - w).amax() < 1e-9, "{} vs {w}", e.w);
        assert!((e.b - b).amax() < 1e-7, "{} vs {b}", e.b);
    }
}
