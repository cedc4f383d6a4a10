//! `memscal device read|write`'s command line (clap), kept beside `args.rs` so the subcommand's
//! options live in one place of their own.

use super::device::{ReadArgs, UnitArgs, WriteArgs};
use super::history::Recording;
use super::Failure;
use crate::io::device::{Firmware, Patience};
use std::path::PathBuf;
use std::time::Duration;

/// `memscal device`: the calibration held in the unit itself.
#[derive(clap::Args)]
pub struct DeviceCmd {
    #[command(subcommand)]
    action: DeviceAction,
}

#[derive(clap::Subcommand)]
enum DeviceAction {
    /// The calibration the unit holds now (its parameters or registers, in the file's units).
    Read(ReadCmd),
    /// Write a calibration into the unit: what it cannot hold said first, the values found saved
    /// to a backup, each write echoed, everything read back (--restore BACKUP puts a backup back).
    Write(Box<WriteCmd>),
}

#[derive(clap::Args)]
struct UnitOpts {
    /// The unit's port: /dev/ttyACM0, /dev/serial/by-id/…, a pseudo-terminal.
    #[arg(long)]
    port: Option<String>,
    /// ardupilot, px4, witmotion or memscal.
    #[arg(long, value_parser = firmware)]
    firmware: Firmware,
    /// The IMU: ArduPilot's instance (INS_ACC2* for 1), PX4's Nth sensor [default: 0; a
    /// restore: the backup's].
    #[arg(long)]
    imu: Option<u8>,
    /// The compass a calibration's magnetometer goes into: ArduPilot's COMPASS_OFS{N+1}, PX4's
    /// Nth sensor (CAL_MAGk_ID).
    #[arg(long, default_value_t = 0)]
    compass: u8,
    /// PX4: the accelerometer's device ID (the slot whose CAL_ACCk_ID holds it is written).
    #[arg(long)]
    accel_id: Option<i64>,
    /// PX4: the gyroscope's device ID (CAL_GYROk_ID).
    #[arg(long)]
    gyro_id: Option<i64>,
    #[arg(long, default_value_t = 115_200)]
    baud: u32,
    /// Each reply's timeout, ms (a lost reply is asked for again).
    #[arg(long, default_value_t = 300)]
    reply_ms: u64,
    /// Attempts per request before the reply is given up (1 … 50).
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=50))]
    tries: u32,
}

impl UnitOpts {
    fn args(&self) -> UnitArgs {
        UnitArgs {
            port: self.port.clone(),
            firmware: self.firmware,
            imu: self.imu.unwrap_or(0),
            imu_given: self.imu.is_some(),
            compass: self.compass,
            accel_id: self.accel_id,
            gyro_id: self.gyro_id,
            baud: self.baud,
            patience: Patience {
                reply: Duration::from_millis(self.reply_ms.clamp(10, 60_000)),
                tries: self.tries,
                ..Patience::default()
            },
        }
    }
}

fn firmware(s: &str) -> Result<Firmware, String> {
    Firmware::parse(s)
        .ok_or_else(|| format!("'{s}': expected ardupilot, px4, witmotion or memscal"))
}

#[derive(clap::Args)]
struct ReadCmd {
    #[command(flatten)]
    unit: UnitOpts,
    /// Also write what was read here (JSON).
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(clap::Args)]
struct WriteCmd {
    /// The memscal calibration file (JSON) to write.
    #[arg(required_unless_present = "restore")]
    calibration: Option<PathBuf>,
    #[command(flatten)]
    unit: UnitOpts,
    /// Say what would be written (and, with --port, what the unit holds now); write nothing.
    #[arg(long)]
    dry_run: bool,
    /// The calibration's recording: the values the board can hold are re-fitted on its segments.
    #[arg(long, conflicts_with = "restore")]
    recording: Option<PathBuf>,
    /// Put this backup (from an earlier write) back instead.
    #[arg(long, conflicts_with = "calibration")]
    restore: Option<PathBuf>,
    /// Where the values found are saved before writing [default: beside the calibration,
    /// NAME.FIRMWARE-imuN-backup-TIME.json].
    #[arg(long)]
    backup: Option<PathBuf>,
    /// The calibration was fitted on this unit's corrected output (a flight controller's
    /// SCALED_IMU, a module's output): compose it with what the unit holds.
    #[arg(long, conflicts_with = "restore")]
    on_top: bool,
    /// Write although the unit says it is another than the calibration's unit_serial (its
    /// memscal firmware serial, its board UID): on purpose, and recorded so in the history.
    #[arg(long, conflicts_with = "restore")]
    force_unit: bool,
    /// Do not record the write in the calibration history.
    #[arg(long, conflicts_with = "db")]
    no_history: bool,
    /// The history database: a SQLite file, or postgres://user@host:port/dbname.
    #[arg(long)]
    db: Option<String>,
}

impl DeviceCmd {
    /// Run the action.
    pub fn run(self, out: &mut dyn std::io::Write) -> Result<(), Failure> {
        match self.action {
            DeviceAction::Read(r) => super::device::read(
                &ReadArgs {
                    unit: r.unit.args(),
                    out: r.out,
                },
                out,
            ),
            DeviceAction::Write(w) => {
                let history = match (&w.db, w.no_history) {
                    (_, true) => Recording::Off,
                    (Some(d), false) => Recording::To(d.clone()),
                    (None, false) => Recording::Default,
                };
                super::device::write(
                    &WriteArgs {
                        unit: w.unit.args(),
                        calibration: w.calibration,
                        dry_run: w.dry_run,
                        recording: w.recording,
                        restore: w.restore,
                        backup: w.backup,
                        on_top: w.on_top,
                        force_unit: w.force_unit,
                        history,
                    },
                    out,
                )
            }
        }
    }
}
