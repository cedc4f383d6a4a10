//! Headless commands behind the binary's subcommands. Each returns an [`Outcome`] so the binary
//! only maps it to an exit code.

pub mod apply;
pub mod calibrate;
pub mod export;
pub mod fit;
pub mod input;
pub mod simpty;
pub mod simulate;
pub mod table;
pub mod verify;

use crate::calib::plan::Plan;
use std::path::Path;

/// Exit codes of the binary (README, "Exit codes").
pub mod exit {
    /// Success.
    pub const OK: i32 = 0;
    /// Bad arguments or input that cannot be read.
    pub const ERROR: i32 = 1;
    /// The calibration was refused: the data cannot determine it, or it breaks a sanity limit.
    pub const REFUSED: i32 = 2;
}

/// Why a command did not succeed, with its exit code.
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct Failure {
    pub code: i32,
    pub message: String,
}

impl Failure {
    pub fn error(message: impl Into<String>) -> Failure {
        Failure {
            code: exit::ERROR,
            message: message.into(),
        }
    }
    pub fn refused(message: impl Into<String>) -> Failure {
        Failure {
            code: exit::REFUSED,
            message: message.into(),
        }
    }
}

/// A preset name (`seed`, `quick`) or a TOML file.
pub fn load_plan(spec: &str) -> Result<Plan, Failure> {
    if let Some(p) = Plan::preset(spec) {
        return Ok(p);
    }
    let path = Path::new(spec);
    if !path.exists() {
        return Err(Failure::error(format!(
            "plan '{spec}': not a preset (seed, quick, poses) and no such file"
        )));
    }
    let text = crate::io::limits::read_document(path, "plan")
        .map_err(|e| Failure::error(format!("plan {spec}: {e}")))?;
    Plan::from_toml(&text).map_err(|e| Failure::error(format!("{spec}: {e}")))
}

/// Write a file whole and atomically (the old one stays on failure), or say which file could
/// not be written.
pub fn write_file(path: &Path, text: &str) -> Result<(), Failure> {
    crate::io::files::write_bytes(path, text.as_bytes())
        .map_err(|e| Failure::error(format!("writing {}: {e}", path.display())))
}
