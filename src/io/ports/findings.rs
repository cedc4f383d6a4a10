//! What the port doctor can find, each in words with the command that mends it.

use std::fmt;

/// A program that has a port open.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Holder {
    /// Its process id.
    pub pid: u32,
    /// Its name as the kernel keeps it (`/proc/PID/comm`: at most 15 characters).
    pub name: String,
}

/// How much a finding matters to opening the port.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Weight {
    /// The port cannot be used until it is mended.
    Blocks,
    /// The port opens, but the stream will suffer.
    Harms,
}

/// One thing the port doctor found.
#[derive(Debug, Clone, PartialEq)]
pub enum Finding {
    /// This user is not in the group that owns the port.
    NotInGroup {
        /// The port's path.
        port: String,
        /// The group that owns it (`dialout` on Debian and Ubuntu).
        group: String,
        /// Its mode bits, e.g. `0660`.
        mode: u32,
    },
    /// The user was added to the group, but this login session started before that.
    GroupNotYetActive {
        /// The port's path.
        port: String,
        /// The group.
        group: String,
    },
    /// The port gives its group nothing: only its owner may open it.
    OwnerOnly {
        /// The port's path.
        port: String,
        /// The owner's name.
        owner: String,
        /// Its mode bits.
        mode: u32,
    },
    /// Another program has the port open.
    HeldBy {
        /// The port's path.
        port: String,
        /// Who.
        holder: Holder,
    },
    /// The port is held exclusively by a program this user may not see.
    HeldUnseen {
        /// The port's path.
        port: String,
    },
    /// brltty is installed and a USB serial adapter it grabs is plugged in with no port.
    BrlttyGrabs {
        /// The adapter's kind (`CH340`, `CP210x`).
        adapter: &'static str,
        /// Its USB vendor and product ids.
        usb_id: (u16, u16),
    },
    /// An FTDI adapter batching its reads.
    FtdiLatency {
        /// The port's path.
        port: String,
        /// The tty's name (`ttyUSB0`), for the sysfs path.
        tty: String,
        /// Its latency timer, ms.
        ms: u32,
    },
    /// The samples arrive more slowly than the unit announces or the plan expects.
    RateShort {
        /// The port's path.
        port: String,
        /// Samples per second that arrived.
        arrived_hz: f64,
        /// The rate expected.
        expected_hz: f64,
        /// Over how many seconds.
        seconds: f64,
    },
}

// The rates of `RateShort` are finite ([`rate_check`] makes no other), so equality is one.
impl Eq for Finding {}

impl Finding {
    /// Whether it stops the port from being used or only harms the stream.
    pub fn weight(&self) -> Weight {
        match self {
            Finding::NotInGroup { .. }
            | Finding::GroupNotYetActive { .. }
            | Finding::OwnerOnly { .. }
            | Finding::HeldUnseen { .. }
            | Finding::BrlttyGrabs { .. } => Weight::Blocks,
            Finding::HeldBy { .. } | Finding::FtdiLatency { .. } | Finding::RateShort { .. } => {
                Weight::Harms
            }
        }
    }

    /// The shell command that mends it, for a copyable field; none when it is a person's doing.
    pub fn command(&self) -> Option<String> {
        match self {
            Finding::NotInGroup { group, .. } => Some(format!("sudo usermod -aG {group} $USER")),
            Finding::GroupNotYetActive { group, .. } => Some(format!("newgrp {group}")),
            Finding::OwnerOnly { port, .. } => Some(format!("sudo chmod 0660 {port}")),
            Finding::HeldBy { holder, .. } => Some(holder_command(holder)),
            Finding::HeldUnseen { port } => Some(format!("sudo fuser -v {port}")),
            Finding::BrlttyGrabs { .. } => Some("sudo apt remove brltty".into()),
            Finding::FtdiLatency { tty, .. } => Some(format!(
                "echo 1 | sudo tee /sys/bus/usb-serial/devices/{tty}/latency_timer"
            )),
            Finding::RateShort { .. } => None,
        }
    }
}

/// What stops the holder, by what it is.
fn holder_command(h: &Holder) -> String {
    match h.name.as_str() {
        "ModemManager" => "sudo systemctl stop ModemManager".into(),
        "brltty" => "sudo systemctl stop brltty".into(),
        _ => format!("kill {}", h.pid),
    }
}

/// What the holder does to the stream, and what to do about it.
fn holder_words(h: &Holder) -> String {
    let Holder { pid, name } = h;
    match name.as_str() {
        "ModemManager" => format!(
            "ModemManager (pid {pid}) has it open: it probes new serial devices with AT commands \
             and takes bytes meant for memscal. memscal's package installs a udev rule that keeps \
             it off USB serial adapters and flight controllers (unplug and plug the unit in again \
             after installing); until then stop it"
        ),
        "brltty" => format!(
            "brltty (pid {pid}), the Braille display driver, has it open. Stop it, or remove it \
             if no Braille display is used"
        ),
        n if n.starts_with("memscal") => format!(
            "a second memscal (pid {pid}) is reading this port: the two would share the bytes. \
             Close that window or command, or stop it"
        ),
        n => {
            let what = if is_serial_monitor(n) {
                "a serial monitor, "
            } else {
                ""
            };
            format!(
                "{what}{n} (pid {pid}) has it open and takes part of the stream: close it, \
                 or stop it"
            )
        }
    }
}

/// Programs people leave open on a port.
fn is_serial_monitor(name: &str) -> bool {
    const MONITORS: [&str; 12] = [
        "screen",
        "minicom",
        "picocom",
        "cutecom",
        "putty",
        "cu",
        "tio",
        "moserial",
        "gtkterm",
        "miniterm.py",
        "QGroundControl",
        "mavproxy.py",
    ];
    MONITORS.contains(&name)
}

impl fmt::Display for Finding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Finding::NotInGroup { port, group, mode } => write!(
                f,
                "{port} belongs to group `{group}` (mode {mode:04o}) and this user is not in it: \
                 add the user to `{group}`, then log out and in again (a new login takes the group)"
            ),
            Finding::GroupNotYetActive { port, group } => write!(
                f,
                "{port} belongs to group `{group}`: this user was added to it, but this login \
                 started before that: log out and in again (or, in this terminal only, start a \
                 shell in the group)"
            ),
            Finding::OwnerOnly { port, owner, mode } => write!(
                f,
                "{port} may be opened by its owner `{owner}` only (mode {mode:04o}): give its group \
                 read and write (memscal's package does it for known adapters at plug-in)"
            ),
            Finding::HeldBy { port, holder } => write!(f, "{port}: {}", holder_words(holder)),
            Finding::HeldUnseen { port } => write!(
                f,
                "{port} is held exclusively by another program this user may not see: the \
                 command names it (ModemManager and brltty, which run as root, are the usual ones)"
            ),
            Finding::BrlttyGrabs { adapter, usb_id } => write!(
                f,
                "a {adapter} USB serial adapter ({:04x}:{:04x}) is plugged in but has no port: \
                 brltty, the Braille display driver, is installed and claims it as a Braille \
                 display. Remove brltty if no Braille display is used, then plug the adapter in again",
                usb_id.0, usb_id.1
            ),
            Finding::FtdiLatency { port, ms, .. } => write!(
                f,
                "{port}: the FTDI adapter's latency timer is {ms} ms: it holds what arrives for up to \
                 {ms} ms before passing it on, so a 1 kHz unit arrives in lumps of about {ms} samples \
                 and the host's time stamps jitter by {ms} ms. Set it to 1 ms (memscal's package \
                 sets it at plug-in)"
            ),
            Finding::RateShort {
                port,
                arrived_hz,
                expected_hz,
                seconds,
            } => write!(
                f,
                "{port}: {arrived_hz:.1} samples/s arrived over {seconds:.0} s where {expected_hz:.1} \
                 were expected ({:.0} % short): check the baud rate, the unit's output rate, and \
                 that no other program reads the port",
                100.0 * (1.0 - arrived_hz / expected_hz)
            ),
        }
    }
}

/// A list of findings, written one to a line under an error, each with its command.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Findings(pub Vec<Finding>);

impl Findings {
    /// Whether one of them stops the port from being used.
    pub fn blocks(&self) -> bool {
        self.0.iter().any(|f| f.weight() == Weight::Blocks)
    }
}

impl fmt::Display for Findings {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for x in &self.0 {
            write!(f, "\n  {x}")?;
            if let Some(c) = x.command() {
                write!(f, "\n      {c}")?;
            }
        }
        Ok(())
    }
}

/// The rate that arrives against the rate expected: a finding when it is short by more than
/// 5 % over at least `min_s` seconds (fewer seconds say too little).
pub fn rate_check(
    port: &str,
    samples: usize,
    seconds: f64,
    expected_hz: f64,
    min_s: f64,
) -> Option<Finding> {
    if !(seconds >= min_s && expected_hz > 0.0 && seconds.is_finite()) {
        return None;
    }
    let arrived_hz = samples as f64 / seconds;
    (arrived_hz < 0.95 * expected_hz).then(|| Finding::RateShort {
        port: port.to_string(),
        arrived_hz,
        expected_hz,
        seconds,
    })
}
