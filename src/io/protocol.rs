//! Which decoder a connection uses, and how the simulated device encodes for it.

use super::decode::mavlink::{encode_highres, MavConfig, MavDecoder};
use super::decode::text::{TextConfig, TextDecoder};
use super::decode::witmotion::{self, WitConfig, WitDecoder};
use super::decode::Decoder;
use crate::calib::samples::Sample;

#[derive(Clone, Debug, PartialEq)]
pub enum Protocol {
    Text(TextConfig),
    Mavlink(MavConfig),
    Witmotion(WitConfig),
}

impl Protocol {
    pub fn name(&self) -> &'static str {
        match self {
            Protocol::Text(_) => "text",
            Protocol::Mavlink(_) => "mavlink",
            Protocol::Witmotion(_) => "witmotion",
        }
    }

    /// The default configuration of a protocol named on the command line.
    pub fn from_name(name: &str) -> Result<Protocol, String> {
        match name {
            "text" => Ok(Protocol::Text(TextConfig::default())),
            "mavlink" => Ok(Protocol::Mavlink(MavConfig::default())),
            "witmotion" => Ok(Protocol::Witmotion(WitConfig::default())),
            _ => Err(format!(
                "unknown protocol '{name}': expected text, mavlink or witmotion"
            )),
        }
    }

    /// A protocol with the options a technician gives: the text column map and units, the
    /// MAVLink IMU. Options that do not apply to the protocol are ignored.
    pub fn configured(
        name: &str,
        columns: Option<&str>,
        accel_unit: &str,
        gyro_unit: &str,
        imu: u8,
    ) -> Result<Protocol, String> {
        let mut p = Protocol::from_name(name)?;
        match &mut p {
            Protocol::Text(c) => {
                if let Some(spec) = columns.filter(|s| !s.trim().is_empty()) {
                    c.columns = Some(super::decode::text::Column::parse_map(spec)?);
                }
                c.accel = accel_unit.parse()?;
                c.gyro = gyro_unit.parse()?;
            }
            Protocol::Mavlink(c) => c.imu = imu,
            Protocol::Witmotion(_) => {}
        }
        Ok(p)
    }

    pub fn decoder(&self) -> Box<dyn Decoder> {
        match self {
            Protocol::Text(c) => Box::new(TextDecoder::new(c.clone())),
            Protocol::Mavlink(c) => Box::new(MavDecoder::new(*c)),
            Protocol::Witmotion(c) => Box::new(WitDecoder::new(*c)),
        }
    }
}

/// Bytes a device speaking `protocol` would send for one sample (with its own time).
/// Text: `t,ax,ay,az,gx,gy,gz[,temp]` in SI; MAVLink: HIGHRES_IMU v2; WitMotion: a time frame,
/// then acceleration and angular rate.
pub fn encode(protocol: &Protocol, seq: u64, s: &Sample) -> Vec<u8> {
    match protocol {
        Protocol::Text(_) => {
            let mut b = ryu::Buffer::new();
            let mut line = String::with_capacity(128);
            for (k, v) in [
                s.t_s, s.accel.x, s.accel.y, s.accel.z, s.gyro.x, s.gyro.y, s.gyro.z,
            ]
            .iter()
            .enumerate()
            {
                if k > 0 {
                    line.push(',');
                }
                line.push_str(b.format(*v));
            }
            if s.temp_c.is_finite() {
                line.push(',');
                line.push_str(b.format(s.temp_c));
            }
            line.push('\n');
            line.into_bytes()
        }
        Protocol::Mavlink(_) => encode_highres(
            mavlink::MavlinkVersion::V2,
            seq as u8,
            s.t_s,
            &s.accel,
            &s.gyro,
            s.temp_c,
        ),
        Protocol::Witmotion(c) => {
            let ms = (s.t_s * 1000.0).round() as u64;
            let (h, m, sec, milli) = (
                (ms / 3_600_000) % 24,
                (ms / 60_000) % 60,
                (ms / 1000) % 60,
                ms % 1000,
            );
            let mut f = [0u8; witmotion::FRAME];
            f[0] = witmotion::HEAD;
            f[1] = 0x50;
            f[5] = h as u8;
            f[6] = m as u8;
            f[7] = sec as u8;
            f[8..10].copy_from_slice(&(milli as u16).to_le_bytes());
            f[10] = witmotion::checksum(&f);
            let mut out = f.to_vec();
            out.extend(witmotion::encode_sample(&s.accel, &s.gyro, s.temp_c, c));
            out
        }
    }
}
