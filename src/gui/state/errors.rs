//! Why the wizard could not do what the technician asked, typed: each variant keeps what it is
//! about (the file, the field, the value), and its text is the line the page shows in red.

use std::path::PathBuf;

/// Why the plan on the Plan page cannot be used, loaded or saved.
#[derive(Debug, thiserror::Error)]
pub enum PlanFormError {
    /// A rate step as typed is not a number.
    #[error("rates: '{0}' is not a number")]
    Rate(String),
    /// A rate step at or beyond the gyroscope's full scale: the reading would clip.
    #[error(
        "rates: {rate} °/s is beyond the gyroscope's full scale ({full_scale} °/s, set on this \
         page): its reading would clip and the step never be captured; use rates within \
         ±{full_scale} °/s"
    )]
    OverRange {
        /// The rate step, °/s.
        rate: f64,
        /// The gyroscope's full scale, °/s.
        full_scale: f64,
    },
    /// A chamber plateau as typed is not a number.
    #[error("plateaus: '{0}' is not a number")]
    Plateau(String),
    /// The plan breaks one of its own rules (a hold too short, a rate out of range, …).
    #[error("{0}")]
    Invalid(#[from] crate::calib::plan::PlanError),
    /// The unit's sample rate cannot carry the oscillating table's highest frequency.
    #[error("oscillating table: {source}{}", if *simulated { "; or Disconnect and choose a faster simulated sample rate on the Connect page" } else { "" })]
    TooSlow {
        /// What the table needs against what the unit gives.
        source: crate::calib::dynamic::DynamicError,
        /// Whether the unit is the simulated one (whose rate the Connect page sets).
        simulated: bool,
    },
    /// The plan file could not be read.
    #[error("{path}: {source}")]
    Read {
        /// The file, as typed.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The plan file is not a plan.
    #[error("{path}: {source}")]
    Parse {
        /// The file, as typed.
        path: String,
        /// What is wrong in it (the key, the line).
        source: crate::calib::plan::PlanError,
    },
    /// The plan could not be written.
    #[error("{path}: {source}")]
    Write {
        /// The file, as typed.
        path: String,
        /// Why.
        source: std::io::Error,
    },
}

/// Why the unit chosen on the Connect page could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// The simulated unit's thread could not start.
    #[error("{0}")]
    Simulator(std::io::Error),
    /// No serial port is chosen.
    #[error("Choose a port or type its path.")]
    NoPort,
    /// The protocol settings (units, column map) are not usable.
    #[error("{0}")]
    Protocol(#[from] crate::io::decode::config::ConfigError),
    /// The port could not be opened.
    #[error("{port}: {reason}")]
    Port {
        /// The port's path.
        port: String,
        /// What the system or the reader said.
        reason: String,
    },
}

/// Why a calibration could not be taken up for verification.
#[derive(Debug, thiserror::Error)]
pub enum VerifyLoadError {
    /// The calibration file could not be read as one.
    #[error("{reason}")]
    Calibration {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// The tolerance file could not be read as one.
    #[error("{reason}")]
    Tolerances {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
}

/// Why a verification's result was not saved beside its calibration.
#[derive(Debug, thiserror::Error)]
#[error("{}: {source}", path.display())]
pub struct SaveError {
    /// The file it was to be saved to.
    pub path: PathBuf,
    /// Why it was not.
    pub source: std::io::Error,
}
