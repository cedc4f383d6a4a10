//! Which unit a session is when several are calibrated together on one fixture, and the
//! simulated units' serials. No egui.

/// Which unit a session is, among those calibrated together.
#[derive(Clone, Debug, PartialEq)]
pub struct UnitTag {
    /// Its place in the order the units were added, from 0.
    pub index: usize,
    /// Its serial: the file names and the history record of its export (empty for the first
    /// unit until it is named: the settings' serial is then used).
    pub serial: String,
    /// The seed of a simulated unit (its own error model and noise).
    pub seed: u64,
    /// Its serial port (`None`: the simulated unit, or the first unit, opened from the settings).
    pub port: Option<String>,
}

impl Default for UnitTag {
    fn default() -> Self {
        UnitTag {
            index: 0,
            serial: String::new(),
            seed: 1,
            port: None,
        }
    }
}

/// The simulated unit of seed `seed`'s serial, as `memscal simulate --units` names its units.
pub fn sim_serial(seed: u64) -> String {
    format!("SIM-{seed}")
}
