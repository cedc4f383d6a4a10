//! A whole unit's correction, as any supported calibration file describes it.
//!
//! `a = T_a u_a + c_a`, then `ω = T_g u_g + c_g + G a`, readings and results in SI units.
//! `G` (rad/s per m/s²) is the gyroscope's sensitivity to specific force: memscal does not
//! estimate it (zero), imucal files may carry one (`K_ga`), and applying such a file must give
//! what imucal gives.

use crate::calib::core::model::TriadCalibration;
use crate::calib::core::samples::{Reading, Sample};
use nalgebra::Matrix3;

/// A whole unit's correction: both triads' affine corrections and the gyroscope's sensitivity
/// to specific force `G` (formula in the module docs); what [`Correction::apply`] does to a sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Correction {
    /// The accelerometer's correction, `a = T_a u_a + c_a` (m/s²).
    pub accel: TriadCalibration,
    /// The gyroscope's correction, `T_g u_g + c_g` (rad/s), before `G a` is added.
    pub gyro: TriadCalibration,
    /// `G`, added to the corrected rate per unit of corrected specific force.
    pub gyro_from_accel: Matrix3<f64>,
}

impl Correction {
    /// Both triads' corrections with no sensitivity to specific force (`G = 0`, as memscal fits).
    pub fn new(accel: TriadCalibration, gyro: TriadCalibration) -> Self {
        Correction {
            accel,
            gyro,
            gyro_from_accel: Matrix3::zeros(),
        }
    }

    /// The corrected sample; time passes through.
    pub fn apply(&self, s: &Sample) -> Sample {
        let accel = self.accel.apply(&s.accel);
        let gyro = self.gyro.apply(&s.gyro) + self.gyro_from_accel * accel;
        Sample { accel, gyro, ..*s }
    }

    /// The corrected reading; time, temperature and field pass through.
    pub fn apply_reading(&self, r: &Reading) -> Reading {
        Reading::with(self.apply(&r.sample()), r.temp_c, r.mag)
    }

    /// Whether every number is finite (a file may decode to a singular or NaN matrix).
    pub fn is_finite(&self) -> bool {
        let finite = |t: &TriadCalibration| {
            t.corrected_from_raw.iter().all(|v| v.is_finite())
                && t.offset.iter().all(|v| v.is_finite())
        };
        finite(&self.accel)
            && finite(&self.gyro)
            && self.gyro_from_accel.iter().all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn gyro_sensitivity_uses_the_corrected_specific_force() {
        let accel = TriadCalibration {
            corrected_from_raw: Matrix3::identity() * 2.0,
            offset: Vector3::new(1.0, 0.0, 0.0),
        };
        let mut c = Correction::new(accel, TriadCalibration::identity());
        c.gyro_from_accel[(2, 0)] = 0.5;
        let s = Reading {
            t_s: 3.0,
            accel: Vector3::new(1.0, 0.0, 0.0),
            gyro: Vector3::zeros(),
            temp_c: 20.0,
            mag: crate::calib::core::samples::Mag::NONE,
        };
        let out = c.apply_reading(&s);
        // a_x = 2·1 + 1 = 3, so ω_z = 0.5 · 3 by hand.
        assert_eq!(out.accel.x, 3.0);
        assert_eq!(out.gyro.z, 1.5);
        assert_eq!((out.t_s, out.temp_c), (3.0, 20.0));
    }
}
