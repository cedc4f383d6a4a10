//! WitMotion binary: 11-byte frames `0x55, type, 8 data bytes, checksum` (the low byte of the sum
//! of the first ten). `0x51` acceleration (±16 g full scale, then temperature in 0.01 °C),
//! `0x52` angular rate (±2000 °/s), `0x50` time of day, `0x54` the magnetic field (three signed
//! 16-bit readings in the unit's counts, [`WitConfig::mag_ut_per_count`] µT each);
//! other types are valid and ignored. A sample is emitted on each angular-rate frame that
//! follows an acceleration frame, with the last field read (the unit sends `0x54` after `0x52`:
//! the field is one frame set behind, which a calibration turning by hand does not see).

use super::{hex, DecodeStats, Decoder, DeviceSample};
use crate::calib::plan::STANDARD_GRAVITY;
use nalgebra::Vector3;

/// Bytes in a frame, its header and checksum included.
pub const FRAME: usize = 11;
/// The first byte of every frame.
pub const HEAD: u8 = 0x55;

/// The full scales a WitMotion unit's signed 16-bit readings span (fixed by the unit: the
/// `--accel-unit` and `--gyro-unit` options do not apply).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WitConfig {
    /// The acceleration that reads ±32768, g (16).
    pub accel_full_scale_g: f64,
    /// The angular rate that reads ±32768, °/s (2000).
    pub gyro_full_scale_dps: f64,
    /// µT per count of the magnetic field frame (`0x54`): the unit's own scale, 1 by default
    /// (the field is then in counts: give `--field-ut` for µT).
    pub mag_ut_per_count: f64,
}

impl Default for WitConfig {
    fn default() -> Self {
        WitConfig {
            accel_full_scale_g: 16.0,
            gyro_full_scale_dps: 2000.0,
            mag_ut_per_count: 1.0,
        }
    }
}

/// Decodes WitMotion frames: resynchronises on `0x55` after garbage, counts a frame whose
/// checksum fails as malformed, and emits a sample on each angular-rate frame that follows an
/// acceleration frame.
pub struct WitDecoder {
    config: WitConfig,
    buf: Vec<u8>,
    accel: Option<(Vector3<f64>, f64)>,
    time_s: Option<f64>,
    mag: Option<Vector3<f64>>,
    stats: DecodeStats,
}

/// The checksum a frame's last byte must hold: the low byte of the sum of its first ten.
pub fn checksum(frame: &[u8]) -> u8 {
    frame[..FRAME - 1]
        .iter()
        .fold(0u8, |a, b| a.wrapping_add(*b))
}

fn triple(d: &[u8], scale: f64) -> Vector3<f64> {
    let v = |i: usize| i16::from_le_bytes([d[i], d[i + 1]]) as f64 / 32768.0 * scale;
    Vector3::new(v(0), v(2), v(4))
}

impl WitDecoder {
    /// A decoder for a unit of `config`'s full scales.
    pub fn new(config: WitConfig) -> WitDecoder {
        WitDecoder {
            config,
            buf: Vec::new(),
            accel: None,
            time_s: None,
            mag: None,
            stats: DecodeStats::default(),
        }
    }

    fn frame(&mut self, f: &[u8], out: &mut Vec<DeviceSample>) {
        let d = &f[2..10];
        match f[1] {
            0x50 => {
                let ms = u16::from_le_bytes([d[6], d[7]]) as f64;
                self.time_s =
                    Some(d[3] as f64 * 3600.0 + d[4] as f64 * 60.0 + d[5] as f64 + ms / 1000.0);
            }
            0x51 => {
                let a = triple(d, self.config.accel_full_scale_g * STANDARD_GRAVITY);
                let t = i16::from_le_bytes([d[6], d[7]]) as f64 / 100.0;
                self.accel = Some((a, t));
            }
            0x52 => {
                if let Some((accel, temp_c)) = self.accel.take() {
                    let gyro = triple(d, self.config.gyro_full_scale_dps.to_radians());
                    out.push(DeviceSample {
                        device_time_s: self.time_s.take(),
                        accel,
                        gyro,
                        temp_c,
                        table_dps: None,
                        mag: self.mag,
                    });
                    self.stats.samples += 1;
                }
            }
            0x54 => self.mag = Some(triple(d, 32768.0 * self.config.mag_ut_per_count)),
            _ => {}
        }
    }
}

impl Decoder for WitDecoder {
    fn feed(&mut self, bytes: &[u8], out: &mut Vec<DeviceSample>) {
        self.stats.bytes += bytes.len() as u64;
        self.buf.extend_from_slice(bytes);
        let mut i = 0;
        let mut skipping = false;
        while i + FRAME <= self.buf.len() {
            let f = &self.buf[i..i + FRAME];
            if f[0] == HEAD && (0x50..=0x5f).contains(&f[1]) && checksum(f) == f[FRAME - 1] {
                let frame: [u8; FRAME] = std::array::from_fn(|k| f[k]);
                self.frame(&frame, out);
                i += FRAME;
                skipping = false;
                continue;
            }
            // Resynchronise one byte at a time; a run of skipped bytes counts once.
            if !skipping {
                let bad = hex(f);
                self.stats.bad(|| bad);
                skipping = true;
            }
            i += 1;
        }
        self.buf.drain(..i);
    }

    fn stats(&self) -> &DecodeStats {
        &self.stats
    }
}

/// One frame of `kind` with the three values (already in counts) and a fourth word.
pub fn encode(kind: u8, v: [i16; 3], extra: i16) -> [u8; FRAME] {
    let mut f = [0u8; FRAME];
    f[0] = HEAD;
    f[1] = kind;
    for (k, x) in v.iter().chain(std::iter::once(&extra)).enumerate() {
        f[2 + 2 * k..4 + 2 * k].copy_from_slice(&x.to_le_bytes());
    }
    f[FRAME - 1] = checksum(&f);
    f
}

/// A sample as the device would send it: acceleration then angular rate.
pub fn encode_sample(
    accel: &Vector3<f64>,
    gyro: &Vector3<f64>,
    temp_c: f64,
    config: &WitConfig,
) -> Vec<u8> {
    let counts = |v: &Vector3<f64>, fs: f64| {
        v.map(|x| (x / fs * 32768.0).round().clamp(-32768.0, 32767.0) as i16)
    };
    let a = counts(accel, config.accel_full_scale_g * STANDARD_GRAVITY);
    let g = counts(gyro, config.gyro_full_scale_dps.to_radians());
    let t = if temp_c.is_finite() {
        (temp_c * 100.0).round() as i16
    } else {
        0
    };
    let mut out = encode(0x51, [a.x, a.y, a.z], t).to_vec();
    out.extend_from_slice(&encode(0x52, [g.x, g.y, g.z], 0));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    type Truth = Vec<(Vector3<f64>, Vector3<f64>)>;

    fn stream(n: usize) -> (Vec<u8>, Truth) {
        let cfg = WitConfig::default();
        let mut bytes = Vec::new();
        let mut truth = Vec::new();
        for k in 0..n {
            let a = Vector3::new(0.1 * k as f64, -9.8, 1.0);
            let g = Vector3::new(0.01, -0.02 * k as f64, 0.5);
            bytes.extend(encode_sample(&a, &g, 25.0, &cfg));
            // A quaternion frame in between: valid, ignored.
            bytes.extend(encode(0x59, [1, 2, 3], 4));
            truth.push((a, g));
        }
        (bytes, truth)
    }

    #[test]
    fn decodes_to_the_counts_resolution() {
        let (bytes, truth) = stream(5);
        let mut d = WitDecoder::new(WitConfig::default());
        let mut out = Vec::new();
        d.feed(&bytes, &mut out);
        assert_eq!(out.len(), 5);
        let lsb_a = 16.0 * STANDARD_GRAVITY / 32768.0;
        for (s, (a, g)) in out.iter().zip(&truth) {
            assert!((s.accel - a).amax() <= lsb_a / 2.0 + 1e-12);
            assert!((s.gyro - g).amax() <= 2000f64.to_radians() / 32768.0);
            assert_eq!(s.temp_c, 25.0);
        }
        assert_eq!(d.stats().malformed, 0);
    }

    #[test]
    fn the_magnetic_field_frame_rides_with_the_next_sample() {
        // 0x51, 0x52: a sample without a field; then 0x54 and the next pair: with it.
        let mut bytes = Vec::new();
        for f in [
            encode(0x51, [0, 0, 2048], 2500),
            encode(0x52, [0, 0, 0], 0),
            encode(0x54, [120, -340, 560], 2500),
            encode(0x51, [0, 0, 2048], 2500),
            encode(0x52, [0, 0, 0], 0),
        ] {
            bytes.extend_from_slice(&f);
        }
        let mut d = WitDecoder::new(WitConfig::default());
        let mut out = Vec::new();
        d.feed(&bytes, &mut out);
        assert_eq!(out.len(), 2);
        assert_eq!(out[0].mag, None);
        assert_eq!(out[1].mag, Some(Vector3::new(120.0, -340.0, 560.0)));
    }

    #[test]
    fn the_frame_layout_matches_the_protocol_by_hand() {
        // 0x51 with az = 0x0800 = 2048 counts → 2048/32768·16 g = 1 g; T = 0x09C4 = 2500 → 25 °C.
        let mut f = [0x55, 0x51, 0, 0, 0, 0, 0x00, 0x08, 0xC4, 0x09, 0];
        f[10] = checksum(&f);
        let g = [0x55, 0x52, 0, 0, 0, 0, 0, 0, 0, 0, 0xa7];
        let mut d = WitDecoder::new(WitConfig::default());
        let mut out = Vec::new();
        d.feed(&f, &mut out);
        d.feed(&g, &mut out);
        assert_eq!(out.len(), 1, "{:?}", d.stats());
        assert!((out[0].accel.z - STANDARD_GRAVITY).abs() < 1e-12);
        assert_eq!(out[0].temp_c, 25.0);
    }

    #[test]
    fn corruption_at_every_byte_loses_only_its_sample_and_split_reads_work() {
        let (bytes, _) = stream(6);
        for pos in 0..bytes.len() {
            let mut b = bytes.clone();
            b[pos] ^= 0x5a;
            let mut d = WitDecoder::new(WitConfig::default());
            let mut out = Vec::new();
            d.feed(&b[..pos / 2], &mut out);
            d.feed(&b[pos / 2..], &mut out);
            assert!(out.len() >= 5, "corrupt byte {pos}: {} samples", out.len());
            let frame_of = pos / FRAME;
            if frame_of % 3 != 2 {
                assert!(d.stats().malformed >= 1, "byte {pos} corrupted unseen");
            }
        }
    }
}
