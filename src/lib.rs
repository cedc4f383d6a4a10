//! memscal: calibration of MEMS inertial measurement units.
//!
//! Layers, lower never importing higher: [`calib`] (pure numerics), [`io`] (bytes to samples,
//! files), `gui` (the wizard), and the thin binary.

pub mod calib;
pub mod cmd;
pub mod io;
