//! ArduPilot's DataFlash logs (`.bin`), read from their documented layout (ardupilot.org,
//! "Onboard Log Messages"; `LogStructure.h`): every message starts `A3 95 type`; the `FMT`
//! messages (type 128) give each type's length, name, field format and column names, so any
//! firmware's log reads the same way.
//!
//! Read: `IMU` (the instance in its `I` column, or `IMU2`, `IMU3` on older firmware) with its
//! temperature `T`, `ACC`/`GYR` where fast sampling logged them, `MAG` (milligauss → µT). Every
//! one of them has the board's offsets, scales and rotation applied: the recording is marked as
//! the board's corrected output, and the log's `INS_ACC*`/`INS_GYR*`/`COMPASS_*` parameters are
//! said, not undone (undoing them also needs the board's orientation, which only some logs hold).

use super::bytes::{Le, Window};
use super::join::{Point, Row, Streams};
use super::{Carries, Choice, LogError, LogFormat, LogRecording, Topic};
use std::collections::{BTreeMap, HashMap};
use std::io::Read;
use std::path::Path;

/// Every message's first two bytes.
const HEAD: [u8; 2] = [0xA3, 0x95];
/// The type of the `FMT` message.
const FMT_TYPE: u8 = 128;
/// An `FMT` message's length: header 3, type, length, name 4, format 16, columns 64.
const FMT_LEN: usize = 89;

/// A message type as its `FMT` defines it.
#[derive(Clone, Debug)]
pub struct Fmt {
    /// Its name (`IMU`).
    pub name: String,
    /// Its whole length, header included.
    pub len: usize,
    /// Each column: its name, its format character, its offset in the payload.
    cols: Vec<(String, u8, usize)>,
}

/// The size of a format character, `None` for one the documentation does not define.
fn size(c: u8) -> Option<usize> {
    Some(match c {
        b'b' | b'B' | b'M' => 1,
        b'h' | b'H' | b'c' | b'C' | b'g' => 2,
        b'i' | b'I' | b'f' | b'e' | b'E' | b'L' | b'n' => 4,
        b'd' | b'q' | b'Q' => 8,
        b'N' => 16,
        b'Z' | b'a' => 64,
        _ => return None,
    })
}

impl Fmt {
    fn parse(p: &[u8]) -> Option<(u8, Fmt)> {
        let text = |b: &[u8]| {
            let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
            String::from_utf8_lossy(&b[..end]).trim().to_string()
        };
        let ty = p.u8_at(0)?;
        let len = p.u8_at(1)? as usize;
        let name = text(p.bytes_at(2, 4)?);
        let format = text(p.bytes_at(6, 16)?);
        let labels = text(p.bytes_at(22, 64)?);
        let mut cols = Vec::new();
        let mut at = 0;
        for (c, l) in format.bytes().zip(labels.split(',')) {
            cols.push((l.to_string(), c, at));
            at += size(c)?;
        }
        (at + 3 == len && len >= 3 && !name.is_empty()).then_some((ty, Fmt { name, len, cols }))
    }

    /// Column `name` of payload `p` as a number (scaled as its format says).
    pub fn value(&self, p: &[u8], name: &str) -> Option<f64> {
        let &(_, c, at) = self.cols.iter().find(|c| c.0 == name)?;
        Some(match c {
            b'b' => p.u8_at(at)? as i8 as f64,
            b'B' | b'M' => p.u8_at(at)? as f64,
            b'h' => p.u16_at(at)? as i16 as f64,
            b'H' => p.u16_at(at)? as f64,
            b'c' => p.u16_at(at)? as i16 as f64 / 100.0,
            b'C' => p.u16_at(at)? as f64 / 100.0,
            b'i' | b'L' => p.u32_at(at)? as i32 as f64,
            b'I' => p.u32_at(at)? as f64,
            b'e' => p.u32_at(at)? as i32 as f64 / 100.0,
            b'E' => p.u32_at(at)? as f64 / 100.0,
            b'f' => f32::from_bits(p.u32_at(at)?) as f64,
            b'd' => f64::from_bits(p.u64_at(at)?),
            b'q' => p.u64_at(at)? as i64 as f64,
            b'Q' => p.u64_at(at)? as f64,
            _ => return None,
        })
    }

    /// Column `name` as text (`n`, `N`, `Z`).
    pub fn text(&self, p: &[u8], name: &str) -> Option<String> {
        let &(_, c, at) = self.cols.iter().find(|c| c.0 == name)?;
        let b = p.bytes_at(at, size(c)?)?;
        let end = b.iter().position(|&x| x == 0).unwrap_or(b.len());
        Some(String::from_utf8_lossy(&b[..end]).to_string())
    }

    fn has(&self, name: &str) -> bool {
        self.cols.iter().any(|c| c.0 == name)
    }
}

/// What a scan read past.
#[derive(Clone, Debug, Default)]
pub struct Scanned {
    /// Bytes skipped to find the next message, how many times, and where first.
    pub resyncs: (usize, u64, Option<u64>),
    /// Where the log ended inside a message.
    pub truncated: Option<u64>,
    /// `FMT` messages that do not parse, and the first's offset.
    pub bad_formats: (usize, Option<u64>),
    /// Parameters, the last value of each.
    pub params: BTreeMap<String, f64>,
}

/// Read a DataFlash log from `src`, calling `on(fmt, payload, offset)` for every message.
pub fn scan<R: Read>(src: R, on: &mut dyn FnMut(&Fmt, &[u8], u64)) -> std::io::Result<Scanned> {
    let mut w = Window::new(src);
    let mut fmts: HashMap<u8, Fmt> = HashMap::new();
    let mut out = Scanned::default();
    let mut lost: Option<u64> = None;
    loop {
        let at = w.position();
        let Some(h) = w.peek(3)? else {
            if w.rest() > 0 {
                out.truncated = Some(at);
            }
            break;
        };
        let (ok, ty) = (h[..2] == HEAD, h[2]);
        let len = if !ok {
            None
        } else if ty == FMT_TYPE {
            Some(FMT_LEN)
        } else {
            fmts.get(&ty).map(|f| f.len)
        };
        let Some(len) = len else {
            // Not a message start (or a type no FMT defined): the next one is looked for.
            lost.get_or_insert(at);
            w.consume(1)?;
            continue;
        };
        // A message is whole when the next one starts right after it (a DataFlash message has
        // no checksum: bytes lost inside it show only there).
        let next = w.peek(len + 2)?.map(|b| b[len..] == HEAD);
        let next_ok = match next {
            Some(ok) => ok,
            None if w.rest() >= len => true,
            None => {
                out.truncated = Some(at);
                break;
            }
        };
        if !next_ok {
            lost.get_or_insert(at);
            w.consume(1)?;
            continue;
        }
        let Some(m) = w.peek(len)? else {
            out.truncated = Some(at);
            break;
        };
        if let Some(from) = lost.take() {
            out.resyncs.0 += 1;
            out.resyncs.1 += at - from;
            out.resyncs.2.get_or_insert(from);
        }
        let p = &m[3..];
        if ty == FMT_TYPE {
            match Fmt::parse(p) {
                Some((t, f)) if t != FMT_TYPE => {
                    fmts.insert(t, f);
                }
                Some(_) => {}
                None => {
                    out.bad_formats.0 += 1;
                    out.bad_formats.1.get_or_insert(at);
                }
            }
        } else if let Some(f) = fmts.get(&ty) {
            if f.name == "PARM" {
                if let (Some(n), Some(v)) = (f.text(p, "Name"), f.value(p, "Value")) {
                    out.params.insert(n, v);
                }
            }
            on(f, p, at);
        }
        w.consume(len)?;
    }
    if let Some(from) = lost {
        out.resyncs.0 += 1;
        out.resyncs.1 += w.position() - from;
        out.resyncs.2.get_or_insert(from);
    }
    Ok(out)
}

/// What a message type carries, and its instance.
fn kind(f: &Fmt, p: &[u8]) -> Option<(Carries, u32)> {
    let (base, suffix) = match f.name.as_str() {
        n if n.starts_with("IMU") => ("IMU", &n[3..]),
        n if n.starts_with("MAG") => ("MAG", &n[3..]),
        "ACC" | "GYR" => (f.name.as_str(), ""),
        _ => return None,
    };
    let inst = match f.value(p, "I") {
        Some(i) => i as u32,
        None if suffix.is_empty() => 0,
        None => suffix.parse::<u32>().ok()?.checked_sub(1)?,
    };
    let c = match base {
        "IMU" if f.has("AccX") && f.has("GyrX") => Carries::Imu,
        "ACC" => Carries::Accel,
        "GYR" => Carries::Gyro,
        "MAG" if f.has("MagX") => Carries::Mag,
        _ => return None,
    };
    Some((c, inst))
}

/// The topic name the command line uses: `IMU`, `ACC`, `GYR`, `MAG`.
fn base_name(c: Carries) -> &'static str {
    match c {
        Carries::Imu => "IMU",
        Carries::Accel => "ACC",
        Carries::Gyro => "GYR",
        Carries::Mag => "MAG",
    }
}

/// A message's time, ns: `SampleUS` where logged (ACC, GYR), else `TimeUS`.
fn time_ns(f: &Fmt, p: &[u8]) -> Option<i64> {
    let us = f.value(p, "SampleUS").or_else(|| f.value(p, "TimeUS"))?;
    Some((us * 1000.0) as i64)
}

/// The types of a log that hold IMU or magnetometer data, per instance.
pub fn list<R: Read>(src: R) -> Result<Vec<Topic>, LogError> {
    let mut found: BTreeMap<(&'static str, u32), Topic> = BTreeMap::new();
    let mut on = |f: &Fmt, p: &[u8], _at: u64| {
        let Some((c, inst)) = kind(f, p) else { return };
        let t = found.entry((base_name(c), inst)).or_insert_with(|| Topic {
            name: base_name(c).to_string(),
            instance: Some(inst),
            type_name: f.name.clone(),
            carries: c,
            count: 0,
            span_ns: None,
            device_id: None,
            corrected: true,
            has_temperature: f.has("T"),
        });
        t.count += 1;
        if let Some(ns) = time_ns(f, p) {
            t.span_ns = Some(t.span_ns.map_or((ns, ns), |(a, b)| (a.min(ns), b.max(ns))));
        }
    };
    scan(src, &mut on)?;
    Ok(found.into_values().collect())
}

fn names(topics: &[Topic], pred: impl Fn(&Topic) -> bool) -> Vec<String> {
    topics
        .iter()
        .filter(|t| pred(t))
        .map(|t| format!("{} ({} messages)", t.id(), t.count))
        .collect()
}

/// The IMU (or ACC with GYR) instance asked for, else the busiest ([`super::busiest`]); the
/// `MAG` asked for, else the first.
fn pick(
    topics: &[Topic],
    choice: &Choice,
) -> Result<(Topic, Option<Topic>, Option<Topic>), LogError> {
    let imu_like = |t: &Topic| matches!(t.carries, Carries::Imu | Carries::Accel);
    let find = |name: &str, inst: u32| {
        topics
            .iter()
            .find(|t| t.name == name && t.instance == Some(inst))
            .cloned()
    };
    let (name, inst) = match &choice.topic {
        Some(spec) => {
            let (n, i) = super::split_instance(spec);
            (n.to_ascii_uppercase(), i.or(choice.instance).unwrap_or(0))
        }
        // The busiest IMU source (of the instance asked for), else `IMU:N` to name in the refusal.
        None => {
            let at = |t: &Topic| choice.instance.is_none_or(|i| t.instance == Some(i));
            match super::busiest(topics, at) {
                Some(t) => (t.name.clone(), t.instance.unwrap_or(0)),
                None => ("IMU".to_string(), choice.instance.unwrap_or(0)),
            }
        }
    };
    let asked = choice
        .topic
        .clone()
        .unwrap_or_else(|| format!("IMU:{inst}"));
    let imu = find(&name, inst).filter(imu_like).ok_or_else(|| {
        if choice.topic.is_none() && !topics.iter().any(imu_like) {
            LogError::NoImu {
                found: names(topics, |_| true),
            }
        } else {
            LogError::NoSuchTopic {
                what: "IMU",
                asked: asked.clone(),
                found: names(topics, imu_like),
            }
        }
    })?;
    let gyro = if imu.carries == Carries::Accel {
        Some(find("GYR", inst).ok_or_else(|| LogError::NoSuchTopic {
            what: "gyroscope",
            asked: format!("GYR:{inst}"),
            found: names(topics, |t| t.carries == Carries::Gyro),
        })?)
    } else {
        None
    };
    let mag = match &choice.mag_topic {
        Some(spec) => {
            let (n, i) = super::split_instance(spec);
            Some(
                find(&n.to_ascii_uppercase(), i.unwrap_or(0))
                    .filter(|t| t.carries == Carries::Mag)
                    .ok_or_else(|| LogError::NoSuchTopic {
                        what: "magnetometer",
                        asked: spec.clone(),
                        found: names(topics, |t| t.carries == Carries::Mag),
                    })?,
            )
        }
        None => topics.iter().find(|t| t.carries == Carries::Mag).cloned(),
    };
    Ok((imu, gyro, mag))
}

/// Read a DataFlash file into a recording.
pub fn read(path: &Path, choice: &Choice) -> Result<LogRecording, LogError> {
    let open = || std::fs::File::open(path).map(|f| std::io::BufReader::with_capacity(1 << 20, f));
    read_with(open, choice)
}

/// Read a DataFlash log held in memory (the fuzz tests' way in).
pub fn read_bytes(bytes: &[u8], choice: &Choice) -> Result<LogRecording, LogError> {
    read_with(|| Ok(bytes), choice)
}

fn read_with<R: Read>(
    open: impl Fn() -> std::io::Result<R>,
    choice: &Choice,
) -> Result<LogRecording, LogError> {
    let topics = list(open()?)?;
    let (imu, gyro, mag) = pick(&topics, choice)?;
    let mut s = Streams {
        at_word: "byte",
        ..Default::default()
    };
    let is = |t: &Option<Topic>, c: Carries, inst: u32| {
        t.as_ref()
            .is_some_and(|t| t.carries == c && t.instance == Some(inst))
    };
    let mut src = crate::io::sha::HashingReader::new(open()?);
    let mut on = |f: &Fmt, p: &[u8], at: u64| {
        let Some((c, inst)) = kind(f, p) else { return };
        let t = time_ns(f, p);
        let v = |pre: &str| -> Option<[f64; 3]> {
            Some([
                f.value(p, &format!("{pre}X"))?,
                f.value(p, &format!("{pre}Y"))?,
                f.value(p, &format!("{pre}Z"))?,
            ])
        };
        if c == imu.carries && Some(inst) == imu.instance {
            let acc = v("Acc");
            let gyr = if c == Carries::Imu {
                v("Gyr").map(Some)
            } else {
                Some(None)
            };
            match (t, acc, gyr) {
                (Some(t_ns), Some(accel), Some(gyro)) => s.rows.push(Row {
                    t_ns,
                    accel,
                    gyro,
                    temp_c: f.value(p, "T").map_or(f32::NAN, |x| x as f32),
                    at,
                }),
                _ => s.skip(format!("{} at byte {at}: a field missing", f.name)),
            }
        } else if is(&gyro, c, inst) {
            if let (Some(t_ns), Some(v)) = (t, v("Gyr")) {
                s.gyro.push(Point { t_ns, v });
            }
        } else if is(&mag, c, inst) {
            if let (Some(t_ns), Some(v)) = (t, v("Mag")) {
                // milligauss → µT.
                s.mag.push(Point {
                    t_ns,
                    v: v.map(|m| m * 0.1),
                });
            }
        }
    };
    let scanned = scan(&mut src, &mut on)?;
    let mut notes = scan_notes(&scanned);
    let (mut recording, t0_ns, more) = super::join::join(s, &imu.id())?;
    recording.sha256 = Some(src.finish());
    notes.extend(more);
    let mut used = vec![imu];
    used.extend(gyro);
    used.extend(mag);
    Ok(LogRecording {
        recording,
        format: LogFormat::Dataflash,
        topics: used,
        corrected: true,
        t0_ns,
        notes,
    })
}

/// The offsets and scales the board applied, by the log's parameters.
fn applied(params: &BTreeMap<String, f64>) -> String {
    let groups: Vec<String> = [
        "INS_ACCOFFS",
        "INS_ACCSCAL",
        "INS_GYROFFS",
        "COMPASS_OFS",
        "COMPASS_DIA",
        "COMPASS_ODI",
    ]
    .iter()
    .filter_map(|g| {
        let xyz: Vec<f64> = ["_X", "_Y", "_Z"]
            .iter()
            .filter_map(|a| params.get(&format!("{g}{a}")).copied())
            .collect();
        (xyz.len() == 3).then(|| format!("{g} ({:.6}, {:.6}, {:.6})", xyz[0], xyz[1], xyz[2]))
    })
    .collect();
    if groups.is_empty() {
        "the log holds none of its calibration parameters".into()
    } else {
        format!("the log's parameters: {}", groups.join(", "))
    }
}

fn scan_notes(s: &Scanned) -> Vec<String> {
    let mut notes = vec![format!(
        "warning: ArduPilot logs its sensors after the board's own calibration and rotation: a calibration fitted on them is on top of the one the board holds ({})",
        applied(&s.params)
    )];
    if let Some(at) = s.truncated {
        notes.push(format!("warning: the log ends inside a message at byte {at}: a log cut short; everything before it is read"));
    }
    if s.resyncs.0 > 0 {
        notes.push(format!(
            "warning: {} byte(s) that make no whole message were skipped in {} place(s), the first at byte {}",
            s.resyncs.1,
            s.resyncs.0,
            s.resyncs.2.unwrap_or(0)
        ));
    }
    if s.bad_formats.0 > 0 {
        notes.push(format!(
            "warning: {} FMT message(s) do not parse (the first at byte {}): their messages are skipped",
            s.bad_formats.0,
            s.bad_formats.1.unwrap_or(0)
        ));
    }
    notes
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An FMT message laid out by hand from the documentation.
    fn fmt(ty: u8, len: u8, name: &str, format: &str, cols: &str) -> Vec<u8> {
        let mut m = vec![0xA3, 0x95, FMT_TYPE, ty, len];
        let pad = |s: &str, n: usize| {
            let mut b = s.as_bytes().to_vec();
            b.resize(n, 0);
            b
        };
        m.extend(pad(name, 4));
        m.extend(pad(format, 16));
        m.extend(pad(cols, 64));
        m
    }

    /// IMU instance 0 with 3 messages, instance 1 with 6 over the same span (by hand).
    fn two_imus() -> Vec<u8> {
        let mut log = fmt(128, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
        log.extend(fmt(
            200,
            3 + 8 + 1 + 24 + 4,
            "IMU",
            "QBfffffff",
            "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,T",
        ));
        for (inst, n, step) in [(0u8, 3u64, 5000u64), (1, 6, 2000)] {
            for k in 0..n {
                log.extend([0xA3, 0x95, 200]);
                log.extend((1_000_000 + k * step).to_le_bytes());
                log.push(inst);
                for v in [0.01f32, 0.02, 0.03, 0.1, 0.2, -9.8, 31.5] {
                    log.extend(v.to_le_bytes());
                }
            }
        }
        log
    }

    #[test]
    fn without_a_topic_the_busiest_imu_instance_is_read() {
        let log = two_imus();
        let rec = read_bytes(&log, &Choice::default()).unwrap();
        assert_eq!(rec.topics[0].id(), "IMU:1");
        assert_eq!(rec.recording.samples.len(), 6);
        // --instance still chooses.
        let zero = Choice {
            instance: Some(0),
            ..Choice::default()
        };
        assert_eq!(read_bytes(&log, &zero).unwrap().recording.samples.len(), 3);
    }

    #[test]
    fn an_imu_message_reads_through_its_fmt_and_garbage_is_skipped_and_said() {
        let mut log = fmt(128, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
        log.extend(fmt(
            200,
            3 + 8 + 1 + 24 + 4,
            "IMU",
            "QBfffffff",
            "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,T",
        ));
        for k in 0..3u64 {
            log.extend([0xA3, 0x95, 200]);
            log.extend((1_000_000 + k * 2500).to_le_bytes());
            log.push(0);
            for v in [0.01f32, 0.02, 0.03, 0.1, 0.2, -9.8, 31.5] {
                log.extend(v.to_le_bytes());
            }
            if k == 0 {
                log.extend([0x00, 0xA3, 0x11]);
            }
        }
        let rec = read_bytes(&log, &Choice::default()).unwrap();
        // The message the garbage follows is not known whole: it goes with the garbage.
        assert_eq!(rec.recording.samples.len(), 2);
        let s = rec.recording.samples.reading(1);
        assert!((s.t_s - 0.0025).abs() < 1e-12);
        assert_eq!(
            (s.accel.z, s.gyro.x, s.temp_c),
            (-9.8f32 as f64, 0.01f32 as f64, 31.5)
        );
        assert!(rec.corrected);
        assert!(
            rec.notes
                .iter()
                .any(|n| n
                    .contains("43 byte(s) that make no whole message were skipped in 1 place(s)")),
            "{:?}",
            rec.notes
        );
    }
}
