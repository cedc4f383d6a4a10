//! ROS 1 bags, format 2.0 (wiki.ros.org *Bags/Format/2.0*; ros_comm's `tools/rosbag/FORMATS`),
//! read as a stream a record at a time.
//!
//! A bag is `#ROSBAG V2.0\n` and then records, each `<header_len><header><data_len><data>`
//! (lengths little-endian `u32`); a header is `<len>name=value` fields, one of them `op`. The
//! messages are in *chunks* (`op=5`, `compression=none|bz2|lz4`, `size=` its bytes uncompressed)
//! holding *connections* (`op=7`: `conn`, `topic`; the data is fields again: `type`, `md5sum`,
//! `message_definition`) and *message data* (`op=2`: `conn`, `time` as `u32` seconds and
//! nanoseconds; the data is the message in ROS 1 serialization). The index records after the
//! chunks (`op=4`, `op=6`, and the connections again) are not needed to read it front to back,
//! so a bag cut short, or one still being recorded (`index_pos=0`), reads to where it stops.
//!
//! ROS 1 serialization is little-endian and packed: `std_msgs/Header` is `uint32 seq`, `time
//! stamp` (`uint32 secs, uint32 nsecs`), `string frame_id` (`uint32` length, bytes);
//! `sensor_msgs/Imu` then `Quaternion orientation`, `float64[9]`, `Vector3 angular_velocity`,
//! `float64[9]`, `Vector3 linear_acceleration`, `float64[9]`; `sensor_msgs/MagneticField` the
//! header, `Vector3 magnetic_field` (tesla), `float64[9]`.

use super::cdr::{CdrError, Stamped};
use super::declared::{Declared, OnMessage, ROS1_ENCODING};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

/// The first line of a ROS 1 bag of format 2.0.
pub const MAGIC: &[u8; 13] = b"#ROSBAG V2.0\n";
/// The encoding a ROS 1 bag's topics are declared with (ROS 1 serialization).
pub const ENCODING: &str = ROS1_ENCODING;
/// The largest record header read: a corrupt length is refused rather than allocated (a
/// connection's header with its message definition is a few kB).
const HEADER_LIMIT: usize = 16 << 20;
/// The largest record data, and chunk uncompressed, read (rosbag's chunks are 768 kB).
const DATA_LIMIT: usize = 256 << 20;

const OP_MSG_DATA: u8 = 0x02;
const OP_CHUNK: u8 = 0x05;
const OP_CONNECTION: u8 = 0x07;

/// Why a file could not be read as a ROS 1 bag at all.
#[derive(Debug, thiserror::Error)]
pub enum Ros1Error {
    /// It does not start with `#ROSBAG V2.0`.
    #[error("{0}: not a ROS 1 bag of format 2.0 (it does not start with '#ROSBAG V2.0'; an older ROS 1 bag: rewrite it with ROS 1's rosbag tools, which write 2.0)")]
    NotABag(PathBuf),
    /// The file could not be read.
    #[error("{path}: {err}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The system's words.
        err: std::io::Error,
    },
}

/// A record header's fields memscal uses.
#[derive(Default)]
struct Header<'a> {
    op: Option<u8>,
    conn: Option<u32>,
    time_ns: Option<i64>,
    topic: Option<&'a [u8]>,
    type_name: Option<&'a [u8]>,
    compression: Option<&'a [u8]>,
    size: Option<u32>,
}

fn le_u32(v: &[u8]) -> Option<u32> {
    Some(u32::from_le_bytes(v.try_into().ok()?))
}

/// The `name=value` fields of `h`, or what is wrong with them.
fn fields(h: &[u8]) -> Result<Header<'_>, String> {
    let mut out = Header::default();
    let mut at = 0usize;
    while at < h.len() {
        let len = h
            .get(at..at + 4)
            .and_then(le_u32)
            .ok_or_else(|| format!("a field length cut at header byte {at}"))?
            as usize;
        let f = h
            .get(at + 4..)
            .and_then(|r| r.get(..len))
            .ok_or_else(|| format!("a field of {len} bytes at header byte {at} runs past it"))?;
        let eq = f
            .iter()
            .position(|&c| c == b'=')
            .ok_or_else(|| format!("a field with no '=' at header byte {at}"))?;
        let (name, value) = (&f[..eq], &f[eq + 1..]);
        match name {
            b"op" => out.op = value.first().copied(),
            b"conn" => out.conn = le_u32(value),
            b"time" if value.len() == 8 => {
                let (s, ns) = (le_u32(&value[..4]), le_u32(&value[4..]));
                out.time_ns = s
                    .zip(ns)
                    .map(|(s, ns)| s as i64 * 1_000_000_000 + ns as i64);
            }
            b"topic" => out.topic = Some(value),
            b"type" => out.type_name = Some(value),
            b"compression" => out.compression = Some(value),
            b"size" => out.size = le_u32(value),
            _ => {}
        }
        at += 4 + len;
    }
    Ok(out)
}

/// The reader's state: the connections declared so far, the messages counted, what to say.
struct Bag<'a, 'b> {
    connections: BTreeMap<u32, Declared>,
    count: u64,
    undeclared: u64,
    notes: Vec<String>,
    on: &'a mut OnMessage<'b>,
}

impl Bag<'_, '_> {
    /// A connection record: its header `h` and its data (fields again).
    fn connection(&mut self, h: &Header, data: &[u8], at: u64) {
        let inner = fields(data).unwrap_or_default();
        let (Some(conn), Some(topic)) = (h.conn, h.topic.or(inner.topic)) else {
            self.notes.push(format!(
                "a connection record at byte {at} names no connection or topic: skipped"
            ));
            return;
        };
        let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
        self.connections.entry(conn).or_insert(Declared {
            name: text(topic),
            type_name: inner.type_name.map(text).unwrap_or_default(),
            encoding: ENCODING.into(),
        });
    }

    /// A message data record.
    fn message(&mut self, h: &Header, data: &[u8]) {
        self.count += 1;
        match h.conn.and_then(|c| self.connections.get(&c)) {
            Some(d) => (self.on)(d, h.time_ns.unwrap_or(0), data, self.count),
            None => self.undeclared += 1,
        }
    }

    /// A chunk, connection or message record of the file's top level (`whole`: not cut short).
    fn record(&mut self, h: &Header, data: &[u8], whole: bool, at: u64) {
        match h.op {
            Some(OP_CHUNK) => {
                let kind = h.compression.unwrap_or(b"none");
                if kind == b"none" {
                    // A chunk cut short (or still being written) holds whole records up to the cut.
                    self.chunk_records(data, at);
                } else if whole {
                    match uncompress(kind, data, h.size) {
                        Ok(plain) => self.chunk_records(&plain, at),
                        Err(why) => self.notes.push(format!(
                            "the chunk at byte {at}: {why}: its messages skipped"
                        )),
                    }
                }
            }
            Some(OP_CONNECTION) if whole => self.connection(h, data, at),
            Some(OP_MSG_DATA) if whole => self.message(h, data),
            _ => {}
        }
    }

    /// The records inside a chunk's (uncompressed) data; `at` is the chunk's byte in the file.
    fn chunk_records(&mut self, data: &[u8], at: u64) {
        let mut pos = 0usize;
        while pos < data.len() {
            let Some((h, d, next)) = inner_record(data, pos) else {
                self.notes.push(format!(
                    "the chunk at byte {at}: a record at byte {pos} of its data is cut or does not parse: the rest of the chunk ({} bytes) skipped",
                    data.len() - pos
                ));
                return;
            };
            match h.op {
                Some(OP_CONNECTION) => self.connection(&h, d, at),
                Some(OP_MSG_DATA) => self.message(&h, d),
                _ => {}
            }
            pos = next;
        }
    }
}

/// The record of `data` at `pos`: its header, its data and where the next starts.
fn inner_record(data: &[u8], pos: usize) -> Option<(Header<'_>, &[u8], usize)> {
    let hl = le_u32(data.get(pos..pos.checked_add(4)?)?)? as usize;
    let hs = pos + 4;
    let h = data.get(hs..hs.checked_add(hl)?)?;
    let dl_at = hs + hl;
    let dl = le_u32(data.get(dl_at..dl_at + 4)?)? as usize;
    let ds = dl_at + 4;
    let d = data.get(ds..ds.checked_add(dl)?)?;
    Some((fields(h).ok()?, d, ds + dl))
}

/// A byte source that knows its offset.
struct Src<R> {
    r: R,
    pos: u64,
}

impl<R: Read> Src<R> {
    /// Up to `n` bytes into `buf` (cleared first): how many there were before the end.
    fn take(&mut self, n: usize, buf: &mut Vec<u8>) -> std::io::Result<usize> {
        buf.clear();
        let got = (&mut self.r).take(n as u64).read_to_end(buf)?;
        self.pos += got as u64;
        Ok(got)
    }

    /// A little-endian `u32`, `None` at the end (and how many bytes of it there were).
    fn u32(&mut self, buf: &mut Vec<u8>) -> std::io::Result<Result<u32, usize>> {
        let got = self.take(4, buf)?;
        Ok(if got == 4 {
            Ok(u32::from_le_bytes([buf[0], buf[1], buf[2], buf[3]]))
        } else {
            Err(got)
        })
    }

    /// Skip `n` bytes: how many there were.
    fn skip(&mut self, n: u64) -> std::io::Result<u64> {
        let got = std::io::copy(&mut (&mut self.r).take(n), &mut std::io::sink())?;
        self.pos += got;
        Ok(got)
    }
}

/// A chunk's data uncompressed (at most `DATA_LIMIT` bytes), or why not.
fn uncompress(kind: &[u8], data: &[u8], size: Option<u32>) -> Result<Vec<u8>, String> {
    let limit = size.map_or(DATA_LIMIT, |s| (s as usize).min(DATA_LIMIT)) as u64;
    let mut out = Vec::with_capacity(limit.min(16 << 20) as usize);
    let res = match kind {
        b"bz2" => bzip2::read::BzDecoder::new(data)
            .take(limit)
            .read_to_end(&mut out),
        b"lz4" => lz4_flex::frame::FrameDecoder::new(data)
            .take(limit)
            .read_to_end(&mut out),
        other => {
            return Err(format!(
                "its compression '{}' is none memscal reads (none, bz2, lz4)",
                String::from_utf8_lossy(other)
            ))
        }
    };
    res.map_err(|e| {
        format!(
            "its {} data does not uncompress ({e})",
            String::from_utf8_lossy(kind)
        )
    })?;
    Ok(out)
}

/// Every message of the ROS 1 bag `src` (named `path` in messages) to `on`, in the bag's order:
/// the topics it declares, and what to tell the operator (records skipped, where it stopped).
pub fn visit<R: Read>(
    src: R,
    path: &Path,
    on: &mut OnMessage,
) -> Result<(Vec<Declared>, Vec<String>), Ros1Error> {
    let io = |err| Ros1Error::Io {
        path: path.to_path_buf(),
        err,
    };
    let mut src = Src { r: src, pos: 0 };
    let mut buf = Vec::new();
    if src.take(MAGIC.len(), &mut buf).map_err(io)? < MAGIC.len() || buf[..] != MAGIC[..] {
        return Err(Ros1Error::NotABag(path.to_path_buf()));
    }
    let mut bag = Bag {
        connections: BTreeMap::new(),
        count: 0,
        undeclared: 0,
        notes: Vec::new(),
        on,
    };
    let (mut head, mut data) = (Vec::new(), Vec::new());
    loop {
        let at = src.pos;
        let cut = |what: &str| {
            format!("it stops inside the {what} of the record at byte {at} (a bag cut short): what came before is read")
        };
        let hl = match src.u32(&mut buf).map_err(io)? {
            Ok(n) => n as usize,
            Err(0) => break,
            Err(_) => {
                bag.notes.push(cut("header length"));
                break;
            }
        };
        if hl > HEADER_LIMIT {
            bag.notes.push(format!("the record at byte {at} has a header of {hl} bytes (over {} MiB: not a bag's): not read past it", HEADER_LIMIT >> 20));
            break;
        }
        if src.take(hl, &mut head).map_err(io)? < hl {
            bag.notes.push(cut("header"));
            break;
        }
        let h = match fields(&head) {
            Ok(h) => h,
            Err(why) => {
                bag.notes.push(format!(
                    "the record at byte {at} has a header that does not parse ({why}): not read past it"
                ));
                break;
            }
        };
        let dl = match src.u32(&mut buf).map_err(io)? {
            Ok(n) => n as usize,
            Err(_) => {
                bag.notes.push(cut("data length"));
                break;
            }
        };
        let wanted = matches!(h.op, Some(OP_CHUNK | OP_CONNECTION | OP_MSG_DATA));
        if !wanted {
            if (src.skip(dl as u64).map_err(io)?) < dl as u64 {
                bag.notes.push(cut("data"));
                break;
            }
            continue;
        }
        if dl > DATA_LIMIT {
            bag.notes.push(format!("the record at byte {at} has {dl} bytes of data (over {} MiB: not a bag's): not read past it", DATA_LIMIT >> 20));
            break;
        }
        let got = src.take(dl, &mut data).map_err(io)?;
        let whole = got == dl;
        bag.record(&h, &data, whole, at);
        if !whole {
            bag.notes.push(cut("data"));
            break;
        }
    }
    if bag.undeclared > 0 {
        bag.notes.push(format!(
            "{} message(s) of connections the bag never declares were skipped",
            bag.undeclared
        ));
    }
    Ok((bag.connections.into_values().collect(), bag.notes))
}

/// A cursor over a ROS 1 message's bytes.
struct Cursor<'a> {
    b: &'a [u8],
    pos: usize,
}

impl Cursor<'_> {
    fn take<const K: usize>(&mut self, field: &'static str) -> Result<[u8; K], CdrError> {
        let bytes = self.b.get(self.pos..self.pos + K).ok_or(CdrError::Short {
            len: self.b.len(),
            field,
        })?;
        self.pos += K;
        let mut out = [0u8; K];
        out.copy_from_slice(bytes);
        Ok(out)
    }

    fn u32(&mut self, field: &'static str) -> Result<u32, CdrError> {
        self.take::<4>(field).map(u32::from_le_bytes)
    }

    fn vec3(&mut self, field: &'static str) -> Result<[f64; 3], CdrError> {
        let mut v = [0.0; 3];
        for x in &mut v {
            *x = f64::from_le_bytes(self.take::<8>(field)?);
        }
        Ok(v)
    }

    fn skip(&mut self, n: usize, field: &'static str) -> Result<(), CdrError> {
        self.pos = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.b.len())
            .ok_or(CdrError::Short {
                len: self.b.len(),
                field,
            })?;
        Ok(())
    }
}

/// The cursor after a message's `std_msgs/Header`, and its stamp, ns.
fn header(b: &[u8]) -> Result<(Cursor<'_>, i64), CdrError> {
    let mut c = Cursor { b, pos: 0 };
    c.u32("header.seq")?;
    let secs = c.u32("header.stamp.secs")?;
    let nsecs = c.u32("header.stamp.nsecs")?;
    let n = c.u32("header.frame_id")? as usize;
    c.skip(n, "header.frame_id")?;
    Ok((c, secs as i64 * 1_000_000_000 + nsecs as i64))
}

/// `sensor_msgs/Imu`: the stamp, the angular velocity (rad/s) and the linear acceleration (m/s²).
pub fn imu(b: &[u8]) -> Result<Stamped<2>, CdrError> {
    let (mut c, stamp_ns) = header(b)?;
    c.skip((4 + 9) * 8, "orientation")?;
    let gyro = c.vec3("angular_velocity")?;
    c.skip(9 * 8, "angular_velocity_covariance")?;
    let accel = c.vec3("linear_acceleration")?;
    Ok(Stamped {
        stamp_ns,
        v: [gyro, accel],
    })
}

/// `sensor_msgs/MagneticField`: the stamp and the field, tesla.
pub fn magnetic_field(b: &[u8]) -> Result<Stamped<1>, CdrError> {
    let (mut c, stamp_ns) = header(b)?;
    let field = c.vec3("magnetic_field")?;
    Ok(Stamped {
        stamp_ns,
        v: [field],
    })
}

/// Only the header's stamp, ns (for listing a topic's span).
pub fn stamp(b: &[u8]) -> Result<i64, CdrError> {
    header(b).map(|h| h.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(name: &str, v: &[u8]) -> Vec<u8> {
        let mut f = ((name.len() + 1 + v.len()) as u32).to_le_bytes().to_vec();
        f.extend(name.as_bytes());
        f.push(b'=');
        f.extend(v);
        f
    }

    fn record(header: &[Vec<u8>], data: &[u8]) -> Vec<u8> {
        let h: Vec<u8> = header.concat();
        let mut r = (h.len() as u32).to_le_bytes().to_vec();
        r.extend(h);
        r.extend((data.len() as u32).to_le_bytes());
        r.extend(data);
        r
    }

    /// A bag written from the format's description by hand: one uncompressed chunk with a
    /// connection and two `Imu` messages, then the second message's chunk cut.
    #[test]
    fn a_hand_made_bag_reads_its_messages_and_names_the_cut() {
        let conn = record(
            &[
                field("op", &[OP_CONNECTION]),
                field("conn", &7u32.to_le_bytes()),
                field("topic", b"/imu"),
            ],
            &[field("topic", b"/imu"), field("type", b"sensor_msgs/Imu")].concat(),
        );
        let mut msg = Vec::new();
        msg.extend(1u32.to_le_bytes()); // seq
        msg.extend(12u32.to_le_bytes());
        msg.extend(500u32.to_le_bytes());
        msg.extend(3u32.to_le_bytes());
        msg.extend(b"imu");
        msg.extend([0u8; 13 * 8]);
        for v in [0.1f64, 0.2, 0.3] {
            msg.extend(v.to_le_bytes());
        }
        msg.extend([0u8; 9 * 8]);
        for v in [1.0f64, 2.0, 9.8] {
            msg.extend(v.to_le_bytes());
        }
        msg.extend([0u8; 9 * 8]);
        let mut time = 12u32.to_le_bytes().to_vec();
        time.extend(900u32.to_le_bytes());
        let m = record(
            &[
                field("op", &[OP_MSG_DATA]),
                field("conn", &7u32.to_le_bytes()),
                field("time", &time),
            ],
            &msg,
        );
        let inner = [conn, m.clone()].concat();
        let chunk = record(
            &[
                field("op", &[OP_CHUNK]),
                field("compression", b"none"),
                field("size", &(inner.len() as u32).to_le_bytes()),
            ],
            &inner,
        );
        let mut bag = MAGIC.to_vec();
        bag.extend(&chunk);
        bag.extend(&chunk[..chunk.len() - 10]);
        let mut got = Vec::new();
        let (declared, notes) = visit(&bag[..], Path::new("t.bag"), &mut |d, t, b, n| {
            got.push((d.name.clone(), t, imu(b).unwrap(), n));
        })
        .unwrap();
        assert_eq!(declared.len(), 1);
        assert_eq!(declared[0].type_name, "sensor_msgs/Imu");
        // The cut chunk's whole connection is read, its cut message is not.
        assert_eq!(got.len(), 1, "{notes:?}");
        let (name, t, s, n) = &got[0];
        assert_eq!((name.as_str(), *t, *n), ("/imu", 12_000_000_900, 1));
        assert_eq!(s.stamp_ns, 12_000_000_500);
        assert_eq!(s.v, [[0.1, 0.2, 0.3], [1.0, 2.0, 9.8]]);
        let second = MAGIC.len() + chunk.len();
        assert!(
            notes
                .iter()
                .any(|n| n.contains(&format!("the chunk at byte {second}: a record at byte")))
                && notes
                    .iter()
                    .any(|n| n.contains(&format!("the data of the record at byte {second}"))),
            "{notes:?}"
        );
    }
}
