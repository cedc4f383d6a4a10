//! MAVLink's parameter protocol from the ground station's side (mavlink.io/en/services/parameter.html):
//! `PARAM_REQUEST_READ` → `PARAM_VALUE`; `PARAM_SET` → the echoed `PARAM_VALUE`, compared; each
//! request sent again when its reply is lost, a bounded number of times. Integer parameters
//! travel in the float field as the board announces in AUTOPILOT_VERSION: byte-wise
//! (`MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE`, PX4) or by value
//! (`MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST`, ArduPilot).

use super::link::Link;
use super::mavframe::{self, Framer, Received, OUR_COMPONENT, OUR_SYSTEM};
use super::{DeviceError, Firmware, ParamDevice, Patience};
use mavlink::dialects::common::{
    MavAutopilot, MavCmd, MavMessage, MavParamType, COMMAND_LONG_DATA, PARAM_REQUEST_READ_DATA,
    PARAM_SET_DATA,
};
use mavlink::MavlinkVersion;
use std::collections::HashMap;
use std::time::Instant;

/// `MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE`.
pub const CAP_BYTEWISE: u64 = 16;
/// `MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST`.
pub const CAP_C_CAST: u64 = 131_072;
/// `MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT` (deprecated; read as a C cast).
pub const CAP_PARAM_FLOAT: u64 = 2;
/// AUTOPILOT_VERSION's message id (MAV_CMD_REQUEST_MESSAGE's param1).
pub const AUTOPILOT_VERSION_ID: f32 = 148.0;

/// How integer parameters ride in PARAM_VALUE's float.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IntEncoding {
    /// The integer's bytes in the float's bytes (PX4).
    Bytewise,
    /// The integer's value converted to float (ArduPilot).
    CCast,
}

impl IntEncoding {
    /// The float that carries integer `v` of type `t`.
    pub fn encode(self, t: MavParamType, v: f64) -> f32 {
        if !is_integer(t) {
            return v as f32;
        }
        match self {
            IntEncoding::CCast => v as f32,
            IntEncoding::Bytewise => {
                let i = v.round() as i64;
                let bits: u32 = match t {
                    MavParamType::MAV_PARAM_TYPE_UINT8 => (i as u8) as u32,
                    MavParamType::MAV_PARAM_TYPE_INT8 => (i as i8 as u8) as u32,
                    MavParamType::MAV_PARAM_TYPE_UINT16 => (i as u16) as u32,
                    MavParamType::MAV_PARAM_TYPE_INT16 => (i as i16 as u16) as u32,
                    MavParamType::MAV_PARAM_TYPE_UINT32 => i as u32,
                    _ => i as i32 as u32,
                };
                f32::from_bits(bits)
            }
        }
    }

    /// The value a float of type `t` carries.
    pub fn decode(self, t: MavParamType, f: f32) -> f64 {
        if !is_integer(t) {
            return f as f64;
        }
        match self {
            IntEncoding::CCast => (f as f64).round(),
            IntEncoding::Bytewise => {
                let b = f.to_bits();
                match t {
                    MavParamType::MAV_PARAM_TYPE_UINT8 => (b as u8) as f64,
                    MavParamType::MAV_PARAM_TYPE_INT8 => (b as u8 as i8) as f64,
                    MavParamType::MAV_PARAM_TYPE_UINT16 => (b as u16) as f64,
                    MavParamType::MAV_PARAM_TYPE_INT16 => (b as u16 as i16) as f64,
                    MavParamType::MAV_PARAM_TYPE_UINT32 => b as f64,
                    _ => (b as i32) as f64,
                }
            }
        }
    }

    /// The encoding a capabilities word announces, if it announces one.
    pub fn announced(capabilities: u64) -> Option<IntEncoding> {
        if capabilities & CAP_BYTEWISE != 0 {
            Some(IntEncoding::Bytewise)
        } else if capabilities & (CAP_C_CAST | CAP_PARAM_FLOAT) != 0 {
            Some(IntEncoding::CCast)
        } else {
            None
        }
    }
}

/// Whether a parameter type is an integer.
pub fn is_integer(t: MavParamType) -> bool {
    !matches!(
        t,
        MavParamType::MAV_PARAM_TYPE_REAL32 | MavParamType::MAV_PARAM_TYPE_REAL64
    )
}

/// A flight controller's parameters over MAVLink.
pub struct MavParams {
    link: Box<dyn Link>,
    framer: Framer,
    firmware: Firmware,
    target: (u8, u8),
    version: MavlinkVersion,
    encoding: IntEncoding,
    /// How the encoding was learnt, for the output.
    pub encoding_source: String,
    types: HashMap<String, MavParamType>,
    seq: u8,
    patience: Patience,
    /// Requests sent again because their reply did not come.
    pub resent: u32,
    /// The board's UID from AUTOPILOT_VERSION (`uid2`, else `uid`), hex, when it gave one.
    pub uid: Option<String>,
}

/// AUTOPILOT_VERSION's board identity in hex: `uid2`'s 18 bytes when not all zero (MAVLink's
/// message definition: it "supersedes the uid field. If this is non-zero, use this field,
/// otherwise use uid"), else `uid` (16 digits) when not zero.
pub fn board_uid(uid: u64, uid2: &[u8]) -> Option<String> {
    if uid2.iter().any(|b| *b != 0) {
        return Some(uid2.iter().map(|b| format!("{b:02X}")).collect());
    }
    (uid != 0).then(|| format!("{uid:016X}"))
}

impl MavParams {
    /// Listen for the board's HEARTBEAT (its system and component), check its autopilot against
    /// `firmware`, and ask AUTOPILOT_VERSION for the integer encoding (the firmware's own when
    /// the board does not say).
    pub fn connect(
        link: Box<dyn Link>,
        firmware: Firmware,
        patience: Patience,
    ) -> Result<MavParams, DeviceError> {
        let mut p = MavParams::on(link, firmware, patience);
        p.heartbeat()?;
        p.learn_encoding(p.encoding)?;
        Ok(p)
    }

    /// The board's UID (AUTOPILOT_VERSION `uid`, else `uid2`, in hex), whatever its autopilot:
    /// `None` when no HEARTBEAT comes within `patience.heartbeat` (no flight controller on the
    /// link) or when the board tells no UID.
    pub fn board_identity(
        link: Box<dyn Link>,
        patience: Patience,
    ) -> Result<Option<String>, DeviceError> {
        let mut p = MavParams::on(link, Firmware::Ardupilot, patience);
        if p.listen()?.is_none() {
            return Ok(None);
        }
        p.learn_encoding(p.encoding)?;
        Ok(p.uid)
    }

    /// A client on `link`, nothing sent or heard yet: the usual ids, `firmware`'s own encoding.
    fn on(link: Box<dyn Link>, firmware: Firmware, patience: Patience) -> MavParams {
        let default = match firmware {
            Firmware::Px4 => IntEncoding::Bytewise,
            _ => IntEncoding::CCast,
        };
        MavParams {
            link,
            framer: Framer::new(),
            firmware,
            target: (1, 1),
            version: MavlinkVersion::V2,
            encoding: default,
            encoding_source: String::new(),
            types: HashMap::new(),
            seq: 0,
            patience,
            resent: 0,
            uid: None,
        }
    }

    /// The encoding in use.
    pub fn encoding(&self) -> IntEncoding {
        self.encoding
    }

    /// Listen for the board's HEARTBEAT: its system, component and version taken, its message
    /// returned (`None` when none came).
    fn listen(&mut self) -> Result<Option<Received>, DeviceError> {
        let deadline = Instant::now() + self.patience.heartbeat;
        let got = self.pump(deadline, |r| match &r.msg {
            MavMessage::HEARTBEAT(h) => h.autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID,
            _ => false,
        })?;
        if let Some(r) = &got {
            self.target = (r.system, r.component);
            self.version = r.version;
        }
        Ok(got)
    }

    fn heartbeat(&mut self) -> Result<(), DeviceError> {
        let Some(r) = self.listen()? else {
            // No heartbeat: the usual ids, and the parameter replies decide.
            return Ok(());
        };
        if let MavMessage::HEARTBEAT(h) = &r.msg {
            let found = match h.autopilot {
                MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA => Some(Firmware::Ardupilot),
                MavAutopilot::MAV_AUTOPILOT_PX4 => Some(Firmware::Px4),
                _ => None,
            };
            if let Some(f) = found.filter(|f| *f != self.firmware) {
                return Err(DeviceError::WrongFirmware {
                    expected: self.firmware.name().into(),
                    found: f.name().into(),
                });
            }
        }
        Ok(())
    }

    fn learn_encoding(&mut self, default: IntEncoding) -> Result<(), DeviceError> {
        for _ in 0..self.patience.tries.min(4) {
            // MAV_CMD_REQUEST_MESSAGE, and the older MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES
            // (superseded, still what some boards answer).
            #[allow(deprecated)]
            let old = MavCmd::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES;
            for (cmd, p1) in [
                (MavCmd::MAV_CMD_REQUEST_MESSAGE, AUTOPILOT_VERSION_ID),
                (old, 1.0),
            ] {
                self.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                    target_system: self.target.0,
                    target_component: self.target.1,
                    command: cmd,
                    param1: p1,
                    ..Default::default()
                }))?;
            }
            let deadline = Instant::now() + self.patience.reply;
            let got = self.pump(deadline, |r| {
                matches!(r.msg, MavMessage::AUTOPILOT_VERSION(_))
            })?;
            if let Some(Received {
                msg: MavMessage::AUTOPILOT_VERSION(v),
                ..
            }) = got
            {
                let caps = v.capabilities.bits();
                self.uid = board_uid(v.uid, &v.uid2);
                match IntEncoding::announced(caps) {
                    Some(e) => {
                        self.encoding = e;
                        self.encoding_source =
                            format!("announced in AUTOPILOT_VERSION (capabilities 0x{caps:x})");
                    }
                    None => {
                        self.encoding = default;
                        self.encoding_source = format!(
                            "AUTOPILOT_VERSION announces no encoding (capabilities 0x{caps:x}): {}'s own",
                            self.firmware.name()
                        );
                    }
                }
                return Ok(());
            }
            self.resent += 1;
        }
        self.encoding = default;
        self.encoding_source = format!(
            "no AUTOPILOT_VERSION came: {}'s own encoding assumed",
            self.firmware.name()
        );
        Ok(())
    }

    fn send(&mut self, msg: &MavMessage) -> Result<(), DeviceError> {
        let bytes = mavframe::encode(self.version, (OUR_SYSTEM, OUR_COMPONENT), self.seq, msg);
        self.seq = self.seq.wrapping_add(1);
        self.link.send(&bytes)
    }

    /// Read until a message `want` accepts, or the deadline.
    fn pump(
        &mut self,
        deadline: Instant,
        mut want: impl FnMut(&Received) -> bool,
    ) -> Result<Option<Received>, DeviceError> {
        loop {
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            let bytes = self.link.recv(deadline - now)?;
            for r in self.framer.feed(&bytes) {
                if want(&r) {
                    return Ok(Some(r));
                }
            }
        }
    }

    /// The next PARAM_VALUE for `name` before the deadline: its type and value.
    fn value_of(
        &mut self,
        name: &str,
        deadline: Instant,
    ) -> Result<Option<(MavParamType, f64)>, DeviceError> {
        let target = self.target;
        let got = self.pump(deadline, |r| match &r.msg {
            MavMessage::PARAM_VALUE(v) => {
                r.system == target.0 && mavframe::param_name(&v.param_id) == name
            }
            _ => false,
        })?;
        Ok(match got.map(|r| r.msg) {
            Some(MavMessage::PARAM_VALUE(v)) => {
                self.types.insert(name.to_string(), v.param_type);
                Some((
                    v.param_type,
                    self.encoding.decode(v.param_type, v.param_value),
                ))
            }
            _ => None,
        })
    }

    fn no_reply(&self, what: String) -> DeviceError {
        DeviceError::NoReply {
            what,
            tries: self.patience.tries,
            wait_ms: self.patience.reply.as_millis() as u64,
        }
    }

    /// The type the board reported for `name` (after a read), REAL32 before.
    pub fn type_of(&self, name: &str) -> MavParamType {
        self.types
            .get(name)
            .copied()
            .unwrap_or(MavParamType::MAV_PARAM_TYPE_REAL32)
    }
}

impl ParamDevice for MavParams {
    fn identity(&self) -> Option<String> {
        self.uid.clone()
    }

    fn describe(&self) -> String {
        let uid = match &self.uid {
            Some(u) => format!("; board UID {u}"),
            None => String::new(),
        };
        format!(
            "{} on {} (system {}, component {}; integers {}{uid})",
            self.firmware.name(),
            self.link.name(),
            self.target.0,
            self.target.1,
            match self.encoding {
                IntEncoding::Bytewise => "byte-wise",
                IntEncoding::CCast => "by value",
            }
        )
    }

    fn read(&mut self, name: &str) -> Result<f64, DeviceError> {
        for attempt in 0..self.patience.tries {
            if attempt > 0 {
                self.resent += 1;
            }
            self.send(&MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
                param_index: -1,
                target_system: self.target.0,
                target_component: self.target.1,
                param_id: mavframe::param_id(name),
            }))?;
            let deadline = Instant::now() + self.patience.reply;
            if let Some((_, v)) = self.value_of(name, deadline)? {
                return Ok(v);
            }
        }
        Err(self.no_reply(format!("PARAM_VALUE for {name}")))
    }

    fn write(&mut self, name: &str, value: f64) -> Result<f64, DeviceError> {
        let t = self.type_of(name);
        let wanted = self.encoding.decode(t, self.encoding.encode(t, value));
        let mut last = None;
        for attempt in 0..self.patience.tries {
            if attempt > 0 {
                self.resent += 1;
            }
            self.send(&MavMessage::PARAM_SET(PARAM_SET_DATA {
                param_value: self.encoding.encode(t, value),
                target_system: self.target.0,
                target_component: self.target.1,
                param_id: mavframe::param_id(name),
                param_type: t,
            }))?;
            let deadline = Instant::now() + self.patience.reply;
            // A late reply to an earlier request may carry the old value: keep listening
            // for the echo of this one until the attempt's time is up.
            while let Some((_, v)) = self.value_of(name, deadline)? {
                if v == wanted {
                    return Ok(v);
                }
                last = Some(v);
            }
        }
        match last {
            Some(held) => Err(DeviceError::Mismatch {
                name: name.to_string(),
                asked: wanted,
                held,
                tries: self.patience.tries,
            }),
            None => Err(self.no_reply(format!("the echo (PARAM_VALUE) of PARAM_SET {name}"))),
        }
    }

    fn save(&mut self) -> Result<(), DeviceError> {
        // ArduPilot and PX4 store every PARAM_SET in their parameter storage at once.
        Ok(())
    }

    fn representable(&self, name: &str, value: f64) -> f64 {
        let t = self.type_of(name);
        self.encoding.decode(t, self.encoding.encode(t, value))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integers_both_ways_in_both_encodings() {
        let t = MavParamType::MAV_PARAM_TYPE_INT32;
        // A PX4 device id above 2^24: exact byte-wise, rounded by value.
        let id = 16_777_217.0;
        let b = IntEncoding::Bytewise.encode(t, id);
        assert_eq!(b.to_bits(), 16_777_217);
        assert_eq!(IntEncoding::Bytewise.decode(t, b), id);
        assert_eq!(IntEncoding::CCast.encode(t, 3.0), 3.0);
        assert_eq!(IntEncoding::CCast.decode(t, 3.0), 3.0);
        let i8t = MavParamType::MAV_PARAM_TYPE_INT8;
        assert_eq!(IntEncoding::Bytewise.encode(i8t, -1.0).to_bits(), 0xff);
        assert_eq!(
            IntEncoding::Bytewise.decode(i8t, f32::from_bits(0xff)),
            -1.0
        );
        let r = MavParamType::MAV_PARAM_TYPE_REAL32;
        assert_eq!(IntEncoding::Bytewise.encode(r, 1.25), 1.25);
        assert_eq!(
            IntEncoding::announced(CAP_BYTEWISE | 4),
            Some(IntEncoding::Bytewise)
        );
        assert_eq!(IntEncoding::announced(CAP_C_CAST), Some(IntEncoding::CCast));
        assert_eq!(IntEncoding::announced(4), None);
    }
}
