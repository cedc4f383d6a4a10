//! A bounded window over a byte stream: the log readers look ahead a record at a time, know the
//! file offset of every byte, and never hold more than one record (plus a read's worth).

use std::io::Read;

/// How much is asked of the source at a time.
const READ_BYTES: usize = 64 << 10;

/// A look-ahead window over `R` that keeps the offset of its first byte.
pub struct Window<R> {
    src: R,
    buf: Vec<u8>,
    /// The first byte not consumed, in `buf`.
    start: usize,
    /// The file offset of `buf[0]`.
    base: u64,
    eof: bool,
}

impl<R: Read> Window<R> {
    /// A window at offset 0 of `src`.
    pub fn new(src: R) -> Self {
        Window {
            src,
            buf: Vec::with_capacity(READ_BYTES),
            start: 0,
            base: 0,
            eof: false,
        }
    }

    /// The file offset of the next byte.
    pub fn position(&self) -> u64 {
        self.base + self.start as u64
    }

    /// The next `n` bytes without consuming them, or `None` when the source ends first (then
    /// [`Window::rest`] is what there was).
    pub fn peek(&mut self, n: usize) -> std::io::Result<Option<&[u8]>> {
        while self.buf.len() - self.start < n && !self.eof {
            if self.start > 0 && self.start >= self.buf.len() / 2 {
                self.buf.drain(..self.start);
                self.base += self.start as u64;
                self.start = 0;
            }
            let have = self.buf.len();
            let want = READ_BYTES.max(n - (have - self.start));
            self.buf.resize(have + want, 0);
            let got = loop {
                match self.src.read(&mut self.buf[have..]) {
                    Ok(k) => break k,
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                    Err(e) => {
                        self.buf.truncate(have);
                        return Err(e);
                    }
                }
            };
            self.buf.truncate(have + got);
            self.eof = got == 0;
        }
        let end = self.start + n;
        Ok((end <= self.buf.len()).then(|| &self.buf[self.start..end]))
    }

    /// What is left before the source ended (after a [`Window::peek`] that found too little).
    pub fn rest(&self) -> usize {
        self.buf.len() - self.start
    }

    /// Move on `n` bytes (at most what was peeked, or across unread bytes by reading them).
    pub fn consume(&mut self, n: usize) -> std::io::Result<()> {
        let have = self.buf.len() - self.start;
        if n <= have {
            self.start += n;
            return Ok(());
        }
        let mut left = (n - have) as u64;
        self.base += self.buf.len() as u64;
        self.buf.clear();
        self.start = 0;
        let copied = std::io::copy(&mut (&mut self.src).take(left), &mut std::io::sink())?;
        left -= copied;
        self.base += copied;
        self.eof = left > 0;
        Ok(())
    }

    /// Move on to file offset `to` (ahead of [`Window::position`]; behind it only within the
    /// bytes still held). Whether it was reached.
    pub fn seek_to(&mut self, to: u64) -> std::io::Result<bool> {
        if to >= self.base && to <= self.base + self.buf.len() as u64 {
            self.start = (to - self.base) as usize;
            return Ok(true);
        }
        if to < self.position() {
            return Ok(false);
        }
        let n = to - self.position();
        self.consume(usize::try_from(n).unwrap_or(usize::MAX))?;
        Ok(self.position() == to)
    }

    /// The source, to finish a hash read through it.
    pub fn into_inner(self) -> R {
        self.src
    }
}

/// Little-endian readers that say `None` past the end of the slice.
pub trait Le {
    /// `u8` at `at`.
    fn u8_at(&self, at: usize) -> Option<u8>;
    /// `u16` at `at`.
    fn u16_at(&self, at: usize) -> Option<u16>;
    /// `u32` at `at`.
    fn u32_at(&self, at: usize) -> Option<u32>;
    /// `u64` at `at`.
    fn u64_at(&self, at: usize) -> Option<u64>;
    /// `n` bytes at `at`.
    fn bytes_at(&self, at: usize, n: usize) -> Option<&[u8]>;
}

impl Le for [u8] {
    fn u8_at(&self, at: usize) -> Option<u8> {
        self.get(at).copied()
    }
    fn u16_at(&self, at: usize) -> Option<u16> {
        Some(u16::from_le_bytes(self.bytes_at(at, 2)?.try_into().ok()?))
    }
    fn u32_at(&self, at: usize) -> Option<u32> {
        Some(u32::from_le_bytes(self.bytes_at(at, 4)?.try_into().ok()?))
    }
    fn u64_at(&self, at: usize) -> Option<u64> {
        Some(u64::from_le_bytes(self.bytes_at(at, 8)?.try_into().ok()?))
    }
    fn bytes_at(&self, at: usize, n: usize) -> Option<&[u8]> {
        self.get(at..at.checked_add(n)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_window_knows_its_offsets_and_seeks_ahead() {
        let data: Vec<u8> = (0..=255u8).cycle().take(200_000).collect();
        let mut w = Window::new(&data[..]);
        assert_eq!(w.peek(3).unwrap(), Some(&data[0..3]));
        w.consume(100_001).unwrap();
        assert_eq!(w.position(), 100_001);
        assert_eq!(w.peek(2).unwrap(), Some(&data[100_001..100_003]));
        assert!(w.seek_to(150_000).unwrap());
        assert_eq!(w.peek(1).unwrap(), Some(&data[150_000..150_001]));
        assert!(!w.seek_to(10).unwrap());
        assert!(!w.seek_to(300_000).unwrap());
        assert_eq!(w.peek(1).unwrap(), None);
    }

    #[test]
    fn a_short_source_says_how_much_was_left() {
        let data = [1u8, 2, 3];
        let mut w = Window::new(&data[..]);
        assert_eq!(w.peek(5).unwrap(), None);
        assert_eq!(w.rest(), 3);
        assert_eq!([1u8, 2].u16_at(0), Some(0x0201));
        assert_eq!([1u8, 2].u16_at(1), None);
    }
}
