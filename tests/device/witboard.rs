//! A pretend WitMotion module, from its "WIT Standard Communication Protocol" page: it streams
//! acceleration (0x51) and angular-rate (0x52) frames, takes `FF AA reg lo hi` writes only while
//! unlocked (`FF AA 69 88 B5`, for 10 s), answers `FF AA 27 reg 00` with a 0x5F frame of four
//! registers from `reg`, and keeps what `FF AA 00 00 00` saved across a restart. It loses a
//! fraction of its answers.

use rand::{Rng, SeedableRng};
use serialport::{SerialPort, TTYPort};
use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

pub struct Module {
    pub regs: [i16; 0x40],
    pub saved: [i16; 0x40],
    unlocked_until: Option<Instant>,
    pub loss: f64,
    pub locked_writes: u32,
    rng: rand_pcg::Pcg64,
}

impl Module {
    pub fn new(loss: f64) -> Module {
        let mut regs = [0i16; 0x40];
        regs[0x05] = 12;
        regs[0x08] = -3;
        Module {
            regs,
            saved: regs,
            unlocked_until: None,
            loss,
            locked_writes: 0,
            rng: rand_pcg::Pcg64::seed_from_u64(3),
        }
    }

    pub fn restart(&mut self) {
        self.regs = self.saved;
        self.unlocked_until = None;
    }

    fn command(&mut self, c: [u8; 5]) -> Option<[u8; 11]> {
        let value = i16::from_le_bytes([c[3], c[4]]);
        match c[2] {
            0x69 if c[3] == 0x88 && c[4] == 0xB5 => {
                self.unlocked_until = Some(Instant::now() + Duration::from_secs(10));
                None
            }
            0x27 => {
                let r = c[3] as usize;
                let mut f = [0u8; 11];
                f[0] = 0x55;
                f[1] = 0x5F;
                for k in 0..4 {
                    let v = self.regs.get(r + k).copied().unwrap_or(0);
                    f[2 + 2 * k..4 + 2 * k].copy_from_slice(&v.to_le_bytes());
                }
                f[10] = f[..10].iter().fold(0u8, |a, b| a.wrapping_add(*b));
                (self.rng.random::<f64>() >= self.loss).then_some(f)
            }
            reg if (reg as usize) < self.regs.len() => {
                if self.unlocked_until.is_none_or(|t| Instant::now() >= t) {
                    self.locked_writes += 1;
                    return None;
                }
                if reg == 0x00 && value == 0 {
                    self.saved = self.regs;
                } else {
                    self.regs[reg as usize] = value;
                }
                None
            }
            _ => None,
        }
    }
}

pub struct Served {
    pub module: Arc<Mutex<Module>>,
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

fn data_frame(kind: u8) -> [u8; 11] {
    let mut f = [0u8; 11];
    f[0] = 0x55;
    f[1] = kind;
    f[6] = 0x00;
    f[7] = 0x08;
    f[10] = f[..10].iter().fold(0u8, |a, b| a.wrapping_add(*b));
    f
}

pub fn serve(module: Module) -> Served {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("wit");
    let (mut master, slave) = TTYPort::pair().unwrap();
    std::os::unix::fs::symlink(slave.name().unwrap(), &link).unwrap();
    master.set_timeout(Duration::from_millis(5)).unwrap();
    let module = Arc::new(Mutex::new(module));
    let stop = Arc::new(AtomicBool::new(false));
    let (m2, s2) = (module.clone(), stop.clone());
    let thread = std::thread::spawn(move || {
        let mut buf: Vec<u8> = Vec::new();
        let mut chunk = [0u8; 256];
        let mut last = Instant::now();
        while !s2.load(Ordering::Relaxed) {
            let mut out = Vec::new();
            if let Ok(n) = master.read(&mut chunk) {
                buf.extend_from_slice(&chunk[..n]);
            }
            let mut i = 0;
            while i + 5 <= buf.len() {
                if buf[i] == 0xFF && buf[i + 1] == 0xAA {
                    let c = [buf[i], buf[i + 1], buf[i + 2], buf[i + 3], buf[i + 4]];
                    if let Some(f) = m2.lock().unwrap().command(c) {
                        out.extend_from_slice(&f);
                    }
                    i += 5;
                } else {
                    i += 1;
                }
            }
            buf.drain(..i);
            if last.elapsed() > Duration::from_millis(10) {
                out.extend_from_slice(&data_frame(0x51));
                out.extend_from_slice(&data_frame(0x52));
                last = Instant::now();
            }
            let _ = master.write_all(&out);
        }
    });
    Served {
        module,
        link,
        stop,
        thread: Some(thread),
        _slave: slave,
        _dir: dir,
    }
}
