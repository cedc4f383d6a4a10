//! Flight logs and robot bags in: PX4's ULog, ArduPilot's DataFlash, ROS 2 bags (MCAP or SQLite)
//! and ROS 1 bags, read into the same
//! [`Recording`] the CSV reader gives (docs/logs.md).
//!
//! Each format's reader is a file here, pure over bytes where the format allows (ULog, MCAP
//! and CDR are read from any `Read`; a SQLite bag needs its file). A log is read twice: once to
//! list what it holds ([`list`]), once to read the topics chosen ([`read`]); each read streams,
//! holding one message at a time, so the memory is the samples', not the file's.

pub mod bytes;
pub mod cdr;
pub mod dataflash;
pub mod declared;
pub mod join;
pub mod px4;
pub mod ros1;
pub mod ros2;
pub mod ulog;

use crate::io::recording::Recording;
use std::path::Path;

/// The log formats memscal reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogFormat {
    /// PX4's ULog (`.ulg`).
    Ulog,
    /// ArduPilot's DataFlash log (`.bin`).
    Dataflash,
    /// A ROS 2 bag: a folder with `metadata.yaml`, or one SQLite `.db3` file.
    Rosbag2,
    /// One MCAP file (a ROS 2 bag's storage, or Foxglove's).
    Mcap,
    /// A ROS 1 bag (`.bag`, format 2.0).
    Rosbag1,
}

impl LogFormat {
    /// Every one, in the order `--format` lists them.
    pub const ALL: [LogFormat; 5] = [
        LogFormat::Ulog,
        LogFormat::Dataflash,
        LogFormat::Rosbag2,
        LogFormat::Rosbag1,
        LogFormat::Mcap,
    ];

    /// The format named `s` (`ulog`, `dataflash`, `rosbag2`, `rosbag1`, `mcap`).
    pub fn from_name(s: &str) -> Option<LogFormat> {
        LogFormat::ALL.into_iter().find(|f| f.name() == s)
    }

    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            LogFormat::Ulog => "ulog",
            LogFormat::Dataflash => "dataflash",
            LogFormat::Rosbag2 => "rosbag2",
            LogFormat::Mcap => "mcap",
            LogFormat::Rosbag1 => "rosbag1",
        }
    }
}

/// What a topic of a log carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Carries {
    /// The accelerometer and the gyroscope in one message (ROS `Imu`, PX4 `sensor_combined`).
    Imu,
    /// The accelerometer alone (PX4 `sensor_accel`).
    Accel,
    /// The gyroscope alone (PX4 `sensor_gyro`).
    Gyro,
    /// The magnetometer (PX4 `sensor_mag`, ROS `MagneticField`).
    Mag,
}

impl Carries {
    fn word(self) -> &'static str {
        match self {
            Carries::Imu => "accelerometer + gyroscope",
            Carries::Accel => "accelerometer",
            Carries::Gyro => "gyroscope",
            Carries::Mag => "magnetometer",
        }
    }
}

/// One topic (a ROS topic, a PX4 topic instance) that holds IMU or magnetometer data.
#[derive(Clone, Debug, PartialEq)]
pub struct Topic {
    /// Its name (`/imu/data`, `sensor_accel`).
    pub name: String,
    /// Its instance (PX4's `multi_id`), `None` where a format has none.
    pub instance: Option<u32>,
    /// Its message type as the log names it (`sensor_msgs/msg/Imu`).
    pub type_name: String,
    /// What it carries.
    pub carries: Carries,
    /// Messages of it in the log.
    pub count: u64,
    /// Its first and last sample time, ns (the log's clock).
    pub span_ns: Option<(i64, i64)>,
    /// The sensor's id (PX4's `device_id`), when the log gives it.
    pub device_id: Option<u32>,
    /// Whether the board already calibrated and rotated it (PX4's `sensor_combined`).
    pub corrected: bool,
    /// Extra fields of sample, such as a temperature.
    pub has_temperature: bool,
}

impl Topic {
    /// How the command line names it: `name`, or `name:instance`.
    pub fn id(&self) -> String {
        match self.instance {
            Some(i) => format!("{}:{i}", self.name),
            None => self.name.clone(),
        }
    }

    /// Its mean rate, Hz, from its count and span.
    pub fn rate_hz(&self) -> Option<f64> {
        let (a, b) = self.span_ns?;
        (b > a && self.count > 1).then(|| (self.count - 1) as f64 / ((b - a) as f64 * 1e-9))
    }

    /// One line of `memscal import --list`.
    pub fn describe(&self) -> String {
        let rate = self
            .rate_hz()
            .map_or("rate unknown".to_string(), |r| format!("{r:.1} Hz"));
        let span = self.span_ns.map_or(String::new(), |(a, b)| {
            format!(
                ", {:.3} s to {:.3} s ({:.1} s)",
                a as f64 * 1e-9,
                b as f64 * 1e-9,
                (b - a) as f64 * 1e-9
            )
        });
        let dev = self
            .device_id
            .map_or(String::new(), |d| format!(", device_id {d}"));
        let temp = if self.has_temperature {
            ", temperature"
        } else {
            ""
        };
        let corrected = if self.corrected {
            " — the board's calibrated, rotated output"
        } else {
            ""
        };
        format!(
            "{} [{}] {}: {} messages, {rate}{span}{dev}{temp}{corrected}",
            self.id(),
            self.type_name,
            self.carries.word(),
            self.count
        )
    }
}

/// The IMU source read when none is chosen: among the topics `keep` keeps that can be read
/// (one message with both, or an accelerometer with a gyroscope topic of the same instance), the
/// one with the most samples; on a tie the highest rate, then the sensor's own output over the
/// board's corrected one, then one message over a pair, then the lowest instance. The command
/// line and the wizard's topic chooser both take it.
pub fn busiest(topics: &[Topic], keep: impl Fn(&Topic) -> bool) -> Option<&Topic> {
    let paired = |t: &Topic| {
        topics
            .iter()
            .any(|g| g.carries == Carries::Gyro && g.instance == t.instance)
    };
    let readable = |t: &&Topic| match t.carries {
        Carries::Imu => keep(t),
        Carries::Accel => keep(t) && paired(t),
        Carries::Gyro | Carries::Mag => false,
    };
    let rate = |t: &Topic| t.rate_hz().unwrap_or(0.0);
    topics.iter().filter(readable).reduce(|best, t| {
        let better = t.count.cmp(&best.count).then_with(|| {
            rate(t)
                .partial_cmp(&rate(best))
                .unwrap_or(std::cmp::Ordering::Equal)
                .then((!t.corrected).cmp(&!best.corrected))
                .then((t.carries == Carries::Imu).cmp(&(best.carries == Carries::Imu)))
                .then(best.instance.cmp(&t.instance))
        });
        if better == std::cmp::Ordering::Greater {
            t
        } else {
            best
        }
    })
}

/// What to read from a log: the topics (none to let the reader choose) and its format.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Choice {
    /// The IMU topic (`--topic`): a ROS topic, or a PX4 topic (`sensor_combined`, `sensor_accel`;
    /// `name:N` for instance N).
    pub topic: Option<String>,
    /// The magnetometer's topic (`--mag-topic`).
    pub mag_topic: Option<String>,
    /// The instance of a PX4 topic (`--instance`).
    pub instance: Option<u32>,
    /// The format, when it is not to be told from the file's first bytes (`--format`).
    pub format: Option<LogFormat>,
}

/// A log read into a recording, with what was chosen and what was found on the way.
#[derive(Clone, Debug)]
pub struct LogRecording {
    /// The samples, as the CSV reader gives them (times from the first sample's, seconds).
    pub recording: Recording,
    /// The log's format.
    pub format: LogFormat,
    /// The IMU topic read (and the gyroscope's when apart), and the magnetometer's.
    pub topics: Vec<Topic>,
    /// Whether the samples are the board's calibrated output (a calibration on them is on top of
    /// what the board holds).
    pub corrected: bool,
    /// The log's clock at the first sample, ns: the recording's time zero.
    pub t0_ns: i64,
    /// What to tell the operator: what was chosen, skipped, or found odd in the times.
    pub notes: Vec<String>,
}

impl LogRecording {
    /// The lines to tell of this log once read: what was read (format, topics, samples), then
    /// every note — the same on the command line and in the wizard.
    pub fn told(&self) -> Vec<String> {
        let topics: Vec<String> = self.topics.iter().map(|t| t.id()).collect();
        let mut v = vec![format!(
            "{} log: read {} ({} samples)",
            self.format.name(),
            topics.join(" + "),
            self.recording.samples.len()
        )];
        v.extend(self.notes.iter().cloned());
        v
    }
}

/// Why a log could not be read.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// The file could not be read.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// A ULog that is not one.
    #[error("{0}")]
    Ulog(#[from] ulog::UlogError),
    /// A ROS 2 bag that could not be opened.
    #[error("{0}")]
    Ros2(#[from] ros2::Ros2Error),
    /// A ROS 1 bag that could not be opened.
    #[error("{0}")]
    Ros1(#[from] ros1::Ros1Error),
    /// The first bytes are no format memscal reads as a log.
    #[error("not a log memscal reads (PX4 ULog, ArduPilot DataFlash, ROS 2 bag in MCAP or SQLite, ROS 1 bag): give --format if it is one")]
    Unknown,
    /// The log has no topic with IMU data.
    #[error("the log holds no IMU data memscal reads ({})", topic_list(.found))]
    NoImu {
        /// The topics it has, with their types.
        found: Vec<String>,
    },
    /// A topic asked for is not in the log.
    #[error("the log has no {what} topic '{asked}' (it has: {})", topic_list(.found))]
    NoSuchTopic {
        /// `IMU` or `magnetometer`.
        what: &'static str,
        /// As given.
        asked: String,
        /// The topics that would do.
        found: Vec<String>,
    },
    /// A topic asked for carries another type.
    #[error("topic '{asked}' is a {type_name}, not {wanted} (the ones that are: {})", topic_list(.found))]
    WrongType {
        /// As given.
        asked: String,
        /// Its type.
        type_name: String,
        /// What would do.
        wanted: &'static str,
        /// The topics that would.
        found: Vec<String>,
    },
    /// Several IMU topics and none chosen.
    #[error("the log has {} IMU topics: choose one with --topic ({})", .found.len(), topic_list(.found))]
    Ambiguous {
        /// Them.
        found: Vec<String>,
    },
    /// The chosen topics held no whole sample.
    #[error("no whole sample in {topic}: {why}")]
    Empty {
        /// The topic.
        topic: String,
        /// Why.
        why: String,
    },
}

fn topic_list(found: &[String]) -> String {
    if found.is_empty() {
        "none".into()
    } else {
        found.join(", ")
    }
}

/// The log format of `path` from its first bytes (a folder: a ROS 2 bag's `metadata.yaml`),
/// `None` for anything else, and for a pipe or a device (which are never opened here: a pipe can
/// be read only once).
pub fn detect(path: &Path) -> Option<LogFormat> {
    let meta = std::fs::metadata(path).ok()?;
    if meta.is_dir() {
        return path
            .join("metadata.yaml")
            .is_file()
            .then_some(LogFormat::Rosbag2);
    }
    if !meta.is_file() {
        return None;
    }
    let mut head = [0u8; 16];
    let n = read_head(path, &mut head).ok()?;
    detect_bytes(&head[..n])
}

fn read_head(path: &Path, head: &mut [u8]) -> std::io::Result<usize> {
    use std::io::Read;
    let mut f = std::fs::File::open(path)?;
    let mut n = 0;
    while n < head.len() {
        match f.read(&mut head[n..])? {
            0 => break,
            k => n += k,
        }
    }
    Ok(n)
}

/// The log format whose magic `head` starts with.
pub fn detect_bytes(head: &[u8]) -> Option<LogFormat> {
    if head.starts_with(ulog::MAGIC) {
        Some(LogFormat::Ulog)
    } else if head.starts_with(ros2::MCAP_MAGIC) {
        Some(LogFormat::Mcap)
    } else if head.starts_with(&[0xA3, 0x95, 0x80]) {
        Some(LogFormat::Dataflash)
    } else if head.starts_with(b"#ROSBAG V") || head.starts_with(b"#ROSRECORD V") {
        // Format 2.0 is read; an older one is refused in words by the ROS 1 reader.
        Some(LogFormat::Rosbag1)
    } else if head.starts_with(b"SQLite format 3\0") {
        Some(LogFormat::Rosbag2)
    } else {
        None
    }
}

fn format_of(path: &Path, choice: &Choice) -> Result<LogFormat, LogError> {
    choice
        .format
        .or_else(|| detect(path))
        .ok_or(LogError::Unknown)
}

/// The topics of `path` that hold IMU or magnetometer data.
pub fn list(path: &Path, choice: &Choice) -> Result<(LogFormat, Vec<Topic>), LogError> {
    let format = format_of(path, choice)?;
    let topics = match format {
        LogFormat::Ulog => px4::list(std::io::BufReader::new(std::fs::File::open(path)?))?,
        LogFormat::Dataflash => {
            dataflash::list(std::io::BufReader::new(std::fs::File::open(path)?))?
        }
        LogFormat::Rosbag2 | LogFormat::Mcap | LogFormat::Rosbag1 => ros2::list(path, format)?.0,
    };
    Ok((format, topics))
}

/// Read `path` into a recording, the topics as `choice` says (or the reader's default).
pub fn read(path: &Path, choice: &Choice) -> Result<LogRecording, LogError> {
    let format = format_of(path, choice)?;
    match format {
        LogFormat::Ulog => px4::read(path, choice),
        LogFormat::Dataflash => dataflash::read(path, choice),
        LogFormat::Rosbag2 | LogFormat::Mcap | LogFormat::Rosbag1 => {
            ros2::read(path, format, choice)
        }
    }
}

/// A topic named `name` or `name:N`: its name and instance.
pub fn split_instance(spec: &str) -> (&str, Option<u32>) {
    match spec.rsplit_once(':') {
        Some((n, i)) if !n.is_empty() => match i.parse() {
            Ok(i) => (n, Some(i)),
            Err(_) => (spec, None),
        },
        _ => (spec, None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn topic(name: &str, inst: u32, carries: Carries, count: u64, span_s: f64) -> Topic {
        Topic {
            name: name.into(),
            instance: Some(inst),
            type_name: name.into(),
            carries,
            count,
            span_ns: Some((0, (span_s * 1e9) as i64)),
            device_id: None,
            corrected: name == "sensor_combined",
            has_temperature: false,
        }
    }

    #[test]
    fn the_busiest_source_is_read_ties_to_the_higher_rate_then_the_sensors_own() {
        use Carries::*;
        let mut t = vec![
            topic("sensor_accel", 0, Accel, 6, 1.0),
            topic("sensor_gyro", 0, Gyro, 6, 1.0),
            topic("sensor_accel", 1, Accel, 1000, 10.0),
            topic("sensor_gyro", 1, Gyro, 1000, 10.0),
            // As many samples in half the time: twice the rate.
            topic("sensor_accel", 2, Accel, 1000, 5.0),
            topic("sensor_gyro", 2, Gyro, 1000, 5.0),
            // Most samples of all, but no gyroscope of its instance: not readable.
            topic("sensor_accel", 3, Accel, 5000, 5.0),
        ];
        assert_eq!(
            busiest(&t, |_| true).map(Topic::id).as_deref(),
            Some("sensor_accel:2")
        );
        // The board's corrected output with as many samples at the same rate: the sensor's own.
        t.push(topic("sensor_combined", 0, Imu, 1000, 5.0));
        assert_eq!(
            busiest(&t, |_| true).map(Topic::id).as_deref(),
            Some("sensor_accel:2")
        );
        t.push(topic("sensor_combined", 1, Imu, 1001, 5.0));
        assert_eq!(
            busiest(&t, |_| true).map(Topic::id).as_deref(),
            Some("sensor_combined:1")
        );
        // Restricted to an instance.
        let at0 = |x: &Topic| x.instance == Some(0);
        assert_eq!(
            busiest(&t, at0).map(Topic::id).as_deref(),
            Some("sensor_combined:0")
        );
        assert!(
            busiest(&t[..1], |_| true).is_none(),
            "an accelerometer alone is no IMU"
        );
    }
}
