//! ROS 2 bags: a folder with `metadata.yaml` and its storage files, or one storage file — MCAP
//! (read with the `mcap` crate's streaming reader, chunk by chunk) or SQLite `.db3` (rosbag2's
//! `topics` and `messages` tables, a row at a time). `sensor_msgs/msg/Imu` and
//! `sensor_msgs/msg/MagneticField` are decoded from CDR ([`super::cdr`]); times are the
//! messages' `header.stamp` (the bag's receive time where a driver leaves the stamp zero); the
//! field's tesla become µT. A ROS 1 bag (`.bag`) is read through the same topics, choices and
//! joins, its records by [`super::ros1`] and its messages in ROS 1 serialization.

use super::cdr;
pub use super::declared::{Declared, OnMessage};
use super::join::{Point, Row, Streams};
use super::{Carries, Choice, LogError, LogFormat, LogRecording, Topic};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

/// The first eight bytes of an MCAP file.
pub const MCAP_MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
/// The largest record (outside chunks) the MCAP reader accepts: a corrupt length is refused
/// rather than allocated.
const RECORD_LIMIT: usize = 256 << 20;

/// Why a bag could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum Ros2Error {
    /// A bag folder with no storage file.
    #[error("{0}: a bag folder with no .mcap or .db3 file in it")]
    NoStorage(PathBuf),
    /// The SQLite file is not a rosbag2 bag, or cannot be read.
    #[error("{path}: not a readable rosbag2 SQLite bag ({why})")]
    Sqlite {
        /// The file.
        path: PathBuf,
        /// SQLite's words.
        why: String,
    },
    /// An MCAP file that cannot be read from its start.
    #[error("{path}: not a readable MCAP file ({why})")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The reader's words.
        why: String,
    },
}

/// `sensor_msgs/Imu` of either serialization, as `d` declares.
fn decode_imu(d: &Declared, b: &[u8]) -> Result<cdr::Stamped<2>, cdr::CdrError> {
    if d.encoding == super::declared::ROS1_ENCODING {
        super::ros1::imu(b)
    } else {
        cdr::imu(b)
    }
}

/// `sensor_msgs/MagneticField` of either serialization, as `d` declares.
fn decode_mag(d: &Declared, b: &[u8]) -> Result<cdr::Stamped<1>, cdr::CdrError> {
    if d.encoding == super::declared::ROS1_ENCODING {
        super::ros1::magnetic_field(b)
    } else {
        cdr::magnetic_field(b)
    }
}

/// A message's header stamp of either serialization, ns.
fn decode_stamp(d: &Declared, b: &[u8]) -> Result<i64, cdr::CdrError> {
    if d.encoding == super::declared::ROS1_ENCODING {
        super::ros1::stamp(b)
    } else {
        cdr::stamp(b)
    }
}

/// The storage files of a bag: the file itself, or a folder's (as `metadata.yaml` lists them,
/// else every `.mcap` and `.db3` in it, by name).
pub fn storage_files(path: &Path) -> Vec<PathBuf> {
    if !path.is_dir() {
        return vec![path.to_path_buf()];
    }
    let listed: Vec<PathBuf> = std::fs::read_to_string(path.join("metadata.yaml"))
        .map(|y| listed_files(&y))
        .unwrap_or_default()
        .into_iter()
        .map(|f| path.join(f))
        .filter(|p| p.is_file())
        .collect();
    if !listed.is_empty() {
        return listed;
    }
    let mut found: Vec<PathBuf> = std::fs::read_dir(path)
        .map(|d| {
            d.flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|e| e == "mcap" || e == "db3"))
                .collect()
        })
        .unwrap_or_default();
    found.sort();
    found
}

/// `relative_file_paths:` of a `metadata.yaml`: the `- name` lines under it.
fn listed_files(yaml: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut inside: Option<usize> = None;
    for line in yaml.lines() {
        let indent = line.len() - line.trim_start().len();
        let t = line.trim();
        if t.starts_with("relative_file_paths:") {
            inside = Some(indent);
            continue;
        }
        if let Some(i) = inside {
            match t.strip_prefix("- ") {
                Some(name) if indent >= i => {
                    out.push(name.trim().trim_matches(['"', '\'']).to_string())
                }
                _ if t.is_empty() => {}
                _ => inside = None,
            }
        }
    }
    out
}

/// Every message of `src` (an MCAP stream) to `on`; the declared topics, and where the file
/// stopped being readable (a bag cut short), if it did.
pub fn visit_mcap<R: Read>(
    mut src: R,
    path: &Path,
    on: &mut OnMessage,
) -> Result<(Vec<Declared>, Option<String>), Ros2Error> {
    use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let opts = LinearReaderOptions::default()
        .with_record_length_limit(RECORD_LIMIT)
        .with_skip_end_magic(false);
    let mut reader = LinearReader::new_with_options(opts);
    let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
    let mut channels: BTreeMap<u16, Declared> = BTreeMap::new();
    let (mut count, mut read) = (0u64, 0u64);
    let mut stopped = None;
    while let Some(event) = reader.next_event() {
        let event = match event {
            Ok(e) => e,
            Err(e) => {
                stopped = Some(format!("after {read} bytes and {count} messages: {e}"));
                break;
            }
        };
        match event {
            LinearReadEvent::ReadRequest(need) => {
                let n = match src.read(reader.insert(need)) {
                    Ok(n) => n,
                    Err(e) => {
                        stopped = Some(format!("after {read} bytes: {e}"));
                        break;
                    }
                };
                read += n as u64;
                reader.notify_read(n);
            }
            LinearReadEvent::Record { opcode, data } => match mcap::parse_record(opcode, data) {
                Ok(mcap::records::Record::Schema { header, .. }) => {
                    schemas.insert(header.id, header.name);
                }
                Ok(mcap::records::Record::Channel(c)) => {
                    let type_name = schemas.get(&c.schema_id).cloned().unwrap_or_default();
                    channels.insert(
                        c.id,
                        Declared {
                            name: c.topic,
                            type_name,
                            encoding: c.message_encoding,
                        },
                    );
                }
                Ok(mcap::records::Record::Message { header, data }) => {
                    count += 1;
                    if let Some(d) = channels.get(&header.channel_id) {
                        on(d, header.log_time as i64, &data, count);
                    }
                }
                Ok(_) => {}
                Err(e) if count == 0 && channels.is_empty() => {
                    return Err(Ros2Error::Mcap {
                        path: path.to_path_buf(),
                        why: e.to_string(),
                    })
                }
                Err(e) => {
                    stopped = Some(format!(
                        "after {count} messages: a record that does not parse ({e})"
                    ));
                    break;
                }
            },
        }
    }
    if count == 0 && channels.is_empty() {
        if let Some(why) = stopped {
            return Err(Ros2Error::Mcap {
                path: path.to_path_buf(),
                why,
            });
        }
    }
    Ok((channels.into_values().collect(), stopped))
}

fn sqlite_error(path: &Path, e: rusqlite::Error) -> Ros2Error {
    Ros2Error::Sqlite {
        path: path.to_path_buf(),
        why: e.to_string(),
    }
}

/// Every message of a SQLite bag whose topic `want` accepts, in the order they were written.
fn visit_db3(
    path: &Path,
    want: &dyn Fn(&Declared) -> bool,
    on: &mut OnMessage,
) -> Result<(Vec<Declared>, Option<String>), Ros2Error> {
    use rusqlite::{Connection, OpenFlags};
    let err = |e| sqlite_error(path, e);
    let db = Connection::open_with_flags(
        path,
        OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(err)?;
    let mut topics: BTreeMap<i64, Declared> = BTreeMap::new();
    let mut q = db
        .prepare("SELECT id, name, type, serialization_format FROM topics")
        .map_err(err)?;
    let rows = q
        .query_map([], |r| {
            Ok((
                r.get::<_, i64>(0)?,
                Declared {
                    name: r.get(1)?,
                    type_name: r.get(2)?,
                    encoding: r.get(3)?,
                },
            ))
        })
        .map_err(err)?;
    for r in rows {
        let (id, d) = r.map_err(err)?;
        topics.insert(id, d);
    }
    let ids: Vec<String> = topics
        .iter()
        .filter(|(_, d)| want(d))
        .map(|(id, _)| id.to_string())
        .collect();
    let mut stopped = None;
    if !ids.is_empty() {
        let sql = format!(
            "SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN ({}) ORDER BY id",
            ids.join(",")
        );
        let mut q = db.prepare(&sql).map_err(err)?;
        let mut rows = q.query([]).map_err(err)?;
        let mut n = 0u64;
        loop {
            match rows.next() {
                Ok(Some(r)) => {
                    n += 1;
                    let (Ok(t), Ok(ts), Ok(data)) =
                        (r.get::<_, i64>(0), r.get::<_, i64>(1), r.get_ref(2))
                    else {
                        continue;
                    };
                    if let (Some(d), Ok(b)) = (topics.get(&t), data.as_blob()) {
                        on(d, ts, b, n);
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    stopped = Some(format!("after {n} messages: {e}"));
                    break;
                }
            }
        }
    }
    Ok((topics.into_values().collect(), stopped))
}

/// Every message of every storage file of the bag at `path`.
fn visit(
    path: &Path,
    want: &dyn Fn(&Declared) -> bool,
    on: &mut OnMessage,
) -> Result<(Vec<Declared>, Vec<String>), LogError> {
    let files = storage_files(path);
    if files.is_empty() {
        return Err(Ros2Error::NoStorage(path.to_path_buf()).into());
    }
    let (mut declared, mut stopped) = (Vec::new(), Vec::new());
    for f in &files {
        let mut head = [0u8; 13];
        let n = std::fs::File::open(f)
            .and_then(|mut h| h.read(&mut head))
            .unwrap_or(0);
        let is_mcap = head[..n].starts_with(MCAP_MAGIC);
        let (d, s) = if head[..n].starts_with(b"#ROS") {
            let file = std::io::BufReader::with_capacity(1 << 20, std::fs::File::open(f)?);
            let mut only = |d: &Declared, t: i64, b: &[u8], n: u64| {
                if want(d) {
                    on(d, t, b, n)
                }
            };
            let (d, notes) = super::ros1::visit(file, f, &mut only)?;
            let file = f.display();
            stopped.extend(notes.into_iter().map(|s| format!("{file}: {s}")));
            (d, None)
        } else if is_mcap {
            let file = std::io::BufReader::with_capacity(1 << 20, std::fs::File::open(f)?);
            let mut only = |d: &Declared, t: i64, b: &[u8], n: u64| {
                if want(d) {
                    on(d, t, b, n)
                }
            };
            visit_mcap(file, f, &mut only)?
        } else {
            visit_db3(f, want, on)?
        };
        for x in d {
            if !declared.contains(&x) {
                declared.push(x);
            }
        }
        stopped.extend(s.map(|s| {
            format!(
                "{}: it stops being readable {s}: what came before is read",
                f.display()
            )
        }));
    }
    Ok((declared, stopped))
}

/// The IMU and magnetometer topics of a bag, and every topic it declares.
pub fn list(path: &Path, _format: LogFormat) -> Result<(Vec<Topic>, Vec<Declared>), LogError> {
    let mut found: BTreeMap<String, Topic> = BTreeMap::new();
    let want = |d: &Declared| d.carries().is_some();
    let mut on = |d: &Declared, log_ns: i64, b: &[u8], _n: u64| {
        let Some(c) = d.carries() else { return };
        let t = found.entry(d.name.clone()).or_insert_with(|| Topic {
            name: d.name.clone(),
            instance: None,
            type_name: d.type_name.clone(),
            carries: c,
            count: 0,
            span_ns: None,
            device_id: None,
            corrected: false,
            has_temperature: false,
        });
        t.count += 1;
        let ns = decode_stamp(d, b)
            .ok()
            .filter(|&s| s != 0)
            .unwrap_or(log_ns);
        t.span_ns = Some(t.span_ns.map_or((ns, ns), |(a, z)| (a.min(ns), z.max(ns))));
    };
    let (declared, _) = visit(path, &want, &mut on)?;
    for d in &declared {
        if let Some(c) = d.carries() {
            found.entry(d.name.clone()).or_insert_with(|| Topic {
                name: d.name.clone(),
                instance: None,
                type_name: d.type_name.clone(),
                carries: c,
                count: 0,
                span_ns: None,
                device_id: None,
                corrected: false,
                has_temperature: false,
            });
        }
    }
    Ok((found.into_values().collect(), declared))
}

fn described(declared: &[Declared], pred: impl Fn(&Declared) -> bool) -> Vec<String> {
    declared
        .iter()
        .filter(|d| pred(d))
        .map(|d| format!("{} [{}]", d.name, d.type_name))
        .collect()
}

/// The topic `spec` names, checked to carry `c`.
fn chosen(declared: &[Declared], spec: &str, c: Carries) -> Result<Declared, LogError> {
    let (what, wanted) = match c {
        Carries::Mag => (
            "magnetometer",
            "a sensor_msgs/msg/MagneticField (CDR or ROS 1)",
        ),
        _ => ("IMU", "a sensor_msgs/msg/Imu (CDR or ROS 1)"),
    };
    let fit = |d: &Declared| d.carries() == Some(c);
    match declared.iter().find(|d| d.name == spec) {
        Some(d) if fit(d) => Ok(d.clone()),
        Some(d) => Err(LogError::WrongType {
            asked: spec.to_string(),
            type_name: format!("{} ({})", d.type_name, d.encoding),
            wanted,
            found: described(declared, fit),
        }),
        None => Err(LogError::NoSuchTopic {
            what,
            asked: spec.to_string(),
            found: described(declared, |_| true),
        }),
    }
}

/// The IMU and magnetometer topics to read: as given, else the only one of each.
fn pick(declared: &[Declared], choice: &Choice) -> Result<(Declared, Option<Declared>), LogError> {
    let of = |c: Carries| -> Vec<&Declared> {
        declared.iter().filter(|d| d.carries() == Some(c)).collect()
    };
    let imu = match &choice.topic {
        Some(t) => chosen(declared, t, Carries::Imu)?,
        None => match of(Carries::Imu).as_slice() {
            [one] => (*one).clone(),
            [] => {
                return Err(LogError::NoImu {
                    found: described(declared, |_| true),
                })
            }
            many => {
                return Err(LogError::Ambiguous {
                    found: many.iter().map(|d| d.name.clone()).collect(),
                })
            }
        },
    };
    let mag = match &choice.mag_topic {
        Some(t) => Some(chosen(declared, t, Carries::Mag)?),
        None => match of(Carries::Mag).as_slice() {
            [one] => Some((*one).clone()),
            _ => None,
        },
    };
    Ok((imu, mag))
}

/// Read a bag into a recording.
pub fn read(path: &Path, format: LogFormat, choice: &Choice) -> Result<LogRecording, LogError> {
    let (topics, declared) = list(path, format)?;
    let (imu, mag) = pick(&declared, choice)?;
    let mut notes = Vec::new();
    if choice.mag_topic.is_none() && mag.is_none() {
        let mags = described(&declared, |d| d.carries() == Some(Carries::Mag));
        if mags.len() > 1 {
            notes.push(format!(
                "the bag has {} magnetometer topics: none read (--mag-topic chooses: {})",
                mags.len(),
                mags.join(", ")
            ));
        }
    }
    let mut s = Streams {
        at_word: "message",
        ..Default::default()
    };
    let (mut unstamped, mut bad_mag) = (0usize, 0usize);
    let want = |d: &Declared| d.name == imu.name || mag.as_ref().is_some_and(|m| m.name == d.name);
    let mut on = |d: &Declared, log_ns: i64, b: &[u8], n: u64| {
        let mut stamp = |x: i64| {
            if x == 0 {
                unstamped += 1;
                log_ns
            } else {
                x
            }
        };
        if d.name == imu.name {
            match decode_imu(d, b) {
                Ok(m) => s.rows.push(Row {
                    t_ns: stamp(m.stamp_ns),
                    accel: m.v[1],
                    gyro: Some(m.v[0]),
                    temp_c: f32::NAN,
                    at: n,
                }),
                Err(e) => s.skip(format!("message {n}: {e}")),
            }
        } else {
            match decode_mag(d, b) {
                Ok(m) => s.mag.push(Point {
                    t_ns: stamp(m.stamp_ns),
                    v: m.v[0].map(|t| t * 1e6),
                }),
                Err(_) => bad_mag += 1,
            }
        }
    };
    let (_, stopped) = visit(path, &want, &mut on)?;
    notes.extend(stopped.into_iter().map(|s| format!("warning: {s}")));
    if unstamped > 0 {
        notes.push(format!("warning: {unstamped} message(s) have no header.stamp (zero): timed by the bag's receive time"));
    }
    if bad_mag > 0 {
        notes.push(format!(
            "warning: {bad_mag} message(s) of {} could not be decoded and were skipped",
            mag.as_ref().map_or("", |m| &m.name)
        ));
    }
    let (mut recording, t0_ns, more) = super::join::join(s, &imu.name)?;
    notes.extend(more);
    if !path.is_dir() {
        recording.sha256 = crate::io::sha::of_file(path).ok();
    }
    let used = topics
        .into_iter()
        .filter(|t| t.name == imu.name || mag.as_ref().is_some_and(|m| m.name == t.name))
        .collect();
    Ok(LogRecording {
        recording,
        format,
        topics: used,
        corrected: false,
        t0_ns,
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_files_a_metadata_yaml_lists_are_found() {
        let y = "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n  relative_file_paths:\n    - hand_0.mcap\n    - \"hand_1.mcap\"\n  duration:\n    nanoseconds: 5\n";
        assert_eq!(listed_files(y), vec!["hand_0.mcap", "hand_1.mcap"]);
    }
}
