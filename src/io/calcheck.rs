//! What a calibration read from a file must satisfy before memscal applies or exports it: every
//! coefficient finite, each correction matrix well conditioned, and each triad within the sanity
//! limits `fit` holds its own results to ([`Limits`]). A file that breaks one is refused, naming
//! the parameter and its value, so a hand-edited or foreign file cannot put an all-zero matrix or a
//! 1e300 scale into corrected data or a C header.

use crate::calib::core::correction::Correction;
use crate::calib::core::model::{Params, Triad, TriadCalibration};
use crate::calib::estimate::ls::{Estimate, ModelScope};
use crate::calib::estimate::quality::{check_limits, Limits};
use crate::calib::thermal::{ThermalModel, EXTRAPOLATION_C};
use crate::io::limits::summarise;
use nalgebra::{Matrix3, Vector3};

/// A correction matrix with a larger condition number is treated as singular.
pub const MAX_CONDITION: f64 = 1e6;
/// A correction matrix cell beyond this is absurd, not a calibration.
pub const MAX_MATRIX_CELL: f64 = 10.0;
/// An offset beyond this (SI) is absurd, not a calibration.
pub const MAX_OFFSET: f64 = 1e6;
/// The largest gyroscope sensitivity to specific force accepted, (rad/s) per (m/s²) (about
/// 5.6 °/s per g; a MEMS gyroscope's is under 0.1 °/s per g).
pub const MAX_G_SENSITIVITY: f64 = 0.01;

/// Why a calibration file is not applied.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("the calibration cannot be right: {}", summarise(.problems, "; "))]
pub struct CalibrationCheck {
    /// Each broken rule, naming the parameter and its value.
    pub problems: Vec<String>,
}

fn cells(m: &Matrix3<f64>) -> impl Iterator<Item = ((usize, usize), f64)> + '_ {
    (0..3).flat_map(move |i| (0..3).map(move |j| ((i, j), m[(i, j)])))
}

/// How much of a calibration can be judged.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scope {
    /// Its input is in the units of its output (memscal's files; imucal's that name their input
    /// unit): every rule, the sanity limits of `fit` included.
    Sanity,
    /// Its input unit is not known (imucal's files before 2.0 map raw counts, with a scale of
    /// about 1/208 that is right there): only finite, not absurd, not singular.
    Structural,
}

/// Problems of one triad: non-finite coefficients, a singular matrix, broken sanity limits.
pub fn triad_problems(
    cal: &TriadCalibration,
    triad: Triad,
    gravity: f64,
    scope: Scope,
) -> Vec<String> {
    let name = triad.name();
    let t = &cal.corrected_from_raw;
    let mut out: Vec<String> = cells(t)
        .filter(|(_, v)| !v.is_finite())
        .map(|((i, j), v)| format!("{name}: correction_matrix[{i}][{j}] = {v}"))
        .chain(
            cal.offset
                .iter()
                .enumerate()
                .filter(|(_, v)| !v.is_finite())
                .map(|(i, v)| format!("{name}: offset[{i}] = {v}")),
        )
        .collect();
    // An absurd number first, in exponent form: the limits below would spell 1e300 out in
    // 301 digits.
    out.extend(
        cells(t)
            .filter(|(_, v)| v.abs() > MAX_MATRIX_CELL)
            .map(|((i, j), v)| {
                format!(
                    "{name}: correction_matrix[{i}][{j}] = {v:e}, absurd (|T| ≤ {MAX_MATRIX_CELL})"
                )
            }),
    );
    out.extend(
        cal.offset
            .iter()
            .enumerate()
            .filter(|(_, v)| v.abs() > MAX_OFFSET)
            .map(|(i, v)| format!("{name}: offset[{i}] = {v:e}, absurd (|c| ≤ {MAX_OFFSET:e})")),
    );
    if !out.is_empty() {
        return out;
    }
    if scope == Scope::Structural {
        return singular(t, name).into_iter().collect();
    }
    // The file's matrix is checked as a full model whatever its `scope` says: a file claiming
    // "offset_only" must still hold a matrix near the identity.
    let est = Estimate {
        cal: *cal,
        std: Params::zeros(),
        scope: ModelScope::Full,
        noise_var: Vector3::zeros(),
        misfit: Vector3::zeros(),
        n: 0,
    };
    out.extend(
        check_limits(&est, triad, &Limits::default(), gravity)
            .iter()
            .map(|p| p.to_string()),
    );
    // Within the limits a matrix is well conditioned; this guards the rule, should they widen.
    if out.is_empty() {
        out.extend(singular(t, name));
    }
    out
}

/// A matrix whose condition number is over [`MAX_CONDITION`] (or NaN), named.
fn singular(t: &Matrix3<f64>, name: &str) -> Option<String> {
    let cond = condition(t);
    (cond.is_nan() || cond > MAX_CONDITION).then(|| {
        format!(
            "{name}: the correction matrix is singular (condition number {cond:e}, limit {MAX_CONDITION:e})"
        )
    })
}

/// The ratio of the largest to the smallest singular value; infinite when singular.
fn condition(t: &Matrix3<f64>) -> f64 {
    let s = t.singular_values();
    let (max, min) = (s.max(), s.min());
    if min > 0.0 {
        max / min
    } else {
        f64::INFINITY
    }
}

/// Check a whole correction; `gravity` turns the accelerometer bias into g.
pub fn check(c: &Correction, gravity: f64, scope: Scope) -> Result<(), CalibrationCheck> {
    let mut problems = triad_problems(&c.accel, Triad::Accelerometer, gravity, scope);
    problems.extend(triad_problems(&c.gyro, Triad::Gyroscope, gravity, scope));
    // In unknown input units the sensitivity's size says nothing; finite it must be.
    let max_g = match scope {
        Scope::Sanity => MAX_G_SENSITIVITY,
        Scope::Structural => f64::INFINITY,
    };
    problems.extend(
        cells(&c.gyro_from_accel)
            .filter(|(_, v)| !v.is_finite() || v.abs() > max_g)
            .map(|((i, j), v)| {
                format!(
                    "gyroscope: sensitivity to specific force [{i}][{j}] = {v:e} (rad/s)/(m/s²), |G| must stay under {MAX_G_SENSITIVITY}"
                )
            }),
    );
    if problems.is_empty() {
        Ok(())
    } else {
        Err(CalibrationCheck { problems })
    }
}

/// Check a thermal model where it is applied: at the reference and at both ends of the range
/// widened by [`EXTRAPOLATION_C`], each as [`check`] checks a fixed correction.
pub fn check_thermal(m: &ThermalModel, gravity: f64) -> Result<(), CalibrationCheck> {
    let [lo, hi] = m.range_c;
    let mut problems = Vec::new();
    for t in [lo - EXTRAPOLATION_C, m.reference_c, hi + EXTRAPOLATION_C] {
        if let Err(e) = check(&m.correction_at(t), gravity, Scope::Sanity) {
            problems.extend(e.problems.iter().map(|p| format!("thermal at {t} °C: {p}")));
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(CalibrationCheck { problems })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::plan::STANDARD_GRAVITY;

    fn with(t: Matrix3<f64>, c: Vector3<f64>) -> Correction {
        let cal = TriadCalibration {
            corrected_from_raw: t,
            offset: c,
        };
        Correction::new(cal, TriadCalibration::identity())
    }

    #[test]
    fn a_counts_calibration_passes_only_the_structural_checks() {
        let g = STANDARD_GRAVITY;
        let counts = with(Matrix3::identity() / 208.0, Vector3::new(-0.5, 0.6, -0.4));
        assert_eq!(check(&counts, g, Scope::Structural), Ok(()));
        let e = check(&counts, g, Scope::Sanity).unwrap_err();
        assert!(e.to_string().contains("scale k_x"), "{e}");
        let zero = with(Matrix3::zeros(), Vector3::zeros());
        let e = check(&zero, g, Scope::Structural).unwrap_err();
        assert!(e.to_string().contains("singular"), "{e}");
    }

    #[test]
    fn identity_passes_and_each_rule_is_named() {
        let g = STANDARD_GRAVITY;
        assert_eq!(
            check(
                &with(Matrix3::identity(), Vector3::zeros()),
                g,
                Scope::Sanity
            ),
            Ok(())
        );
        let e = check(&with(Matrix3::zeros(), Vector3::zeros()), g, Scope::Sanity).unwrap_err();
        assert!(e.to_string().contains("singular"), "{e}");
        let e = check(
            &with(Matrix3::identity() * 1e300, Vector3::zeros()),
            g,
            Scope::Sanity,
        )
        .unwrap_err();
        assert!(
            e.to_string().contains("correction_matrix[0][0] = 1e300"),
            "{e}"
        );
        assert!(e.to_string().len() < 400, "{e}");
        let mut t = Matrix3::identity();
        t[(0, 1)] = 0.2;
        let e = check(&with(t, Vector3::zeros()), g, Scope::Sanity).unwrap_err();
        assert!(e.to_string().contains("misalignment"), "{e}");
        let e = check(
            &with(Matrix3::identity(), Vector3::new(0.0, 6.0, 0.0)),
            g,
            Scope::Sanity,
        )
        .unwrap_err();
        assert!(e.to_string().contains("bias b_y"), "{e}");
        let e = check(
            &with(Matrix3::identity(), Vector3::new(f64::NAN, 0.0, 0.0)),
            g,
            Scope::Sanity,
        )
        .unwrap_err();
        assert!(e.to_string().contains("offset[0] = NaN"), "{e}");
    }
}
