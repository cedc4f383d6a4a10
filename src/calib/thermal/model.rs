//! A fitted thermal model: its coefficients per triad, the correction at a temperature, the
//! residual per plateau.

use super::assign::*;
use super::solve::*;
use crate::calib::core::correction::Correction;
use crate::calib::core::samples::Reading;
use crate::calib::estimate::fit::FitReport;
use crate::calib::plan::thermal::*;
use serde::{Deserialize, Serialize};

/// The residual of the model over one plateau (or over the ramp windows).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct PlateauResidual {
    /// The planned plateau, °C; `None` for the ramp windows.
    pub plateau_c: Option<f64>,
    /// Mean temperature of its segments, °C.
    pub measured_c: f64,
    /// Segments (or windows) used.
    pub segments: usize,
    /// RMS over its segments of the mean residual `r − (T(ΔT) ū + c(ΔT))`, per axis, SI.
    pub accelerometer_rms: [f64; 3],
    /// The same for the gyroscope, rad/s.
    // `schemars(description = "")`: the docs added for the schema stay out of the calibration
    // file's schema (see the note on `Plan`).
    #[schemars(description = "")]
    pub gyroscope_rms: [f64; 3],
    /// Largest segment-mean residual of any axis: m/s² and °/s.
    pub accelerometer_max: f64,
    /// The gyroscope's largest segment-mean residual of any axis, °/s.
    #[schemars(description = "")]
    pub gyroscope_max_dps: f64,
}

/// The fitted thermal model of a unit.
#[derive(Clone, Debug, PartialEq)]
pub struct ThermalModel {
    /// `T_ref`, °C.
    pub reference_c: f64,
    /// The plateaus' measured temperatures, lowest and highest, °C.
    pub range_c: [f64; 2],
    /// The accelerometer's model: `T(ΔT)` and `c(ΔT)` with their 1σ.
    pub accel: ThermalTriad,
    /// The gyroscope's model (`T = I` held when the session has no rate steps).
    pub gyro: ThermalTriad,
    /// Per plateau, then the ramps (when any window was used).
    pub residuals: Vec<PlateauResidual>,
}

/// What a temperature became before the model was evaluated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Clamp {
    /// Within the calibrated range (or within [`EXTRAPOLATION_C`] of it).
    Inside,
    /// No temperature: the reference was used.
    Missing,
    /// Further outside than [`EXTRAPOLATION_C`]: the nearest valid temperature was used.
    Outside,
}

impl ThermalModel {
    /// The temperature the model is evaluated at for `temp_c`, and what was done to it.
    pub fn valid_temperature(&self, temp_c: f64) -> (f64, Clamp) {
        if !temp_c.is_finite() {
            return (self.reference_c, Clamp::Missing);
        }
        let (lo, hi) = (
            self.range_c[0] - EXTRAPOLATION_C,
            self.range_c[1] + EXTRAPOLATION_C,
        );
        if (lo..=hi).contains(&temp_c) {
            (temp_c, Clamp::Inside)
        } else {
            (temp_c.clamp(lo, hi), Clamp::Outside)
        }
    }

    /// The whole unit's correction at `temp_c` (taken as [`ThermalModel::valid_temperature`]).
    pub fn correction_at(&self, temp_c: f64) -> Correction {
        let dt = self.valid_temperature(temp_c).0 - self.reference_c;
        Correction::new(self.accel.at(dt), self.gyro.at(dt))
    }

    /// One reading corrected at its own temperature (time, temperature and field pass
    /// through).
    pub fn apply(&self, r: &Reading) -> Reading {
        self.correction_at(f64::from(r.temp_c)).apply_reading(r)
    }
}

/// A thermal calibration: the model, the ordinary fit at the reference plateau (the file's
/// top-level blocks), and how the segments fell on the plateaus.
#[derive(Clone, Debug)]
pub struct ThermalReport {
    /// The fitted thermal model.
    pub model: ThermalModel,
    /// The ordinary fit at the plateau nearest `T_ref`: the calibration file's top-level blocks,
    /// for every reader that knows no thermal block.
    pub reference: FitReport,
    /// How the segments fell on the plateaus and the ramps.
    pub assignment: Assignment,
    /// What the operator should know, one sentence each (each plateau's coverage warnings, poses
    /// trimmed at a ramp, steps on no plateau, the reference used); none of it refuses the model.
    pub warnings: Vec<String>,
}
