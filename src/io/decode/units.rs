//! Units a device may send, and their factors to SI.

use super::config::ConfigError;
use crate::calib::plan::STANDARD_GRAVITY;
use std::str::FromStr;

/// Accelerometer unit: `mps2`, `g`, `mg`, or `counts:<counts per g>`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AccelUnit {
    /// m/s² (`mps2`): SI already.
    Mps2,
    /// Standard gravities (`g`), 9.80665 m/s² each.
    G,
    /// Thousandths of a standard gravity (`mg`): MAVLink RAW_IMU's, ArduPilot's.
    MilliG,
    /// Raw converter counts (`counts:N`).
    Counts {
        /// Counts per standard gravity (a ±2 g 16-bit part: 16384).
        per_g: f64,
    },
}

/// Gyroscope unit: `rads`, `mrads`, `dps`, `mdps`, or `counts:<counts per °/s>`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GyroUnit {
    /// rad/s (`rads`): SI already.
    Rads,
    /// mrad/s (ArduPilot's RAW_IMU).
    MilliRads,
    /// Degrees per second (`dps`).
    Dps,
    /// Thousandths of a degree per second (`mdps`).
    MilliDps,
    /// Raw converter counts (`counts:N`).
    Counts {
        /// Counts per °/s (a ±250 °/s 16-bit part: 131).
        per_dps: f64,
    },
}

impl AccelUnit {
    /// Counts per g of a raw integer reading in this unit (`mg`: 1000).
    pub fn per_g(self) -> f64 {
        STANDARD_GRAVITY / self.to_si()
    }

    /// m/s² per unit.
    pub fn to_si(self) -> f64 {
        match self {
            AccelUnit::Mps2 => 1.0,
            AccelUnit::G => STANDARD_GRAVITY,
            AccelUnit::MilliG => STANDARD_GRAVITY / 1000.0,
            AccelUnit::Counts { per_g } => STANDARD_GRAVITY / per_g,
        }
    }
}

impl GyroUnit {
    /// Counts per rad/s of a raw integer reading in this unit (`mrads`: 1000).
    pub fn per_rads(self) -> f64 {
        1.0 / self.to_si()
    }

    /// rad/s per unit.
    pub fn to_si(self) -> f64 {
        let dps = 1f64.to_radians();
        match self {
            GyroUnit::Rads => 1.0,
            GyroUnit::MilliRads => 1e-3,
            GyroUnit::Dps => dps,
            GyroUnit::MilliDps => dps / 1000.0,
            GyroUnit::Counts { per_dps } => dps / per_dps,
        }
    }
}

/// Magnetometer unit: `uT`, `mG` (milligauss, 0.1 µT), `G` (gauss, 100 µT) or `nT`.
/// memscal's magnetometer readings are in µT.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum MagUnit {
    /// Microtesla (`uT`, `µT`).
    #[default]
    MicroTesla,
    /// Milligauss (`mG`): MAVLink SCALED_IMU's.
    MilliGauss,
    /// Gauss (`G`): MAVLink HIGHRES_IMU's.
    Gauss,
    /// Nanotesla (`nT`): the World Magnetic Model's.
    NanoTesla,
}

impl MagUnit {
    /// µT per unit.
    pub fn to_ut(self) -> f64 {
        match self {
            MagUnit::MicroTesla => 1.0,
            MagUnit::MilliGauss => 0.1,
            MagUnit::Gauss => 100.0,
            MagUnit::NanoTesla => 1e-3,
        }
    }
}

impl FromStr for MagUnit {
    type Err = ConfigError;
    fn from_str(s: &str) -> Result<Self, ConfigError> {
        // Case matters between mG and MG only in theory: mG is the one in use.
        match s.trim() {
            "uT" | "ut" | "µT" | "microtesla" => Ok(MagUnit::MicroTesla),
            "mG" | "mg" | "mgauss" | "milligauss" => Ok(MagUnit::MilliGauss),
            "G" | "g" | "gauss" => Ok(MagUnit::Gauss),
            "nT" | "nt" | "nanotesla" => Ok(MagUnit::NanoTesla),
            _ => Err(ConfigError::UnknownMagUnit(s.to_string())),
        }
    }
}

fn counts(s: &str, per: &'static str) -> Result<f64, ConfigError> {
    let v: f64 = s.parse().map_err(|_| ConfigError::CountsNotANumber {
        value: s.to_string(),
        per,
    })?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(ConfigError::CountsNotPositive {
            value: s.to_string(),
            per,
        })
    }
}

impl FromStr for AccelUnit {
    type Err = ConfigError;
    fn from_str(s: &str) -> Result<Self, ConfigError> {
        match s.trim().to_ascii_lowercase().as_str() {
            "mps2" | "m/s2" | "m/s^2" => Ok(AccelUnit::Mps2),
            "g" => Ok(AccelUnit::G),
            "mg" => Ok(AccelUnit::MilliG),
            t => match t.strip_prefix("counts:") {
                Some(c) => Ok(AccelUnit::Counts {
                    per_g: counts(c, "g")?,
                }),
                None => Err(ConfigError::UnknownAccelUnit(s.to_string())),
            },
        }
    }
}

impl FromStr for GyroUnit {
    type Err = ConfigError;
    fn from_str(s: &str) -> Result<Self, ConfigError> {
        match s.trim().to_ascii_lowercase().as_str() {
            "rads" | "rad/s" => Ok(GyroUnit::Rads),
            "mrads" | "mrad/s" => Ok(GyroUnit::MilliRads),
            "dps" | "deg/s" => Ok(GyroUnit::Dps),
            "mdps" => Ok(GyroUnit::MilliDps),
            t => match t.strip_prefix("counts:") {
                Some(c) => Ok(GyroUnit::Counts {
                    per_dps: counts(c, "°/s")?,
                }),
                None => Err(ConfigError::UnknownGyroUnit(s.to_string())),
            },
        }
    }
}
