//! The `magnetometer` block of a calibration file: `corrected = soft_iron (raw −
//! hard_iron)` in µT, the frame it is in, the field and its inclination, each parameter's 1σ
//! and the figures the fit was judged by (docs/formats.md, "The magnetometer block").

use crate::calib::mag::figures::MotionCalFigures;
use crate::calib::mag::heading::HeadingCheck;
use crate::calib::mag::{MagFit, MagFrame, OutlierSpan, Shape};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Larger than any soft-iron cell or hard iron can be (µT, or µT per unit of the raw reading).
const ABSURD: f64 = 1e7;

/// What is wrong with a `magnetometer` block read from a file, naming its key.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MagBlockError {
    /// `unit` is not `uT`.
    #[error("magnetometer.unit = '{0}': expected uT")]
    Unit(String),
    /// A number is not finite or absurdly large.
    #[error("magnetometer.{key} = {value}: not a finite number of a magnetometer calibration")]
    Value {
        /// The key (`soft_iron`, `hard_iron`, `field_ut`, …).
        key: &'static str,
        /// The offending value.
        value: f64,
    },
    /// `soft_iron` is singular or mirrored.
    #[error("magnetometer.soft_iron: det = {0:.3e}: a correction must be invertible and right-handed (det > 0)")]
    Singular(f64),
}

/// The 1σ of each parameter of the block.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct MagStd {
    /// Of each cell of `soft_iron`.
    pub soft_iron: [[f64; 3]; 3],
    /// Of `hard_iron`, µT.
    pub hard_iron: [f64; 3],
    /// Of `field_ut`: absent, since the data do not determine the field's magnitude (it is
    /// given, or fixed by the convention `det W = 1`; see `MagBlock::scale`). Files that carry
    /// a number here (older memscal) gave the 1σ of that convention's number.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field_ut: Option<f64>,
    /// Of `inclination_deg`, degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inclination_deg: Option<f64>,
}

/// How the fit went: the figures a magnetometer calibration is judged by.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct MagQuality {
    /// Samples with a field.
    pub samples: usize,
    /// Samples used (outliers left out).
    pub used: usize,
    /// The rms of the corrected norm against `field_ut` over the samples used, µT.
    pub norm_rms_ut: f64,
    /// The same for the Li & Griffiths algebraic fit of the same samples, µT.
    pub algebraic_norm_rms_ut: f64,
    /// MotionCal's four figures, %.
    pub motioncal: MotionCalFigures,
    /// The windows' inclinations' rms about the fitted one, degrees (aligned fits).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dip_rms_deg: Option<f64>,
    /// Their χ² per degree of freedom against their noise alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dip_chi2_dof: Option<f64>,
    /// Each still window's inclination, degrees, in time order.
    #[serde(default)]
    pub window_dips_deg: Vec<f64>,
    /// The spans left out (a magnet or a tool passing).
    #[serde(default)]
    pub outliers: Vec<OutlierSpan>,
    /// What `soft_iron` was fitted as (`scalar`: the hard iron alone, `diagonal`, `symmetric`,
    /// `general`: aligned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape: Option<Shape>,
    /// The heading check against the gyroscope on moves the fit did not see.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<HeadingCheck>,
    /// Samples at the chip's full scale, left out.
    #[serde(default)]
    pub clipped: usize,
    /// What the fit said.
    #[serde(default)]
    pub warnings: Vec<String>,
}

/// The `magnetometer` block.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct MagBlock {
    /// Always `uT`.
    pub unit: String,
    /// `accelerometer` (aligned to the accelerometer's frame of this file, from the still
    /// windows) or `magnetometer` (`soft_iron` symmetric, on the magnetometer's own axes).
    pub frame: MagFrame,
    /// `W`, rows: corrected = `W (raw − b)`.
    pub soft_iron: [[f64; 3]; 3],
    /// `b`, µT.
    pub hard_iron: [f64; 3],
    /// The corrected norm, µT.
    pub field_ut: f64,
    /// Whether `field_ut` was given (`--field-ut`, the plan) rather than read by the sensor's own
    /// scale.
    pub field_given: bool,
    /// What fixes the scale of `soft_iron` and so `field_ut`: the data do not (`k W` and `k F`
    /// fit alike).
    #[serde(default)]
    pub scale: MagScale,
    /// The field's inclination below the horizontal, degrees (aligned fits).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inclination_deg: Option<f64>,
    /// The angle of `soft_iron`'s rotation part, degrees: how far the chip is turned against
    /// the frame.
    pub rotation_deg: f64,
    /// Each parameter's 1σ.
    pub std: MagStd,
    /// The figures.
    pub quality: MagQuality,
}

/// What fixes a magnetometer calibration's scale.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema, Default,
)]
#[serde(rename_all = "snake_case")]
pub enum MagScale {
    /// `det W = 1`: the sensor's own mean gain; `field_ut` is what it then reads, not the site's
    /// field.
    #[default]
    UnitDeterminant,
    /// The site's field given (`--field-ut`, the plan): the corrected norm is it.
    GivenField,
}

impl MagScale {
    /// Said with the field: what the number is.
    pub fn note(self) -> &'static str {
        match self {
            MagScale::UnitDeterminant => {
                "not measured: the scale is fixed by det W = 1 (the sensor's mean gain); give the site's field with --field-ut"
            }
            MagScale::GivenField => "given",
        }
    }
}

fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| m[(i, j)]))
}

fn finite_or(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

impl MagBlock {
    /// The block of a fit.
    pub fn of(fit: &MagFit) -> MagBlock {
        MagBlock {
            unit: "uT".into(),
            frame: fit.frame,
            soft_iron: rows(&fit.soft_iron),
            hard_iron: fit.hard_iron.into(),
            field_ut: fit.field_ut,
            field_given: fit.field_given,
            scale: if fit.field_given {
                MagScale::GivenField
            } else {
                MagScale::UnitDeterminant
            },
            inclination_deg: fit.inclination_deg,
            rotation_deg: fit.rotation_deg,
            std: MagStd {
                soft_iron: rows(&fit.soft_iron_std),
                hard_iron: fit.hard_iron_std.into(),
                field_ut: fit.field_std,
                inclination_deg: fit.inclination_std,
            },
            quality: MagQuality {
                samples: fit.samples,
                used: fit.used,
                norm_rms_ut: fit.norm_rms_ut,
                algebraic_norm_rms_ut: fit.algebraic_norm_rms_ut,
                motioncal: fit.motioncal,
                dip_rms_deg: finite_or(fit.dip_rms_deg),
                dip_chi2_dof: finite_or(fit.dip_chi2_dof),
                window_dips_deg: fit.window_dips_deg.clone(),
                outliers: fit.outliers.clone(),
                shape: Some(fit.shape),
                heading: fit.heading.clone(),
                clipped: fit.clipped,
                warnings: fit.warnings.clone(),
            },
        }
    }

    /// `W`.
    pub fn soft_iron(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|i, j| self.soft_iron[i][j])
    }

    /// `b`, µT.
    pub fn hard_iron(&self) -> Vector3<f64> {
        Vector3::from(self.hard_iron)
    }

    /// The corrected field of a raw reading, µT.
    pub fn apply(&self, raw: &Vector3<f64>) -> Vector3<f64> {
        self.soft_iron() * (raw - self.hard_iron())
    }

    /// Check a block read from a file: its unit, every number finite and bounded, `W`
    /// invertible and right-handed.
    pub fn check(&self) -> Result<(), MagBlockError> {
        if self.unit != "uT" {
            return Err(MagBlockError::Unit(self.unit.clone()));
        }
        let bad = |key: &'static str, v: f64| {
            (!(v.is_finite() && v.abs() < ABSURD)).then_some(MagBlockError::Value { key, value: v })
        };
        let cells = self.soft_iron.iter().flatten().map(|&v| ("soft_iron", v));
        let iron = self.hard_iron.iter().map(|&v| ("hard_iron", v));
        let more = [
            ("field_ut", self.field_ut),
            ("rotation_deg", self.rotation_deg),
        ];
        let incl = self.inclination_deg.map(|v| ("inclination_deg", v));
        if let Some(e) = cells
            .chain(iron)
            .chain(more)
            .chain(incl)
            .find_map(|(k, v)| bad(k, v))
        {
            return Err(e);
        }
        let det = self.soft_iron().determinant();
        if det.is_nan() || det <= 0.0 {
            return Err(MagBlockError::Singular(det));
        }
        Ok(())
    }
}
