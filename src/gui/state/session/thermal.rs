//! The chamber's state on the session: whether the plateau has settled, and its status line.

use crate::gui::state::session::Session;
use crate::gui::state::thermal::*;

impl Session {
    /// Whether the chamber has settled at the plateau under way.
    pub fn chamber_settled(&self) -> bool {
        let (Some(target), Some((t, rate))) = (
            self.thermal.plateau_c(&self.plan),
            chamber_reading(self.samples.held()),
        ) else {
            return false;
        };
        (t - target).abs() <= SETTLED_WITHIN_C && rate.abs() <= SETTLED_C_PER_MIN
    }

    /// The chamber line: where it is and whether it has settled.
    pub fn thermal_status(&self) -> String {
        let Some((t, rate)) = chamber_reading(self.samples.held()) else {
            return "no temperature from the unit (the temp_c channel): a chamber plan needs it"
                .into();
        };
        let motion = if rate.abs() < 0.05 {
            "steady".to_string()
        } else if rate > 0.0 {
            format!("rising {rate:.1} °C/min")
        } else {
            format!("falling {:.1} °C/min", -rate)
        };
        match self.thermal.plateau_c(&self.plan) {
            Some(p) if self.chamber_settled() => {
                format!("at the {p} °C plateau: {t:.1} °C, {motion}: hold the poses and rate steps")
            }
            // Far from the plateau it is on its way there, steady or not; near it, settling.
            Some(p) if (t - p).abs() > SETTLED_WITHIN_C => format!(
                "waiting for the chamber to reach {p} °C: now {t:.1} °C ({:.1} °C to go), {motion}",
                (t - p).abs()
            ),
            Some(p) => {
                format!("waiting for the chamber to settle at {p} °C: now {t:.1} °C, {motion}")
            }
            None => format!("chamber: {t:.1} °C, {motion}; every plateau is done"),
        }
    }
}
