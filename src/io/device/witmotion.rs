//! A WitMotion module's offset registers over its own protocol ("WIT Standard Communication
//! Protocol", wit-motion.gitbook.io): `FF AA 69 88 B5` unlocks for 10 s, `FF AA <reg> <lo>
//! <hi>` writes a 16-bit register, `FF AA 27 <reg> 00` asks for four registers from `reg`
//! (answered by a `55 5F` frame), `FF AA 00 00 00` saves. AXOFFSET … GZOFFSET (0x05 … 0x0A) are
//! subtracted from the readings: `output = measured − offset`, in the output's counts (16 g and
//! 2000 °/s over 32768, as [`crate::io::decode::witmotion`] decodes them). The module keeps no
//! scale or misalignment.

use super::link::Link;
use super::{DeviceError, ParamDevice, Patience};
use crate::calib::device::Reduced;
use crate::io::decode::witmotion::{checksum, WitConfig, FRAME, HEAD};
use std::time::Instant;

/// The offset registers, in order: accelerometer x y z, gyroscope x y z.
pub const OFFSET_REGISTERS: [(&str, u8); 6] = [
    ("AXOFFSET", 0x05),
    ("AYOFFSET", 0x06),
    ("AZOFFSET", 0x07),
    ("GXOFFSET", 0x08),
    ("GYOFFSET", 0x09),
    ("GZOFFSET", 0x0A),
];
/// `FF AA 69 88 B5`: unlock.
pub const UNLOCK: [u8; 5] = [0xFF, 0xAA, 0x69, 0x88, 0xB5];
/// `FF AA 00 00 00`: save.
pub const SAVE: [u8; 5] = [0xFF, 0xAA, 0x00, 0x00, 0x00];
/// READADDR: the register whose write asks for a read.
pub const READADDR: u8 = 0x27;
/// The frame type of a register read's answer.
pub const REGISTERS_FRAME: u8 = 0x5F;

/// The command writing `value` to register `reg`.
pub fn write_command(reg: u8, value: i16) -> [u8; 5] {
    let [lo, hi] = value.to_le_bytes();
    [0xFF, 0xAA, reg, lo, hi]
}

/// The command asking for four registers from `reg`.
pub fn read_command(reg: u8) -> [u8; 5] {
    [0xFF, 0xAA, READADDR, reg, 0x00]
}

/// The counts per SI unit of the accelerometer's and the gyroscope's offsets.
pub fn counts_per_si(config: &WitConfig) -> (f64, f64) {
    let g = crate::calib::plan::STANDARD_GRAVITY;
    (
        32768.0 / (config.accel_full_scale_g * g),
        32768.0 / config.gyro_full_scale_dps.to_radians(),
    )
}

/// The register values (counts) of a reduced calibration's offsets: accelerometer then gyroscope.
pub fn offsets_in_counts(accel: &Reduced, gyro: &Reduced, config: &WitConfig) -> [f64; 6] {
    let (a, g) = counts_per_si(config);
    [
        accel.offset.x * a,
        accel.offset.y * a,
        accel.offset.z * a,
        gyro.offset.x * g,
        gyro.offset.y * g,
        gyro.offset.z * g,
    ]
}

/// A WitMotion module.
pub struct WitModule {
    link: Box<dyn Link>,
    pending: Vec<u8>,
    patience: Patience,
    /// The first bytes heard, kept to tell a MAVLink board answering in its own protocol.
    heard: Vec<u8>,
}

fn register(name: &str) -> Result<u8, DeviceError> {
    OFFSET_REGISTERS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, r)| *r)
        .ok_or_else(|| DeviceError::Refused {
            name: name.to_string(),
            reason: "not an offset register (AXOFFSET … GZOFFSET)".into(),
        })
}

impl WitModule {
    /// A module on `link` (nothing is sent yet).
    pub fn new(link: Box<dyn Link>, patience: Patience) -> WitModule {
        WitModule {
            link,
            pending: Vec::new(),
            patience,
            heard: Vec::new(),
        }
    }

    /// The first register of the next register frame before the deadline.
    fn next_registers(&mut self, deadline: Instant) -> Result<Option<i16>, DeviceError> {
        loop {
            let mut i = 0;
            let mut found = None;
            while i + FRAME <= self.pending.len() {
                let f = &self.pending[i..i + FRAME];
                if f[0] == HEAD && checksum(f) == f[FRAME - 1] {
                    // The answer carries no address: the frame answers the last read asked.
                    if f[1] == REGISTERS_FRAME && found.is_none() {
                        found = Some(i16::from_le_bytes([f[2], f[3]]));
                    }
                    i += FRAME;
                } else {
                    i += 1;
                }
            }
            self.pending.drain(..i);
            if found.is_some() {
                return Ok(found);
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            let bytes = self.link.recv(deadline - now)?;
            if self.heard.len() < 1 << 14 {
                self.heard.extend_from_slice(&bytes);
            }
            self.pending.extend(bytes);
        }
    }

    fn read_register(&mut self, name: &str, reg: u8) -> Result<i16, DeviceError> {
        for _ in 0..self.patience.tries {
            self.pending.clear();
            self.link.send(&UNLOCK)?;
            self.link.send(&read_command(reg))?;
            let deadline = Instant::now() + self.patience.reply;
            if let Some(v) = self.next_registers(deadline)? {
                return Ok(v);
            }
        }
        // The heartbeats on the wire say what the board is, better than a guess.
        if let Some(f) = super::mavframe::heartbeat_in(&self.heard) {
            return Err(DeviceError::WrongFirmware {
                expected: "witmotion".into(),
                found: f.name().into(),
            });
        }
        Err(DeviceError::NoReply {
            what: format!("register {name} (0x{reg:02X}; is this a WitMotion module?)"),
            tries: self.patience.tries,
            wait_ms: self.patience.reply.as_millis() as u64,
        })
    }
}

impl ParamDevice for WitModule {
    fn describe(&self) -> String {
        format!("WitMotion module on {}", self.link.name())
    }

    fn read(&mut self, name: &str) -> Result<f64, DeviceError> {
        let reg = register(name)?;
        Ok(self.read_register(name, reg)? as f64)
    }

    /// The protocol has no echo of a write: the register is read back as its echo.
    fn write(&mut self, name: &str, value: f64) -> Result<f64, DeviceError> {
        let reg = register(name)?;
        let v = value.round().clamp(i16::MIN as f64, i16::MAX as f64) as i16;
        self.link.send(&UNLOCK)?;
        self.link.send(&write_command(reg, v))?;
        Ok(self.read_register(name, reg)? as f64)
    }

    fn save(&mut self) -> Result<(), DeviceError> {
        self.link.send(&UNLOCK)?;
        self.link.send(&SAVE)
    }

    fn representable(&self, _name: &str, value: f64) -> f64 {
        value.round().clamp(i16::MIN as f64, i16::MAX as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_are_the_documented_bytes() {
        assert_eq!(write_command(0x05, -2), [0xFF, 0xAA, 0x05, 0xFE, 0xFF]);
        assert_eq!(read_command(0x08), [0xFF, 0xAA, 0x27, 0x08, 0x00]);
        let (a, g) = counts_per_si(&WitConfig::default());
        // 1 g reads 2048 counts; 1 °/s reads 16.384 counts.
        assert!((a * crate::calib::plan::STANDARD_GRAVITY - 2048.0).abs() < 1e-9);
        assert!((g * 1f64.to_radians() - 16.384).abs() < 1e-9);
    }
}
