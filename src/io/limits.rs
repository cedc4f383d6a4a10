//! Bounds on what memscal reads, and how a message quotes what it read.
//!
//! Every line reader stops collecting a line at [`MAX_LINE_BYTES`] and discards the rest of it, so
//! a file of one 2 GB line costs a fixed buffer, not 2 GB; the line is then a malformed line like
//! any other. Whole-file inputs (calibration, segments, plan, tolerance JSON and TOML) are refused
//! above [`MAX_DOCUMENT_BYTES`] before they are read. A message quotes at most [`QUOTE_CHARS`]
//! characters of any input, with control bytes escaped, through [`quote`].

use std::io::{BufRead, Read};
use std::path::Path;

/// The longest line any reader accepts, bytes (a sample line is under 200).
pub const MAX_LINE_BYTES: usize = 64 * 1024;
/// The largest JSON or TOML file read whole, bytes (a calibration file is about 30 KB).
pub const MAX_DOCUMENT_BYTES: u64 = 16 * 1024 * 1024;
pub use crate::calib::core::text::{quote, quote_str, summarise, LIST_ITEMS, QUOTE_CHARS};

/// Why a whole-file input could not be read.
#[derive(Debug, thiserror::Error)]
pub enum DocumentError {
    /// The file could not be opened or read.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// The file is larger than [`MAX_DOCUMENT_BYTES`].
    #[error("{size} bytes: larger than the {limit} bytes a {what} may have")]
    TooLarge {
        /// What the file should hold ("calibration file").
        what: &'static str,
        /// Its size, bytes.
        size: u64,
        /// The limit, bytes.
        limit: u64,
    },
    /// The file is empty.
    #[error("the file is empty: no {what} in it")]
    Empty {
        /// What the file should hold.
        what: &'static str,
    },
    /// The file is not UTF-8 text (binary data, or another encoding).
    #[error("not text: byte {offset} is not UTF-8 (a {what} is UTF-8 text)")]
    NotText {
        /// What the file should hold.
        what: &'static str,
        /// Offset of the first bad byte.
        offset: usize,
    },
}

/// A JSON or TOML file as text: at most [`MAX_DOCUMENT_BYTES`] (checked before reading), UTF-8,
/// a leading byte-order mark dropped (as a CSV's is).
pub fn read_document(path: &Path, what: &'static str) -> Result<String, DocumentError> {
    let file = std::fs::File::open(path)?;
    let size = file.metadata()?.len();
    if size > MAX_DOCUMENT_BYTES {
        return Err(DocumentError::TooLarge {
            what,
            size,
            limit: MAX_DOCUMENT_BYTES,
        });
    }
    // The size may change under us (a pipe, a growing file): read one byte past the limit at most.
    let mut bytes = Vec::with_capacity(size as usize);
    file.take(MAX_DOCUMENT_BYTES + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_DOCUMENT_BYTES {
        return Err(DocumentError::TooLarge {
            what,
            size: bytes.len() as u64,
            limit: MAX_DOCUMENT_BYTES,
        });
    }
    document_text(bytes, what)
}

/// Bytes of a document as text, BOM dropped; empty and non-UTF-8 are errors.
pub fn document_text(bytes: Vec<u8>, what: &'static str) -> Result<String, DocumentError> {
    let mut text = String::from_utf8(bytes).map_err(|e| DocumentError::NotText {
        what,
        offset: e.utf8_error().valid_up_to(),
    })?;
    if text.starts_with('\u{feff}') {
        text.drain(..3);
    }
    if text.trim().is_empty() {
        return Err(DocumentError::Empty { what });
    }
    Ok(text)
}

/// Drop a leading UTF-8 byte-order mark.
pub fn strip_bom(text: &str) -> &str {
    text.strip_prefix('\u{feff}').unwrap_or(text)
}

/// One line from a [`LineReader`].
#[derive(Debug, PartialEq)]
pub enum Line<'a> {
    /// The line's bytes, without the `\n` (a `\r` before it is kept; trim it).
    Text(&'a [u8]),
    /// A line over the limit: its first bytes (for the message) and its whole length.
    TooLong {
        /// The first bytes kept.
        start: &'a [u8],
        /// The line's length in bytes.
        len: u64,
    },
}

/// Lines of a reader with bounded memory: a line over `max` bytes is not collected past `max`;
/// the rest of it is read and dropped.
pub struct LineReader<R> {
    inner: R,
    buf: Vec<u8>,
    max: usize,
    line_no: usize,
    consumed: u64,
}

impl<R: BufRead> LineReader<R> {
    /// Lines of at most [`MAX_LINE_BYTES`].
    pub fn new(inner: R) -> Self {
        Self::with_limit(inner, MAX_LINE_BYTES)
    }

    /// Lines of at most `max` bytes.
    pub fn with_limit(inner: R, max: usize) -> Self {
        LineReader {
            inner,
            buf: Vec::with_capacity(256),
            max,
            line_no: 0,
            consumed: 0,
        }
    }

    /// Bytes read so far, newlines included: where the next line starts.
    pub fn position(&self) -> u64 {
        self.consumed
    }

    /// Lines returned so far.
    pub fn lines_read(&self) -> usize {
        self.line_no
    }

    /// The next line and its 1-based number, `None` at the end of the input.
    pub fn next_line(&mut self) -> std::io::Result<Option<(usize, Line<'_>)>> {
        self.buf.clear();
        let mut len: u64 = 0;
        let mut any = false;
        loop {
            let chunk = match self.inner.fill_buf() {
                Ok(c) => c,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            };
            if chunk.is_empty() {
                break;
            }
            any = true;
            let (take, done) = match chunk.iter().position(|&b| b == b'\n') {
                Some(i) => (i, true),
                None => (chunk.len(), false),
            };
            let room = self.max.saturating_sub(self.buf.len());
            self.buf.extend_from_slice(&chunk[..take.min(room)]);
            len += take as u64;
            self.consumed += (take + usize::from(done)) as u64;
            self.inner.consume(take + usize::from(done));
            if done {
                break;
            }
        }
        if !any {
            return Ok(None);
        }
        self.line_no += 1;
        let line = if len > self.max as u64 {
            Line::TooLong {
                start: &self.buf[..self.buf.len().min(QUOTE_CHARS)],
                len,
            }
        } else {
            Line::Text(&self.buf)
        };
        Ok(Some((self.line_no, line)))
    }
}

/// The reason a too-long line is skipped, for every reader alike.
pub fn too_long(start: &[u8], len: u64) -> String {
    format!(
        "a line of {len} bytes, over the limit of {MAX_LINE_BYTES}: {}",
        quote(start)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_lines_are_cut_and_the_rest_read_normally() {
        let mut text = b"short\n".to_vec();
        text.extend(std::iter::repeat_n(b'x', 100));
        text.extend(b"\nlast");
        let mut r = LineReader::with_limit(std::io::BufReader::with_capacity(7, &text[..]), 10);
        assert_eq!(r.next_line().unwrap(), Some((1, Line::Text(b"short"))));
        match r.next_line().unwrap() {
            Some((2, Line::TooLong { start, len: 100 })) => assert_eq!(start, b"xxxxxxxxxx"),
            other => panic!("{other:?}"),
        }
        assert_eq!(r.next_line().unwrap(), Some((3, Line::Text(b"last"))));
        assert_eq!(r.next_line().unwrap(), None);
    }

    #[test]
    fn documents_lose_their_bom_and_empty_is_named() {
        let t = document_text(b"\xef\xbb\xbf{}".to_vec(), "plan").unwrap();
        assert_eq!(t, "{}");
        let e = document_text(b" \n".to_vec(), "plan").unwrap_err();
        assert!(e.to_string().contains("empty"), "{e}");
        let e = document_text(b"ab\xff".to_vec(), "plan").unwrap_err();
        assert!(e.to_string().contains("byte 2"), "{e}");
    }
}
