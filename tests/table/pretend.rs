//! A pretend rate table on a pseudo-terminal, written from Ideal Aerosmith's public ASCII
//! command set (docs/table.md), not from memscal's driver: each command a line ending CR LF,
//! answered by a response line and a prompt line. Its rate ramps at the `ACL` acceleration in
//! the simulated unit's time (`start_at`'s speed); every `JOG`/`STO` is passed on to the
//! simulated unit as `RATE`, so the unit turns with it (`SGO` as `OSC`). Every command is
//! logged with its time.

use serialport::{SerialPort, TTYPort};
use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// How the pretend table behaves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode {
    /// As the command set says.
    Normal,
    /// Answers until its first `JOG`, then never again (unplugged, crashed).
    SilentAfterJog,
    /// Answers `?` to every command.
    Refuses,
    /// Never answers.
    Mute,
    /// Answers every command with bytes that are no line.
    Garbage,
}

/// What the table went through, shared with the test.
#[derive(Debug, Default)]
pub struct Log {
    /// Every command line, with when it came.
    pub commands: Vec<(Instant, String)>,
    pub target: f64,
    pub rate: f64,
    pub accel: f64,
    pub last: Option<Instant>,
    /// The simulated unit's time over the wall's (its sines last cycles / f / speed here).
    pub speed: f64,
    /// The sinusoid set up (`AMP`, `FRQ`, `CYC`), and until when one runs (`SGO`).
    pub sine: (f64, f64, u32),
    pub sine_until: Option<Instant>,
}

impl Log {
    fn step(&mut self) {
        let now = Instant::now();
        let dt = self.last.map_or(0.0, |t| (now - t).as_secs_f64());
        self.last = Some(now);
        let d = self.target - self.rate;
        // Its ramp in the unit's time: a table and the unit it turns reach a rate together.
        let max = self.accel.max(1.0) * self.speed.max(1.0) * dt;
        self.rate += d.clamp(-max, max);
    }

    /// Standing still: no rate commanded and none left, no sinusoid under way.
    pub fn still(&mut self) -> bool {
        self.step();
        self.target == 0.0 && self.rate == 0.0 && !self.oscillating()
    }

    fn oscillating(&self) -> bool {
        self.sine_until.is_some_and(|t| Instant::now() < t)
    }

    /// The sinusoids run (`SGO`), with the `AMP`, `FRQ` and `CYC` set before each.
    pub fn sines(&self) -> Vec<(f64, f64, u32)> {
        let mut set = (0.0, 0.0, 0);
        let mut out = Vec::new();
        for (_, c) in &self.commands {
            let n = |p: &str| c.strip_prefix(p).and_then(|r| r.parse::<f64>().ok());
            if let Some(a) = n("AMP") {
                set.0 = a;
            } else if let Some(f) = n("FRQ") {
                set.1 = f;
            } else if let Some(k) = n("CYC") {
                set.2 = k as u32;
            } else if c == "SGO" {
                out.push(set);
            }
        }
        out
    }

    pub fn jogs(&self) -> Vec<f64> {
        self.commands
            .iter()
            .filter_map(|(_, c)| c.strip_prefix("JOG").and_then(|r| r.parse().ok()))
            .collect()
    }
}

/// A pretend table: its terminal's path and what it logged.
pub struct Pretend {
    pub path: String,
    pub log: Arc<Mutex<Log>>,
    stop: Arc<AtomicBool>,
    handle: Option<std::thread::JoinHandle<()>>,
}

impl Drop for Pretend {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// Start a pretend table; `unit` (the simulated unit's command terminal) is told each rate.
pub fn start(mode: Mode, unit: Option<std::fs::File>) -> Pretend {
    start_at(mode, unit, 1.0)
}

/// [`start`] for a unit simulated at `speed` times real time: a sinusoid of `n` cycles at `f`
/// lasts `n / f / speed` here.
pub fn start_at(mode: Mode, unit: Option<std::fs::File>, speed: f64) -> Pretend {
    let (mut master, slave) = TTYPort::pair().unwrap();
    master.set_timeout(Duration::from_millis(2)).unwrap();
    let path = slave.name().unwrap();
    let log = Arc::new(Mutex::new(Log {
        accel: 100.0,
        speed,
        sine: (0.0, 1.0, 1),
        ..Log::default()
    }));
    let stop = Arc::new(AtomicBool::new(false));
    let (l2, s2) = (log.clone(), stop.clone());
    let handle = std::thread::spawn(move || {
        let _slave = slave;
        let mut unit = unit;
        let mut buf = Vec::new();
        let mut silent = false;
        while !s2.load(Ordering::SeqCst) {
            let mut b = [0u8; 256];
            if let Ok(n) = master.read(&mut b) {
                buf.extend_from_slice(&b[..n]);
            }
            while let Some(i) = buf.windows(2).position(|w| w == b"\r\n") {
                let line = String::from_utf8_lossy(&buf[..i]).trim().to_string();
                buf.drain(..i + 2);
                let mut log = l2.lock().unwrap();
                log.step();
                log.commands.push((Instant::now(), line.clone()));
                if silent || mode == Mode::Mute {
                    continue;
                }
                let reply = match mode {
                    Mode::Refuses => "?\r\n>\r\n".to_string(),
                    Mode::Garbage => "\u{1}\u{7f}\u{2}xx\u{3}".repeat(40),
                    _ => answer(&line, &mut log, unit.as_mut()),
                };
                drop(log);
                if mode == Mode::SilentAfterJog && line.starts_with("JOG") {
                    silent = true;
                    continue;
                }
                let _ = master.write_all(reply.as_bytes());
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    });
    Pretend {
        path,
        log,
        stop,
        handle: Some(handle),
    }
}

fn number(s: &str) -> Option<f64> {
    s.trim().parse().ok()
}

/// The command set's answers: a response line, then the prompt.
fn answer(line: &str, log: &mut Log, unit: Option<&mut std::fs::File>) -> String {
    let verb: String = line
        .chars()
        .take_while(|c| c.is_ascii_alphabetic())
        .collect();
    let arg = number(&line[verb.len()..]);
    let mut unit = unit;
    let mut tell = |line: String| {
        if let Some(u) = unit.as_mut() {
            let _ = u.write_all(line.as_bytes());
        }
    };
    let response = match (verb.as_str(), arg) {
        ("ACL", Some(a)) if a > 0.0 => {
            log.accel = a;
            "OK".to_string()
        }
        ("JOG", Some(r)) if r.abs() <= 1000.0 => {
            log.target = r;
            tell(format!("RATE {r}\n"));
            "OK".to_string()
        }
        ("STO", None) => {
            log.target = 0.0;
            tell("RATE 0\n".into());
            "OK".to_string()
        }
        ("PVE", None) => format!("{:.4}", log.rate),
        ("PPO", None) => "0.0000".to_string(),
        ("AMP", Some(a)) if a > 0.0 && a <= 1000.0 => {
            log.sine.0 = a;
            "OK".to_string()
        }
        ("FRQ", Some(f)) if f > 0.0 => {
            log.sine.1 = f;
            "OK".to_string()
        }
        ("CYC", Some(n)) if n >= 1.0 && n.fract() == 0.0 => {
            log.sine.2 = n as u32;
            "OK".to_string()
        }
        ("SGO", None) if log.rate == 0.0 && log.target == 0.0 => {
            let (a, f, n) = log.sine;
            let wall = f64::from(n) / f / log.speed.max(1e-9);
            log.sine_until = Some(Instant::now() + Duration::from_secs_f64(wall));
            tell(format!("OSC {f} {a} {n}\n"));
            "OK".to_string()
        }
        ("MCO", Some(tol)) => {
            if !log.oscillating() && (log.rate - log.target).abs() <= tol {
                "1".into()
            } else {
                "0".into()
            }
        }
        ("STA", None) => format!("PRETEND TABLE RATE {:.3}", log.target),
        _ => "?".to_string(),
    };
    format!("{response}\r\n>\r\n")
}
