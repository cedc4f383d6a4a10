//! Decoders: bytes in, samples out. Pure (no I/O, no clock), they resynchronise after garbage
//! and accept frames split across reads anywhere.

pub mod config;
pub mod mavlink;
pub mod text;
pub mod units;
pub mod witmotion;

use nalgebra::Vector3;

/// A sample as the device sent it, in SI units, before host timestamps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeviceSample {
    /// The device's own clock, seconds, when the stream carries one.
    pub device_time_s: Option<f64>,
    /// Specific force, m/s², in the device's axes.
    pub accel: Vector3<f64>,
    /// Angular rate, rad/s, in the device's axes.
    pub gyro: Vector3<f64>,
    /// °C, NaN when absent.
    pub temp_c: f64,
    /// The rate table's own rate about its spin axis, °/s (the text protocol's `table`
    /// column), when the stream carries it.
    pub table_dps: Option<f64>,
    /// The magnetic field, µT, in the magnetometer's axes, when the stream carries it.
    pub mag: Option<Vector3<f64>>,
}

/// How many malformed frames are kept verbatim for the operator.
pub const KEEP_EXAMPLES: usize = 5;

/// What a decoder has seen since it was made.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DecodeStats {
    /// Bytes fed.
    pub bytes: u64,
    /// Samples decoded.
    pub samples: u64,
    /// Lines or frames that did not decode (bad checksum, wrong field count, …).
    pub malformed: u64,
    /// The first few, verbatim (lossy UTF-8 for binary protocols: hex).
    pub examples: Vec<String>,
}

impl DecodeStats {
    fn bad(&mut self, example: impl FnOnce() -> String) {
        self.malformed += 1;
        if self.examples.len() < KEEP_EXAMPLES {
            self.examples.push(example());
        }
    }
}

/// A byte-stream decoder.
pub trait Decoder: Send {
    /// Decode what `bytes` completes; keep any partial frame for the next call.
    fn feed(&mut self, bytes: &[u8], out: &mut Vec<DeviceSample>);
    /// The counts so far.
    fn stats(&self) -> &DecodeStats;
}

fn hex(bytes: &[u8]) -> String {
    bytes
        .iter()
        .take(32)
        .map(|b| format!("{b:02x}"))
        .collect::<Vec<_>>()
        .join(" ")
}
