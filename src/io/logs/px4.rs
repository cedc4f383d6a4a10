//! PX4's sensor topics in a ULog: `sensor_accel`, `sensor_gyro`, `sensor_mag` per instance (the
//! board frame, before calibration: what a calibration is fitted on), or `sensor_combined` (the
//! estimator's input: already calibrated and rotated by the board).
//!
//! Units as PX4 logs them: m/s², rad/s, gauss (× 100 → µT), °C; times from
//! `timestamp_sample` where the topic has it, else `timestamp`, µs.

use super::join::{Point, Row, Streams};
use super::ulog::{self, Layout, Scanned, Subscription};
use super::{Carries, Choice, LogError, LogFormat, LogRecording, Topic};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

/// The topics read, and what each carries.
const TOPICS: [(&str, Carries); 4] = [
    ("sensor_combined", Carries::Imu),
    ("sensor_accel", Carries::Accel),
    ("sensor_gyro", Carries::Gyro),
    ("sensor_mag", Carries::Mag),
];

/// PX4's "no relative timestamp" (`RELATIVE_TIMESTAMP_INVALID`).
const RELATIVE_INVALID: i128 = i32::MAX as i128;

fn carries(name: &str) -> Option<Carries> {
    TOPICS.iter().find(|t| t.0 == name).map(|t| t.1)
}

/// A sample's time, µs: `timestamp_sample`, else `timestamp`.
fn time_us(layout: &Layout, sample: &[u8]) -> Option<i128> {
    let slot = layout
        .slot("timestamp_sample")
        .or_else(|| layout.slot("timestamp"))?;
    Layout::integer(sample, slot)
}

fn triple(layout: &Layout, sample: &[u8], names: [&str; 3]) -> Option<[f64; 3]> {
    let mut v = [0.0; 3];
    for (k, n) in names.iter().enumerate() {
        v[k] = Layout::number(sample, layout.slot(n)?, 0)?;
    }
    Some(v)
}

fn array3(layout: &Layout, sample: &[u8], name: &str) -> Option<[f64; 3]> {
    let slot = layout.slot(name)?;
    let mut v = [0.0; 3];
    for (k, x) in v.iter_mut().enumerate() {
        *x = Layout::number(sample, slot, k)?;
    }
    Some(v)
}

fn scalar(layout: &Layout, sample: &[u8], name: &str) -> Option<f64> {
    Layout::number(sample, layout.slot(name)?, 0)
}

/// The topics of a ULog that hold IMU or magnetometer data.
pub fn list<R: Read>(src: R) -> Result<Vec<Topic>, LogError> {
    let mut found: BTreeMap<(String, u8), Topic> = BTreeMap::new();
    let want = |n: &str| carries(n).is_some();
    let mut on = |sub: &Subscription, sample: &[u8], _at: u64| {
        let Some(layout) = &sub.layout else { return };
        let Some(c) = carries(&sub.name) else { return };
        let t = found
            .entry((sub.name.clone(), sub.instance))
            .or_insert_with(|| Topic {
                name: sub.name.clone(),
                instance: Some(sub.instance as u32),
                type_name: sub.name.clone(),
                carries: c,
                count: 0,
                span_ns: None,
                device_id: None,
                corrected: sub.name == "sensor_combined",
                has_temperature: layout.slot("temperature").is_some(),
            });
        t.count += 1;
        if let Some(us) = time_us(layout, sample).and_then(|u| i64::try_from(u).ok()) {
            let ns = us.saturating_mul(1000);
            t.span_ns = Some(t.span_ns.map_or((ns, ns), |(a, b)| (a.min(ns), b.max(ns))));
        }
        if t.device_id.is_none() {
            t.device_id = layout
                .slot("device_id")
                .and_then(|s| Layout::integer(sample, s))
                .and_then(|d| u32::try_from(d).ok());
        }
    };
    ulog::scan(src, &want, &mut on)?;
    Ok(found.into_values().collect())
}

/// The IMU source chosen: `sensor_combined`, or `sensor_accel` and `sensor_gyro` of one instance.
#[derive(Clone, Debug)]
struct Picked {
    imu: Topic,
    gyro: Option<Topic>,
    mag: Option<Topic>,
    notes: Vec<String>,
}

fn names(topics: &[Topic], pred: impl Fn(&Topic) -> bool) -> Vec<String> {
    topics
        .iter()
        .filter(|t| pred(t))
        .map(|t| format!("{} ({} messages)", t.id(), t.count))
        .collect()
}

fn find<'a>(topics: &'a [Topic], name: &str, instance: u32) -> Option<&'a Topic> {
    topics
        .iter()
        .find(|t| t.name == name && t.instance == Some(instance))
}

/// The topics `choice` names, or else the IMU source with the most samples ([`super::busiest`])
/// and the magnetometer of its instance (else the first).
fn pick(topics: &[Topic], choice: &Choice) -> Result<Picked, LogError> {
    let imu_like = |t: &Topic| matches!(t.carries, Carries::Imu | Carries::Accel);
    let mut notes = Vec::new();
    let (imu, gyro) = match &choice.topic {
        Some(spec) => {
            let (name, inst) = super::split_instance(spec);
            let inst = inst.or(choice.instance).unwrap_or(0);
            let name = if name == "sensor_gyro" {
                "sensor_accel"
            } else {
                name
            };
            match find(topics, name, inst) {
                Some(t) if imu_like(t) => (t.clone(), gyro_of(topics, t)?),
                Some(t) => {
                    return Err(LogError::WrongType {
                        asked: spec.clone(),
                        type_name: t.type_name.clone(),
                        wanted: "an IMU topic",
                        found: names(topics, imu_like),
                    })
                }
                None => {
                    return Err(LogError::NoSuchTopic {
                        what: "IMU",
                        asked: spec.clone(),
                        found: names(topics, imu_like),
                    })
                }
            }
        }
        None => {
            let inst = choice.instance;
            let at = |t: &Topic| inst.is_none_or(|i| t.instance == Some(i));
            let best = super::busiest(topics, at).ok_or_else(|| LogError::NoImu {
                found: names(topics, |_| true),
            })?;
            let others: Vec<String> = topics
                .iter()
                .filter(|t| imu_like(t) && at(t) && t.id() != best.id())
                .filter(|t| super::busiest(topics, |u| u.id() == t.id()).is_some())
                .map(|t| t.id())
                .collect();
            if !others.is_empty() {
                notes.push(format!(
                    "{} chosen, the IMU source with the most samples (the log also has {}; --topic chooses)",
                    best.id(),
                    others.join(", ")
                ));
            }
            (best.clone(), gyro_of(topics, best)?)
        }
    };
    let mag = pick_mag(topics, choice, &imu)?;
    Ok(Picked {
        imu,
        gyro,
        mag,
        notes,
    })
}

/// `sensor_gyro` of the same instance as `sensor_accel`.
fn gyro_of(topics: &[Topic], imu: &Topic) -> Result<Option<Topic>, LogError> {
    if imu.carries != Carries::Accel {
        return Ok(None);
    }
    let inst = imu.instance.unwrap_or(0);
    match find(topics, "sensor_gyro", inst) {
        Some(g) => Ok(Some(g.clone())),
        None => Err(LogError::NoSuchTopic {
            what: "gyroscope",
            asked: format!("sensor_gyro:{inst}"),
            found: names(topics, |t| t.carries == Carries::Gyro),
        }),
    }
}

fn pick_mag(topics: &[Topic], choice: &Choice, imu: &Topic) -> Result<Option<Topic>, LogError> {
    let mags = || names(topics, |t| t.carries == Carries::Mag);
    match &choice.mag_topic {
        Some(spec) => {
            let (name, inst) = super::split_instance(spec);
            match find(topics, name, inst.unwrap_or(0)) {
                Some(t) if t.carries == Carries::Mag => Ok(Some(t.clone())),
                Some(t) => Err(LogError::WrongType {
                    asked: spec.clone(),
                    type_name: t.type_name.clone(),
                    wanted: "a magnetometer topic",
                    found: mags(),
                }),
                None => Err(LogError::NoSuchTopic {
                    what: "magnetometer",
                    asked: spec.clone(),
                    found: mags(),
                }),
            }
        }
        // sensor_combined of older firmware carries the field itself.
        None if imu.carries == Carries::Imu => Ok(None),
        None => Ok(find(topics, "sensor_mag", imu.instance.unwrap_or(0))
            .or_else(|| topics.iter().find(|t| t.carries == Carries::Mag))
            .cloned()),
    }
}

/// Read a ULog file into a recording.
pub fn read(path: &Path, choice: &Choice) -> Result<LogRecording, LogError> {
    let open = || std::fs::File::open(path).map(|f| std::io::BufReader::with_capacity(1 << 20, f));
    read_with(open, choice)
}

/// Read a ULog held in memory (the fuzz tests' way in).
pub fn read_bytes(bytes: &[u8], choice: &Choice) -> Result<LogRecording, LogError> {
    read_with(|| Ok(bytes), choice)
}

/// Read a ULog from the start twice: once to list its topics, once to read the chosen ones.
fn read_with<R: Read>(
    open: impl Fn() -> std::io::Result<R>,
    choice: &Choice,
) -> Result<LogRecording, LogError> {
    let topics = list(open()?)?;
    let picked = pick(&topics, choice)?;
    let (streams, scanned, sha) = gather(crate::io::sha::HashingReader::new(open()?), &picked)?;
    let mut notes = picked.notes.clone();
    notes.extend(scan_notes(&scanned));
    if picked.imu.corrected {
        notes.push("warning: sensor_combined is the board's output, already calibrated and rotated into the vehicle's frame: a calibration fitted on it is on top of the one the board holds (log sensor_accel and sensor_gyro to calibrate the sensor itself)".into());
    }
    let (mut recording, t0_ns, more) = super::join::join(streams, &picked.imu.id())?;
    recording.sha256 = Some(sha);
    notes.extend(more);
    let mut used = vec![picked.imu.clone()];
    used.extend(picked.gyro.clone());
    used.extend(picked.mag.clone());
    Ok(LogRecording {
        recording,
        format: LogFormat::Ulog,
        topics: used,
        corrected: picked.imu.corrected,
        t0_ns,
        notes,
    })
}

/// What the scan read past, as notes.
fn scan_notes(s: &Scanned) -> Vec<String> {
    let mut notes = Vec::new();
    if let Some((at, left)) = s.truncated {
        notes.push(format!("warning: the log ends inside a message at byte {at} ({left} bytes of it): a log cut short; everything before it is read"));
    }
    if s.flaw_count > 0 {
        let first: Vec<String> = s
            .flaws
            .iter()
            .map(|f| format!("byte {}: {}", f.offset, f.what))
            .collect();
        notes.push(format!(
            "warning: {} flaw(s) in the log read past ({})",
            s.flaw_count,
            first.join("; ")
        ));
    }
    if s.dropouts.0 > 0 {
        notes.push(format!("warning: the logger dropped data {} time(s), {} ms in all: the samples have gaps there", s.dropouts.0, s.dropouts.1));
    }
    notes
}

/// Every message of the picked topics, as rows and points, in one pass of `src`.
fn gather<R: Read>(
    src: crate::io::sha::HashingReader<R>,
    p: &Picked,
) -> Result<(Streams, Scanned, String), LogError> {
    let mut s = Streams {
        at_word: "byte",
        ..Default::default()
    };
    let same = |t: &Topic, sub: &Subscription| {
        t.name == sub.name && t.instance == Some(sub.instance as u32)
    };
    let is = |t: &Option<Topic>, sub: &Subscription| t.as_ref().is_some_and(|t| same(t, sub));
    let wanted = |n: &str| {
        n == p.imu.name
            || p.gyro.as_ref().is_some_and(|t| t.name == n)
            || p.mag.as_ref().is_some_and(|t| t.name == n)
    };
    let mut last_mag_us = None;
    let mut on = |sub: &Subscription, sample: &[u8], at: u64| {
        let Some(layout) = sub.layout.as_deref() else {
            return;
        };
        if same(&p.imu, sub) {
            imu_row(
                layout,
                sample,
                at,
                p.imu.carries,
                &mut s,
                &mut last_mag_us,
                p.mag.is_none(),
            );
        } else if is(&p.gyro, sub) {
            match (
                time_us(layout, sample),
                triple(layout, sample, ["x", "y", "z"]),
            ) {
                (Some(t), Some(v)) => s.gyro.push(Point { t_ns: ns(t), v }),
                _ => s.skip(format!("sensor_gyro at byte {at}: shorter than its format")),
            }
        } else if is(&p.mag, sub) {
            match (
                time_us(layout, sample),
                triple(layout, sample, ["x", "y", "z"]),
            ) {
                (Some(t), Some(v)) => s.mag.push(Point {
                    t_ns: ns(t),
                    v: v.map(|g| g * 100.0),
                }),
                _ => s.skip(format!("sensor_mag at byte {at}: shorter than its format")),
            }
        }
    };
    let (scanned, src) = ulog::scan(src, &wanted, &mut on)?;
    Ok((s, scanned, src.finish()))
}

fn ns(us: i128) -> i64 {
    i64::try_from(us.saturating_mul(1000)).unwrap_or(i64::MAX)
}

/// One message of the IMU topic: `sensor_accel` (the gyroscope apart) or `sensor_combined`.
fn imu_row(
    layout: &Layout,
    sample: &[u8],
    at: u64,
    c: Carries,
    s: &mut Streams,
    last_mag_us: &mut Option<i128>,
    combined_mag: bool,
) {
    let Some(t) = time_us(layout, sample) else {
        s.skip(format!("byte {at}: no time in the message"));
        return;
    };
    let row = if c == Carries::Accel {
        triple(layout, sample, ["x", "y", "z"]).map(|accel| Row {
            t_ns: ns(t),
            accel,
            gyro: None,
            temp_c: scalar(layout, sample, "temperature").map_or(f32::NAN, |v| v as f32),
            at,
        })
    } else {
        let accel = array3(layout, sample, "accelerometer_m_s2");
        let gyro = array3(layout, sample, "gyro_rad");
        if combined_mag {
            combined_field(layout, sample, t, s, last_mag_us);
        }
        accel.zip(gyro).map(|(accel, gyro)| Row {
            t_ns: ns(t),
            accel,
            gyro: Some(gyro),
            temp_c: f32::NAN,
            at,
        })
    };
    match row {
        Some(r) => s.rows.push(r),
        None => s.skip(format!("byte {at}: shorter than its format")),
    }
}

/// Older `sensor_combined` carries `magnetometer_ga` at `timestamp + magnetometer_timestamp_relative`,
/// repeated until the next reading: each reading once.
fn combined_field(
    layout: &Layout,
    sample: &[u8],
    t: i128,
    s: &mut Streams,
    last: &mut Option<i128>,
) {
    let (Some(v), Some(rel)) = (
        array3(layout, sample, "magnetometer_ga"),
        layout
            .slot("magnetometer_timestamp_relative")
            .and_then(|r| Layout::integer(sample, r)),
    ) else {
        return;
    };
    if rel == RELATIVE_INVALID {
        return;
    }
    let tm = t + rel;
    if *last != Some(tm) {
        *last = Some(tm);
        s.mag.push(Point {
            t_ns: ns(tm),
            v: v.map(|g| g * 100.0),
        });
    }
}
