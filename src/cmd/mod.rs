//! Headless commands behind the binary's subcommands. Each returns `Result<_, Failure>` (a [`Failure`]
//! carries its [`Exit`]), so the binary only maps it to an exit code: one table, [`Exit`].

pub mod apply;
pub mod args;
pub mod calibrate;
pub mod device;
pub mod device_args;
pub mod device_guard;
pub mod dynamic;
pub mod export;
pub mod fit;
pub mod free;
pub mod history;
pub mod import;
pub mod input;
pub mod job;
pub mod mag;
pub mod noise;
pub mod package;
mod parse;
pub mod paths;
pub mod ports;
pub mod report;
pub mod simmag;
pub mod simpty;
pub mod simulate;
pub mod table;
pub mod thermal;
pub mod verify;

use crate::calib::plan::Plan;
pub use parse::ValueError;
use std::path::Path;

/// The binary's exit codes, the one table (README, "Exit codes").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exit {
    /// Done: the output was written (or verify passed).
    Ok = 0,
    /// Bad arguments (clap's usage errors too) or input that cannot be read.
    Error = 1,
    /// The calibration was refused: the data cannot determine it, or it breaks a sanity limit.
    Refused = 2,
    /// `calibrate`/`verify --port`: the plan was not complete before `--timeout-s`.
    TimedOut = 3,
    /// `calibrate`/`verify --port`: the port was lost after it had opened, for too long.
    PortLost = 4,
    /// `verify`: a check failed its tolerance.
    VerifyFailed = 5,
    /// `device write`: the unit did not take the calibration (a value echoed or read back
    /// otherwise, a command refused); what had been changed was put back where it could be, and
    /// the message says each parameter's state.
    DeviceFailed = 6,
    /// `calibrate --table`: the rate table failed or fell silent mid-run (no answer within its
    /// bound), or is no table at all; the table was told to stop, the recording is kept, no
    /// calibration is written.
    TableFailed = 7,
    /// `calibrate` with several units: at least one unit was not calibrated (unplugged,
    /// silent, garbage, the plan not complete, its fit refused); the others were written, and
    /// the message names each one left out, what happened and its recording (kept).
    BatchNotWhole = 8,
    /// Stopped by SIGINT (Ctrl-C), SIGTERM or SIGHUP, whenever it comes: nothing half-written
    /// is left, the old file stays, a `calibrate` recording is kept whole (128 + SIGINT, as a
    /// shell reports it, for all three).
    Interrupted = 130,
}

impl Exit {
    /// The number the process exits with.
    pub fn code(self) -> i32 {
        self as i32
    }
}

/// Why a command did not succeed, with its exit code.
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct Failure {
    /// How the process ends.
    pub code: Exit,
    /// What went wrong, in words, for standard error.
    pub message: String,
    /// The message already says what the session's recording holds and how to fit it (a
    /// write to it failed): `calibrate` adds nothing on the recording kept.
    pub tells_recording: bool,
}

impl Failure {
    /// Bad arguments or unreadable input (exit 1).
    pub fn error(message: impl Into<String>) -> Failure {
        Failure::new(Exit::Error, message)
    }
    /// A refused calibration (exit 2).
    pub fn refused(message: impl Into<String>) -> Failure {
        Failure::new(Exit::Refused, message)
    }
    /// A write that failed: which file and why; a stop signal is [`Exit::Interrupted`].
    pub fn writing(path: &Path, e: std::io::Error) -> Failure {
        let code = if crate::io::files::is_stop(&e) {
            Exit::Interrupted
        } else {
            Exit::Error
        };
        Failure::new(code, format!("writing {}: {e}", path.display()))
    }
    /// A write to the session's recording that failed mid-capture (exit 1): `message` says
    /// what the file holds and how to go on.
    pub fn recording_failed(message: impl Into<String>) -> Failure {
        Failure {
            tells_recording: true,
            ..Failure::error(message)
        }
    }
    /// Any other outcome of the table.
    pub fn new(code: Exit, message: impl Into<String>) -> Failure {
        Failure {
            code,
            message: message.into(),
            tells_recording: false,
        }
    }
}

/// io's refusals of an input, reported in their own words as bad input (exit 1,
/// [`Exit::Error`]). A refusal that is a refused calibration (exit 2) is mapped where it is made.
macro_rules! input_errors {
    ($($t:ty),* $(,)?) => {$(
        impl From<$t> for Failure {
            fn from(e: $t) -> Failure {
                Failure::error(e.to_string())
            }
        }
    )*};
}

input_errors!(
    crate::io::formats::imu_tk::ImuTkError,
    crate::io::formats::imucal::ImucalError,
    crate::io::thermalblock::ThermalBlockError,
    crate::io::formats::load::LoadFileError,
);

impl From<crate::io::files::SamePath> for Failure {
    fn from(e: crate::io::files::SamePath) -> Failure {
        Failure::error(e.to_string())
    }
}

/// Once at the start of the process: a write past a file-size limit (`ulimit -f`) fails with an
/// error the command reports, and its temporary file is removed, instead of the signal that
/// would kill the process half-way through a file.
pub fn prepare_process() {
    let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let _ = signal_hook::flag::register(signal_hook::consts::SIGXFSZ, flag);
    crate::io::files::handle_stop_signals();
}

/// The files an input reads, each with the role it plays in messages.
pub fn input_paths(input: &input::Input) -> Vec<(&'static str, &Path)> {
    let mut v: Vec<(&'static str, &Path)> = Vec::new();
    v.extend(input.recording.as_deref().map(|p| ("the recording", p)));
    v.extend(input.accel_file.as_deref().map(|p| ("--accel", p)));
    v.extend(input.gyro_file.as_deref().map(|p| ("--gyro", p)));
    v
}

/// A plan given as a file (not a preset), as an input path.
pub fn plan_path(spec: &str) -> Option<(&'static str, &Path)> {
    Plan::preset(spec)
        .is_none()
        .then(|| ("--plan", Path::new(spec)))
}

/// A preset name (`seed`, `quick`) or a TOML file.
pub fn load_plan(spec: &str) -> Result<Plan, Failure> {
    if let Some(p) = Plan::preset(spec) {
        return Ok(p);
    }
    let path = Path::new(spec);
    if !path.exists() {
        return Err(Failure::error(format!(
            "plan '{spec}': not a preset (seed, quick, poses, free) and no such file"
        )));
    }
    let text = crate::io::limits::read_document(path, "plan")
        .map_err(|e| Failure::error(format!("plan {spec}: {e}")))?;
    Plan::from_toml(&text).map_err(|e| Failure::error(format!("{spec}: {e}")))
}

/// Write a file whole and atomically (the old one stays on failure), or say which file could
/// not be written.
pub fn write_file(path: &Path, text: &str) -> Result<(), Failure> {
    crate::io::files::write_bytes(path, text.as_bytes()).map_err(|e| Failure::writing(path, e))
}
