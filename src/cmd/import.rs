//! `memscal import LOG --out rec.csv`: a flight log or a robot bag written as memscal's CSV, and
//! `memscal import LOG --list`: what in it holds IMU or magnetometer data. Also the hook by which
//! `fit`, `noise`, `verify` and `apply` read a log where they take a recording
//! ([`read_log`]), and the options they share ([`LogOpts`]).

use super::Failure;
use crate::io::logs::{self, Choice, LogFormat, LogRecording};
use crate::io::recording::{CsvWriter, Recording};
use std::io::Write;
use std::path::{Path, PathBuf};

/// How a command that takes a recording chooses what to read from a log (docs/logs.md).
#[derive(clap::Args, Clone, Debug, Default)]
pub struct LogOpts {
    /// A log's IMU topic: a ROS topic (/imu/data), or a PX4 topic (sensor_combined,
    /// sensor_accel; NAME:N for instance N) [default: the only one; PX4: the most samples].
    #[arg(long)]
    pub topic: Option<String>,
    /// A log's magnetometer topic (sensor_msgs/msg/MagneticField; PX4: `sensor_mag[:N]`).
    #[arg(long)]
    pub mag_topic: Option<String>,
    /// A PX4 topic's instance (multi_id) [default: the topic's, else 0].
    #[arg(long)]
    pub instance: Option<u32>,
    /// The log's format, when it is not to be told from its first bytes: ulog, dataflash,
    /// rosbag2, rosbag1 or mcap.
    #[arg(long, value_parser = log_format)]
    pub log_format: Option<LogFormat>,
}

impl LogOpts {
    /// What to read.
    pub fn choice(&self) -> Choice {
        Choice {
            topic: self.topic.clone(),
            mag_topic: self.mag_topic.clone(),
            instance: self.instance,
            format: self.log_format,
        }
    }
}

/// `memscal import`'s arguments.
#[derive(clap::Args, Debug)]
pub struct ImportCmd {
    /// The log: a PX4 .ulg, an ArduPilot .bin, a ROS 2 bag (its folder, or one .mcap or .db3
    /// file), a ROS 1 .bag.
    pub log: PathBuf,
    /// The IMU topic (see `--list`) [default: the only one; PX4: the most samples].
    #[arg(long)]
    pub topic: Option<String>,
    /// The magnetometer's topic [default: the only one; PX4: sensor_mag of the same instance].
    #[arg(long)]
    pub mag_topic: Option<String>,
    /// A PX4 topic's instance (multi_id).
    #[arg(long)]
    pub instance: Option<u32>,
    /// The format, instead of the one the file's first bytes say: ulog, dataflash, rosbag2,
    /// rosbag1 or mcap.
    #[arg(long, value_parser = log_format)]
    pub format: Option<LogFormat>,
    /// List the topics with IMU or magnetometer data (rates, counts, instances, time span).
    #[arg(long, conflicts_with = "out")]
    pub list: bool,
    /// The recording to write (memscal's CSV, times from the first sample).
    #[arg(long, required_unless_present = "list")]
    pub out: Option<PathBuf>,
}

/// `--format`'s value.
fn log_format(s: &str) -> Result<LogFormat, String> {
    LogFormat::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = LogFormat::ALL.iter().map(|f| f.name()).collect();
        let ros1 = if s == "rosbag1" {
            " (ROS 1 bags are not read yet)"
        } else {
            ""
        };
        format!(
            "'{s}' is no log format memscal reads{ros1}: {}",
            names.join(", ")
        )
    })
}

fn failure(path: &Path, e: logs::LogError) -> Failure {
    Failure::error(format!("{}: {e}", path.display()))
}

/// Run `memscal import`.
pub fn run(cmd: &ImportCmd, out: &mut dyn Write) -> Result<(), Failure> {
    let choice = Choice {
        topic: cmd.topic.clone(),
        mag_topic: cmd.mag_topic.clone(),
        instance: cmd.instance,
        format: cmd.format,
    };
    let name = cmd.log.display().to_string();
    if cmd.list {
        let (format, topics) = logs::list(&cmd.log, &choice).map_err(|e| failure(&cmd.log, e))?;
        let _ = writeln!(
            out,
            "{name}: {} log, {} topic(s) with IMU or magnetometer data",
            format.name(),
            topics.len()
        );
        for t in &topics {
            let _ = writeln!(out, "  {}", t.describe());
        }
        return Ok(());
    }
    let Some(to) = &cmd.out else {
        return Err(Failure::error("import: --out FILE is needed (or --list)"));
    };
    super::paths::Paths::new()
        .input("the log", &cmd.log)
        .output("--out", to)
        .check()?;
    let log = logs::read(&cmd.log, &choice).map_err(|e| failure(&cmd.log, e))?;
    tell(&log, &name, out);
    let rec = &log.recording;
    crate::io::files::write_with(to, |f| {
        let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
        write_csv(&mut w, rec)?;
        w.flush()
    })
    .map_err(|e| Failure::writing(to, e))?;
    let span = rec.samples.last().map_or(0.0, |s| s.t_s);
    let _ = writeln!(
        out,
        "{}: {} samples over {span:.3} s from {}{}",
        to.display(),
        rec.samples.len(),
        log.topics
            .iter()
            .map(|t| t.id())
            .collect::<Vec<_>>()
            .join(" + "),
        if rec.has_temperature {
            ", with temperature"
        } else {
            ""
        }
    );
    Ok(())
}

/// The recording as memscal's CSV (temperature and field columns when it has them).
fn write_csv<W: Write>(w: W, rec: &Recording) -> std::io::Result<()> {
    let mut csv = if rec.has_mag {
        CsvWriter::with_mag(w, rec.has_temperature)?
    } else {
        CsvWriter::new(w, rec.has_temperature)?
    };
    for s in rec.samples.readings() {
        csv.write(&s)?;
    }
    csv.flush()
}

/// What was read, and what was found on the way, to the operator.
fn tell(log: &LogRecording, name: &str, out: &mut dyn Write) {
    for n in log.told() {
        let _ = writeln!(out, "{name}: {n}");
    }
}

/// A log where a command takes a recording: `None` when `path` is no log (nor `--log-format`
/// says it is), else the recording and the lines to tell (what was read, what was skipped, the
/// board's corrected output said).
pub fn read_log(path: &Path, choice: &Choice) -> Result<Option<(Recording, Vec<String>)>, Failure> {
    if choice.format.is_none() && logs::detect(path).is_none() {
        return Ok(None);
    }
    let log = logs::read(path, choice).map_err(|e| failure(path, e))?;
    let lines = log.told();
    Ok(Some((log.recording, lines)))
}
