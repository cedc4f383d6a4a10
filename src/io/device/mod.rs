//! Writing a calibration into a unit and reading it back: the transports
//! ([`link`]), MAVLink's parameter protocol ([`mavparam`], for ArduPilot and PX4, whose
//! parameter layouts are [`flightstack`]), WitMotion's offset registers ([`witmotion`]),
//! memscal's own serial command set ([`memscal_cmd`], [`memscal_fw`]), and the one write
//! procedure all of them go through ([`engine`]: backup first, echo compared, read back,
//! restored on a failure half-way). The pure part — what each firmware can hold, the reduced
//! model's fit and its cost — is `calib::device`. docs/device.md has the mapping and its sources.

pub mod compass;
pub mod engine;
pub mod flightstack;
pub mod link;
pub mod mavframe;
pub mod mavparam;
pub mod memscal_cmd;
pub mod memscal_fw;
pub mod restore;
pub mod session;
pub mod witmotion;

use crate::calib::device::Holds;
use std::time::Duration;

/// Which firmware the unit runs: what it can hold and how it is spoken to (`--firmware`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Firmware {
    /// ArduPilot: MAVLink parameters `INS_*`, integers by value (C cast).
    Ardupilot,
    /// PX4: MAVLink parameters `CAL_*`, integers byte-wise.
    Px4,
    /// A WitMotion module: its offset registers over its own binary protocol.
    Witmotion,
    /// A unit with memscal's serial command set: the full 12 parameters per triad.
    Memscal,
}

/// Whether a parameter takes whole numbers only: ArduPilot's `INS_GYR_CAL` switch, WitMotion's
/// offset registers (counts).
pub fn whole_only(name: &str) -> bool {
    matches!(
        name,
        "INS_GYR_CAL" | "AXOFFSET" | "AYOFFSET" | "AZOFFSET" | "GXOFFSET" | "GYOFFSET" | "GZOFFSET"
    )
}

/// The instances a firmware names, in words.
fn instances(last: u8) -> String {
    match last {
        0 => "this firmware has one IMU: give --imu 0 (or leave it out)".into(),
        n => format!("this firmware names IMU instances 0 to {n}"),
    }
}

/// `1st`, `2nd`, `3rd`, `4th`, … `11th`, `21st`.
pub fn ordinal(n: usize) -> String {
    let suffix = match (n % 10, n % 100) {
        (_, 11..=13) => "th",
        (1, _) => "st",
        (2, _) => "nd",
        (3, _) => "rd",
        _ => "th",
    };
    format!("{n}{suffix}")
}

/// A value for a message: shortest form, and never "-0" (a negative zero is shown as 0).
pub fn shown(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else {
        format!("{v}")
    }
}

/// Where the values a unit holds are saved before a write of the calibration `cal`: beside it,
/// `NAME.FIRMWARE-imuN-backup-TIME.json` (UTC; `-2`, `-3`, … added when that name is taken),
/// for the command line and the wizard alike.
pub fn backup_path(cal: &std::path::Path, f: Firmware, imu: u8) -> std::path::PathBuf {
    let stem = cal
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "calibration".into());
    let time = chrono::Utc::now().format("%Y%m%dT%H%M%SZ");
    let name = |k: u32| match k {
        1 => format!("{stem}.{}-imu{imu}-backup-{time}.json", f.name()),
        k => format!("{stem}.{}-imu{imu}-backup-{time}-{k}.json", f.name()),
    };
    // Two writes within a second: the second backup gets a number, never the first's name.
    (1..1000)
        .map(|k| cal.with_file_name(name(k)))
        .find(|p| std::fs::symlink_metadata(p).is_err())
        .unwrap_or_else(|| cal.with_file_name(name(1000)))
}

impl Firmware {
    /// The firmware's name in a sentence.
    pub fn title(self) -> &'static str {
        match self {
            Firmware::Ardupilot => "ArduPilot",
            Firmware::Px4 => "PX4",
            Firmware::Witmotion => "WitMotion",
            Firmware::Memscal => "memscal firmware",
        }
    }

    /// What the firmware holds of a calibration, as a formula (docs/device.md, section 2).
    pub fn mapping_words(self) -> &'static str {
        match self {
            Firmware::Ardupilot => "accel corrected = (raw − INS_ACC*OFFS_*) ⊙ INS_ACC*SCAL_*, gyro = raw − INS_GYR*OFFS_*, INS_GYR_CAL = 0",
            Firmware::Px4 => "accel corrected = (raw − CAL_ACCn_*OFF) ⊙ CAL_ACCn_*SCALE, gyro = raw − CAL_GYROn_*OFF, slot n the one whose CAL_*n_ID is the unit's",
            Firmware::Witmotion => "output = measured − AXOFFSET … GZOFFSET, in counts (16 g, 2000 °/s over 32768)",
            Firmware::Memscal => "corrected = T · raw + c, all 12 parameters per triad",
        }
    }

    /// The name `--firmware` takes and the history stores.
    pub fn name(self) -> &'static str {
        match self {
            Firmware::Ardupilot => "ardupilot",
            Firmware::Px4 => "px4",
            Firmware::Witmotion => "witmotion",
            Firmware::Memscal => "memscal",
        }
    }

    /// The firmware `--firmware` names, or `None`.
    pub fn parse(s: &str) -> Option<Firmware> {
        [
            Firmware::Ardupilot,
            Firmware::Px4,
            Firmware::Witmotion,
            Firmware::Memscal,
        ]
        .into_iter()
        .find(|f| f.name().eq_ignore_ascii_case(s.trim()))
    }

    /// What it keeps of the accelerometer's and of the gyroscope's correction.
    pub fn holds(self) -> (Holds, Holds) {
        match self {
            Firmware::Ardupilot | Firmware::Px4 => (Holds::OffsetScale, Holds::OffsetOnly),
            Firmware::Witmotion => (Holds::OffsetOnly, Holds::OffsetOnly),
            Firmware::Memscal => (Holds::Full, Holds::Full),
        }
    }
}

/// How long to wait for each reply and how often to ask again.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Patience {
    /// One attempt's wait for its reply.
    pub reply: Duration,
    /// Attempts per request (the first included) before the reply is given up as lost.
    pub tries: u32,
    /// How long to listen for the board's first HEARTBEAT (MAVLink).
    pub heartbeat: Duration,
}

impl Default for Patience {
    fn default() -> Self {
        Patience {
            reply: Duration::from_millis(300),
            tries: 20,
            heartbeat: Duration::from_secs(4),
        }
    }
}

/// Why talking to the unit failed, naming the parameter or register.
#[derive(Debug, thiserror::Error)]
pub enum DeviceError {
    /// The port could not be opened.
    #[error("{port}: cannot open: {reason}")]
    Open {
        /// The port as given.
        port: String,
        /// The system's words.
        reason: String,
    },
    /// The port is not one (missing, a file, not a terminal, no permission).
    #[error(transparent)]
    Port(crate::io::reader::OpenError),
    /// Reading or writing the port failed (unplugged?).
    #[error("{port}: {source}")]
    Io {
        /// The port.
        port: String,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// Every attempt went unanswered.
    #[error("{what}: no reply after {tries} tries of {wait_ms} ms each (is the unit connected, at this --baud, and is --firmware its firmware?)")]
    NoReply {
        /// What was asked (`PARAM_VALUE for INS_ACCOFFS_X`).
        what: String,
        /// Attempts made.
        tries: u32,
        /// Each attempt's wait, ms.
        wait_ms: u64,
    },
    /// The unit answered with another value than the one written.
    #[error("{name}: asked {asked}, the unit holds {held} after {tries} tries")]
    Mismatch {
        /// The parameter or register.
        name: String,
        /// The value sent.
        asked: f64,
        /// The value the unit echoed or read back.
        held: f64,
        /// Attempts made.
        tries: u32,
    },
    /// The unit refused the command (memscal firmware's `ERR`).
    #[error("{name}: the unit refused: {reason}")]
    Refused {
        /// The parameter or triad.
        name: String,
        /// The unit's words.
        reason: String,
    },
    /// PX4: no calibration slot holds the unit's device ID.
    #[error("{kind}: no calibration slot is the unit's ({found}); give --imu N for the Nth sensor, or --accel-id/--gyro-id (PX4 fills CAL_*_ID only when a calibration is saved: calibrate once in QGroundControl)")]
    NoSlot {
        /// `CAL_ACC` or `CAL_GYRO`.
        kind: String,
        /// The IDs found, slot by slot.
        found: String,
    },
    /// The board says it is another firmware than `--firmware`.
    #[error("the board's HEARTBEAT says it runs {found}, not {expected}: give --firmware {found}")]
    WrongFirmware {
        /// What `--firmware` said.
        expected: String,
        /// What the board says.
        found: String,
    },
    /// `--imu N` beyond what the firmware's parameters name.
    #[error("--imu {0}: {words}", words = instances(*.1))]
    Instance(u8, u8),
    /// A device ID changed while the unit was written (it is never written by memscal).
    #[error("{name} changed during the write: it was {before} before, the unit now holds {now} (an ID memscal never writes: another program, or the board re-detected its sensor)")]
    IdChanged {
        /// The ID parameter.
        name: String,
        /// Its value before the write.
        before: f64,
        /// Its value read after.
        now: f64,
    },
}

/// A unit's calibration storage, one named value at a time: each firmware's protocol behind one
/// face, so that the backup, the write, the read-back and the restore are one procedure.
pub trait ParamDevice {
    /// The unit in words (port, firmware, system id) for messages and the record.
    fn describe(&self) -> String;
    /// The value the unit holds now.
    fn read(&mut self, name: &str) -> Result<f64, DeviceError>;
    /// Write `value` and return what the unit echoes it holds (retrying a lost reply).
    fn write(&mut self, name: &str, value: f64) -> Result<f64, DeviceError>;
    /// Make what was written survive a power cycle (a no-op where every write is stored).
    fn save(&mut self) -> Result<(), DeviceError>;
    /// The value the unit holds, or `None` when it does not answer for it (a parameter it
    /// may not have).
    fn probe(&mut self, name: &str) -> Result<Option<f64>, DeviceError> {
        match self.read(name) {
            Ok(v) => Ok(Some(v)),
            Err(DeviceError::NoReply { .. }) => Ok(None),
            Err(e) => Err(e),
        }
    }
    /// The unit's own identity when it tells one: memscal firmware's `MC INFO` serial, a flight
    /// controller's board UID (AUTOPILOT_VERSION `uid2`, else `uid`). `None` when it tells none.
    fn identity(&self) -> Option<String> {
        None
    }
    /// The value the unit would hold for `value` (its own rounding: f32, or register counts).
    fn representable(&self, name: &str, value: f64) -> f64 {
        let _ = name;
        value as f32 as f64
    }
}
