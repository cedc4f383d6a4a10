//! Why a connection's configuration is refused: a protocol, a unit or a column map a
//! technician typed (on the command line or the Connect page). Typed, so that a caller can
//! tell one refusal from another without reading its words; worded once, here.

/// A refused connection setting, with what was typed.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ConfigError {
    /// A protocol name memscal does not speak.
    #[error("unknown protocol '{0}': expected text, mavlink or witmotion")]
    UnknownProtocol(String),
    /// An accelerometer unit that is none of the known ones.
    #[error("accelerometer unit '{0}': expected mps2, g, mg or counts:<counts per g>")]
    UnknownAccelUnit(String),
    /// A gyroscope unit that is none of the known ones.
    #[error("gyroscope unit '{0}': expected rads, mrads, dps, mdps or counts:<counts per deg/s>")]
    UnknownGyroUnit(String),
    /// A magnetometer unit that is none of the known ones.
    #[error("magnetometer unit '{0}': expected uT, mG, G or nT")]
    UnknownMagUnit(String),
    /// `counts:N` whose N is not a number.
    #[error("'{value}' is not a number of counts per {per}")]
    CountsNotANumber {
        /// What followed `counts:`.
        value: String,
        /// What the counts are per: "g" or "°/s".
        per: &'static str,
    },
    /// `counts:N` whose N is zero, negative or not finite.
    #[error("counts per {per} must be positive, not {value}")]
    CountsNotPositive {
        /// What followed `counts:`.
        value: String,
        /// What the counts are per: "g" or "°/s".
        per: &'static str,
    },
    /// A column map naming a column memscal does not know.
    #[error("--columns: unknown column '{0}' (known: ax ay az gx gy gz t t_ms t_us temp table _)")]
    UnknownColumn(String),
    /// A column map without every accelerometer and gyroscope axis.
    #[error("the column map lacks {}", .0.join(", "))]
    MissingColumns(Vec<&'static str>),
    /// A unit given for WitMotion, whose frames have fixed units.
    #[error("{flag} {unit}: WitMotion frames have fixed units (±16 g, ±2000 °/s full scale); the option does not apply")]
    FixedUnits {
        /// The option given: `--accel-unit` or `--gyro-unit`.
        flag: &'static str,
        /// Its value.
        unit: String,
    },
}
