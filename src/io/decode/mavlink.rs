//! MAVLink v1 and v2 (common dialect): HIGHRES_IMU, SCALED_IMU/2/3 and RAW_IMU of one chosen IMU.
//!
//! Framing and the checksum are checked here so that a frame split across reads, or garbage
//! before it, costs nothing; the payload is parsed by the `mavlink` crate.

use super::{hex, DecodeStats, Decoder, DeviceSample};
use crate::calib::plan::STANDARD_GRAVITY;
use mavlink::dialects::common::MavMessage;
use mavlink::{MavlinkVersion, Message};
use nalgebra::Vector3;

const STX_V1: u8 = 0xFE;
const STX_V2: u8 = 0xFD;
const SIGNED: u8 = 0x01;

/// Which of a MAVLink stream's IMU messages to read, and RAW_IMU's counts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MavConfig {
    /// 0 for HIGHRES_IMU id 0, SCALED_IMU and RAW_IMU id 0; 1 for SCALED_IMU2; 2 for SCALED_IMU3.
    pub imu: u8,
    /// RAW_IMU counts: accelerometer counts per g (1000: ArduPilot's mg).
    pub raw_accel_per_g: f64,
    /// RAW_IMU counts: gyroscope counts per rad/s (1000: ArduPilot's mrad/s).
    pub raw_gyro_per_rads: f64,
}

impl Default for MavConfig {
    fn default() -> Self {
        MavConfig {
            imu: 0,
            raw_accel_per_g: 1000.0,
            raw_gyro_per_rads: 1000.0,
        }
    }
}

/// Decodes MAVLink v1 and v2 frames (signed or not): HIGHRES_IMU, SCALED_IMU, SCALED_IMU2/3 and
/// RAW_IMU of the configured IMU become samples; other messages are skipped, frames whose
/// checksum fails are counted as malformed.
pub struct MavDecoder {
    config: MavConfig,
    buf: Vec<u8>,
    stats: DecodeStats,
}

/// Length of the whole frame starting at `b[0]`, once its header is in.
fn frame_len(b: &[u8]) -> Option<usize> {
    match *b.first()? {
        STX_V1 => Some(8 + *b.get(1)? as usize),
        STX_V2 => {
            let len = *b.get(1)? as usize;
            let signed = b.get(2)? & SIGNED != 0;
            Some(12 + len + if signed { 13 } else { 0 })
        }
        _ => None,
    }
}

/// `(version, msgid, payload)` of a complete frame whose checksum holds.
fn check(f: &[u8]) -> Option<(MavlinkVersion, u32, &[u8])> {
    let len = f[1] as usize;
    let (version, id, head) = if f[0] == STX_V1 {
        (MavlinkVersion::V1, f[5] as u32, 6)
    } else {
        (
            MavlinkVersion::V2,
            u32::from_le_bytes([f[7], f[8], f[9], 0]),
            10,
        )
    };
    let crc = u16::from_le_bytes([f[head + len], f[head + len + 1]]);
    let extra = MavMessage::extra_crc(id);
    (mavlink::calculate_crc(&f[1..head + len], extra) == crc).then_some((
        version,
        id,
        &f[head..head + len],
    ))
}

impl MavDecoder {
    /// A decoder of the IMU `config` names.
    pub fn new(config: MavConfig) -> MavDecoder {
        MavDecoder {
            config,
            buf: Vec::new(),
            stats: DecodeStats::default(),
        }
    }

    fn sample(&self, msg: &MavMessage) -> Option<DeviceSample> {
        let imu = self.config.imu;
        let g = STANDARD_GRAVITY;
        // A field of exactly zero on every axis is a message without a magnetometer.
        let field = |v: Vector3<f64>| (v != Vector3::zeros()).then_some(v);
        let scaled = |t: u32, a: [i16; 3], w: [i16; 3], temp: i16, mag: [i16; 3]| DeviceSample {
            device_time_s: Some(t as f64 / 1000.0),
            accel: Vector3::new(a[0] as f64, a[1] as f64, a[2] as f64) * g / 1000.0,
            gyro: Vector3::new(w[0] as f64, w[1] as f64, w[2] as f64) / 1000.0,
            // 0 means "not sent" in SCALED_IMU's temperature extension.
            temp_c: if temp == 0 {
                f64::NAN
            } else {
                temp as f64 / 100.0
            },
            table_dps: None,
            // SCALED_IMU*: milligauss.
            mag: field(Vector3::new(mag[0] as f64, mag[1] as f64, mag[2] as f64) * 0.1),
        };
        match msg {
            MavMessage::HIGHRES_IMU(m) if m.id == imu => Some(DeviceSample {
                device_time_s: Some(m.time_usec as f64 / 1e6),
                accel: Vector3::new(m.xacc, m.yacc, m.zacc).cast(),
                gyro: Vector3::new(m.xgyro, m.ygyro, m.zgyro).cast(),
                temp_c: m.temperature as f64,
                table_dps: None,
                // HIGHRES_IMU: gauss.
                mag: field(Vector3::new(m.xmag, m.ymag, m.zmag).cast::<f64>() * 100.0),
            }),
            MavMessage::SCALED_IMU(m) if imu == 0 => Some(scaled(
                m.time_boot_ms,
                [m.xacc, m.yacc, m.zacc],
                [m.xgyro, m.ygyro, m.zgyro],
                m.temperature,
                [m.xmag, m.ymag, m.zmag],
            )),
            MavMessage::SCALED_IMU2(m) if imu == 1 => Some(scaled(
                m.time_boot_ms,
                [m.xacc, m.yacc, m.zacc],
                [m.xgyro, m.ygyro, m.zgyro],
                m.temperature,
                [m.xmag, m.ymag, m.zmag],
            )),
            MavMessage::SCALED_IMU3(m) if imu == 2 => Some(scaled(
                m.time_boot_ms,
                [m.xacc, m.yacc, m.zacc],
                [m.xgyro, m.ygyro, m.zgyro],
                m.temperature,
                [m.xmag, m.ymag, m.zmag],
            )),
            MavMessage::RAW_IMU(m) if m.id == imu => Some(DeviceSample {
                device_time_s: Some(m.time_usec as f64 / 1e6),
                accel: Vector3::new(m.xacc as f64, m.yacc as f64, m.zacc as f64) * g
                    / self.config.raw_accel_per_g,
                gyro: Vector3::new(m.xgyro as f64, m.ygyro as f64, m.zgyro as f64)
                    / self.config.raw_gyro_per_rads,
                temp_c: if m.temperature == 0 {
                    f64::NAN
                } else {
                    m.temperature as f64 / 100.0
                },
                table_dps: None,
                // RAW_IMU's field is the sensor's raw reading; ArduPilot sends milligauss.
                mag: field(Vector3::new(m.xmag as f64, m.ymag as f64, m.zmag as f64) * 0.1),
            }),
            _ => None,
        }
    }
}

impl Decoder for MavDecoder {
    fn feed(&mut self, bytes: &[u8], out: &mut Vec<DeviceSample>) {
        self.stats.bytes += bytes.len() as u64;
        self.buf.extend_from_slice(bytes);
        let mut i = 0;
        let mut skipping = false;
        while i < self.buf.len() {
            let rest = &self.buf[i..];
            let Some(len) = frame_len(rest) else {
                if rest[0] == STX_V1 || rest[0] == STX_V2 {
                    break; // header not complete yet
                }
                i += 1;
                continue; // garbage between frames
            };
            if rest.len() < len {
                break;
            }
            match check(&rest[..len]) {
                Some((version, id, payload)) => {
                    if let Ok(msg) = MavMessage::parse(version, id, payload) {
                        if let Some(s) = self.sample(&msg) {
                            out.push(s);
                            self.stats.samples += 1;
                        }
                    }
                    i += len;
                    skipping = false;
                }
                None => {
                    // A bad checksum, or a 0xFD/0xFE inside garbage: resync one byte on.
                    if !skipping {
                        let bad = hex(&rest[..len.min(rest.len())]);
                        self.stats.bad(|| bad);
                        skipping = true;
                    }
                    i += 1;
                }
            }
        }
        self.buf.drain(..i);
    }

    fn stats(&self) -> &DecodeStats {
        &self.stats
    }
}

/// A HIGHRES_IMU frame, as a device would send it (the crate's own encoder).
pub fn encode_highres(
    version: MavlinkVersion,
    seq: u8,
    t_s: f64,
    accel: &Vector3<f64>,
    gyro: &Vector3<f64>,
    temp_c: f64,
) -> Vec<u8> {
    let msg = MavMessage::HIGHRES_IMU(mavlink::dialects::common::HIGHRES_IMU_DATA {
        time_usec: (t_s * 1e6).round() as u64,
        xacc: accel.x as f32,
        yacc: accel.y as f32,
        zacc: accel.z as f32,
        xgyro: gyro.x as f32,
        ygyro: gyro.y as f32,
        zgyro: gyro.z as f32,
        temperature: if temp_c.is_finite() {
            temp_c as f32
        } else {
            0.0
        },
        ..Default::default()
    });
    let header = mavlink::MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: seq,
    };
    let mut out = Vec::new();
    // Writing into a Vec cannot fail.
    let _ = mavlink::write_versioned_msg(&mut out, version, header, &msg);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{RAW_IMU_DATA, SCALED_IMU2_DATA};

    fn frames(version: MavlinkVersion, n: usize) -> Vec<u8> {
        (0..n)
            .flat_map(|k| {
                encode_highres(
                    version,
                    k as u8,
                    0.01 * k as f64,
                    &Vector3::new(0.0, 0.5 * k as f64, 9.8),
                    &Vector3::new(0.1, 0.0, -0.2),
                    30.0,
                )
            })
            .collect()
    }

    fn decode(cfg: MavConfig, chunks: &[&[u8]]) -> (Vec<DeviceSample>, DecodeStats) {
        let mut d = MavDecoder::new(cfg);
        let mut out = Vec::new();
        for c in chunks {
            d.feed(c, &mut out);
        }
        (out, d.stats().clone())
    }

    #[test]
    fn highres_v1_and_v2_with_garbage_between() {
        for version in [MavlinkVersion::V1, MavlinkVersion::V2] {
            let mut bytes = b"\x00garbage\xfd\x01".to_vec();
            for f in frames(version, 4).chunks(1) {
                bytes.extend_from_slice(f);
            }
            let (out, _) = decode(MavConfig::default(), &[&bytes]);
            assert_eq!(out.len(), 4, "{version:?}");
            assert_eq!(out[3].device_time_s, Some(0.03));
            assert!((out[3].accel.y - 1.5).abs() < 1e-6);
            assert_eq!(out[0].temp_c, 30.0);
        }
    }

    #[test]
    fn scaled_and_raw_imu_pick_the_chosen_imu() {
        let header = mavlink::MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        };
        let mut bytes = Vec::new();
        let s2 = MavMessage::SCALED_IMU2(SCALED_IMU2_DATA {
            time_boot_ms: 1500,
            zacc: 1000,
            xgyro: -500,
            // Milligauss: 0.1 µT each.
            xmag: 200,
            zmag: -450,
            ..Default::default()
        });
        let raw = MavMessage::RAW_IMU(RAW_IMU_DATA {
            time_usec: 7,
            zacc: 4096,
            id: 1,
            ..Default::default()
        });
        for m in [&s2, &raw] {
            mavlink::write_versioned_msg(&mut bytes, MavlinkVersion::V2, header, m).unwrap();
        }
        let cfg = MavConfig {
            imu: 1,
            raw_accel_per_g: 4096.0,
            ..Default::default()
        };
        let (out, _) = decode(cfg, &[&bytes]);
        assert_eq!(out.len(), 2);
        assert!((out[0].accel.z - STANDARD_GRAVITY).abs() < 1e-12);
        assert!((out[0].gyro.x + 0.5).abs() < 1e-12);
        assert_eq!(out[0].device_time_s, Some(1.5));
        assert_eq!(out[0].mag, Some(Vector3::new(20.0, 0.0, -45.0)));
        assert!((out[1].accel.z - STANDARD_GRAVITY).abs() < 1e-12);
        assert_eq!(out[1].mag, None, "a field of zero on every axis is none");
        let (none, _) = decode(MavConfig::default(), &[&bytes]);
        assert!(none.is_empty(), "IMU 0 sends nothing here");
    }

    #[test]
    fn corruption_at_every_byte_and_split_reads() {
        for version in [MavlinkVersion::V1, MavlinkVersion::V2] {
            let bytes = frames(version, 5);
            let (whole, _) = decode(MavConfig::default(), &[&bytes]);
            for cut in 0..bytes.len() {
                let (out, _) = decode(MavConfig::default(), &[&bytes[..cut], &bytes[cut..]]);
                assert_eq!(out, whole, "{version:?} cut at {cut}");
            }
            for pos in 0..bytes.len() {
                let mut b = bytes.clone();
                b[pos] ^= 0x21;
                let (out, _) = decode(MavConfig::default(), &[&b]);
                // Every byte is under the checksum or is the start marker: the corrupted frame
                // is lost, and a corrupted length may cost its neighbour; never more, never none.
                assert!(
                    (3..=4).contains(&out.len()),
                    "{version:?} byte {pos}: {} of 5",
                    out.len()
                );
            }
        }
    }
}
