//! `memscal ports [PORT]`: every serial port with its USB vendor and product, serial number,
//! driver and `/dev/serial/by-id/` name, and what the port doctor (`io::ports`) finds in the
//! way: the group to join, a program holding the port, brltty holding an adapter, an FTDI
//! latency timer. With a PORT, that one is opened as `calibrate` opens it. Exit 1 when
//! something stops a port from being used.

use super::{Exit, Failure};
use crate::io::ports::{Examined, Finding, Findings, PortInfo};
use std::io::Write;

/// What `memscal ports` is asked.
#[derive(clap::Args, Clone, Debug)]
pub struct PortsArgs {
    /// A port to open and examine (a /dev/serial/by-id/ link, /dev/ttyUSB0, a pseudo-terminal);
    /// without it, every serial port is listed (none is opened).
    pub port: Option<String>,
    /// The baud rate PORT is opened at.
    #[arg(long, default_value_t = 115_200)]
    pub baud: u32,
}

/// Run it.
pub fn run(args: &PortsArgs, out: &mut dyn Write) -> Result<(), Failure> {
    match &args.port {
        Some(p) => one(p, args.baud, out),
        None => all(out),
    }
}

fn all(out: &mut dyn Write) -> Result<(), Failure> {
    let (ports, general) = crate::io::ports::examine_all();
    if ports.is_empty() {
        say(
            out,
            "no serial port found (is the unit plugged in? `lsusb` lists USB devices)",
        );
    }
    for e in &ports {
        show_port(out, e);
    }
    show_findings(out, "", &general);
    let blocked = general.blocks() || ports.iter().any(|e| e.findings.blocks() || !e.may_open);
    if blocked {
        return Err(Failure::new(
            Exit::Error,
            "a port cannot be used as it is: the lines above say why and how to mend it",
        ));
    }
    Ok(())
}

fn one(path: &str, baud: u32, out: &mut dyn Write) -> Result<(), Failure> {
    let listed = crate::io::ports::examine_all().0;
    let dev = std::fs::canonicalize(path).ok();
    let known = listed
        .iter()
        .find(|e| dev.as_deref() == Some(std::path::Path::new(&e.port.path)));
    if let Some(e) = known {
        say(out, &describe(&e.port));
    }
    // Opened as the commands open it: the same checks, the same words, the doctor's findings.
    match crate::io::reader::preflight(path, baud) {
        Ok(port) => {
            // What harms the stream (another reader, a 16 ms latency) went to standard error
            // as the port opened, as it does for every command.
            drop(port);
            say(out, &format!("{path}: opens at {baud} baud"));
            Ok(())
        }
        Err(e) => Err(Failure::error(e.to_string())),
    }
}

/// One line for a port: its path, what it is, its driver.
fn describe(p: &PortInfo) -> String {
    let mut s = p.path.clone();
    if let Some(u) = &p.usb {
        s.push_str(&format!("  USB {:04x}:{:04x}", u.vid, u.pid));
        if let Some(k) = crate::io::ports::sysfs::known_adapter(u.vid, u.pid) {
            s.push_str(&format!(" ({k})"));
        }
        for (label, v) in [
            ("", &u.manufacturer),
            ("", &u.product),
            ("serial ", &u.serial),
        ] {
            if let Some(v) = v {
                s.push_str(&format!("  {label}{v:?}"));
            }
        }
    }
    if let Some(d) = &p.driver {
        s.push_str(&format!("  driver {d}"));
    }
    s
}

fn show_port(out: &mut dyn Write, e: &Examined) {
    say(out, &describe(&e.port));
    if let Some(b) = &e.port.by_id {
        say(out, &format!("  {b}"));
    }
    let access = if e.may_open {
        "this user may open it"
    } else {
        "this user may not open it"
    };
    say(out, &format!("  {access}"));
    show_findings(out, "  ", &e.findings);
}

fn show_findings(out: &mut dyn Write, indent: &str, f: &Findings) {
    for x in &f.0 {
        say(out, &format!("{indent}{}: {x}", mark(x)));
        if let Some(c) = x.command() {
            say(out, &format!("{indent}    $ {c}"));
        }
    }
}

fn mark(f: &Finding) -> &'static str {
    match f.weight() {
        crate::io::ports::Weight::Blocks => "REFUSED",
        crate::io::ports::Weight::Harms => "WARNING",
    }
}

fn say(out: &mut dyn Write, line: &str) {
    let _ = writeln!(out, "{line}");
}
