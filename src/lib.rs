//! memscal: calibration of MEMS inertial measurement units.
//!
//! Layers, lower never importing higher: [`calib`] (pure numerics), [`io`] (bytes to samples,
//! files), `gui` (the wizard), and the thin binary.

// Numerics index rows and columns by axis number; iterator chains would hide which is which.
#![allow(clippy::needless_range_loop)]
// Every public item says what it is for; clippy -D warnings makes a missing one an
// error in CI.
#![warn(missing_docs)]

pub mod calib;
pub mod cmd;
pub mod gui;
pub mod io;
