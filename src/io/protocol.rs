//! Which decoder a connection uses, and how the simulated device encodes for it.

use super::decode::config::ConfigError;
use super::decode::mavlink::{encode_highres, MavConfig, MavDecoder};
use super::decode::text::{TextConfig, TextDecoder};
use super::decode::units::{AccelUnit, GyroUnit};
use super::decode::witmotion::{self, WitConfig, WitDecoder};
use super::decode::Decoder;
use crate::calib::core::samples::Reading;

/// What a connection's bytes are, with the settings of its decoder (`--protocol`).
#[derive(Clone, Debug, PartialEq)]
pub enum Protocol {
    /// Lines of numbers (`text`): the column map and units.
    Text(TextConfig),
    /// MAVLink v1/v2 (`mavlink`): which IMU, and RAW_IMU's counts.
    Mavlink(MavConfig),
    /// WitMotion's 11-byte frames (`witmotion`): fixed full scales.
    Witmotion(WitConfig),
}

impl Protocol {
    /// The name the command line and the Connect page use: `text`, `mavlink` or `witmotion`.
    pub fn name(&self) -> &'static str {
        match self {
            Protocol::Text(_) => "text",
            Protocol::Mavlink(_) => "mavlink",
            Protocol::Witmotion(_) => "witmotion",
        }
    }

    /// The default configuration of a protocol named on the command line.
    pub fn from_name(name: &str) -> Result<Protocol, ConfigError> {
        match name {
            "text" => Ok(Protocol::Text(TextConfig::default())),
            "mavlink" => Ok(Protocol::Mavlink(MavConfig::default())),
            "witmotion" => Ok(Protocol::Witmotion(WitConfig::default())),
            _ => Err(ConfigError::UnknownProtocol(name.to_string())),
        }
    }

    /// A protocol with the options a technician gives: the text column map and units, the
    /// MAVLink IMU. The units are the text protocol's (MAVLink keeps its own for RAW_IMU).
    pub fn configured(
        name: &str,
        columns: Option<&str>,
        accel_unit: &str,
        gyro_unit: &str,
        imu: u8,
    ) -> Result<Protocol, ConfigError> {
        let mut p = Protocol::from_name(name)?;
        if let Protocol::Text(_) = p {
            p = Protocol::with_units(name, columns, Some(accel_unit), Some(gyro_unit), imu)?;
        } else if let Protocol::Mavlink(c) = &mut p {
            c.imu = imu;
        }
        Ok(p)
    }

    /// A protocol with the command line's options. `--accel-unit`/`--gyro-unit` set the text
    /// protocol's units (default m/s² and rad/s) and MAVLink RAW_IMU's counts (default `mg` and
    /// `mrads`, ArduPilot's); WitMotion's frames have fixed units, so a unit given for it is refused.
    pub fn with_units(
        name: &str,
        columns: Option<&str>,
        accel_unit: Option<&str>,
        gyro_unit: Option<&str>,
        imu: u8,
    ) -> Result<Protocol, ConfigError> {
        let mut p = Protocol::from_name(name)?;
        let accel: Option<AccelUnit> = accel_unit.map(str::parse).transpose()?;
        let gyro: Option<GyroUnit> = gyro_unit.map(str::parse).transpose()?;
        match &mut p {
            Protocol::Text(c) => {
                if let Some(spec) = columns.filter(|s| !s.trim().is_empty()) {
                    c.columns = Some(super::decode::text::Column::parse_map(spec)?);
                }
                c.accel = accel.unwrap_or(c.accel);
                c.gyro = gyro.unwrap_or(c.gyro);
            }
            Protocol::Mavlink(c) => {
                c.imu = imu;
                if let Some(a) = accel {
                    c.raw_accel_per_g = a.per_g();
                }
                if let Some(g) = gyro {
                    c.raw_gyro_per_rads = g.per_rads();
                }
            }
            Protocol::Witmotion(_) => {
                for (flag, given) in [("--accel-unit", accel_unit), ("--gyro-unit", gyro_unit)] {
                    if let Some(u) = given {
                        return Err(ConfigError::FixedUnits {
                            flag,
                            unit: u.to_string(),
                        });
                    }
                }
            }
        }
        Ok(p)
    }

    /// A new decoder of this protocol (each connection's own, with its own counts).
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
pub fn encode(protocol: &Protocol, seq: u64, s: &Reading) -> Vec<u8> {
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
            f64::from(s.temp_c),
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
            out.extend(witmotion::encode_sample(
                &s.accel,
                &s.gyro,
                f64::from(s.temp_c),
                c,
            ));
            out
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mavlink_raw_imu_takes_the_units_given() {
        let Protocol::Mavlink(c) =
            Protocol::with_units("mavlink", None, Some("counts:4096"), Some("mrads"), 0).unwrap()
        else {
            panic!("not mavlink")
        };
        assert!((c.raw_accel_per_g - 4096.0).abs() < 1e-9);
        assert!((c.raw_gyro_per_rads - 1000.0).abs() < 1e-9);
        let Protocol::Mavlink(c) =
            Protocol::with_units("mavlink", None, None, Some("counts:16.4"), 0).unwrap()
        else {
            panic!("not mavlink")
        };
        assert_eq!(c.raw_accel_per_g, 1000.0, "the default stays");
        assert!((c.raw_gyro_per_rads - 16.4 * 180.0 / std::f64::consts::PI).abs() < 1e-9);
        let e = Protocol::with_units("witmotion", None, Some("g"), None, 0).unwrap_err();
        assert_eq!(
            e,
            ConfigError::FixedUnits {
                flag: "--accel-unit",
                unit: "g".into()
            }
        );
        assert!(e.to_string().contains("--accel-unit g"), "{e}");
    }
}
