//! The 12-parameter affine error model of one triad (method.md §2).
//!
//! Correction form `r = T u + c` with `T = S + M`; sensor form `u = T⁻¹ (r − c)`,
//! whose zero-input reading is the bias `b = −T⁻¹ c`.

use nalgebra::{Matrix3, SVector, Vector3};
use serde::{Deserialize, Serialize};

/// The parameter vector `θ = [k_x k_y k_z | m_xy m_xz m_yx m_yz m_zx m_zy | c_x c_y c_z]`.
pub type Params = SVector<f64, 12>;

/// Names of the entries of [`Params`], in order.
pub const PARAM_NAMES: [&str; 12] = [
    "k_x", "k_y", "k_z", "m_xy", "m_xz", "m_yx", "m_yz", "m_zx", "m_zy", "c_x", "c_y", "c_z",
];

/// `(row, column)` of each misalignment entry of `M`, in parameter order.
pub const MISALIGNMENT_CELLS: [(usize, usize); 6] =
    [(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)];

/// Which triad a calibration belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Triad {
    /// The accelerometer: specific force, m/s².
    Accelerometer,
    /// The gyroscope: angular rate, rad/s.
    Gyroscope,
}

impl Triad {
    /// The triad's lower-case name as files, reports and messages spell it (`accelerometer`,
    /// `gyroscope`; serde writes the same).
    pub fn name(self) -> &'static str {
        match self {
            Triad::Accelerometer => "accelerometer",
            Triad::Gyroscope => "gyroscope",
        }
    }
    /// SI unit of readings and offsets.
    pub fn unit(self) -> &'static str {
        match self {
            Triad::Accelerometer => "m/s^2",
            Triad::Gyroscope => "rad/s",
        }
    }
}

/// Index in [`Params`] of the parameter that multiplies raw axis `col` in corrected axis `row`
/// (`k_i` on the diagonal, `m_ij` elsewhere).
pub fn param_index(row: usize, col: usize) -> usize {
    if row == col {
        return row;
    }
    let cell = MISALIGNMENT_CELLS
        .iter()
        .position(|&rc| rc == (row, col))
        .unwrap_or(0);
    3 + cell
}

/// Index in [`Params`] of the offset `c_row`.
pub fn offset_index(row: usize) -> usize {
    9 + row
}

/// A triad's calibration in correction form.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriadCalibration {
    /// `T = S + M`, maps raw readings to corrected values (`corrected_from_raw`).
    pub corrected_from_raw: Matrix3<f64>,
    /// `c`, added after `T`.
    pub offset: Vector3<f64>,
}

impl Default for TriadCalibration {
    fn default() -> Self {
        Self::identity()
    }
}

impl TriadCalibration {
    /// The correction that changes nothing, `T = I` and `c = 0` (also the [`Default`]).
    pub fn identity() -> Self {
        TriadCalibration {
            corrected_from_raw: Matrix3::identity(),
            offset: Vector3::zeros(),
        }
    }

    /// The correction a parameter vector θ describes, in [`Params`] order: `k_i` on the diagonal of
    /// `T`, `m_ij` at row i, column j, then `c`.
    pub fn from_params(p: &Params) -> Self {
        let mut t = Matrix3::from_diagonal(&Vector3::new(p[0], p[1], p[2]));
        for (n, &(i, j)) in MISALIGNMENT_CELLS.iter().enumerate() {
            t[(i, j)] = p[3 + n];
        }
        TriadCalibration {
            corrected_from_raw: t,
            offset: Vector3::new(p[9], p[10], p[11]),
        }
    }

    /// The parameter vector θ of this correction, in [`Params`] order (the inverse of
    /// [`TriadCalibration::from_params`]).
    pub fn params(&self) -> Params {
        let t = &self.corrected_from_raw;
        let mut p = Params::zeros();
        for i in 0..3 {
            p[i] = t[(i, i)];
            p[9 + i] = self.offset[i];
        }
        for (n, &(i, j)) in MISALIGNMENT_CELLS.iter().enumerate() {
            p[3 + n] = t[(i, j)];
        }
        p
    }

    /// Build from the sensor form: `u = forward (r) + bias`, i.e. `forward = T⁻¹`, `bias = −T⁻¹ c`.
    /// `None` when `forward` is singular.
    pub fn from_sensor_form(raw_from_true: &Matrix3<f64>, bias: &Vector3<f64>) -> Option<Self> {
        let t = raw_from_true.try_inverse()?;
        Some(TriadCalibration {
            corrected_from_raw: t,
            offset: -(t * bias),
        })
    }

    /// `T⁻¹`: the sensor's forward matrix (`raw_from_true`). `None` when `T` is singular.
    pub fn raw_from_true(&self) -> Option<Matrix3<f64>> {
        self.corrected_from_raw.try_inverse()
    }

    /// The raw reading at zero input, `b = −T⁻¹ c`.
    pub fn bias(&self) -> Option<Vector3<f64>> {
        Some(-(self.raw_from_true()? * self.offset))
    }

    /// The scale factors `k_x k_y k_z`: the diagonal of `T` (dimensionless, 1 for a perfect axis).
    pub fn scale_factors(&self) -> Vector3<f64> {
        self.corrected_from_raw.diagonal()
    }

    /// The six misalignments `m_xy m_xz m_yx m_yz m_zx m_zy`.
    pub fn misalignment(&self) -> [f64; 6] {
        MISALIGNMENT_CELLS.map(|(i, j)| self.corrected_from_raw[(i, j)])
    }

    /// Corrected value of a raw reading: `T u + c`.
    pub fn apply(&self, raw: &Vector3<f64>) -> Vector3<f64> {
        self.corrected_from_raw * raw + self.offset
    }

    /// The raw reading a perfect input `r` produces: `T⁻¹ (r − c)`.
    pub fn invert(&self, corrected: &Vector3<f64>) -> Option<Vector3<f64>> {
        Some(self.raw_from_true()? * (corrected - self.offset))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example() -> TriadCalibration {
        let p = Params::from_column_slice(&[
            1.01, 0.98, 1.02, 0.003, -0.002, 0.001, 0.004, -0.005, 0.002, 0.1, -0.2, 0.05,
        ]);
        TriadCalibration::from_params(&p)
    }

    #[test]
    fn params_round_trip_and_layout() {
        let cal = example();
        let t = cal.corrected_from_raw;
        // Hand check of the layout: M[i][j] = m_ij.
        assert_eq!(t[(0, 1)], 0.003); // m_xy
        assert_eq!(t[(0, 2)], -0.002); // m_xz
        assert_eq!(t[(1, 0)], 0.001); // m_yx
        assert_eq!(t[(2, 1)], 0.002); // m_zy
        assert_eq!(TriadCalibration::from_params(&cal.params()), cal);
        assert_eq!(param_index(1, 2), 6);
        assert_eq!(PARAM_NAMES[param_index(2, 0)], "m_zx");
    }

    #[test]
    fn sensor_form_round_trip() {
        let cal = example();
        let b = cal.bias().unwrap();
        let back = TriadCalibration::from_sensor_form(&cal.raw_from_true().unwrap(), &b).unwrap();
        assert!((back.params() - cal.params()).norm() < 1e-14);
        // The bias is the raw reading at zero input.
        assert!((cal.apply(&b)).norm() < 1e-14);
    }

    #[test]
    fn apply_inverts() {
        let cal = example();
        let r = Vector3::new(9.8, -0.3, 1.2);
        let u = cal.invert(&r).unwrap();
        assert!((cal.apply(&u) - r).norm() < 1e-13);
    }
}
