//! The unit of a check's value and limit, and the one conversion into the units people read.

use crate::calib::plan::STANDARD_GRAVITY;
use serde::{Deserialize, Serialize};

/// The unit a check's value and limit are in, written in the verification file as its symbol.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum CheckUnit {
    /// m/s²: the accelerometer's checks (gravity norm, residual bias).
    #[serde(rename = "m/s²")]
    Mps2,
    /// °/s: a rate step's error.
    #[serde(rename = "°/s")]
    Dps,
    /// Degrees: an angle (a free calibration's gravity-direction error).
    #[serde(rename = "°")]
    Deg,
    /// µT: the magnetometer's norm.
    #[serde(rename = "µT")]
    Ut,
    /// No unit: a planned segment that was not captured, so nothing was measured.
    #[serde(rename = "")]
    NotMeasured,
}

impl CheckUnit {
    /// The symbol, as the file and the text output write it.
    pub fn symbol(self) -> &'static str {
        match self {
            CheckUnit::Mps2 => "m/s²",
            CheckUnit::Dps => "°/s",
            CheckUnit::Deg => "°",
            CheckUnit::Ut => "µT",
            CheckUnit::NotMeasured => "",
        }
    }

    /// A value in this unit as a technician reads it: specific force in mg (of standard
    /// gravity, so that "2 mg" means the same on every bench), the others as they are. The one
    /// place the conversion is made.
    pub fn shown(self, value: f64) -> (f64, &'static str) {
        match self {
            CheckUnit::Mps2 => (value * 1e3 / STANDARD_GRAVITY, "mg"),
            other => (value, other.symbol()),
        }
    }
}

impl std::fmt::Display for CheckUnit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.symbol())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specific_force_is_shown_in_mg_of_standard_gravity_and_nothing_else_moves() {
        // 9.80665 mm/s² is 1 mg by definition.
        let (v, u) = CheckUnit::Mps2.shown(STANDARD_GRAVITY * 2e-3);
        assert!((v - 2.0).abs() < 1e-12 && u == "mg", "{v} {u}");
        assert_eq!(CheckUnit::Dps.shown(0.25), (0.25, "°/s"));
        assert_eq!(CheckUnit::Deg.shown(1.5), (1.5, "°"));
    }

    #[test]
    fn the_file_keeps_the_symbols_it_always_had() {
        for u in [
            CheckUnit::Mps2,
            CheckUnit::Dps,
            CheckUnit::Deg,
            CheckUnit::NotMeasured,
        ] {
            let json = serde_json::to_string(&u).unwrap();
            assert_eq!(json, format!("\"{}\"", u.symbol()));
            assert_eq!(serde_json::from_str::<CheckUnit>(&json).unwrap(), u);
        }
        assert!(serde_json::from_str::<CheckUnit>("\"furlong\"").is_err());
    }
}
