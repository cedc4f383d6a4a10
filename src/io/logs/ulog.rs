//! PX4's ULog, read from its documented layout (docs.px4.io, "ULog File Format"): a 16-byte
//! header, then messages of `u16 size, u8 type, payload`. Format messages (`F`) define each
//! topic's fields; `A` subscribes a topic instance to a message id; `D` carries one sample.
//!
//! The reader streams: one message is held at a time. What it cannot read it names by file
//! offset and goes on: an unknown message type after a sync marker is skipped to the next one,
//! a message cut by the end of the file ends the read (a flight cut short), appended data
//! (the `B` message's offsets) is read where it starts, as PX4's own tools do.

use super::bytes::{Le, Window};
use std::collections::HashMap;
use std::io::Read;

/// The first seven bytes of every ULog file.
pub const MAGIC: &[u8; 7] = b"ULog\x01\x12\x35";
/// The sync marker's payload (`S` messages): where a reader picks up after corruption.
const SYNC: [u8; 8] = [0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12];
/// Nested message types deeper than this are a corrupt format, not a message.
const MAX_DEPTH: usize = 8;

/// A field's primitive type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Prim {
    /// `int8_t`, `uint8_t`, `bool`, `char`.
    I8,
    /// `uint8_t`, `bool`, `char`.
    U8,
    /// `int16_t`.
    I16,
    /// `uint16_t`.
    U16,
    /// `int32_t`.
    I32,
    /// `uint32_t`.
    U32,
    /// `int64_t`.
    I64,
    /// `uint64_t`.
    U64,
    /// `float`.
    F32,
    /// `double`.
    F64,
}

impl Prim {
    fn of(name: &str) -> Option<Prim> {
        Some(match name {
            "int8_t" => Prim::I8,
            "uint8_t" | "bool" | "char" => Prim::U8,
            "int16_t" => Prim::I16,
            "uint16_t" => Prim::U16,
            "int32_t" => Prim::I32,
            "uint32_t" => Prim::U32,
            "int64_t" => Prim::I64,
            "uint64_t" => Prim::U64,
            "float" => Prim::F32,
            "double" => Prim::F64,
            _ => return None,
        })
    }

    /// Its size, bytes.
    pub fn size(self) -> usize {
        match self {
            Prim::I8 | Prim::U8 => 1,
            Prim::I16 | Prim::U16 => 2,
            Prim::I32 | Prim::U32 | Prim::F32 => 4,
            Prim::I64 | Prim::U64 | Prim::F64 => 8,
        }
    }
}

/// One field of a format as written: its type's name, array length, name.
#[derive(Clone, Debug)]
struct FieldDef {
    ty: String,
    count: usize,
    name: String,
}

/// Where a top-level field of a topic lies in its data messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Slot {
    /// Offset in the sample (after the message id), bytes.
    pub offset: usize,
    /// Its type, `None` for a nested message.
    pub prim: Option<Prim>,
    /// Elements (1 for a scalar).
    pub count: usize,
}

/// A topic's layout: its top-level fields by name, and its size.
#[derive(Clone, Debug, Default)]
pub struct Layout {
    fields: HashMap<String, Slot>,
    /// The sample's size, bytes (trailing padding may be missing from a message).
    pub size: usize,
}

impl Layout {
    /// The field `name`, if the topic has it.
    pub fn slot(&self, name: &str) -> Option<Slot> {
        self.fields.get(name).copied()
    }

    /// The number at element `k` of `slot` in `sample`, as f64 (`None` past the message's end).
    pub fn number(sample: &[u8], slot: Slot, k: usize) -> Option<f64> {
        let p = slot.prim?;
        if k >= slot.count {
            return None;
        }
        let at = slot.offset + k * p.size();
        Some(match p {
            Prim::I8 => sample.u8_at(at)? as i8 as f64,
            Prim::U8 => sample.u8_at(at)? as f64,
            Prim::I16 => sample.u16_at(at)? as i16 as f64,
            Prim::U16 => sample.u16_at(at)? as f64,
            Prim::I32 => sample.u32_at(at)? as i32 as f64,
            Prim::U32 => sample.u32_at(at)? as f64,
            Prim::I64 => sample.u64_at(at)? as i64 as f64,
            Prim::U64 => sample.u64_at(at)? as f64,
            Prim::F32 => f32::from_bits(sample.u32_at(at)?) as f64,
            Prim::F64 => f64::from_bits(sample.u64_at(at)?),
        })
    }

    /// An integer field (a timestamp, a device id) exactly, `None` for a float or past the end.
    pub fn integer(sample: &[u8], slot: Slot) -> Option<i128> {
        let at = slot.offset;
        Some(match slot.prim? {
            Prim::I8 => sample.u8_at(at)? as i8 as i128,
            Prim::U8 => sample.u8_at(at)? as i128,
            Prim::I16 => sample.u16_at(at)? as i16 as i128,
            Prim::U16 => sample.u16_at(at)? as i128,
            Prim::I32 => sample.u32_at(at)? as i32 as i128,
            Prim::U32 => sample.u32_at(at)? as i128,
            Prim::I64 => sample.u64_at(at)? as i64 as i128,
            Prim::U64 => sample.u64_at(at)? as i128,
            Prim::F32 | Prim::F64 => return None,
        })
    }
}

/// A topic instance the log subscribed (an `A` message) with its resolved layout.
#[derive(Clone, Debug)]
pub struct Subscription {
    /// The topic (`sensor_accel`).
    pub name: String,
    /// Its instance (`multi_id`).
    pub instance: u8,
    /// Its fields, `None` when its format was missing or corrupt.
    pub layout: Option<std::sync::Arc<Layout>>,
}

/// What went wrong where, in a log that was read on past it.
#[derive(Clone, Debug, PartialEq)]
pub struct Flaw {
    /// The file offset of the message.
    pub offset: u64,
    /// What was wrong.
    pub what: String,
}

/// How a scan ended, and what it read past.
#[derive(Clone, Debug, Default)]
pub struct Scanned {
    /// Where the file ended inside a message (a flight cut short), and the bytes left.
    pub truncated: Option<(u64, usize)>,
    /// The first few flaws read past, and how many in all.
    pub flaws: Vec<Flaw>,
    /// All flaws.
    pub flaw_count: usize,
    /// Dropouts the logger wrote (`O` messages): how many and their total, ms.
    pub dropouts: (usize, u64),
    /// Parameters (`P` messages), last value of each.
    pub params: HashMap<String, f64>,
    /// Bytes read in all.
    pub bytes: u64,
}

impl Scanned {
    fn flaw(&mut self, offset: u64, what: String) {
        self.flaw_count += 1;
        if self.flaws.len() < 5 {
            self.flaws.push(Flaw { offset, what });
        }
    }
}

/// Why a ULog could not be read at all.
#[derive(Debug, thiserror::Error)]
pub enum UlogError {
    /// Reading the file failed.
    #[error("reading the log: {0}")]
    Io(#[from] std::io::Error),
    /// The first bytes are not ULog's.
    #[error("not a ULog file: its first bytes are not ULog's magic 'ULog' 01 12 35")]
    NotUlog,
}

/// Parse a format message's text `name:type field;type field;…`.
fn parse_format(text: &str) -> Option<(String, Vec<FieldDef>)> {
    let (name, rest) = text.split_once(':')?;
    let mut fields = Vec::new();
    for part in rest.split(';').filter(|p| !p.trim().is_empty()) {
        let (ty, fname) = part.trim().split_once(' ')?;
        let (ty, count) = match ty.split_once('[') {
            Some((t, n)) => (t, n.strip_suffix(']')?.parse::<usize>().ok()?),
            None => (ty, 1),
        };
        if count == 0 || count > 1 << 16 {
            return None;
        }
        fields.push(FieldDef {
            ty: ty.to_string(),
            count,
            name: fname.trim().to_string(),
        });
    }
    Some((name.to_string(), fields))
}

/// The size of format `name` (nested formats resolved), `None` when one is missing, corrupt or
/// nested too deep (a loop).
fn size_of(name: &str, formats: &HashMap<String, Vec<FieldDef>>, depth: usize) -> Option<usize> {
    if depth > MAX_DEPTH {
        return None;
    }
    let mut size = 0usize;
    for f in formats.get(name)? {
        let one = match Prim::of(&f.ty) {
            Some(p) => p.size(),
            None => size_of(&f.ty, formats, depth + 1)?,
        };
        size = size.checked_add(one.checked_mul(f.count)?)?;
    }
    Some(size)
}

/// The top-level layout of format `name`.
fn layout_of(name: &str, formats: &HashMap<String, Vec<FieldDef>>) -> Option<Layout> {
    let mut layout = Layout::default();
    for f in formats.get(name)? {
        let prim = Prim::of(&f.ty);
        let one = match prim {
            Some(p) => p.size(),
            None => size_of(&f.ty, formats, 1)?,
        };
        layout.fields.insert(
            f.name.clone(),
            Slot {
                offset: layout.size,
                prim,
                count: f.count,
            },
        );
        layout.size = layout.size.checked_add(one.checked_mul(f.count)?)?;
    }
    Some(layout)
}

/// The message types this reader knows (the others are skipped, or are corruption).
fn known(t: u8) -> bool {
    matches!(
        t,
        b'B' | b'F' | b'I' | b'M' | b'P' | b'Q' | b'A' | b'R' | b'D' | b'L' | b'C' | b'S' | b'O'
    )
}

/// The scan's state between messages.
struct State {
    formats: HashMap<String, Vec<FieldDef>>,
    subs: HashMap<u16, Subscription>,
    layouts: HashMap<String, std::sync::Arc<Layout>>,
    appended: Vec<u64>,
    seen_sync: bool,
    out: Scanned,
}

/// Read a ULog from `src`, calling `on_data(subscription, sample, offset)` for every data
/// message (the sample after its message id) of a topic `want(name)` accepts.
pub fn scan<R: Read>(
    src: R,
    want: &dyn Fn(&str) -> bool,
    on_data: &mut dyn FnMut(&Subscription, &[u8], u64),
) -> Result<(Scanned, R), UlogError> {
    let mut w = Window::new(src);
    match w.peek(16)? {
        Some(h) if h[..7] == MAGIC[..] => {}
        _ => return Err(UlogError::NotUlog),
    }
    w.consume(16)?;
    let mut st = State {
        formats: HashMap::new(),
        subs: HashMap::new(),
        layouts: HashMap::new(),
        appended: Vec::new(),
        seen_sync: false,
        out: Scanned::default(),
    };
    loop {
        let at = w.position();
        // Appended data: a message that would run past the next offset is cut; the rest
        // starts there.
        if let Some(&next) = st.appended.first() {
            let size = w.peek(3)?.and_then(|h| h.u16_at(0)).unwrap_or(0) as u64;
            if at + 3 + size > next {
                st.appended.remove(0);
                if !w.seek_to(next)? {
                    break;
                }
                continue;
            }
        }
        let Some(head) = w.peek(3)? else {
            if w.rest() > 0 {
                st.out.truncated = Some((at, w.rest()));
            }
            break;
        };
        let (size, kind) = (head.u16_at(0).unwrap_or(0) as usize, head[2]);
        let Some(msg) = w.peek(3 + size)? else {
            st.out.truncated = Some((at, w.rest()));
            break;
        };
        let payload = &msg[3..];
        if !known(kind) && st.seen_sync {
            st.out.flaw(
                at,
                format!("unknown message type 0x{kind:02x} ({size} bytes): skipped to the next sync marker"),
            );
            w.consume(1)?;
            if !find_sync(&mut w)? {
                break;
            }
            continue;
        }
        message(&mut st, kind, payload, at, want, on_data);
        w.consume(3 + size)?;
    }
    st.out.bytes = w.position();
    Ok((st.out, w.into_inner()))
}

/// Move to just after the next sync marker; whether there was one.
fn find_sync<R: Read>(w: &mut Window<R>) -> std::io::Result<bool> {
    loop {
        let Some(b) = w.peek(SYNC.len())? else {
            let rest = w.rest();
            w.consume(rest)?;
            return Ok(false);
        };
        if b == SYNC {
            w.consume(SYNC.len())?;
            return Ok(true);
        }
        w.consume(1)?;
    }
}

/// One whole message.
fn message(
    st: &mut State,
    kind: u8,
    p: &[u8],
    at: u64,
    want: &dyn Fn(&str) -> bool,
    on_data: &mut dyn FnMut(&Subscription, &[u8], u64),
) {
    match kind {
        b'B' => flags(st, p, at),
        b'F' => match std::str::from_utf8(p).ok().and_then(parse_format) {
            Some((name, fields)) => {
                st.layouts.remove(&name);
                st.formats.insert(name, fields);
            }
            None => st.out.flaw(
                at,
                "a format message that does not parse: its topic cannot be read".into(),
            ),
        },
        b'A' => subscribe(st, p, at),
        b'R' => {
            if let Some(id) = p.u16_at(0) {
                st.subs.remove(&id);
            }
        }
        b'D' => {
            let Some(id) = p.u16_at(0) else {
                st.out.flaw(at, "a data message shorter than its id".into());
                return;
            };
            if let Some(sub) = st.subs.get(&id) {
                if want(&sub.name) {
                    on_data(sub, &p[2..], at);
                }
            }
        }
        b'P' => param(st, p),
        b'O' => {
            st.out.dropouts.0 += 1;
            st.out.dropouts.1 += p.u16_at(0).unwrap_or(0) as u64;
        }
        b'S' => st.seen_sync |= p == SYNC,
        _ => {}
    }
}

/// The flag bits: appended data's offsets.
fn flags(st: &mut State, p: &[u8], at: u64) {
    let incompat = p.u8_at(8).unwrap_or(0);
    if incompat & 1 != 0 {
        st.appended = (0..3)
            .filter_map(|k| p.u64_at(16 + 8 * k))
            .filter(|&o| o > at)
            .collect();
        st.appended.sort_unstable();
    }
    if p.bytes_at(9, 7).is_some_and(|b| b.iter().any(|&x| x != 0)) {
        st.out.flaw(
            at,
            "the log sets incompatible flags this reader does not know: it is read as far as it goes"
                .into(),
        );
    }
}

/// An `A` message: instance `u8`, id `u16`, topic name.
fn subscribe(st: &mut State, p: &[u8], at: u64) {
    let (Some(instance), Some(id), Some(name)) = (
        p.u8_at(0),
        p.u16_at(1),
        p.get(3..).and_then(|b| std::str::from_utf8(b).ok()),
    ) else {
        st.out
            .flaw(at, "a subscription message that does not parse".into());
        return;
    };
    let layout = match st.layouts.get(name) {
        Some(l) => Some(l.clone()),
        None => layout_of(name, &st.formats).map(|l| {
            let l = std::sync::Arc::new(l);
            st.layouts.insert(name.to_string(), l.clone());
            l
        }),
    };
    if layout.is_none() {
        st.out.flaw(
            at,
            format!("topic {name} (instance {instance}) has no readable format: its samples are skipped"),
        );
    }
    st.subs.insert(
        id,
        Subscription {
            name: name.to_string(),
            instance,
            layout,
        },
    );
}

/// A `P` message: key length `u8`, `type name`, value.
fn param(st: &mut State, p: &[u8]) {
    let Some(n) = p.u8_at(0).map(usize::from) else {
        return;
    };
    let Some(key) = p.bytes_at(1, n).and_then(|b| std::str::from_utf8(b).ok()) else {
        return;
    };
    let Some((ty, name)) = key.split_once(' ') else {
        return;
    };
    let v = &p[1 + n..];
    let value = match ty {
        "float" => v.u32_at(0).map(|b| f32::from_bits(b) as f64),
        "int32_t" => v.u32_at(0).map(|b| b as i32 as f64),
        _ => None,
    };
    if let Some(value) = value {
        st.out.params.insert(name.to_string(), value);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_format_with_nested_arrays_and_padding_has_its_offsets() {
        let mut formats = HashMap::new();
        for text in [
            "inner:float[2] a;uint8_t b;",
            "outer:uint64_t timestamp;inner[3] n;uint8_t[3] _padding0;float x;",
        ] {
            let (name, fields) = parse_format(text).unwrap();
            formats.insert(name, fields);
        }
        let l = layout_of("outer", &formats).unwrap();
        assert_eq!(l.slot("n").unwrap().offset, 8);
        // 8 + 3 × 9 + 3.
        assert_eq!(l.slot("x").unwrap().offset, 38);
        assert_eq!(l.size, 42);
    }

    #[test]
    fn a_format_that_nests_itself_has_no_layout() {
        let mut formats = HashMap::new();
        let (name, fields) = parse_format("loop:uint64_t t;loop x;").unwrap();
        formats.insert(name, fields);
        assert!(layout_of("loop", &formats).is_none());
        assert!(parse_format("bad:float[x] y;").is_none());
        assert!(parse_format("no colon").is_none());
    }
}
