//! The port doctor: what stands between a technician and a USB serial unit on Linux, found on
//! the machine and said in words with the command that mends it (`memscal ports`, and when a
//! port will not open, or opens shared, in `calibrate`, `verify --port`, `device` and the
//! wizard's Connect page). docs/packaging.md lists what it looks at.
//!
//! Everything is read under a [`Root`] (`/`, or a fake tree in the tests): the ports and their
//! USB ids from sysfs (`sysfs.rs`), who holds a port from `/proc/*/fd` (`procfs.rs`), the group
//! that owns it from `stat` and `/etc/group` (`access.rs`); the findings and their words are in
//! `findings.rs`.

pub mod access;
pub mod findings;
pub mod procfs;
pub mod sysfs;

pub use findings::{rate_check, Finding, Findings, Holder, Weight};
pub use sysfs::{PortInfo, Root, UsbInfo};

/// Why a port would not open, as the reader's checks found it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trouble {
    /// Nothing at the path.
    Missing,
    /// This user may not open it.
    Permission,
    /// Another program holds it exclusively.
    Busy,
    /// Something else (not a terminal, the system's refusal).
    Other,
}

/// The device itself behind a path (a `/dev/serial/by-id/` link resolved).
fn device_of(path: &str) -> String {
    std::fs::canonicalize(path)
        .map(|p| p.to_string_lossy().into_owned())
        .unwrap_or_else(|_| path.to_string())
}

/// What the doctor finds about a port that would not open, on this machine.
pub fn on_open_error(path: &str, trouble: Trouble) -> Findings {
    on_open_error_in(&Root::system(), path, trouble, std::process::id())
}

/// [`on_open_error`] under `root`, leaving out process `me`.
pub fn on_open_error_in(root: &Root, path: &str, trouble: Trouble, me: u32) -> Findings {
    let dev = device_of(path);
    let found = match trouble {
        Trouble::Missing => brltty(root),
        Trouble::Permission => {
            vec![
                access::port_access(root, path).unwrap_or_else(|| Finding::NotInGroup {
                    port: path.to_string(),
                    group: "dialout".into(),
                    mode: 0o660,
                }),
            ]
        }
        Trouble::Busy | Trouble::Other => {
            let held = held_by(root, path, &dev, me);
            if held.is_empty() && trouble == Trouble::Busy {
                vec![Finding::HeldUnseen {
                    port: path.to_string(),
                }]
            } else {
                held
            }
        }
    };
    Findings(found)
}

/// What harms the stream of a port that has just opened: another program reading it too, an
/// FTDI adapter's latency timer above 1 ms.
pub fn on_open(path: &str) -> Findings {
    on_open_in(&Root::system(), path, std::process::id())
}

/// [`on_open`] under `root`, leaving out process `me`.
pub fn on_open_in(root: &Root, path: &str, me: u32) -> Findings {
    let dev = device_of(path);
    let mut found = held_by(root, path, &dev, me);
    found.extend(latency(root, path, &dev));
    Findings(found)
}

/// Every program but `me` with the device open, as findings on `path`.
fn held_by(root: &Root, path: &str, dev: &str, me: u32) -> Vec<Finding> {
    procfs::holders(root, dev, me)
        .into_iter()
        .map(|holder| Finding::HeldBy {
            port: path.to_string(),
            holder,
        })
        .collect()
}

/// An FTDI latency timer above 1 ms on the device's tty.
fn latency(root: &Root, path: &str, dev: &str) -> Option<Finding> {
    let tty = dev.rsplit('/').next()?.to_string();
    let t = root.text(&root.at(&format!("/sys/class/tty/{tty}/device/latency_timer")))?;
    let ms = sysfs::parse_latency(&t)?;
    (ms > 1).then(|| Finding::FtdiLatency {
        port: path.to_string(),
        tty,
        ms,
    })
}

/// Whether brltty is installed (its program, or its udev rule).
fn brltty_installed(root: &Root) -> bool {
    [
        "/usr/bin/brltty",
        "/bin/brltty",
        "/usr/sbin/brltty",
        "/sbin/brltty",
    ]
    .iter()
    .any(|p| root.at(p).exists())
}

/// A CH340 or CP210x plugged in with no port while brltty is installed.
pub fn brltty(root: &Root) -> Vec<Finding> {
    if !brltty_installed(root) {
        return Vec::new();
    }
    sysfs::usb_adapters(root)
        .into_iter()
        .filter(|(_, kind, has_tty)| !has_tty && matches!(*kind, "CH340" | "CP210x"))
        .map(|(u, kind, _)| Finding::BrlttyGrabs {
            adapter: kind,
            usb_id: (u.vid, u.pid),
        })
        .collect()
}

/// One port as `memscal ports` shows it: what it is and what the doctor finds.
#[derive(Debug, Clone)]
pub struct Examined {
    /// The port.
    pub port: PortInfo,
    /// Whether this user may open it.
    pub may_open: bool,
    /// What stands in the way or harms the stream.
    pub findings: Findings,
}

/// Every serial port on this machine, examined, and what concerns none of them (brltty holding
/// an adapter that has no port).
pub fn examine_all() -> (Vec<Examined>, Findings) {
    examine_all_in(&Root::system(), std::process::id(), access::may_open)
}

/// [`examine_all`] under `root`, leaving out process `me`, with `may_open` saying whether this
/// user may open a device.
pub fn examine_all_in(
    root: &Root,
    me: u32,
    may_open: impl Fn(&str) -> bool,
) -> (Vec<Examined>, Findings) {
    let ports = sysfs::list(root)
        .into_iter()
        .map(|port| {
            let ok = may_open(&port.path);
            let mut findings = on_open_in(root, &port.path, me);
            if let Some(why) = (!ok)
                .then(|| access::port_access(root, &port.path))
                .flatten()
            {
                findings.0.insert(0, why);
            }
            Examined {
                port,
                may_open: ok,
                findings,
            }
        })
        .collect();
    (ports, Findings(brltty(root)))
}

/// The doctor's findings for one path the user names (a by-id link, a pseudo-terminal).
pub fn examine(path: &str) -> Findings {
    let root = Root::system();
    let mut f = on_open_in(&root, path, std::process::id());
    if std::fs::metadata(path).is_err() {
        f.0.extend(brltty(&root));
    } else if let Some(why) = (!access::may_open(path))
        .then(|| access::port_access(&root, path))
        .flatten()
    {
        f.0.insert(0, why);
    }
    f
}

#[cfg(test)]
mod tests;
