//! The `[magnetometer]` section of a plan: the preset `mag` turns the unit through as
//! many attitudes as possible, as MotionCal asks, and fits the magnetometer alone (a mag-only
//! recording, or the magnetometer of a 9-axis one). The free plan needs no section: it fits the
//! magnetometer whenever the recording has one.

use serde::{Deserialize, Serialize};

/// The `[magnetometer]` section.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MagPlan {
    /// The local field, µT (the World Magnetic Model's for the site): the corrected norm is
    /// then this; without it the sensor's own mean scale is kept and the field it reads is
    /// reported. `fit --field-ut` overrides it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field_ut: Option<f64>,
    /// How long to turn the unit, seconds (the simulated session's length).
    pub turn_s: f64,
}

impl Default for MagPlan {
    fn default() -> Self {
        MagPlan {
            field_ut: None,
            turn_s: 60.0,
        }
    }
}

impl MagPlan {
    /// The key and the reason of a value out of range.
    pub fn invalid(&self) -> Option<(&'static str, String, &'static str)> {
        if let Some(f) = self
            .field_ut
            .filter(|f| !(f.is_finite() && (1.0..=1000.0).contains(f)))
        {
            return Some((
                "magnetometer.field_ut",
                f.to_string(),
                "the local field is 1 … 1000 µT (the Earth's is 20 … 70 µT)",
            ));
        }
        if !(self.turn_s.is_finite() && self.turn_s > 0.0 && self.turn_s <= 86_400.0) {
            return Some((
                "magnetometer.turn_s",
                self.turn_s.to_string(),
                "more than 0 s and at most 86400 s (24 h)",
            ));
        }
        None
    }
}
