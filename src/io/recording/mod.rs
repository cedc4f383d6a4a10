//! Recordings: CSV with a header naming `t_s,ax,ay,az,gx,gy,gz` (optional `temp_c`, and
//! `table_dps`, the rate table's own rate about its spin axis in °/s), SI units.
//!
//! Columns may come in any order; `t` is accepted for `t_s`, and other columns are ignored.
//! A line that does not parse (wrong field count, NaN, a non-number, garbage bytes) is skipped,
//! counted and reported by line number: one bad line never costs the rest of a recording.

use super::limits::{quote, quote_str, strip_bom, too_long, Line, LineReader};
use super::sha::HashingReader;
use crate::calib::core::samples::{
    check_time, rate_from_time, Occurrences, Reading, Samples, TimeIssues, GAP_FACTOR,
};
use memo::Memo;
use nalgebra::Vector3;
use std::io::{BufRead, Write};

/// Fields split on the stack; a line with more goes to the heap.
const STACK_FIELDS: usize = 32;

/// A file at least this large is read in parallel chunks.
const PARALLEL_BYTES: u64 = 16 << 20;

/// A time stamp as written (`0.49`), or in exponent form when it is too large or too small to
/// read that way (a `1e308` is one number, not 309 digits).
fn seconds(t: f64) -> String {
    if t == 0.0 || (1e-3..1e9).contains(&t.abs()) {
        format!("{t}")
    } else {
        format!("{t:.6e}")
    }
}

/// How many skipped lines are kept verbatim in the report.
const KEEP_BAD_LINES: usize = 20;

/// The largest specific force any MEMS accelerometer reads, m/s² (about 1000 g): a value beyond
/// it is a corrupt field, not a reading.
pub const MAX_ACCEL_MPS2: f64 = 1.0e4;
/// The largest angular rate any MEMS gyroscope reads, rad/s (about 57 000 °/s).
pub const MAX_GYRO_RADS: f64 = 1.0e3;

/// A line that was skipped, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct BadLine {
    /// 1-based, counting the header.
    pub line: usize,
    /// Why it was skipped, quoting at most a few dozen characters of it.
    pub reason: String,
}

/// Samples read from a file, with what was skipped.
#[derive(Clone, Debug, Default)]
pub struct Recording {
    /// The samples, in file order, with the temperature and the field as columns when the file
    /// has them.
    pub samples: Samples,
    /// Whether the file had a time column.
    pub has_time: bool,
    /// Whether the file had a temperature column.
    pub has_temperature: bool,
    /// The first few skipped lines.
    pub bad_lines: Vec<BadLine>,
    /// All skipped lines.
    pub skipped: usize,
    /// `(sample, line)` wherever the line numbers of the samples stop running one apart (after
    /// a skipped or blank line): the line of any sample, without a number stored per sample.
    pub line_anchors: Vec<(usize, usize)>,
    /// The rate table's rate (°/s, NaN where a line leaves it empty), one per sample, when the
    /// file has a `table_dps` column: the reference of the oscillating-table method.
    pub table_dps: Option<Vec<f64>>,
    /// The SHA-256 of the file's bytes, hex, when the same read that parsed it computed it.
    pub sha256: Option<String>,
    /// Whether the file had the magnetometer's `mx,my,mz` columns.
    pub has_mag: bool,
    /// Whether it had them alone, without accelerometer or gyroscope columns (a mag-only
    /// recording: their readings are zero).
    pub mag_only: bool,
}

impl Recording {
    /// The sample rate: from the time column, else the one given.
    pub fn rate_hz(&self, given: Option<f64>) -> Option<f64> {
        let from_time = if self.has_time {
            rate_from_time(&self.samples)
        } else {
            None
        };
        from_time.or(given)
    }

    /// The file line of sample `k` (1-based, the header is line 1).
    pub fn line_of(&self, k: usize) -> usize {
        let i = self.line_anchors.partition_point(|a| a.0 <= k);
        match i.checked_sub(1).map(|i| self.line_anchors[i]) {
            Some((sample, line)) => line + (k - sample),
            None => k + 2,
        }
    }

    /// Note that sample `k` comes from `line`, when that breaks the run.
    pub fn note_line(&mut self, k: usize, line: usize) {
        if self.line_of(k) != line {
            self.line_anchors.push((k, line));
        }
    }

    /// Count a skipped line, keeping the first few.
    pub fn skip(&mut self, line: usize, reason: String) {
        self.skipped += 1;
        if self.bad_lines.len() < KEEP_BAD_LINES {
            self.bad_lines.push(BadLine { line, reason });
        }
    }

    /// A sentence on what was skipped, or `None` when nothing was.
    pub fn skipped_summary(&self) -> Option<String> {
        if self.skipped == 0 {
            return None;
        }
        let first: Vec<String> = self
            .bad_lines
            .iter()
            .take(5)
            .map(|b| format!("line {}: {}", b.line, b.reason))
            .collect();
        Some(format!(
            "{} malformed line(s) skipped ({}{})",
            self.skipped,
            first.join("; "),
            if self.skipped > 5 {
                format!("; and {} more", self.skipped - first.len())
            } else {
                String::new()
            }
        ))
    }

    /// Warnings on the time column (backward steps, duplicates, resets, gaps), by line number.
    pub fn time_warnings(&self) -> Vec<String> {
        if !self.has_time {
            return Vec::new();
        }
        let issues = check_time(&self.samples);
        time_sentences(&issues, |k| self.line_of(k))
    }
}

/// Time-column findings in words, `line` mapping a sample index to its file line.
pub fn time_sentences(issues: &TimeIssues, line: impl Fn(usize) -> usize) -> Vec<String> {
    let at = |o: &Occurrences, what: &str| -> Option<String> {
        (o.count > 0).then(|| {
            let lines: Vec<String> = o
                .first
                .iter()
                .map(|e| {
                    let (t, prev) = (seconds(e.t_s), seconds(e.prev_s));
                    format!("line {} ({t} s after {prev} s)", line(e.sample))
                })
                .collect();
            let more = o.count - o.first.len();
            format!(
                "time column: {} {what} ({}{})",
                o.count,
                lines.join(", "),
                if more > 0 {
                    format!(", and {more} more")
                } else {
                    String::new()
                }
            )
        })
    };
    let mut out = Vec::new();
    out.extend(at(&issues.backwards, "backward step(s)"));
    out.extend(at(&issues.duplicates, "duplicated timestamp(s)"));
    out.extend(at(&issues.resets, "clock reset(s) (back by more than 1 s)"));
    if let Some(p) = issues.period_s {
        out.extend(at(
            &issues.gaps,
            &format!("gap(s) over {GAP_FACTOR}× the median period of {p:.6} s"),
        ));
    }
    out
}

/// Why a recording could not be read.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file could not be read.
    #[error("reading the recording: {0}")]
    Io(#[from] std::io::Error),
    /// The file has no bytes, or only blank lines.
    #[error("the file is empty: no header and no samples")]
    EmptyFile,
    /// The header lacks one of the six columns of a sample.
    #[error(
        "recording header (line 1) has no column '{column}' (found: {}; expected t_s,ax,ay,az,gx,gy,gz separated by ',', ';' or tabs)",
        quote_str(&.found.join(","))
    )]
    MissingColumn {
        /// The column looked for (`ax` … `gz`).
        column: &'static str,
        /// The header's names, trimmed and lower-cased, in file order.
        found: Vec<String>,
    },
    /// The first line that is not blank is over [`MAX_LINE_BYTES`](super::limits::MAX_LINE_BYTES).
    #[error("recording header (line 1) is not a header: {}", too_long(.start, *.len))]
    HeaderTooLong {
        /// The line's first bytes, as read (quoted in the message).
        start: Vec<u8>,
        /// The line's whole length, bytes.
        len: u64,
    },
    /// No time column and no rate given.
    #[error("no time column and no sample rate: pass --rate-hz")]
    NoRate,
    /// Not one line held a sample.
    #[error("{}", empty_message(*.skipped, .first))]
    Empty {
        /// Lines skipped.
        skipped: usize,
        /// The first of them.
        first: Option<BadLine>,
    },
}

/// Why one line of a recording is skipped: worded, it is the line's [`BadLine::reason`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LineError {
    /// The line splits into another number of fields than the header names. The line itself
    /// may be anything (binary), so it is not quoted.
    #[error("{found} fields, the header names {expected}")]
    FieldCount {
        /// Fields on the line.
        found: usize,
        /// Columns in the header.
        expected: usize,
    },
    /// A field the sample needs is not a number.
    #[error("field {field} is not a number ({name} = {}){}", quote(.value), comma_hint(*.decimal_comma))]
    NotANumber {
        /// The field's position on the line, 1-based.
        field: usize,
        /// Its column's name in the header.
        name: String,
        /// The field as read, trimmed.
        value: Vec<u8>,
        /// Whether it holds a `,` in a file separated by `;` or tabs: a decimal comma.
        decimal_comma: bool,
    },
    /// A field the sample needs is an infinity or NaN.
    #[error("field {field} is not finite ({name} = {})", quote(.value))]
    NotFinite {
        /// The field's position on the line, 1-based.
        field: usize,
        /// Its column's name in the header.
        name: String,
        /// The field as read, trimmed.
        value: Vec<u8>,
    },
    /// A reading beyond any sensor's range ([`MAX_ACCEL_MPS2`], [`MAX_GYRO_RADS`]): a corrupt
    /// field, not a reading.
    #[error("field {field} ({name}) = {value:e} is beyond any sensor's range (|{name}| ≤ {max:e} {unit})")]
    OutOfRange {
        /// The field's position on the line, 1-based.
        field: usize,
        /// Its column's name in the header.
        name: String,
        /// The value read, in the file's unit (SI).
        value: f64,
        /// The largest magnitude accepted, in `unit`.
        max: f64,
        /// `m/s²` or `rad/s`.
        unit: &'static str,
    },
}

/// The hint a non-number with a comma gets in a file whose fields are not separated by commas.
fn comma_hint(decimal_comma: bool) -> &'static str {
    if decimal_comma {
        " (a decimal comma? memscal reads '.' decimals)"
    } else {
        ""
    }
}

fn empty_message(skipped: usize, first: &Option<BadLine>) -> String {
    match first {
        None if skipped == 0 => "a header (line 1) and no sample lines after it".into(),
        None => format!("no valid sample in the recording ({skipped} line(s) skipped)"),
        Some(b) => format!(
            "no valid sample in the recording ({skipped} line(s) skipped; line {}: {})",
            b.line, b.reason
        ),
    }
}

/// Where each quantity sits in a line.
#[derive(Clone, Debug)]
struct Columns {
    time: Option<usize>,
    accel: [usize; 3],
    gyro: [usize; 3],
    temp: Option<usize>,
    table: Option<usize>,
    /// `mx,my,mz` (µT), when all three are there.
    mag: Option<[usize; 3]>,
    count: usize,
    separator: u8,
    names: Vec<String>,
    /// What each column holds, for [`parse_fast`]; `None` when one column would hold two things.
    roles: Option<Vec<Role>>,
}

/// What a column holds: nothing the sample needs, or the slot of `parse_line`'s fields (0–2 the
/// accelerometer, 3–5 the gyroscope, 6 the time, 7 the temperature, 8 the table's rate, 9–11
/// the magnetometer).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Role {
    Skip,
    Slot(usize),
}

/// Each column's role, from where the header put each quantity.
fn roles_of(cols: &Columns) -> Option<Vec<Role>> {
    let mut roles = vec![Role::Skip; cols.count];
    let slots = cols.accel.iter().chain(&cols.gyro).map(|&k| Some(k));
    let slots = slots.chain([cols.time, cols.temp, cols.table]);
    let mag = cols.mag.map_or([None; 3], |m| m.map(Some));
    let slots = slots.chain(mag);
    for (slot, k) in slots.enumerate() {
        if let Some(k) = k {
            if roles[k] != Role::Skip {
                return None;
            }
            roles[k] = Role::Slot(slot);
        }
    }
    Some(roles)
}

/// The separator a header uses: `,`, else `;` or tab when they split it into enough names.
fn separator_of(line: &str) -> u8 {
    [b',', b';', b'\t']
        .into_iter()
        .find(|&s| line.bytes().filter(|&b| b == s).count() >= 5)
        .unwrap_or(b',')
}

fn parse_header(line: &str) -> Result<Columns, RecordingError> {
    let line = strip_bom(line);
    let separator = separator_of(line);
    let names: Vec<String> = line
        .split(separator as char)
        .map(|s| s.trim().to_ascii_lowercase())
        .collect();
    let find = |alts: &[&str]| names.iter().position(|n| alts.contains(&n.as_str()));
    let need = |column: &'static str| {
        find(&[column]).ok_or_else(|| RecordingError::MissingColumn {
            column,
            found: names.clone(),
        })
    };
    let mut cols = Columns {
        time: find(&["t_s", "t"]),
        accel: [need("ax")?, need("ay")?, need("az")?],
        gyro: [need("gx")?, need("gy")?, need("gz")?],
        temp: find(&["temp_c"]),
        table: find(&["table_dps"]),
        mag: crate::io::magcols::mag_columns(&names),
        count: names.len(),
        separator,
        names,
        roles: None,
    };
    cols.roles = roles_of(&cols);
    Ok(cols)
}

/// One field as a finite number within the range of the quantity it holds.
fn field(
    parts: &[&[u8]],
    k: usize,
    cols: &Columns,
    limit: Option<(f64, &'static str)>,
) -> Result<f64, LineError> {
    let f = parts[k].trim_ascii();
    let name = || cols.names[k].clone();
    let v: f64 = fast_float2::parse(f).map_err(|_| LineError::NotANumber {
        field: k + 1,
        name: name(),
        value: f.to_vec(),
        decimal_comma: cols.separator != b',' && f.contains(&b','),
    })?;
    if !v.is_finite() {
        return Err(LineError::NotFinite {
            field: k + 1,
            name: name(),
            value: f.to_vec(),
        });
    }
    if let Some((max, unit)) = limit {
        if v.abs() > max {
            return Err(LineError::OutOfRange {
                field: k + 1,
                name: name(),
                value: v,
                max,
                unit,
            });
        }
    }
    Ok(v)
}

/// Parse the fields the columns use; others are ignored. `temp_c` may be empty or NaN (none).
/// `memo` holds the fields this reader has seen (one per thread).
fn parse_line(
    line: &[u8],
    cols: &Columns,
    fields: &mut [f64; 12],
    memo: &mut Memo,
) -> Result<(), LineError> {
    match parse_fast(line, cols, fields, memo) {
        Some(()) => Ok(()),
        None => parse_fields(line, cols, fields),
    }
}

/// A well-formed line in one pass, each number read where it starts (the split, the trims and
/// the second look at every byte were half of the reading time). `None` for anything else (a
/// space, an empty or bad field, another field count, a value out of range): [`parse_fields`]
/// then reads it or words why not. What it accepts, it reads to the same values, since
/// `fast_float2::parse` is `parse_partial` that consumed the whole field, and `memo` gives what
/// `parse_partial` gave on the same bytes.
fn parse_fast(line: &[u8], cols: &Columns, fields: &mut [f64; 12], memo: &mut Memo) -> Option<()> {
    let roles = cols.roles.as_deref()?;
    let sep = cols.separator;
    let mut pos = 0;
    fields[7..12].fill(f64::NAN);
    for (j, &role) in roles.iter().enumerate() {
        if j > 0 {
            if line.get(pos) != Some(&sep) {
                return None;
            }
            pos += 1;
        }
        let rest = &line[pos..];
        let Role::Slot(k) = role else {
            pos += memchr::memchr(sep, rest).unwrap_or(rest.len());
            continue;
        };
        // The temperature, the table's rate and the field may be empty (none).
        let optional = k >= 7;
        if optional && rest.first().is_none_or(|&b| b == sep) {
            continue;
        }
        let (v, n) = memo.number(rest, k, sep)?;
        pos += n;
        if line.get(pos).is_some_and(|&b| b != sep) {
            return None;
        }
        let in_range = v.is_finite()
            && match k {
                0..=2 => v.abs() <= MAX_ACCEL_MPS2,
                3..=5 => v.abs() <= MAX_GYRO_RADS,
                9..=11 => v.abs() <= crate::io::magcols::MAX_MAG_UT,
                _ => true,
            };
        match (in_range, optional) {
            (true, _) => fields[k] = v,
            (false, true) => {}
            (false, false) => return None,
        }
    }
    (pos == line.len()).then_some(())
}

/// [`parse_line`] field by field, each trimmed, with the reason when a field is not usable.
fn parse_fields(line: &[u8], cols: &Columns, fields: &mut [f64; 12]) -> Result<(), LineError> {
    // The fields on the stack: a heap vector per line was a fifth of the reading time.
    let mut stack: [&[u8]; STACK_FIELDS] = [&[]; STACK_FIELDS];
    let mut heap: Vec<&[u8]> = Vec::new();
    let mut n = 0;
    for part in line.split(|&b| b == cols.separator) {
        if n < STACK_FIELDS {
            stack[n] = part;
        } else {
            if n == STACK_FIELDS {
                heap.extend_from_slice(&stack);
            }
            heap.push(part);
        }
        n += 1;
    }
    let parts: &[&[u8]] = if n <= STACK_FIELDS {
        &stack[..n]
    } else {
        &heap
    };
    if parts.len() != cols.count {
        // The count says it; the line itself may be anything (binary), so it is not quoted.
        return Err(LineError::FieldCount {
            found: parts.len(),
            expected: cols.count,
        });
    }
    let accel = Some((MAX_ACCEL_MPS2, "m/s²"));
    let gyro = Some((MAX_GYRO_RADS, "rad/s"));
    for (slot, &k) in cols.accel.iter().enumerate() {
        fields[slot] = field(parts, k, cols, accel)?;
    }
    for (slot, &k) in cols.gyro.iter().enumerate() {
        fields[3 + slot] = field(parts, k, cols, gyro)?;
    }
    if let Some(k) = cols.time {
        fields[6] = field(parts, k, cols, None)?;
    }
    fields[7] = cols
        .temp
        .and_then(|k| fast_float2::parse::<f64, _>(parts[k].trim_ascii()).ok())
        .filter(|v| v.is_finite())
        .unwrap_or(f64::NAN);
    fields[8] = cols
        .table
        .and_then(|k| fast_float2::parse::<f64, _>(parts[k].trim_ascii()).ok())
        .filter(|v| v.is_finite())
        .unwrap_or(f64::NAN);
    crate::io::magcols::parse_mag(parts, cols.mag, &mut fields[9..12]);
    Ok(())
}

/// The header: the first line that is not blank.
fn read_header<R: BufRead>(lines: &mut LineReader<R>) -> Result<Columns, RecordingError> {
    loop {
        match lines.next_line()? {
            None => return Err(RecordingError::EmptyFile),
            Some((_, Line::TooLong { start, len })) => {
                return Err(RecordingError::HeaderTooLong {
                    start: start.to_vec(),
                    len,
                })
            }
            Some((_, Line::Text(t))) if t.trim_ascii().is_empty() => continue,
            Some((_, Line::Text(t))) => {
                return parse_header(String::from_utf8_lossy(t).trim());
            }
        }
    }
}

/// Read a recording. Without a time column, timestamps follow from `rate_hz`. Memory is the
/// samples plus one line of at most [`crate::io::limits::MAX_LINE_BYTES`].
pub fn read_csv<R: BufRead>(reader: R, rate_hz: Option<f64>) -> Result<Recording, RecordingError> {
    let mut lines = LineReader::new(reader);
    let cols = read_header(&mut lines)?;
    let period = period_of(&cols, rate_hz)?;
    let mut rec = empty_like(&cols);
    read_rows(&mut lines, &cols, period, u64::MAX, &mut rec)?;
    finish(rec)
}

/// The sample period when there is no time column (0 when there is one).
fn period_of(cols: &Columns, rate_hz: Option<f64>) -> Result<f64, RecordingError> {
    match (cols.time, rate_hz) {
        (None, Some(r)) if r > 0.0 && r.is_finite() => Ok(1.0 / r),
        (None, _) => Err(RecordingError::NoRate),
        (Some(_), _) => Ok(0.0),
    }
}

fn empty_like(cols: &Columns) -> Recording {
    Recording {
        has_time: cols.time.is_some(),
        has_temperature: cols.temp.is_some(),
        has_mag: cols.mag.is_some(),
        table_dps: cols.table.map(|_| Vec::new()),
        ..Default::default()
    }
}

/// An empty recording is an error that says what was skipped.
fn finish(rec: Recording) -> Result<Recording, RecordingError> {
    if rec.samples.is_empty() {
        return Err(RecordingError::Empty {
            skipped: rec.skipped,
            first: rec.bad_lines.first().cloned(),
        });
    }
    Ok(rec)
}

/// The rows of lines starting before byte `end` (of what `lines` reads), into `rec`; line
/// numbers are `lines`' own.
fn read_rows<R: BufRead>(
    lines: &mut LineReader<R>,
    cols: &Columns,
    period: f64,
    end: u64,
    rec: &mut Recording,
) -> Result<(), RecordingError> {
    let mut fields = [0.0f64; 12];
    let mut memo = Memo::new();
    while lines.position() < end {
        let Some((line_no, line)) = lines.next_line()? else {
            break;
        };
        let line = match line {
            Line::Text(t) => t.trim_ascii(),
            Line::TooLong { start, len } => {
                rec.skip(line_no, too_long(start, len));
                continue;
            }
        };
        if line.is_empty() {
            continue;
        }
        match parse_line(line, cols, &mut fields, &mut memo) {
            Ok(()) => {
                let k = rec.samples.len();
                let t_s = if cols.time.is_some() {
                    fields[6]
                } else {
                    k as f64 * period
                };
                rec.note_line(k, line_no);
                rec.samples.push(reading(t_s, &fields));
                if let Some(t) = &mut rec.table_dps {
                    t.push(fields[8]);
                }
            }
            Err(reason) => rec.skip(line_no, reason.to_string()),
        }
    }
    Ok(())
}

/// The reading of a parsed line's `fields` at `t_s`.
fn reading(t_s: f64, fields: &[f64; 12]) -> Reading {
    Reading {
        t_s,
        accel: Vector3::new(fields[0], fields[1], fields[2]),
        gyro: Vector3::new(fields[3], fields[4], fields[5]),
        temp_c: fields[7] as f32,
        mag: crate::calib::core::samples::Mag::from(crate::io::magcols::mag_of(&fields[9..12])),
    }
}

/// Read a recording file (see [`read_csv`]). A large file is read once, in order, and hashed
/// as it is read, while its blocks of lines are parsed on every core and joined in order: the
/// same samples, line numbers and skips as one pass, and the SHA-256 of the same bytes.
pub fn read_csv_file(
    path: &std::path::Path,
    rate_hz: Option<f64>,
) -> Result<Recording, RecordingError> {
    let file = std::fs::File::open(path)?;
    let size = file.metadata().map(|m| m.len()).unwrap_or(0);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get().min(8));
    let regular = file.metadata().is_ok_and(|m| m.is_file());
    if size < PARALLEL_BYTES || cores < 2 || !regular {
        return read_csv_hashed(std::io::BufReader::with_capacity(1 << 20, file), rate_hz);
    }
    parallel::read(file, size, cores, parallel::BLOCK_BYTES, rate_hz)
}

/// [`read_csv`] in one pass, with the SHA-256 of the bytes read (a pipe, a small file).
pub fn read_csv_hashed<R: BufRead>(
    reader: R,
    rate_hz: Option<f64>,
) -> Result<Recording, RecordingError> {
    let mut src = HashingReader::new(reader);
    let mut rec = read_csv(&mut src, rate_hz)?;
    rec.sha256 = Some(src.finish());
    Ok(rec)
}

/// Writes samples in the recording format, shortest round-trip decimal for every value.
pub struct CsvWriter<W: Write> {
    out: W,
    temperature: bool,
    device_time: bool,
    table: bool,
    /// `mx,my,mz` after `temp_c`.
    mag: bool,
    /// A live recording with the table's rate after `device_t_s` ([`CsvWriter::live_with_table`]),
    /// and whether that rate is the commanded one (a `table_commanded` column of 1s).
    live_table: Option<bool>,
    line: Vec<u8>,
}

impl<W: Write> CsvWriter<W> {
    /// A recording with the header written: `t_s,ax,ay,az,gx,gy,gz`, and `temp_c` when
    /// `temperature` (empty where a sample has none).
    pub fn new(mut out: W, temperature: bool) -> std::io::Result<Self> {
        out.write_all(if temperature {
            b"t_s,ax,ay,az,gx,gy,gz,temp_c\n"
        } else {
            b"t_s,ax,ay,az,gx,gy,gz\n"
        })?;
        Ok(CsvWriter {
            out,
            temperature,
            device_time: false,
            table: false,
            mag: false,
            live_table: None,
            line: Vec::with_capacity(256),
        })
    }

    /// A recording with the magnetometer's columns: `t_s,ax,ay,az,gx,gy,gz`, `temp_c` when
    /// `temperature`, then `mx,my,mz` in µT (empty where a sample has no field).
    pub fn with_mag(mut out: W, temperature: bool) -> std::io::Result<Self> {
        out.write_all(if temperature {
            b"t_s,ax,ay,az,gx,gy,gz,temp_c,mx,my,mz\n"
        } else {
            b"t_s,ax,ay,az,gx,gy,gz,mx,my,mz\n"
        })?;
        Ok(CsvWriter {
            out,
            temperature,
            device_time: false,
            table: false,
            mag: true,
            live_table: None,
            line: Vec::with_capacity(256),
        })
    }

    /// A live recording: `temp_c` (empty when the device sends none) and `device_t_s` (the
    /// device's own clock, empty when it has none) after the six channels.
    pub fn with_device_time(mut out: W, temperature: bool) -> std::io::Result<Self> {
        out.write_all(if temperature {
            b"t_s,ax,ay,az,gx,gy,gz,temp_c,device_t_s\n"
        } else {
            b"t_s,ax,ay,az,gx,gy,gz,device_t_s\n"
        })?;
        Ok(CsvWriter {
            out,
            temperature,
            device_time: true,
            table: false,
            mag: false,
            live_table: None,
            line: Vec::with_capacity(256),
        })
    }

    /// A live recording driven by a rate table: `temp_c`, `device_t_s`, then `table_dps` (the
    /// table's rate at each sample, empty where none) and, when `commanded` (a table that reports
    /// no measured rate), `table_commanded` (1: `table_dps` is the rate commanded, not measured).
    pub fn live_with_table(
        mut out: W,
        temperature: bool,
        commanded: bool,
    ) -> std::io::Result<Self> {
        let mut header = String::from("t_s,ax,ay,az,gx,gy,gz");
        if temperature {
            header.push_str(",temp_c");
        }
        header.push_str(",device_t_s,table_dps");
        if commanded {
            header.push_str(",table_commanded");
        }
        header.push('\n');
        out.write_all(header.as_bytes())?;
        Ok(CsvWriter {
            out,
            temperature,
            device_time: true,
            table: false,
            mag: false,
            live_table: Some(commanded),
            line: Vec::with_capacity(256),
        })
    }

    /// One live sample: its device time and the table's rate (written only by a writer made by
    /// [`CsvWriter::live_with_table`]; any other writes as [`CsvWriter::write_with_device_time`]).
    pub fn write_live(
        &mut self,
        s: &Reading,
        device_t_s: f64,
        table_dps: f64,
    ) -> std::io::Result<()> {
        self.fill_line(s, device_t_s);
        if let Some(commanded) = self.live_table {
            // The table's columns go before the line's end.
            self.line.pop();
            let mut fmt = ryu::Buffer::new();
            self.line.push(b',');
            if table_dps.is_finite() {
                self.line
                    .extend_from_slice(fmt.format(table_dps).as_bytes());
            }
            if commanded {
                let flag: &[u8] = if table_dps.is_finite() { b",1" } else { b"," };
                self.line.extend_from_slice(flag);
            }
            self.line.push(b'\n');
        }
        self.out.write_all(&self.line)
    }

    /// One reading as a line (a writer with a last column, device time or table rate, leaves it
    /// empty).
    pub fn write(&mut self, s: &Reading) -> std::io::Result<()> {
        self.write_with_device_time(s, f64::NAN)
    }

    /// A recording with the rate table's column: `table_dps` last (empty where not finite).
    pub fn with_table(mut out: W, temperature: bool) -> std::io::Result<Self> {
        out.write_all(if temperature {
            b"t_s,ax,ay,az,gx,gy,gz,temp_c,table_dps\n"
        } else {
            b"t_s,ax,ay,az,gx,gy,gz,table_dps\n"
        })?;
        Ok(CsvWriter {
            out,
            temperature,
            device_time: false,
            table: true,
            mag: false,
            live_table: None,
            line: Vec::with_capacity(256),
        })
    }

    /// One sample and the table's rate, °/s (a writer made by [`CsvWriter::with_table`]).
    pub fn write_with_table(&mut self, s: &Reading, table_dps: f64) -> std::io::Result<()> {
        self.write_with_device_time(s, table_dps)
    }

    /// One sample and the last column's value, `device_t_s` (s) or `table_dps` (°/s) as the writer
    /// was made; empty where not finite, and nothing for a writer with neither column.
    pub fn write_with_device_time(&mut self, s: &Reading, device_t_s: f64) -> std::io::Result<()> {
        self.fill_line(s, device_t_s);
        self.out.write_all(&self.line)
    }

    /// The line of one sample in `self.line`, ending in '\n'.
    fn fill_line(&mut self, s: &Reading, device_t_s: f64) {
        let mut fmt = ryu::Buffer::new();
        self.line.clear();
        let values = [
            s.t_s, s.accel.x, s.accel.y, s.accel.z, s.gyro.x, s.gyro.y, s.gyro.z,
        ];
        for (k, v) in values.iter().enumerate() {
            if k > 0 {
                self.line.push(b',');
            }
            self.line.extend_from_slice(fmt.format(*v).as_bytes());
        }
        // The temperature and the field are single precision in a sample: written as such,
        // they read back to the same value in fewer digits.
        fn optional<F: ryu::Float + Copy>(
            line: &mut Vec<u8>,
            fmt: &mut ryu::Buffer,
            v: F,
            finite: bool,
        ) {
            line.push(b',');
            if finite {
                line.extend_from_slice(fmt.format(v).as_bytes());
            }
        }
        if self.temperature {
            optional(&mut self.line, &mut fmt, s.temp_c, s.temp_c.is_finite());
        }
        if self.mag {
            let m = s.mag.axes().unwrap_or([f32::NAN; 3]);
            m.iter()
                .for_each(|v| optional(&mut self.line, &mut fmt, *v, v.is_finite()));
        }
        // The last column: the device's clock, or the table's rate (never both).
        if self.device_time || self.table {
            optional(&mut self.line, &mut fmt, device_t_s, device_t_s.is_finite());
        }
        self.line.push(b'\n');
    }

    /// Flush the underlying writer (the file's durability is its owner's: [`crate::io::files`]).
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }

    /// The underlying writer, every line written to it.
    pub fn into_inner(self) -> W {
        self.out
    }

    /// The underlying writer, to sync or inspect it between lines.
    pub fn get_mut(&mut self) -> &mut W {
        &mut self.out
    }
}

mod memo;
mod parallel;

#[cfg(test)]
mod tests;
