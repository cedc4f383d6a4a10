//! SHA-256 of the files a calibration names (the recording) and of the calibration itself, as
//! lower-case hex: what a certificate and the history quote.
//!
//! At the hardware's speed: the `sha2` crate (0.11) asks the CPU at run time (`cpufeatures`) and
//! uses the x86 SHA extensions (`sha_ni` in `/proc/cpuinfo`) or ARMv8's SHA2 instructions where
//! present, its portable code elsewhere. A recording is hashed on the thread that reads it while
//! its blocks are parsed on the others (`io::recording`'s parallel reader).

use sha2::{Digest, Sha256};
use std::io::{BufRead, Read};
use std::path::Path;

/// The SHA-256 of `bytes`, hex.
pub fn of_bytes(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// The SHA-256 of a file, read in blocks (a recording may be gigabytes), hex.
pub fn of_file(path: &Path) -> std::io::Result<String> {
    let mut f = std::fs::File::open(path)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(hex(&h.finalize()))
}

/// A reader that hashes every byte read through it (by `read`, or by `consume` after
/// `fill_buf`): a recording's SHA-256 from the same read that parses it, not a second one.
pub struct HashingReader<R> {
    inner: R,
    sha: Sha256,
}

impl<R> HashingReader<R> {
    /// Hash what `inner` gives.
    pub fn new(inner: R) -> Self {
        HashingReader {
            inner,
            sha: Sha256::new(),
        }
    }

    /// The SHA-256 of everything read so far, hex.
    pub fn finish(self) -> String {
        hex(&self.sha.finalize())
    }
}

impl<R: Read> Read for HashingReader<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.sha.update(&buf[..n]);
        Ok(n)
    }
}

impl<R: BufRead> BufRead for HashingReader<R> {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        self.inner.fill_buf()
    }

    fn consume(&mut self, amt: usize) {
        // What is consumed was returned by the last `fill_buf` and is still buffered: asking
        // again does no I/O.
        if let Ok(buf) = self.inner.fill_buf() {
            self.sha.update(&buf[..amt.min(buf.len())]);
        }
        self.inner.consume(amt);
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_standard_test_vectors() {
        // FIPS 180-2 examples.
        assert_eq!(
            super::of_bytes(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_eq!(
            super::of_bytes(b""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
    }

    #[test]
    fn a_hashing_reader_hashes_reads_and_consumes_alike() {
        use std::io::{BufRead, Read};
        let text: Vec<u8> = (0..100_000u32).flat_map(|k| k.to_le_bytes()).collect();
        let mut r = super::HashingReader::new(std::io::BufReader::with_capacity(1000, &text[..]));
        let mut line = Vec::new();
        r.read_until(7, &mut line).unwrap();
        let mut rest = Vec::new();
        r.read_to_end(&mut rest).unwrap();
        assert_eq!(line.len() + rest.len(), text.len());
        assert_eq!(r.finish(), super::of_bytes(&text));
    }
}
