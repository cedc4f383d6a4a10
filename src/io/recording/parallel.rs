//! A large recording read once: one thread reads the file in order and hashes each block as it
//! is read; the blocks (whole lines each) are parsed on every core and joined in file order.
//!
//! Why this shape: the file's bytes pass through memory once (a second read for the SHA-256 was a
//! twentieth of a fit), the hash sees them in order as SHA-256 needs, and the parse, the most
//! work per byte, runs on both cores. A few block buffers circulate between the reader and the
//! parsers, so memory is the samples and those buffers, not the file.

use super::{empty_like, finish, parse_line, period_of, read_header, BadLine, Columns, Recording};
use super::{Memo, RecordingError, KEEP_BAD_LINES};
use crate::calib::core::samples::{Sample, Samples};
use crate::io::limits::{too_long, LineReader, MAX_LINE_BYTES, QUOTE_CHARS};
use crate::io::sha::HashingReader;
use std::io::Read;

/// Bytes a block is read in: large enough that the hand-over costs nothing per line (a few
/// hundred blocks for a 600 MB recording), small enough that what is in flight beside the
/// samples is a few MiB: at 4 MiB the block buffers and the blocks' own sample vectors were
/// 30 MiB of the peak, at 1 MiB they are under 8.
pub const BLOCK_BYTES: usize = 1 << 20;

/// Buffers in flight for each parsing thread (one being parsed, one read meanwhile).
const BUFFERS_PER_THREAD: usize = 2;

/// What the reader hands a parser: whole lines, or a line over the limit already measured.
enum Job {
    /// A buffer and how many of its bytes are the block's.
    Lines(Vec<u8>, usize),
    TooLong {
        start: Vec<u8>,
        len: u64,
    },
}

/// One block's rows with block-local sample indices and line numbers, and its line count.
struct Chunk {
    rec: Recording,
    lines: usize,
}

/// Read `file` (of `size` bytes) with `threads` parsing threads and blocks of `block` bytes.
pub(super) fn read(
    file: std::fs::File,
    size: u64,
    threads: usize,
    block: usize,
    rate_hz: Option<f64>,
) -> Result<Recording, RecordingError> {
    let mut src = HashingReader::new(std::io::BufReader::with_capacity(1 << 16, file));
    let mut first = LineReader::new(&mut src);
    let cols = read_header(&mut first)?;
    let header_lines = first.lines_read();
    let period = period_of(&cols, rate_hz)?;
    let threads = threads.max(1);
    let (pool_tx, pool_rx) = crossbeam_channel::unbounded::<Vec<u8>>();
    for _ in 0..threads * BUFFERS_PER_THREAD {
        // Each buffer grows to a block once and is reused, not allocated and faulted in per block.
        let _ = pool_tx.send(Vec::new());
    }
    let (job_tx, job_rx) = crossbeam_channel::bounded::<(usize, Job)>(threads);
    let (done_tx, done_rx) = crossbeam_channel::unbounded::<(usize, Chunk)>();
    // A block's sample vector, once joined, goes back to the parsers: a fresh one per block
    // was faulted in page by page (a tenth of the parsers' time).
    let (spare_tx, spare_rx) = crossbeam_channel::unbounded::<Vec<Sample>>();
    let mut joined = Joined::new(&cols, header_lines, period, size, spare_tx);
    let outcome = std::thread::scope(|scope| {
        let parsers: Vec<_> = (0..threads)
            .map(|_| {
                let (jobs, done, pool) = (job_rx.clone(), done_tx.clone(), pool_tx.clone());
                let spare = spare_rx.clone();
                let cols = &cols;
                scope.spawn(move || {
                    let mut memo = Memo::new();
                    for (i, job) in jobs {
                        let chunk = match job {
                            Job::Lines(buf, len) => {
                                let into = spare.try_recv().unwrap_or_default();
                                let chunk = parse_block(&buf[..len], cols, period, into, &mut memo);
                                let _ = pool.send(buf);
                                chunk
                            }
                            Job::TooLong { start, len } => too_long_chunk(cols, &start, len),
                        };
                        if done.send((i, chunk)).is_err() {
                            return;
                        }
                    }
                })
            })
            .collect();
        drop((job_rx, done_tx));
        // Only the parsers give buffers back: one that stops cannot leave the reader waiting.
        drop(pool_tx);
        // The read and the hash on a thread of their own: on this one they waited for each
        // join, and the parsers for them (the hash is a third of the read's work).
        let src = &mut src;
        let reader = scope.spawn(move || {
            let sent = feed(src, block, &pool_rx, &job_tx);
            drop(job_tx);
            sent
        });
        // Every parsed block, in whatever order they finish; a closed channel before the last
        // one is a parser that panicked.
        for (i, chunk) in done_rx.iter() {
            joined.add(i, chunk);
        }
        let mut panicked = false;
        for p in parsers {
            panicked |= p.join().is_err();
        }
        let sent = match reader.join() {
            Ok(sent) => sent,
            Err(_) => Err(std::io::Error::other("the reading thread panicked")),
        };
        match sent {
            Ok(n) if !panicked && joined.next == n => Ok(()),
            Ok(_) => Err(RecordingError::Io(std::io::Error::other(
                "a reading thread panicked",
            ))),
            Err(e) => Err(RecordingError::Io(e)),
        }
    });
    outcome?;
    let mut rec = joined.rec;
    rec.sha256 = Some(src.finish());
    finish(rec)
}

/// Read `src` to its end in blocks of whole lines, sending each to the parsers: the number of
/// jobs sent.
///
/// A buffer's length is the part of it ever written (zeroed once, when it first grows that
/// far): zeroing every block before reading into it was a fiftieth of the fit.
fn feed(
    src: &mut impl Read,
    block: usize,
    pool: &crossbeam_channel::Receiver<Vec<u8>>,
    jobs: &crossbeam_channel::Sender<(usize, Job)>,
) -> std::io::Result<usize> {
    let stopped = || std::io::Error::other("the parsing threads stopped");
    let mut carry: Vec<u8> = Vec::new();
    // The buffer a skipped long line was read through, used again before one from the pool.
    let mut spare: Option<Vec<u8>> = None;
    let mut sent = 0;
    loop {
        let mut buf = match spare.take() {
            Some(b) => b,
            None => pool.recv().map_err(|_| stopped())?,
        };
        if buf.len() < carry.len() {
            buf.resize(carry.len(), 0);
        }
        buf[..carry.len()].copy_from_slice(&carry);
        let mut have = carry.len();
        carry.clear();
        // Fill to a block, and on until the block holds a newline; a line grown past the limit
        // with no end in sight is measured and skipped as it streams by.
        let mut eof = fill(src, &mut buf, &mut have, block)?;
        let cut = loop {
            if let Some(i) = memchr::memrchr(b'\n', &buf[..have]) {
                break Some(i + 1);
            }
            if eof {
                break Some(have);
            }
            if have > MAX_LINE_BYTES {
                break None;
            }
            let target = have + block;
            eof = fill(src, &mut buf, &mut have, target)?;
        };
        let job = match cut {
            Some(0) => break,
            Some(cut) => {
                carry.extend_from_slice(&buf[cut..have]);
                Job::Lines(buf, cut)
            }
            None => {
                let start = buf[..QUOTE_CHARS.min(have)].to_vec();
                let (len, at_end) = skip_long_line(src, &mut buf, have, &mut carry, block)?;
                spare = Some(buf);
                eof = at_end;
                Job::TooLong { start, len }
            }
        };
        jobs.send((sent, job)).map_err(|_| stopped())?;
        sent += 1;
        if eof && carry.is_empty() {
            break;
        }
    }
    Ok(sent)
}

/// Read into `buf[*have..]` until `*have` reaches `target` or the input ends: whether it ended.
fn fill(
    src: &mut impl Read,
    buf: &mut Vec<u8>,
    have: &mut usize,
    target: usize,
) -> std::io::Result<bool> {
    if buf.len() < target {
        buf.resize(target, 0);
    }
    while *have < target {
        match src.read(&mut buf[*have..target]) {
            Ok(0) => return Ok(true),
            Ok(n) => *have += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(false)
}

/// `buf` holds the first `have` bytes of a line with no newline yet: read on to its end,
/// keeping nothing of it but what follows its newline (into `carry`). The line's length, and
/// whether the input ended.
fn skip_long_line(
    src: &mut impl Read,
    buf: &mut Vec<u8>,
    have: usize,
    carry: &mut Vec<u8>,
    block: usize,
) -> std::io::Result<(u64, bool)> {
    let mut len = have as u64;
    loop {
        let mut got = 0;
        let eof = fill(src, buf, &mut got, block)?;
        if let Some(i) = memchr::memchr(b'\n', &buf[..got]) {
            carry.extend_from_slice(&buf[i + 1..got]);
            return Ok((len + i as u64, eof));
        }
        len += got as u64;
        if eof {
            return Ok((len, true));
        }
    }
}

/// The rows of a block of whole lines (the last one may lack its newline at the file's end).
/// The rows go into `into` (emptied, its room kept); `memo` is the parsing thread's.
fn parse_block(
    block: &[u8],
    cols: &Columns,
    period: f64,
    mut into: Vec<Sample>,
    memo: &mut Memo,
) -> Chunk {
    let mut rec = empty_like(cols);
    into.clear();
    // Room for the block's samples at 100 bytes a line: a vector doubled from nothing was
    // copied a dozen times per block.
    into.reserve(block.len() / 100);
    rec.samples = Samples {
        rows: into,
        ..Samples::default()
    };
    let mut fields = [0.0f64; 12];
    let mut from = 0;
    let mut line_no = 0;
    while from < block.len() {
        let end = memchr::memchr(b'\n', &block[from..]).map_or(block.len(), |i| from + i);
        let raw = &block[from..end];
        from = end + 1;
        line_no += 1;
        if raw.len() > MAX_LINE_BYTES {
            let start = &raw[..QUOTE_CHARS.min(raw.len())];
            rec.skip(line_no, too_long(start, raw.len() as u64));
            continue;
        }
        let line = raw.trim_ascii();
        if line.is_empty() {
            continue;
        }
        match parse_line(line, cols, &mut fields, memo) {
            Ok(()) => {
                let k = rec.samples.len();
                rec.note_line(k, line_no);
                let t_s = if cols.time.is_some() {
                    fields[6]
                } else {
                    k as f64 * period
                };
                rec.samples.push(super::reading(t_s, &fields));
                if let Some(t) = &mut rec.table_dps {
                    t.push(fields[8]);
                }
            }
            Err(reason) => rec.skip(line_no, reason.to_string()),
        }
    }
    Chunk {
        rec,
        lines: line_no,
    }
}

/// A line over the limit, as its own one-line block.
fn too_long_chunk(cols: &Columns, start: &[u8], len: u64) -> Chunk {
    let mut rec = empty_like(cols);
    rec.skip(1, too_long(start, len));
    Chunk { rec, lines: 1 }
}

/// The blocks joined in file order as they come: each waits until those before it are in.
struct Joined {
    rec: Recording,
    waiting: std::collections::BTreeMap<usize, Chunk>,
    next: usize,
    line_off: usize,
    period: f64,
    untimed: bool,
    /// Where a joined block's emptied sample vector goes back to the parsers.
    spare: crossbeam_channel::Sender<Vec<Sample>>,
}

impl Joined {
    fn new(
        cols: &Columns,
        header_lines: usize,
        period: f64,
        size: u64,
        spare: crossbeam_channel::Sender<Vec<Sample>>,
    ) -> Joined {
        let mut rec = empty_like(cols);
        // Room for the samples a file of this size holds at 100 bytes a line (the simulator's
        // lines are 120–130): untouched room costs address space, not memory, and the vector
        // grows as usual past it.
        let guess = usize::try_from(size / 100).unwrap_or(0);
        rec.samples.reserve(guess);
        Joined {
            rec,
            waiting: Default::default(),
            next: 0,
            line_off: header_lines,
            period,
            untimed: cols.time.is_none(),
            spare,
        }
    }

    fn add(&mut self, i: usize, chunk: Chunk) {
        self.waiting.insert(i, chunk);
        while let Some(chunk) = self.waiting.remove(&self.next) {
            let lines = chunk.lines;
            let emptied = join(
                &mut self.rec,
                chunk.rec,
                self.line_off,
                self.period,
                self.untimed,
            );
            // None left to take it once the parsers are done: it is then simply dropped.
            let _ = self.spare.send(emptied);
            self.line_off += lines;
            self.next += 1;
        }
    }
}

/// Append a block read on its own: its samples, skips and line anchors shifted by what came
/// before (`line_off` lines, `rec.samples.len()` samples). The block's sample vector comes
/// back empty, its room kept for another block.
fn join(
    rec: &mut Recording,
    chunk: Recording,
    line_off: usize,
    period: f64,
    untimed: bool,
) -> Vec<Sample> {
    let k_off = rec.samples.len();
    let line_of_first = chunk.line_of(0) + line_off;
    let anchors: Vec<(usize, usize)> = chunk
        .line_anchors
        .iter()
        .map(|&(k, l)| (k + k_off, l + line_off))
        .collect();
    let mut samples = chunk.samples;
    if untimed {
        // As one pass numbers them: the global index times the period.
        for (k, s) in samples.iter_mut().enumerate() {
            s.t_s = (k + k_off) as f64 * period;
        }
    }
    rec.samples.append(&mut samples);
    if let (Some(all), Some(part)) = (&mut rec.table_dps, chunk.table_dps) {
        all.extend(part);
    }
    if k_off < rec.samples.len() {
        rec.note_line(k_off, line_of_first);
    }
    for (k, l) in anchors {
        rec.note_line(k, l);
    }
    for b in chunk.bad_lines {
        if rec.bad_lines.len() < KEEP_BAD_LINES {
            rec.bad_lines.push(BadLine {
                line: b.line + line_off,
                reason: b.reason,
            });
        }
    }
    rec.skipped += chunk.skipped;
    samples.rows
}
