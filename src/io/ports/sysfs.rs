//! The serial ports the kernel knows, read from sysfs under a root folder (`/`, or a fake one
//! in the tests): each port's USB ids, serial number, driver, `/dev/serial/by-id/` name and
//! latency timer. The parsing is pure; reading is in the functions taking a [`Root`].

use std::path::{Path, PathBuf};

/// The folder the system's files are read under: `/` on a machine, a fake tree in a test.
#[derive(Debug, Clone)]
pub struct Root(pub PathBuf);

impl Root {
    /// The machine's own.
    pub fn system() -> Root {
        Root(PathBuf::from("/"))
    }

    /// An absolute path of the system (`/sys/class/tty`) under this root.
    pub fn at(&self, abs: &str) -> PathBuf {
        self.0.join(abs.trim_start_matches('/'))
    }

    /// A small text file's contents, trimmed; none when it cannot be read.
    pub fn text(&self, p: &Path) -> Option<String> {
        std::fs::read_to_string(p)
            .ok()
            .map(|s| s.trim().to_string())
    }
}

/// What a USB device says of itself.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct UsbInfo {
    /// Vendor id.
    pub vid: u16,
    /// Product id.
    pub pid: u16,
    /// The maker's name, when it gives one.
    pub manufacturer: Option<String>,
    /// The product's name, when it gives one.
    pub product: Option<String>,
    /// Its serial number, when it has one.
    pub serial: Option<String>,
}

/// One serial port.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PortInfo {
    /// The device (`/dev/ttyUSB0`).
    pub path: String,
    /// The tty's name (`ttyUSB0`).
    pub tty: String,
    /// The kernel driver bound to it (`ftdi_sio`, `cp210x`, `ch341`, `pl2303`, `cdc_acm`).
    pub driver: Option<String>,
    /// The USB device it belongs to.
    pub usb: Option<UsbInfo>,
    /// Its stable name under `/dev/serial/by-id/`.
    pub by_id: Option<String>,
    /// An FTDI adapter's latency timer, ms.
    pub latency_ms: Option<u32>,
}

/// A USB id as sysfs writes it (`0403`), hex.
pub fn parse_hex_id(text: &str) -> Option<u16> {
    u16::from_str_radix(text.trim(), 16).ok()
}

/// A latency timer as sysfs writes it (`16`), ms.
pub fn parse_latency(text: &str) -> Option<u32> {
    text.trim().parse().ok()
}

/// The name a known adapter or board goes by, from its USB ids.
pub fn known_adapter(vid: u16, pid: u16) -> Option<&'static str> {
    Some(match (vid, pid) {
        (0x0403, 0x6001 | 0x6010 | 0x6011 | 0x6014 | 0x6015) => "FTDI",
        (0x10c4, 0xea60 | 0xea70 | 0xea71) => "CP210x",
        (0x1a86, 0x7523 | 0x5523 | 0x55d4) => "CH340",
        (0x067b, 0x2303 | 0x23a3) => "PL2303",
        (0x0483, 0x5740) => "STM32 virtual COM port",
        (0x1209, 0x5740 | 0x5741) => "ArduPilot board",
        (0x26ac, _) => "PX4 board",
        (0x2dae, _) => "CubePilot board",
        (0x3162, _) => "Holybro board",
        _ => return None,
    })
}

/// Whether a tty name is one a serial unit can be on: USB serial, USB modem class, the
/// board's UARTs; a legacy `ttyS` only when a UART answers behind it (its `type` is not 0).
fn is_serial_tty(root: &Root, name: &str) -> bool {
    if name.starts_with("ttyS") {
        let t = root.text(&root.at(&format!("/sys/class/tty/{name}/type")));
        return t.is_some_and(|t| t != "0");
    }
    ["ttyUSB", "ttyACM", "ttyAMA", "ttyTHS", "ttymxc"]
        .iter()
        .any(|p| name.starts_with(p))
}

/// Every serial port under `root`, sorted by name.
pub fn list(root: &Root) -> Vec<PortInfo> {
    let Ok(dir) = std::fs::read_dir(root.at("/sys/class/tty")) else {
        return Vec::new();
    };
    let by_id = by_id_names(root);
    let mut ports: Vec<PortInfo> = dir
        .flatten()
        .filter_map(|e| e.file_name().into_string().ok())
        .filter(|n| is_serial_tty(root, n))
        .map(|tty| port_info(root, &tty, &by_id))
        .collect();
    ports.sort_by(|a, b| a.tty.cmp(&b.tty));
    ports
}

/// One tty's port, with `by_id` the `/dev/serial/by-id/` links as (link name, tty name).
fn port_info(root: &Root, tty: &str, by_id: &[(String, String)]) -> PortInfo {
    let dev = root.at(&format!("/sys/class/tty/{tty}/device"));
    let driver = std::fs::read_link(dev.join("driver"))
        .ok()
        .and_then(|l| l.file_name().map(|n| n.to_string_lossy().into_owned()));
    let usb = std::fs::canonicalize(&dev)
        .ok()
        .and_then(|d| usb_above(root, &d));
    let latency_ms = root
        .text(&dev.join("latency_timer"))
        .and_then(|t| parse_latency(&t));
    PortInfo {
        path: format!("/dev/{tty}"),
        tty: tty.to_string(),
        driver,
        usb,
        by_id: by_id
            .iter()
            .find(|(_, t)| t == tty)
            .map(|(l, _)| format!("/dev/serial/by-id/{l}")),
        latency_ms,
    }
}

/// The USB device a sysfs folder belongs to: the nearest folder above with an `idVendor`.
fn usb_above(root: &Root, from: &Path) -> Option<UsbInfo> {
    let top = std::fs::canonicalize(&root.0).ok()?;
    let mut d = Some(from);
    while let Some(here) = d {
        if !here.starts_with(&top) || here == top {
            return None;
        }
        if let Some(u) = usb_info(root, here) {
            return Some(u);
        }
        d = here.parent();
    }
    None
}

/// A USB device folder's ids and names, when it is one.
pub fn usb_info(root: &Root, dir: &Path) -> Option<UsbInfo> {
    let vid = parse_hex_id(&root.text(&dir.join("idVendor"))?)?;
    let pid = parse_hex_id(&root.text(&dir.join("idProduct"))?)?;
    let named = |f: &str| root.text(&dir.join(f)).filter(|s| !s.is_empty());
    Some(UsbInfo {
        vid,
        pid,
        manufacturer: named("manufacturer"),
        product: named("product"),
        serial: named("serial"),
    })
}

/// `/dev/serial/by-id/`'s links: (link name, the tty it points at).
fn by_id_names(root: &Root) -> Vec<(String, String)> {
    let Ok(dir) = std::fs::read_dir(root.at("/dev/serial/by-id")) else {
        return Vec::new();
    };
    dir.flatten()
        .filter_map(|e| {
            let target = std::fs::read_link(e.path()).ok()?;
            let tty = target.file_name()?.to_string_lossy().into_owned();
            Some((e.file_name().to_string_lossy().into_owned(), tty))
        })
        .collect()
}

/// USB devices plugged in whose ids name a known adapter, and whether a tty hangs below each.
pub fn usb_adapters(root: &Root) -> Vec<(UsbInfo, &'static str, bool)> {
    let Ok(dir) = std::fs::read_dir(root.at("/sys/bus/usb/devices")) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for e in dir.flatten() {
        let Ok(d) = std::fs::canonicalize(e.path()) else {
            continue;
        };
        let Some(u) = usb_info(root, &d) else {
            continue;
        };
        if let Some(kind) = known_adapter(u.vid, u.pid) {
            let has_tty = has_tty_below(&d, 3);
            out.push((u, kind, has_tty));
        }
    }
    out
}

/// Whether a `tty*` folder lies within `depth` levels under `dir`.
fn has_tty_below(dir: &Path, depth: u32) -> bool {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return false;
    };
    entries.flatten().any(|e| {
        let name = e.file_name();
        let name = name.to_string_lossy();
        let is_dir = e.file_type().is_ok_and(|t| t.is_dir());
        if !is_dir {
            return false;
        }
        name.starts_with("tty") || (depth > 1 && has_tty_below(&e.path(), depth - 1))
    })
}
