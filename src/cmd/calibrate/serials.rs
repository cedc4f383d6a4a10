//! A batch's serials: `--serial` in the order of the ports, else the unit's own (memscal
//! firmware's `MC INFO`, a flight controller's board UID from MAVLink's AUTOPILOT_VERSION),
//! else the port's name; each made a file name, two equal refused.

use super::PortLink;
use crate::cmd::Failure;
use std::time::Duration;

/// Where a unit's serial came from (said at the start of the batch).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// `--serial`.
    Given,
    /// The unit's own answer to `MC INFO`.
    Unit,
    /// A flight controller's board UID (AUTOPILOT_VERSION `uid`, else `uid2`).
    Board,
    /// The port's name (the unit told none).
    Port,
}

impl Source {
    /// In words, for the batch's first lines.
    pub fn words(self) -> &'static str {
        match self {
            Source::Given => "--serial",
            Source::Unit => "the unit's MC INFO",
            Source::Board => "the flight controller's AUTOPILOT_VERSION uid",
            Source::Port => "the port's name (the unit told none: --serial names it)",
        }
    }
}

/// The serial of each port, in order, with where it came from. The units asked are asked at
/// once, each on a thread of its own.
pub fn serials(
    ports: &[String],
    given: &[String],
    links: &[PortLink],
) -> Result<Vec<(String, Source)>, Failure> {
    if given.len() > ports.len() {
        return Err(Failure::error(format!(
            "{} --serial for {} --port: at most one per port, in the order of the ports",
            given.len(),
            ports.len()
        )));
    }
    let found: Vec<(String, Source)> = std::thread::scope(|scope| {
        let asks: Vec<_> = ports
            .iter()
            .enumerate()
            .map(|(k, port)| {
                let given = given.get(k).filter(|s| !s.trim().is_empty()).cloned();
                let link = &links[k];
                scope.spawn(move || match given {
                    Some(s) => (s, Source::Given),
                    None => ask_unit(port, link)
                        .unwrap_or_else(|| (file_name(port_name(port)), Source::Port)),
                })
            })
            .collect();
        asks.into_iter()
            .zip(ports)
            .map(|(h, port)| h.join().unwrap_or_else(|_| (file_name(port), Source::Port)))
            .collect()
    });
    for (i, (a, _)) in found.iter().enumerate() {
        if let Some(j) = found[..i]
            .iter()
            .position(|(b, _)| file_name(a) == file_name(b))
        {
            return Err(Failure::error(format!(
                "--port {} and --port {} are both unit '{a}': each unit needs its own serial (give --serial once per port, in order); nothing done",
                ports[j], ports[i]
            )));
        }
    }
    Ok(found)
}

/// The unit's own serial and where it came from: memscal firmware's, when the unit on `port`
/// speaks the text protocol and answers `MC INFO` within two seconds; a flight controller's
/// board UID, when it speaks MAVLink, beats its HEARTBEAT within 1.5 s (a flight controller
/// sends one a second) and answers AUTOPILOT_VERSION with a UID; `None` for any other unit.
fn ask_unit(port: &str, link: &PortLink) -> Option<(String, Source)> {
    use crate::io::device::Patience;
    use crate::io::device::{link::open_serial, mavparam::MavParams, memscal_fw::MemscalFw};
    let l = open_serial(port, link.baud).ok()?;
    let (s, source) = match link.protocol.as_str() {
        "text" => {
            let patience = Patience {
                reply: Duration::from_millis(1000),
                tries: 2,
                ..Patience::default()
            };
            let fw = MemscalFw::connect(Box::new(l), patience).ok()?;
            (fw.serial, Source::Unit)
        }
        "mavlink" => {
            let patience = Patience {
                reply: Duration::from_millis(700),
                tries: 2,
                heartbeat: Duration::from_millis(1500),
            };
            let uid = MavParams::board_identity(Box::new(l), patience).ok()??;
            (uid, Source::Board)
        }
        _ => return None,
    };
    let s = s.trim().to_string();
    (!s.is_empty()).then_some((s, source))
}

/// The last part of a port's path (`/dev/serial/by-id/usb-…-if00` → `usb-…-if00`).
fn port_name(port: &str) -> &str {
    port.rsplit('/').find(|p| !p.is_empty()).unwrap_or(port)
}

/// A serial as a file name: letters, digits, `.`, `-` and `_` kept, anything else `_`; never
/// empty, never starting with a dot.
pub fn file_name(serial: &str) -> String {
    let mut s: String = serial
        .trim()
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() || s.starts_with('.') {
        s.insert(0, '_');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_serial_is_made_a_file_name() {
        assert_eq!(file_name("SIM-3"), "SIM-3");
        assert_eq!(file_name("A 3/x"), "A_3_x");
        assert_eq!(file_name("../etc"), "_.._etc");
        assert_eq!(file_name(""), "_");
        assert_eq!(port_name("/dev/serial/by-id/usb-X-if00"), "usb-X-if00");
    }

    #[test]
    fn two_ports_with_one_serial_are_refused() {
        let links = vec![
            PortLink {
                baud: 115_200,
                protocol: "mavlink".into(),
                columns: None,
                imu: 0,
            };
            2
        ];
        let ports = ["/nonexistent/a".to_string(), "/nonexistent/b".to_string()];
        let e = serials(&ports, &["A 1".into(), "A/1".into()], &links).unwrap_err();
        assert!(e.message.contains("both unit"), "{}", e.message);
        let ok = serials(&ports, &["S1".into()], &links).unwrap();
        assert_eq!(ok[0], ("S1".to_string(), Source::Given));
        assert_eq!(ok[1], ("b".to_string(), Source::Port));
    }
}
