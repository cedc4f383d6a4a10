//! The host side of memscal's command set ([`super::memscal_cmd`]): each triad's 12 parameters
//! read with `MC GET`, written with `MC SET` and its echo compared, stored with `MC SAVE`.
//! Parameters are named `A.k_x` … `G.c_z` (triad letter, then the file's parameter name).
//! [`UnitLink`] puts a simulated [`Unit`] behind a [`Link`], in process.

use super::link::Link;
use super::memscal_cmd::{format_request, parse_reply, Reply, Request, Unit};
use super::{DeviceError, ParamDevice, Patience};
use crate::calib::core::model::{Triad, PARAM_NAMES};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// The name of parameter `i` (0 … 11) of a triad: `A.k_x`, `G.c_z`.
pub fn param_name(t: Triad, i: usize) -> String {
    let l = match t {
        Triad::Accelerometer => "A",
        Triad::Gyroscope => "G",
    };
    format!("{l}.{}", PARAM_NAMES[i])
}

fn split(name: &str) -> Option<(Triad, usize)> {
    let (l, p) = name.split_once('.')?;
    let t = match l {
        "A" => Triad::Accelerometer,
        "G" => Triad::Gyroscope,
        _ => return None,
    };
    Some((t, PARAM_NAMES.iter().position(|n| *n == p)?))
}

/// A unit speaking memscal's command set.
pub struct MemscalFw {
    link: Box<dyn Link>,
    pending: Vec<u8>,
    patience: Patience,
    cache: [Option<[f64; 12]>; 2],
    /// `MC INFO`'s serial, once asked.
    pub serial: String,
}

fn slot(t: Triad) -> usize {
    match t {
        Triad::Accelerometer => 0,
        Triad::Gyroscope => 1,
    }
}

impl MemscalFw {
    /// Ask `MC INFO` (retrying a lost reply): the unit must answer before anything else.
    pub fn connect(link: Box<dyn Link>, patience: Patience) -> Result<MemscalFw, DeviceError> {
        let mut fw = MemscalFw {
            link,
            pending: Vec::new(),
            patience,
            cache: [None, None],
            serial: String::new(),
        };
        if let Reply::Info { serial, .. } = fw.ask(
            &Request::Info,
            |r| matches!(r, Reply::Info { .. }),
            "MC INFO",
        )? {
            fw.serial = serial;
        }
        Ok(fw)
    }

    /// Send a request and wait for the first reply `want` accepts (an `MC ERR` ends it).
    fn ask(
        &mut self,
        req: &Request,
        want: impl Fn(&Reply) -> bool,
        what: &str,
    ) -> Result<Reply, DeviceError> {
        let line = format!("{}\n", format_request(req));
        for _ in 0..self.patience.tries {
            self.link.send(line.as_bytes())?;
            let deadline = Instant::now() + self.patience.reply;
            while let Some(reply) = self.next_reply(deadline)? {
                if let Reply::Err(why) = &reply {
                    return Err(DeviceError::Refused {
                        name: what.to_string(),
                        reason: why.clone(),
                    });
                }
                if want(&reply) {
                    return Ok(reply);
                }
            }
        }
        Err(DeviceError::NoReply {
            what: format!("the answer to {what}"),
            tries: self.patience.tries,
            wait_ms: self.patience.reply.as_millis() as u64,
        })
    }

    /// The next `MC` line before the deadline (sample lines skipped).
    fn next_reply(&mut self, deadline: Instant) -> Result<Option<Reply>, DeviceError> {
        loop {
            while let Some(i) = self.pending.iter().position(|&b| b == b'\n') {
                let line: Vec<u8> = self.pending.drain(..=i).collect();
                let text = String::from_utf8_lossy(&line);
                if let Some(r) = parse_reply(text.trim()) {
                    return Ok(Some(r));
                }
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            let bytes = self.link.recv(deadline - now)?;
            self.pending.extend(bytes);
            // A stream with no newline for long is no text stream: keep the buffer bounded.
            if self.pending.len() > 1 << 16 {
                self.pending.clear();
            }
        }
    }

    /// The triad's 12 parameters as the unit holds them now.
    pub fn get(&mut self, t: Triad) -> Result<[f64; 12], DeviceError> {
        let what = format!("MC GET {}", param_name(t, 0).chars().next().unwrap_or('A'));
        match self.ask(
            &Request::Get(t),
            |r| matches!(r, Reply::Cal(u, _) if *u == t),
            &what,
        )? {
            Reply::Cal(_, p) => {
                self.cache[slot(t)] = Some(p);
                Ok(p)
            }
            _ => unreachable_reply(&what),
        }
    }

    /// Write a triad's 12 parameters; what the unit echoes it holds.
    pub fn set(&mut self, t: Triad, p: [f64; 12]) -> Result<[f64; 12], DeviceError> {
        let what = format!("MC SET {}", param_name(t, 0).chars().next().unwrap_or('A'));
        match self.ask(
            &Request::Set(t, p),
            |r| matches!(r, Reply::Cal(u, _) if *u == t),
            &what,
        )? {
            Reply::Cal(_, held) => {
                self.cache[slot(t)] = Some(held);
                Ok(held)
            }
            _ => unreachable_reply(&what),
        }
    }
}

fn unreachable_reply(what: &str) -> Result<[f64; 12], DeviceError> {
    Err(DeviceError::NoReply {
        what: format!("the answer to {what}"),
        tries: 1,
        wait_ms: 0,
    })
}

fn unknown(name: &str) -> DeviceError {
    DeviceError::Refused {
        name: name.to_string(),
        reason: "not a parameter of the memscal command set (A.k_x … G.c_z)".into(),
    }
}

impl ParamDevice for MemscalFw {
    fn describe(&self) -> String {
        format!(
            "memscal firmware on {} (serial {})",
            self.link.name(),
            self.serial
        )
    }

    fn identity(&self) -> Option<String> {
        Some(self.serial.clone()).filter(|s| !s.is_empty())
    }

    fn read(&mut self, name: &str) -> Result<f64, DeviceError> {
        let (t, i) = split(name).ok_or_else(|| unknown(name))?;
        Ok(self.get(t)?[i])
    }

    fn write(&mut self, name: &str, value: f64) -> Result<f64, DeviceError> {
        let (t, i) = split(name).ok_or_else(|| unknown(name))?;
        let mut p = match self.cache[slot(t)] {
            Some(p) => p,
            None => self.get(t)?,
        };
        p[i] = value;
        Ok(self.set(t, p)?[i])
    }

    fn save(&mut self) -> Result<(), DeviceError> {
        self.ask(&Request::Save, |r| matches!(r, Reply::Ok(_)), "MC SAVE")
            .map(|_| ())
    }

    fn representable(&self, _name: &str, value: f64) -> f64 {
        value
    }
}

/// A simulated unit behind a [`Link`]: lines sent to it are answered by its firmware at once.
pub struct UnitLink {
    unit: Arc<Mutex<Unit>>,
    line: Vec<u8>,
    out: Vec<u8>,
}

impl UnitLink {
    /// A link to `unit` (shared with whatever streams its corrected samples).
    pub fn new(unit: Arc<Mutex<Unit>>) -> UnitLink {
        UnitLink {
            unit,
            line: Vec::new(),
            out: Vec::new(),
        }
    }
}

impl Link for UnitLink {
    fn send(&mut self, bytes: &[u8]) -> Result<(), DeviceError> {
        for &b in bytes {
            if b != b'\n' {
                self.line.push(b);
                continue;
            }
            let text = String::from_utf8_lossy(&self.line).into_owned();
            self.line.clear();
            let reply = match self.unit.lock() {
                Ok(mut u) => u.handle(text.trim()),
                Err(_) => None,
            };
            if let Some(r) = reply {
                self.out.extend(r.into_bytes());
                self.out.push(b'\n');
            }
        }
        Ok(())
    }

    fn recv(&mut self, timeout: std::time::Duration) -> Result<Vec<u8>, DeviceError> {
        if self.out.is_empty() {
            std::thread::sleep(timeout.min(std::time::Duration::from_millis(1)));
        }
        Ok(std::mem::take(&mut self.out))
    }

    fn name(&self) -> String {
        "the simulated unit".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_parameter_written_is_echoed_and_saved() {
        let unit = Arc::new(Mutex::new(Unit::new("SIM1")));
        let mut fw =
            MemscalFw::connect(Box::new(UnitLink::new(unit.clone())), Patience::default()).unwrap();
        assert_eq!(fw.serial, "SIM1");
        assert_eq!(fw.read("A.k_x").unwrap(), 1.0);
        assert_eq!(fw.write("G.c_z", 0.01).unwrap(), 0.01);
        assert_eq!(fw.read("G.c_z").unwrap(), 0.01);
        fw.save().unwrap();
        assert_eq!(unit.lock().unwrap().saved[1][11], 0.01);
        assert!(fw.read("X.k_x").is_err());
        let e = fw.write("A.k_x", 3.0).unwrap_err();
        assert!(e.to_string().contains("range 0"), "{e}");
    }
}
