//! memscal's serial command set for units with their own firmware (docs/device.md, "The memscal
//! command set"; the C reference parser is docs/firmware/memscal_cmd.c): text lines beginning
//! `MC`, on the same port as the unit's sample lines, each answered by one line.
//!
//! ```text
//! MC INFO                 → MC INFO memscal-cmd 1 <serial>
//! MC GET A|G              → MC CAL A|G k_x k_y k_z m_xy m_xz m_yx m_yz m_zx m_zy c_x c_y c_z
//! MC SET A|G <12 numbers> → MC CAL A|G <the 12 now held>   (or MC ERR <reason>)
//! MC SAVE                 → MC OK SAVE                      (what is held survives a restart)
//! ```
//!
//! The 12 numbers are the calibration file's triad in its parameter order, SI units:
//! `corrected = T · raw + c`. The unit checks them before taking any (`MC ERR range 3` names
//! the first one out of range, 0-based) and answers with what it now holds, which the host
//! compares with what it sent.

use crate::calib::core::correction::Correction;
use crate::calib::core::model::{Params, Triad, TriadCalibration};
use crate::calib::core::samples::{Reading, Sample};

/// The protocol's version in `MC INFO`.
pub const VERSION: u32 = 1;

/// A line from the host.
#[derive(Clone, Debug, PartialEq)]
pub enum Request {
    /// `MC INFO`.
    Info,
    /// `MC GET A|G`.
    Get(Triad),
    /// `MC SET A|G` and the 12 parameters.
    Set(Triad, [f64; 12]),
    /// `MC SAVE`.
    Save,
}

/// A line from the unit.
#[derive(Clone, Debug, PartialEq)]
pub enum Reply {
    /// `MC INFO memscal-cmd <version> <serial>`.
    Info {
        /// The protocol version.
        version: u32,
        /// The unit's serial.
        serial: String,
    },
    /// `MC CAL A|G` and the 12 parameters held.
    Cal(Triad, [f64; 12]),
    /// `MC OK <what>`.
    Ok(String),
    /// `MC ERR <reason>`.
    Err(String),
}

fn letter(t: Triad) -> &'static str {
    match t {
        Triad::Accelerometer => "A",
        Triad::Gyroscope => "G",
    }
}

fn triad(s: Option<&str>) -> Option<Triad> {
    match s? {
        "A" | "a" => Some(Triad::Accelerometer),
        "G" | "g" => Some(Triad::Gyroscope),
        _ => None,
    }
}

fn twelve<'a>(words: impl Iterator<Item = &'a str>) -> Option<[f64; 12]> {
    let v: Vec<f64> = words
        .map(|w| w.parse::<f64>().ok())
        .collect::<Option<_>>()?;
    v.try_into().ok()
}

fn numbers(p: &[f64; 12]) -> String {
    p.iter()
        .map(|v| format!("{v}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The line of a request (no newline).
pub fn format_request(r: &Request) -> String {
    match r {
        Request::Info => "MC INFO".into(),
        Request::Get(t) => format!("MC GET {}", letter(*t)),
        Request::Set(t, p) => format!("MC SET {} {}", letter(*t), numbers(p)),
        Request::Save => "MC SAVE".into(),
    }
}

/// A request, `Ok(None)` for a line that is not one of the set (a sample, another command),
/// or the reason an `MC` line is malformed.
pub fn parse_request(line: &str) -> Result<Option<Request>, String> {
    let mut w = line.split_whitespace();
    if w.next() != Some("MC") {
        return Ok(None);
    }
    let verb = w.next().unwrap_or("");
    let r = match verb {
        "INFO" => Request::Info,
        "SAVE" => Request::Save,
        "GET" => Request::Get(triad(w.next()).ok_or("GET needs A or G")?),
        "SET" => {
            let t = triad(w.next()).ok_or("SET needs A or G")?;
            Request::Set(t, twelve(w).ok_or("SET needs 12 numbers")?)
        }
        _ => return Err(format!("unknown verb '{verb}'")),
    };
    Ok(Some(r))
}

/// The line of a reply (no newline).
pub fn format_reply(r: &Reply) -> String {
    match r {
        Reply::Info { version, serial } => format!("MC INFO memscal-cmd {version} {serial}"),
        Reply::Cal(t, p) => format!("MC CAL {} {}", letter(*t), numbers(p)),
        Reply::Ok(what) => format!("MC OK {what}"),
        Reply::Err(why) => format!("MC ERR {why}"),
    }
}

/// A reply, or `None` for a line that is none (a sample line).
pub fn parse_reply(line: &str) -> Option<Reply> {
    let mut w = line.split_whitespace();
    if w.next() != Some("MC") {
        return None;
    }
    match w.next()? {
        "INFO" => {
            let _name = w.next()?;
            let version = w.next()?.parse().ok()?;
            Some(Reply::Info {
                version,
                serial: w.next().unwrap_or("").to_string(),
            })
        }
        "CAL" => {
            let t = triad(w.next())?;
            Some(Reply::Cal(t, twelve(w)?))
        }
        "OK" => Some(Reply::Ok(w.collect::<Vec<_>>().join(" "))),
        "ERR" => Some(Reply::Err(w.collect::<Vec<_>>().join(" "))),
        _ => None,
    }
}

/// The first parameter a unit must not take, 0-based: not finite, a scale outside 0.5 … 2, a
/// misalignment of 0.5 or more, an offset of 1000 or more (the reference parser's limits).
pub fn out_of_range(p: &[f64; 12]) -> Option<usize> {
    p.iter().enumerate().position(|(i, v)| {
        !v.is_finite()
            || match i {
                0..=2 => !(0.5..=2.0).contains(v),
                3..=8 => v.abs() >= 0.5,
                _ => v.abs() >= 1000.0,
            }
    })
}

/// A unit's firmware as the simulator runs it: the calibration it applies to its stream, what
/// survives a restart, and the answer to each line.
#[derive(Clone, Debug, PartialEq)]
pub struct Unit {
    /// The serial `MC INFO` gives.
    pub serial: String,
    /// The correction applied now (identity: the raw readings).
    pub held: [[f64; 12]; 2],
    /// What `MC SAVE` stored (what a restart comes back with).
    pub saved: [[f64; 12]; 2],
    /// A triad whose `MC SET` the firmware refuses, with its reason (a unit whose calibration
    /// storage for it is locked): the simulated fixture's unit that will not take a write.
    pub refuses: Option<(Triad, String)>,
}

fn identity() -> [f64; 12] {
    let mut p = [0.0; 12];
    p[..3].copy_from_slice(&[1.0; 3]);
    p
}

fn index(t: Triad) -> usize {
    match t {
        Triad::Accelerometer => 0,
        Triad::Gyroscope => 1,
    }
}

impl Unit {
    /// A unit holding the identity (it streams its raw readings).
    pub fn new(serial: &str) -> Unit {
        Unit {
            serial: serial.to_string(),
            held: [identity(); 2],
            saved: [identity(); 2],
            refuses: None,
        }
    }

    /// The answer to a line, or `None` when it is not one of the set.
    pub fn handle(&mut self, line: &str) -> Option<String> {
        let reply = match parse_request(line) {
            Ok(None) => return None,
            Err(why) => Reply::Err(why),
            Ok(Some(Request::Info)) => Reply::Info {
                version: VERSION,
                serial: self.serial.clone(),
            },
            Ok(Some(Request::Get(t))) => Reply::Cal(t, self.held[index(t)]),
            Ok(Some(Request::Set(t, _))) if self.refuses.as_ref().is_some_and(|r| r.0 == t) => {
                Reply::Err(
                    self.refuses
                        .as_ref()
                        .map(|r| r.1.clone())
                        .unwrap_or_default(),
                )
            }
            Ok(Some(Request::Set(t, p))) => match out_of_range(&p) {
                Some(i) => Reply::Err(format!("range {i}")),
                None => {
                    self.held[index(t)] = p;
                    Reply::Cal(t, p)
                }
            },
            Ok(Some(Request::Save)) => {
                self.saved = self.held;
                Reply::Ok("SAVE".into())
            }
        };
        Some(format_reply(&reply))
    }

    /// A power cycle: what was saved comes back, anything unsaved is lost.
    pub fn restart(&mut self) {
        self.held = self.saved;
    }

    /// The correction it applies.
    pub fn correction(&self) -> Correction {
        let t = |p: &[f64; 12]| TriadCalibration::from_params(&Params::from_column_slice(p));
        Correction::new(t(&self.held[0]), t(&self.held[1]))
    }

    /// A raw sample as the unit sends it: corrected by what it holds.
    pub fn output(&self, raw: &Sample) -> Sample {
        self.correction().apply(raw)
    }

    /// A raw reading as the unit sends it: corrected by what it holds, its temperature and
    /// field as read.
    pub fn output_reading(&self, raw: &Reading) -> Reading {
        self.correction().apply_reading(raw)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_round_trip_and_the_unit_answers_each() {
        let p = [
            1.01, 0.99, 1.0, 0.001, -0.002, 0.0, 0.003, 0.0, 0.0, 0.1, -0.2, 0.05,
        ];
        let req = Request::Set(Triad::Accelerometer, p);
        let line = format_request(&req);
        assert_eq!(parse_request(&line), Ok(Some(req)));
        let mut u = Unit::new("SN7");
        let echo = u.handle(&line).unwrap();
        assert_eq!(
            parse_reply(&echo),
            Some(Reply::Cal(Triad::Accelerometer, p))
        );
        assert_eq!(
            u.handle("MC GET A").map(|l| parse_reply(&l)),
            Some(Some(Reply::Cal(Triad::Accelerometer, p)))
        );
        assert_eq!(u.handle("0.01,0.0,9.8"), None);
        assert_eq!(
            u.handle("MC INFO").as_deref(),
            Some("MC INFO memscal-cmd 1 SN7")
        );
        // Not saved: a restart forgets it.
        u.restart();
        assert_eq!(u.held[0], identity());
        u.handle(&line);
        assert_eq!(u.handle("MC SAVE").as_deref(), Some("MC OK SAVE"));
        u.restart();
        assert_eq!(u.held[0], p);
        let mut bad = p;
        bad[4] = 0.7;
        let e = u
            .handle(&format_request(&Request::Set(Triad::Gyroscope, bad)))
            .unwrap();
        assert_eq!(e, "MC ERR range 4");
        assert_eq!(u.held[1], identity(), "nothing taken");
        assert!(u.handle("MC SET G 1 2").unwrap().starts_with("MC ERR"));
    }
}
