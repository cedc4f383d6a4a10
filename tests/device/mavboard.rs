//! A pretend flight controller's MAVLink parameter service, written from the protocol's pages
//! (mavlink.io/en/services/parameter.html) and the two stacks' behaviour, not from memscal's
//! client: HEARTBEAT at 5 Hz, AUTOPILOT_VERSION on MAV_CMD_REQUEST_MESSAGE or
//! MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, PARAM_REQUEST_READ and PARAM_SET answered by a
//! broadcast PARAM_VALUE (nothing for a parameter it does not have), integers by value
//! (ArduPilot) or byte-wise (PX4), every set stored at once (it survives `restart`), ArduPilot's
//! INS_GYR_CAL = 1 replacing the gyro offsets at boot, and a fraction of requests and replies lost.

use mavlink::dialects::common::*;
use mavlink::{MavHeader, MavlinkVersion, Message};
use rand::{Rng, SeedableRng};
use serialport::{SerialPort, TTYPort};
use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stack {
    ArduPilot,
    Px4,
}

pub struct Board {
    pub stack: Stack,
    /// name → (type, value): what the board holds now.
    pub params: BTreeMap<String, (MavParamType, f64)>,
    /// What its storage holds (what a restart comes back with).
    pub stored: BTreeMap<String, (MavParamType, f64)>,
    /// Probability of losing an incoming request, and of losing a reply.
    pub loss: (f64, f64),
    /// Names whose PARAM_SET the board refuses (it answers with the value it keeps).
    pub refuse: Vec<String>,
    /// Every PARAM_SET taken, in order.
    pub sets: Vec<String>,
    pub lost_replies: u32,
    /// AUTOPILOT_VERSION's `uid`, the board's unique ID (0: the board tells none).
    pub uid: u64,
    /// AUTOPILOT_VERSION's `uid2`, which "supersedes the uid field" when not all zero
    /// (MAVLink's message definition).
    pub uid2: [u8; 18],
    rng: rand_pcg::Pcg64,
}

const F: MavParamType = MavParamType::MAV_PARAM_TYPE_REAL32;
const I32: MavParamType = MavParamType::MAV_PARAM_TYPE_INT32;
const I8: MavParamType = MavParamType::MAV_PARAM_TYPE_INT8;

/// The gyro offsets an ArduPilot board estimates at boot with INS_GYR_CAL = 1.
pub const BOOT_GYRO_ESTIMATE: f64 = 0.0123;

impl Board {
    fn new(stack: Stack, params: Vec<(String, MavParamType, f64)>, loss: (f64, f64)) -> Board {
        let params: BTreeMap<_, _> = params.into_iter().map(|(n, t, v)| (n, (t, v))).collect();
        Board {
            stack,
            stored: params.clone(),
            params,
            loss,
            refuse: Vec::new(),
            sets: Vec::new(),
            lost_replies: 0,
            uid: 0,
            uid2: [0; 18],
            rng: rand_pcg::Pcg64::seed_from_u64(7),
        }
    }

    /// ArduPilot with two IMUs, each calibrated once already, INS_GYR_CAL = 1 (its default).
    pub fn ardupilot(loss: (f64, f64)) -> Board {
        let mut p = Vec::new();
        for (s, base) in [("", 0.01), ("2", 0.02)] {
            for a in ["X", "Y", "Z"] {
                p.push((format!("INS_ACC{s}OFFS_{a}"), F, base));
                p.push((format!("INS_ACC{s}SCAL_{a}"), F, 1.0 + base));
                p.push((format!("INS_GYR{s}OFFS_{a}"), F, -base / 10.0));
            }
        }
        p.push(("INS_ACC_ID".into(), I32, 2_753_028.0));
        p.push(("INS_ACC2_ID".into(), I32, 2_753_036.0));
        p.push(("INS_GYR_ID".into(), I32, 2_752_772.0));
        p.push(("INS_GYR2_ID".into(), I32, 2_752_780.0));
        p.push(("INS_GYR_CAL".into(), I8, 1.0));
        p.push(("AHRS_ORIENTATION".into(), I8, 0.0));
        // One compass, as it leaves the factory (AP_Compass: offsets added, mGauss).
        for a in ["X", "Y", "Z"] {
            p.push((format!("COMPASS_OFS_{a}"), F, 0.0));
            p.push((format!("COMPASS_DIA_{a}"), F, 1.0));
            p.push((format!("COMPASS_ODI_{a}"), F, 0.0));
        }
        p.push(("COMPASS_DEV_ID".into(), I32, 97_539.0));
        Board::new(Stack::ArduPilot, p, loss)
    }

    /// PX4 with three calibration slots per kind; `ids` are (accel, gyro) IDs slot by slot.
    pub fn px4(loss: (f64, f64), ids: [(i64, i64); 3]) -> Board {
        let mut p = Vec::new();
        for (k, (a, g)) in ids.iter().enumerate() {
            p.push((format!("CAL_ACC{k}_ID"), I32, *a as f64));
            p.push((format!("CAL_GYRO{k}_ID"), I32, *g as f64));
            p.push((format!("CAL_ACC{k}_PRIO"), I32, 50.0));
            for ax in ["X", "Y", "Z"] {
                p.push((format!("CAL_ACC{k}_{ax}OFF"), F, 0.001 * (k + 1) as f64));
                p.push((format!("CAL_ACC{k}_{ax}SCALE"), F, 1.0));
                p.push((format!("CAL_GYRO{k}_{ax}OFF"), F, 0.0));
            }
        }
        // One magnetometer slot, in use.
        p.push(("CAL_MAG0_ID".into(), I32, 396_809.0));
        for ax in ["X", "Y", "Z"] {
            p.push((format!("CAL_MAG0_{ax}OFF"), F, 0.0));
            p.push((format!("CAL_MAG0_{ax}SCALE"), F, 1.0));
            p.push((format!("CAL_MAG0_{ax}ODIAG"), F, 0.0));
        }
        Board::new(Stack::Px4, p, loss)
    }

    pub fn value(&self, name: &str) -> f64 {
        self.params.get(name).map(|p| p.1).unwrap_or(f64::NAN)
    }

    /// A power cycle: the stored values come back; ArduPilot with INS_GYR_CAL = 1 then
    /// estimates its gyro offsets afresh.
    pub fn restart(&mut self) {
        self.params = self.stored.clone();
        if self.stack == Stack::ArduPilot && self.value("INS_GYR_CAL") == 1.0 {
            for (name, p) in self.params.iter_mut() {
                if name.starts_with("INS_GYR") && name.contains("OFFS_") {
                    p.1 = BOOT_GYRO_ESTIMATE;
                }
            }
        }
    }

    fn wire(&self, t: MavParamType, v: f64) -> f32 {
        match (self.stack, t) {
            (_, MavParamType::MAV_PARAM_TYPE_REAL32) => v as f32,
            (Stack::ArduPilot, _) => v as f32,
            (Stack::Px4, MavParamType::MAV_PARAM_TYPE_INT8) => {
                f32::from_bits((v as i8 as u8) as u32)
            }
            (Stack::Px4, _) => f32::from_bits(v as i32 as u32),
        }
    }

    fn unwire(&self, t: MavParamType, f: f32) -> f64 {
        match (self.stack, t) {
            (_, MavParamType::MAV_PARAM_TYPE_REAL32) => f as f64,
            (Stack::ArduPilot, _) => (f as f64).round(),
            (Stack::Px4, MavParamType::MAV_PARAM_TYPE_INT8) => (f.to_bits() as u8 as i8) as f64,
            (Stack::Px4, _) => (f.to_bits() as i32) as f64,
        }
    }

    fn value_msg(&self, name: &str) -> Option<MavMessage> {
        let (t, v) = *self.params.get(name)?;
        let index = self.params.keys().position(|k| k == name)? as u16;
        Some(MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: self.wire(t, v),
            param_count: self.params.len() as u16,
            param_index: index,
            param_id: name.into(),
            param_type: t,
        }))
    }

    /// The replies to one message (before losses).
    fn handle(&mut self, msg: &MavMessage) -> Vec<MavMessage> {
        match msg {
            MavMessage::PARAM_REQUEST_READ(r) => {
                let name = r.param_id.to_str().unwrap_or("").to_string();
                self.value_msg(&name).into_iter().collect()
            }
            MavMessage::PARAM_SET(s) => {
                let name = s.param_id.to_str().unwrap_or("").to_string();
                let Some(&(t, _)) = self.params.get(&name) else {
                    return Vec::new();
                };
                if !self.refuse.contains(&name) {
                    let v = self.unwire(t, s.param_value);
                    self.params.insert(name.clone(), (t, v));
                    self.stored.insert(name.clone(), (t, v));
                    self.sets.push(name.clone());
                }
                self.value_msg(&name).into_iter().collect()
            }
            MavMessage::COMMAND_LONG(c) => {
                #[allow(deprecated)]
                let asks = c.command == MavCmd::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES
                    || (c.command == MavCmd::MAV_CMD_REQUEST_MESSAGE && c.param1 == 148.0);
                if !asks {
                    return Vec::new();
                }
                let bits = match self.stack {
                    Stack::ArduPilot => 131_072 | 8192 | 4,
                    Stack::Px4 => 16 | 8192 | 4,
                };
                vec![MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
                    capabilities: MavProtocolCapability::from_bits_truncate(bits),
                    uid: self.uid,
                    uid2: self.uid2,
                    ..Default::default()
                })]
            }
            _ => Vec::new(),
        }
    }

    fn heartbeat(&self) -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: match self.stack {
                Stack::ArduPilot => MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
                Stack::Px4 => MavAutopilot::MAV_AUTOPILOT_PX4,
            },
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_STANDBY,
            mavlink_version: 3,
        })
    }
}

fn frame(seq: u8, msg: &MavMessage) -> Vec<u8> {
    let mut out = Vec::new();
    let h = MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: seq,
    };
    let _ = mavlink::write_versioned_msg(&mut out, MavlinkVersion::V2, h, msg);
    out
}

/// Whole messages out of a byte buffer (v1 and v2, checksums checked).
fn frames(buf: &mut Vec<u8>) -> Vec<MavMessage> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < buf.len() {
        let b = &buf[i..];
        let (len, head, id) = match b[0] {
            0xFE if b.len() >= 6 => (8 + b[1] as usize, 6, b[5] as u32),
            0xFD if b.len() >= 10 => (
                12 + b[1] as usize,
                10,
                u32::from_le_bytes([b[7], b[8], b[9], 0]),
            ),
            0xFE | 0xFD => break,
            _ => {
                i += 1;
                continue;
            }
        };
        if b.len() < len {
            break;
        }
        let n = b[1] as usize;
        let crc = u16::from_le_bytes([b[head + n], b[head + n + 1]]);
        let version = if b[0] == 0xFE {
            MavlinkVersion::V1
        } else {
            MavlinkVersion::V2
        };
        if mavlink::calculate_crc(&b[1..head + n], MavMessage::extra_crc(id)) == crc {
            if let Ok(m) = MavMessage::parse(version, id, &b[head..head + n]) {
                out.push(m);
            }
            i += len;
        } else {
            i += 1;
        }
    }
    buf.drain(..i);
    out
}

/// A board served on a new pseudo-terminal, reachable at `link`, until dropped.
pub struct Served {
    pub board: Arc<Mutex<Board>>,
    pub link: std::path::PathBuf,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
    _slave: TTYPort,
    _dir: tempfile::TempDir,
}

impl Drop for Served {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

pub fn serve(board: Board) -> Served {
    serve_on(board, None)
}

/// A board served as [`serve`] does, its IMU traffic the whole frames read from `imu` (a
/// simulated unit's MAVLink stream, `memscal simulate --pty --protocol mavlink`) instead of the
/// constant RAW_IMU: a flight controller streaming its IMU while it answers the link.
#[allow(dead_code)]
pub fn serve_streaming(board: Board, imu: &std::path::Path) -> Served {
    let port = serialport::new(imu.to_str().unwrap(), 115_200)
        .timeout(Duration::from_millis(1))
        .open_native()
        .unwrap();
    serve_on(board, Some(port))
}

/// The bytes of the whole frames at the front of `buf` (by their lengths), taken out of it.
fn whole_frames(buf: &mut Vec<u8>) -> Vec<u8> {
    let mut i = 0;
    let mut out = Vec::new();
    while i < buf.len() {
        let b = &buf[i..];
        let len = match b[0] {
            0xFE if b.len() >= 2 => 8 + b[1] as usize,
            0xFD if b.len() >= 3 => 12 + b[1] as usize + if b[2] & 1 != 0 { 13 } else { 0 },
            0xFE | 0xFD => break,
            _ => {
                i += 1;
                continue;
            }
        };
        if b.len() < len {
            break;
        }
        out.extend_from_slice(&b[..len]);
        i += len;
    }
    buf.drain(..i);
    out
}

/// Write `out` whole as the reader takes it (a full terminal waited for, as a blocking write
/// would), but give up once `stop` is set or the terminal is gone.
fn write_until_stopped(master: &mut TTYPort, mut out: &[u8], stop: &AtomicBool) {
    while !out.is_empty() && !stop.load(Ordering::Relaxed) {
        match master.write(out) {
            Ok(0) => return,
            Ok(n) => out = &out[n..],
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => return,
            Err(_) => std::thread::sleep(Duration::from_millis(1)),
        }
    }
}

fn serve_on(board: Board, mut imu: Option<TTYPort>) -> Served {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("fc");
    let (mut master, slave) = TTYPort::pair().unwrap();
    std::os::unix::fs::symlink(slave.name().unwrap(), &link).unwrap();
    let wait = if imu.is_some() { 1 } else { 5 };
    master.set_timeout(Duration::from_millis(wait)).unwrap();
    // Never a blocking write: with nobody reading the other end (the command under test gone)
    // a full pseudo-terminal would hold the board's thread in write(2) and Drop's join forever.
    {
        use std::os::fd::AsRawFd;
        let fd = master.as_raw_fd();
        // SAFETY: fcntl on a file descriptor this function owns, flags read then set.
        unsafe {
            let flags = libc::fcntl(fd, libc::F_GETFL);
            libc::fcntl(fd, libc::F_SETFL, flags | libc::O_NONBLOCK);
        }
    }
    let board = Arc::new(Mutex::new(board));
    let stop = Arc::new(AtomicBool::new(false));
    let (b2, s2) = (board.clone(), stop.clone());
    let thread = std::thread::spawn(move || {
        let mut buf = Vec::new();
        let mut seq = 0u8;
        let mut last_beat = Instant::now() - Duration::from_secs(1);
        let mut last_imu = Instant::now();
        let mut chunk = [0u8; 512];
        let mut streamed = Vec::new();
        let mut big = vec![0u8; 1 << 16];
        while !s2.load(Ordering::Relaxed) {
            let mut out = Vec::new();
            if let Ok(n) = master.read(&mut chunk) {
                buf.extend_from_slice(&chunk[..n]);
            }
            let msgs = frames(&mut buf);
            let mut b = b2.lock().unwrap();
            for m in msgs {
                if b.rng.random::<f64>() < b.loss.0 {
                    continue;
                }
                for r in b.handle(&m) {
                    if b.rng.random::<f64>() < b.loss.1 {
                        b.lost_replies += 1;
                        continue;
                    }
                    out.extend(frame(seq, &r));
                    seq = seq.wrapping_add(1);
                }
            }
            if last_beat.elapsed() > Duration::from_millis(200) {
                out.extend(frame(seq, &b.heartbeat()));
                seq = seq.wrapping_add(1);
                last_beat = Instant::now();
            }
            drop(b);
            if let Some(port) = &mut imu {
                // The unit's own stream, whole frames only between the board's.
                if let Ok(n) = port.read(&mut big) {
                    streamed.extend_from_slice(&big[..n]);
                }
                out.extend(whole_frames(&mut streamed));
            } else if last_imu.elapsed() > Duration::from_millis(10) {
                // Other traffic, as a board streams: RAW_IMU at 100 Hz.
                let imu = MavMessage::RAW_IMU(RAW_IMU_DATA {
                    zacc: 1000,
                    ..Default::default()
                });
                out.extend(frame(seq, &imu));
                seq = seq.wrapping_add(1);
                last_imu = Instant::now();
            }
            write_until_stopped(&mut master, &out, &s2);
        }
    });
    Served {
        board,
        link,
        stop,
        thread: Some(thread),
        _slave: slave,
        _dir: dir,
    }
}
