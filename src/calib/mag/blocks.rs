//! The parameters' covariance from the session's own blocks in time: a misfit that moves slowly
//! (a hard iron that wanders as the chip warms, a hand that goes on from the face it holds) makes
//! the residuals of a whole stretch of the session agree, and no count of independent samples
//! describes it. The sandwich `H⁻¹ M H⁻¹` with `H = JᵀJ` and `M = K/(K − 1) Σ_B g_B g_Bᵀ`,
//! `g_B = Σ_{i∈B} J_iᵀ r_i` the score of block `B` (the weighted residuals `r` and Jacobian `J`),
//! holds whatever the misfit's correlation within a block; the blocks are [`BLOCKS`] equal spans
//! of the session's time. The fit's `(JᵀJ)⁻¹` with the residuals' own correlation ([`super::robust`])
//! stays where it is the larger: [`larger`].

use nalgebra::{DMatrix, DVector};

/// How many equal spans of time the session is cut into. Each should hold more than the misfit's
/// correlation (a face and the move to the next: 5–10 s of a hand, so a session of 200 s or
/// more holds 16 of them); more blocks read `M` less noisily (it has `K − 1` degrees of freedom,
/// and a 1σ read from 15 has tails near a Student t's: about 6 % beyond 2σ).
pub const BLOCKS: usize = 16;

/// The sandwich covariance of the parameters of weighted Jacobian `j` and residuals `r` whose
/// rows fall at times `t_s` (s): `None` when `JᵀJ` is singular or the rows span no time.
pub fn block_covariance(j: &DMatrix<f64>, r: &DVector<f64>, t_s: &[f64]) -> Option<DMatrix<f64>> {
    let (lo, hi) = t_s
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| {
            (a.min(t), b.max(t))
        });
    if hi.is_nan() || lo.is_nan() || hi <= lo || t_s.len() != j.nrows() {
        return None;
    }
    let np = j.ncols();
    let mut g = vec![DVector::<f64>::zeros(np); BLOCKS];
    for (k, &t) in t_s.iter().enumerate() {
        let b = (((t - lo) / (hi - lo) * BLOCKS as f64) as usize).min(BLOCKS - 1);
        g[b] += j.row(k).transpose() * r[k];
    }
    let used = g.iter().filter(|v| v.amax() > 0.0).count();
    if used < 2 {
        return None;
    }
    let mut m = DMatrix::<f64>::zeros(np, np);
    for v in &g {
        m += v * v.transpose();
    }
    m *= used as f64 / (used as f64 - 1.0);
    let h_inv = (j.transpose() * j).try_inverse()?;
    Some(&h_inv * m * &h_inv)
}

/// The larger of two covariances in every direction: `A^{1/2} max(I, A^{-1/2} B A^{-1/2}) A^{1/2}`
/// (the eigenvalues of `B` against `A` floored at 1). `a` when it is not positive definite.
pub fn larger(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let Some(chol) = a.clone().cholesky() else {
        return a.clone();
    };
    let l = chol.l();
    let Some(l_inv) = l.clone().try_inverse() else {
        return a.clone();
    };
    let inner = &l_inv * b * l_inv.transpose();
    let inner = (&inner + inner.transpose()) * 0.5;
    let eig = inner.symmetric_eigen();
    let floored = DMatrix::from_diagonal(&eig.eigenvalues.map(|v| v.max(1.0)));
    let q = &eig.eigenvectors;
    &l * (q * floored * q.transpose()) * l.transpose()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The larger covariance is at least each in every direction, and `a` where `b` is smaller.
    #[test]
    fn the_larger_covariance_holds_both() {
        let a = DMatrix::from_row_slice(2, 2, &[2.0, 0.5, 0.5, 1.0]);
        let b = DMatrix::from_row_slice(2, 2, &[1.0, -0.8, -0.8, 3.0]);
        let c = larger(&a, &b);
        for v in [[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, -1.0], [0.3, -2.0]] {
            let v = DVector::from_row_slice(&v);
            let q = |m: &DMatrix<f64>| (v.transpose() * m * &v)[0];
            assert!(q(&c) >= q(&a) - 1e-12 && q(&c) >= q(&b) - 1e-12, "{v}");
        }
        assert!((larger(&a, &(&a * 0.5)) - &a).amax() < 1e-12);
    }

    /// Residuals that share one value over each block (a slow misfit): the sandwich's variance
    /// of a mean is the blocks' scatter, the count of samples says far less.
    #[test]
    fn a_misfit_shared_within_blocks_widens_the_mean() {
        let n = 1600;
        let t: Vec<f64> = (0..n).map(|k| k as f64).collect();
        let j = DMatrix::from_element(n, 1, 1.0);
        let r = DVector::from_fn(n, |k, _| if (k / 100) % 2 == 0 { 1.0 } else { -1.0 });
        let cov = block_covariance(&j, &r, &t).unwrap();
        // Sixteen blocks of ±100: Σ g² = 16 · 100², times 16/15, over n²; the count says 1/n.
        let want = 16.0 / 15.0 * 16.0 * 1e4 / (n as f64).powi(2);
        assert!(
            (cov[(0, 0)] - want).abs() < 1e-9 * want,
            "{} vs {want}",
            cov[(0, 0)]
        );
        assert!(cov[(0, 0)] > 50.0 / n as f64);
    }
}
