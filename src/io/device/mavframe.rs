//! MAVLink frames both ways for the parameter protocol: a framer that takes bytes as they come
//! (garbage and split frames included) and gives whole messages with their sender, and the
//! encoding of a message from memscal (system 255, component 190, as a ground station).

use mavlink::dialects::common::MavMessage;
use mavlink::types::CharArray;
use mavlink::{MavHeader, MavlinkVersion, Message};

/// memscal's system id on the link (a ground station's).
pub const OUR_SYSTEM: u8 = 255;
/// memscal's component id (MAV_COMP_ID_MISSIONPLANNER).
pub const OUR_COMPONENT: u8 = 190;

/// A message and who sent it, in which version.
#[derive(Clone, Debug)]
pub struct Received {
    /// The sender's system id.
    pub system: u8,
    /// The sender's component id.
    pub component: u8,
    /// The frame's sequence number.
    pub sequence: u8,
    /// The frame's version (the reply goes in the same).
    pub version: MavlinkVersion,
    /// The message.
    pub msg: MavMessage,
}

/// Whole frames out of a byte stream; a frame whose checksum fails is skipped.
#[derive(Default)]
pub struct Framer {
    buf: Vec<u8>,
}

impl Framer {
    /// An empty framer.
    pub fn new() -> Framer {
        Framer::default()
    }

    /// Feed bytes; every message they complete.
    pub fn feed(&mut self, bytes: &[u8]) -> Vec<Received> {
        self.buf.extend_from_slice(bytes);
        let mut out = Vec::new();
        let mut i = 0;
        while i < self.buf.len() {
            let rest = &self.buf[i..];
            let need = match rest[0] {
                0xFE if rest.len() >= 2 => 8 + rest[1] as usize,
                0xFD if rest.len() >= 3 => {
                    12 + rest[1] as usize + if rest[2] & 1 != 0 { 13 } else { 0 }
                }
                0xFE | 0xFD => break,
                _ => {
                    i += 1;
                    continue;
                }
            };
            if rest.len() < need {
                break;
            }
            match parse(&rest[..need]) {
                Some(r) => {
                    out.push(r);
                    i += need;
                }
                None => i += 1,
            }
        }
        self.buf.drain(..i);
        out
    }
}

fn parse(f: &[u8]) -> Option<Received> {
    let len = f[1] as usize;
    let (version, id, head, seq, sys, comp) = if f[0] == 0xFE {
        (MavlinkVersion::V1, f[5] as u32, 6, f[2], f[3], f[4])
    } else {
        let id = u32::from_le_bytes([f[7], f[8], f[9], 0]);
        (MavlinkVersion::V2, id, 10, f[4], f[5], f[6])
    };
    let crc = u16::from_le_bytes([f[head + len], f[head + len + 1]]);
    if mavlink::calculate_crc(&f[1..head + len], MavMessage::extra_crc(id)) != crc {
        return None;
    }
    let msg = MavMessage::parse(version, id, &f[head..head + len]).ok()?;
    Some(Received {
        system: sys,
        component: comp,
        sequence: seq,
        version,
        msg,
    })
}

/// The autopilot a MAVLink HEARTBEAT among `bytes` names (what a port heard while it was
/// spoken to in another protocol): ArduPilot, PX4, or `None` when no heartbeat came.
pub fn heartbeat_in(bytes: &[u8]) -> Option<super::Firmware> {
    use mavlink::dialects::common::MavAutopilot;
    Framer::new()
        .feed(bytes)
        .into_iter()
        .find_map(|r| match r.msg {
            MavMessage::HEARTBEAT(h) => match h.autopilot {
                MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA => Some(super::Firmware::Ardupilot),
                MavAutopilot::MAV_AUTOPILOT_PX4 => Some(super::Firmware::Px4),
                _ => None,
            },
            _ => None,
        })
}

/// The bytes of `msg` from `(system, component)` with sequence `seq`.
pub fn encode(
    version: MavlinkVersion,
    (system, component): (u8, u8),
    seq: u8,
    msg: &MavMessage,
) -> Vec<u8> {
    let header = MavHeader {
        system_id: system.into(),
        component_id: component,
        sequence: seq,
    };
    let mut out = Vec::new();
    let _ = mavlink::write_versioned_msg(&mut out, version, header, msg);
    out
}

/// A parameter's id as the 16 bytes MAVLink carries (NUL-padded, not terminated at 16).
pub fn param_id(name: &str) -> CharArray<16> {
    CharArray::from(name)
}

/// The name in a parameter id field.
pub fn param_name(id: &CharArray<16>) -> String {
    let bytes: &[u8; 16] = id;
    let end = bytes.iter().position(|&b| b == 0).unwrap_or(16);
    String::from_utf8_lossy(&bytes[..end]).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{MavParamType, PARAM_VALUE_DATA};

    #[test]
    fn frames_split_anywhere_and_garbage_between() {
        let msg = MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: 1.5,
            param_count: 2,
            param_index: 1,
            param_id: param_id("INS_ACCOFFS_X"),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        });
        for version in [MavlinkVersion::V1, MavlinkVersion::V2] {
            let mut bytes = b"\x01\x02junk".to_vec();
            bytes.extend(encode(version, (1, 1), 7, &msg));
            bytes.extend(encode(version, (1, 1), 8, &msg));
            let mut f = Framer::new();
            let mut got = Vec::new();
            for b in bytes.chunks(3) {
                got.extend(f.feed(b));
            }
            assert_eq!(got.len(), 2, "{version:?}");
            assert_eq!(got[1].sequence, 8);
            let MavMessage::PARAM_VALUE(v) = &got[0].msg else {
                panic!("{:?}", got[0].msg)
            };
            assert_eq!(param_name(&v.param_id), "INS_ACCOFFS_X");
            assert_eq!(v.param_value, 1.5);
        }
        assert_eq!(
            param_name(&param_id("0123456789ABCDEFXYZ")),
            "0123456789ABCDEF"
        );
    }
}
