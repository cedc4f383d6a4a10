//! The reader thread of a connection: reads with a short timeout, decodes, stamps, and hands
//! batches to consumers over a bounded channel. A full channel drops the batch and counts it:
//! the port is never blocked and memory never grows without bound.

use super::decode::Decoder;
use super::protocol::Protocol;
use super::timestamps::Timestamper;
use crate::calib::core::samples::Mag;
use crate::calib::core::samples::{Reading, Samples};
use crossbeam_channel::{bounded, Receiver, Sender, TrySendError};
use std::io::{ErrorKind, Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Samples decoded over about 10 ms, with the device's own time of each (NaN where none).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Batch {
    /// The samples, stamped ([`Timestamper`]: the device's clock when it has one, else the host's,
    /// smoothed), SI units.
    pub samples: Samples,
    /// The device's own time of each sample as decoded, s; NaN where the stream carries none.
    pub device_time_s: Vec<f64>,
    /// The rate table's rate about its spin axis per sample, °/s (a `table` column; the
    /// simulated table), NaN where none; shorter than `samples` when the last ones have none
    /// (empty when none has).
    pub table_dps: Vec<f64>,
}

/// What the reader has seen since it started (over every reconnection), sent every 500 ms as
/// [`Event::Status`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Status {
    /// Bytes read from the port.
    pub bytes: u64,
    /// Samples decoded.
    pub samples: u64,
    /// Measured over the last status period, samples per second of host time.
    pub rate_hz: f64,
    /// Lines or frames the decoder could not read: counted and skipped.
    pub malformed: u64,
    /// Batches dropped because the channel was full (its consumer too slow): their samples are lost.
    pub dropped_batches: u64,
    /// The first malformed lines or frames, verbatim.
    pub examples: Vec<String>,
    /// Resets, steps back and repeats of the device's clock (when the stream carries one).
    pub clock: super::timestamps::ClockEvents,
}

/// What the reader's thread reports besides samples, over [`Reader::events`].
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// The port opened: at the start, or again after a loss.
    Connected {
        /// The port's path.
        path: String,
    },
    /// The counts so far, every 500 ms while connected.
    Status(Status),
    /// The port failed or vanished: what was received is kept; a reconnection follows.
    Disconnected {
        /// Why, in words (a [`LinkError`]'s): the read or write that failed, or the first opening
        /// on the reader's thread; a reopening that fails again sends none.
        error: String,
    },
    /// The reader waits, then tries to open the port again.
    Reconnecting {
        /// The attempt's number since the port was lost, from 1.
        attempt: u32,
        /// The wait before it, ms: 100 ms × 2^attempt, at most 2 s.
        wait_ms: u64,
    },
    /// The reader's thread ended: stopped by its owner, or the port lost with `reconnect` off.
    Stopped,
}

/// How a [`Reader`] opens and reads its port.
#[derive(Clone, Debug)]
pub struct ReaderConfig {
    /// The serial device, as `/dev/ttyUSB0` or `/dev/serial/by-id/…`.
    pub path: String,
    /// Its baud rate (a pseudo-terminal ignores it).
    pub baud: u32,
    /// What the bytes are: the decoder and its settings.
    pub protocol: Protocol,
    /// How often decoded samples are handed on as a [`Batch`] (10 ms by [`ReaderConfig::new`]).
    pub batch_interval: Duration,
    /// Batches the channel holds before it drops: 1000 × 10 ms = 10 s of data.
    pub capacity: usize,
    /// Whether a lost port is opened again (backing off up to 2 s) instead of ending the reader.
    pub reconnect: bool,
}

impl ReaderConfig {
    /// A configuration with the defaults: batches every 10 ms, 1000 of them buffered (10 s of data),
    /// reconnecting after a loss.
    pub fn new(path: &str, baud: u32, protocol: Protocol) -> ReaderConfig {
        ReaderConfig {
            path: path.into(),
            baud,
            protocol,
            batch_interval: Duration::from_millis(10),
            capacity: 1000,
            reconnect: true,
        }
    }
}

/// A running reader: its thread owns the port and sends samples and events over bounded channels.
/// Dropping it stops the thread and waits for it.
pub struct Reader {
    /// Decoded samples, a batch about every `batch_interval`; when full, new batches are dropped and
    /// counted ([`Status::dropped_batches`]).
    pub batches: Receiver<Batch>,
    /// Connection changes and status; at most 256 wait (more are dropped).
    pub events: Receiver<Event>,
    commands: Sender<Vec<u8>>,
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<()>>,
}

/// Short, so a batch waits at most this plus the batch interval before it is handed on.
const READ_TIMEOUT: Duration = Duration::from_millis(5);
const STATUS_EVERY: Duration = Duration::from_millis(500);
const BACKOFF_MAX: Duration = Duration::from_secs(2);

impl Reader {
    /// Start reading `config.path`, opening it on the reader's thread (and again after a loss).
    pub fn spawn(config: ReaderConfig) -> std::io::Result<Reader> {
        Reader::spawn_with(config, None)
    }

    /// Start reading a port already opened by [`preflight`] (so a unit that resets on open is
    /// opened once); it is reopened by path after a loss.
    pub fn spawn_open(config: ReaderConfig, port: OpenPort) -> std::io::Result<Reader> {
        Reader::spawn_with(config, Some(port.0))
    }

    fn spawn_with(
        config: ReaderConfig,
        first: Option<Box<dyn serialport::SerialPort>>,
    ) -> std::io::Result<Reader> {
        let (btx, brx) = bounded(config.capacity);
        let (etx, erx) = bounded(256);
        let (ctx, crx) = bounded(64);
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let name = format!("reader {}", config.path);
        let handle = std::thread::Builder::new()
            .name(name)
            .spawn(move || run(config, first, btx, etx, crx, flag))?;
        Ok(Reader {
            batches: brx,
            events: erx,
            commands: ctx,
            stop,
            handle: Some(handle),
        })
    }

    /// Bytes for the device (a command line for the simulated unit). False when the queue is full.
    pub fn send(&self, bytes: Vec<u8>) -> bool {
        self.commands.try_send(bytes).is_ok()
    }

    /// Stop the thread and wait for it to end (as dropping the reader does).
    pub fn stop(mut self) {
        self.halt();
    }

    fn halt(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

impl Drop for Reader {
    fn drop(&mut self) {
        self.halt();
    }
}

/// A port that opened as a serial port, for [`Reader::spawn_open`].
pub struct OpenPort(Box<dyn serialport::SerialPort>);

impl OpenPort {
    /// The port itself, for another user of it than the reader (`device write`).
    pub fn into_inner(self) -> Box<dyn serialport::SerialPort> {
        self.0
    }
}

/// Why a port could not be opened at all: each is the user's to fix, so it ends a command at once
/// instead of being retried as a lost connection.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum OpenError {
    /// Nothing at that path.
    #[error("{path}: no such port (is the unit plugged in? `ls /dev/serial/by-id/` lists USB serial units)")]
    Missing {
        /// The port's path, as given.
        path: String,
    },
    /// A file or folder, not a device.
    #[error("{path}: is a {kind}, not a serial port")]
    NotADevice {
        /// The path, as given.
        path: String,
        /// What it is: `regular file`, `folder`, or a special file that is no character device.
        kind: &'static str,
    },
    /// The device exists but this user may not open it (the port doctor says why).
    #[error("{path}: permission denied")]
    Permission {
        /// The port's path, as given.
        path: String,
    },
    /// Another program holds the port exclusively.
    #[error("{path}: in use by another program")]
    Busy {
        /// The port's path, as given.
        path: String,
    },
    /// Any of the above with what the port doctor (`io::ports`) found: the group to join, the
    /// program holding the port, brltty holding an adapter.
    #[error("{error}{findings}")]
    Diagnosed {
        /// What the checks found.
        error: Box<OpenError>,
        /// Why, and the commands that mend it.
        findings: crate::io::ports::Findings,
    },
    /// A device that is not a terminal (`/dev/null`), or one the OS refuses to configure.
    #[error("{path}: not a serial port ({reason})")]
    NotSerial {
        /// The device's path, as given.
        path: String,
        /// Why: not a terminal, or the system's (or serialport's) words.
        reason: String,
    },
}

/// Why a connection that had opened was lost, or could not be opened again: worded, the
/// `error` of [`Event::Disconnected`].
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// Opening the port again (at the start on the reader's thread, or after a loss) failed.
    #[error("{path}: {source}")]
    Reopen {
        /// The port's path.
        path: String,
        /// serialport's error.
        #[source]
        source: serialport::Error,
    },
    /// A command for the device could not be written.
    #[error("writing: {0}")]
    Write(#[source] std::io::Error),
    /// A read failed (other than the short timeout): the device vanished, most often.
    #[error("{0}")]
    Read(#[source] std::io::Error),
}

/// Open `path` once as a serial port, or say why it cannot be one, with what the port doctor
/// finds; a port that opens while another program reads it too (or an FTDI adapter batching
/// for 16 ms) is said on standard error.
pub fn preflight(path: &str, baud: u32) -> Result<OpenPort, OpenError> {
    use crate::io::ports::{self, Trouble};
    match checked_open(path, baud) {
        Ok(port) => {
            for f in ports::on_open(path).0 {
                eprintln!("memscal: warning: {f}");
                if let Some(c) = f.command() {
                    eprintln!("      {c}");
                }
            }
            Ok(port)
        }
        // Not a serial device at all (/dev/null, a file): who holds it says nothing of a port.
        Err(error @ (OpenError::NotSerial { .. } | OpenError::NotADevice { .. })) => Err(error),
        Err(error) => {
            let trouble = match error {
                OpenError::Missing { .. } => Trouble::Missing,
                OpenError::Permission { .. } => Trouble::Permission,
                OpenError::Busy { .. } => Trouble::Busy,
                _ => Trouble::Other,
            };
            let findings = ports::on_open_error(path, trouble);
            Err(match findings.0.is_empty() {
                true => error,
                false => OpenError::Diagnosed {
                    error: Box::new(error),
                    findings,
                },
            })
        }
    }
}

/// The checks of [`preflight`] and the opening itself.
fn checked_open(path: &str, baud: u32) -> Result<OpenPort, OpenError> {
    use std::os::unix::fs::FileTypeExt;
    let p = path.to_string();
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == ErrorKind::PermissionDenied => {
            return Err(OpenError::Permission { path: p })
        }
        Err(_) => return Err(OpenError::Missing { path: p }),
    };
    let kind = meta.file_type();
    if kind.is_file() || kind.is_dir() {
        let kind = if kind.is_dir() {
            "folder"
        } else {
            "regular file"
        };
        return Err(OpenError::NotADevice { path: p, kind });
    }
    if !kind.is_char_device() {
        let kind = "special file (not a character device)";
        return Err(OpenError::NotADevice { path: p, kind });
    }
    // Asked of the device itself, not read from serialport's words for ENOTTY ("Not a
    // typewriter", which means nothing to a technician and differs between C libraries).
    if !is_terminal(path).map_err(|e| match e.kind() {
        ErrorKind::PermissionDenied => OpenError::Permission { path: p.clone() },
        ErrorKind::ResourceBusy => OpenError::Busy { path: p.clone() },
        _ => OpenError::NotSerial {
            path: p.clone(),
            reason: e.to_string(),
        },
    })? {
        return Err(OpenError::NotSerial {
            path: p,
            reason: "the device is not a terminal".into(),
        });
    }
    serialport::new(path, baud)
        .timeout(READ_TIMEOUT)
        .open()
        .map(OpenPort)
        .map_err(|e| match e.kind() {
            serialport::ErrorKind::Io(ErrorKind::PermissionDenied) => {
                OpenError::Permission { path: p }
            }
            // serialport's word for TIOCEXCL or its lock held by another program.
            serialport::ErrorKind::NoDevice => OpenError::Busy { path: p },
            _ => OpenError::NotSerial {
                path: p,
                reason: e.description,
            },
        })
}

/// Whether the character device at `path` is a terminal, opened without waiting for a carrier
/// (`O_NONBLOCK`) and without becoming the process's controlling terminal (`O_NOCTTY`).
fn is_terminal(path: &str) -> std::io::Result<bool> {
    use std::io::IsTerminal;
    use std::os::unix::fs::OpenOptionsExt;
    let f = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY)
        .open(path)?;
    Ok(f.is_terminal())
}

fn open(config: &ReaderConfig) -> Result<Box<dyn serialport::SerialPort>, LinkError> {
    serialport::new(&config.path, config.baud)
        .timeout(READ_TIMEOUT)
        .open()
        .map_err(|source| LinkError::Reopen {
            path: config.path.clone(),
            source,
        })
}

fn run(
    config: ReaderConfig,
    mut first: Option<Box<dyn serialport::SerialPort>>,
    batches: Sender<Batch>,
    events: Sender<Event>,
    commands: Receiver<Vec<u8>>,
    stop: Arc<AtomicBool>,
) {
    let mut decoder = config.protocol.decoder();
    let mut stamps = Timestamper::default();
    let mut status = Status::default();
    let start = Instant::now();
    let mut attempt = 0u32;
    while !stop.load(Ordering::Relaxed) {
        let opened = match first.take() {
            Some(port) => Ok(port),
            None => open(&config),
        };
        match opened {
            Ok(port) => {
                attempt = 0;
                let _ = events.try_send(Event::Connected {
                    path: config.path.clone(),
                });
                let error = pump(
                    port,
                    decoder.as_mut(),
                    &mut stamps,
                    &mut status,
                    &batches,
                    &events,
                    &commands,
                    &stop,
                    start,
                    config.batch_interval,
                );
                match error {
                    Some(e) => {
                        let error = e.to_string();
                        let _ = events.try_send(Event::Disconnected { error });
                    }
                    None => break,
                }
            }
            Err(e) if attempt == 0 => {
                let error = e.to_string();
                let _ = events.try_send(Event::Disconnected { error });
            }
            Err(_) => {}
        }
        if !config.reconnect {
            break;
        }
        attempt += 1;
        let wait =
            (Duration::from_millis(100) * 2u32.saturating_pow(attempt.min(5))).min(BACKOFF_MAX);
        let _ = events.try_send(Event::Reconnecting {
            attempt,
            wait_ms: wait.as_millis() as u64,
        });
        sleep_unless_stopped(wait, &stop);
    }
    let _ = events.try_send(Event::Stopped);
}

fn sleep_unless_stopped(d: Duration, stop: &AtomicBool) {
    let end = Instant::now() + d;
    while Instant::now() < end && !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Read until the port fails (its error) or a stop is asked (`None`).
#[allow(clippy::too_many_arguments)]
fn pump(
    mut port: Box<dyn serialport::SerialPort>,
    decoder: &mut dyn Decoder,
    stamps: &mut Timestamper,
    status: &mut Status,
    batches: &Sender<Batch>,
    events: &Sender<Event>,
    commands: &Receiver<Vec<u8>>,
    stop: &AtomicBool,
    start: Instant,
    interval: Duration,
) -> Option<LinkError> {
    let mut buf = vec![0u8; 64 * 1024];
    let mut decoded = Vec::new();
    let mut pending = Batch::default();
    let mut last_flush = Instant::now();
    let mut last_status = Instant::now();
    let mut samples_at_status = status.samples;
    while !stop.load(Ordering::Relaxed) {
        while let Ok(cmd) = commands.try_recv() {
            if let Err(e) = port.write_all(&cmd) {
                return Some(LinkError::Write(e));
            }
        }
        match port.read(&mut buf) {
            Ok(0) => {}
            Ok(n) => {
                let host = start.elapsed().as_secs_f64();
                decoder.feed(&buf[..n], &mut decoded);
                for d in decoded.drain(..) {
                    let t_s = stamps.stamp(d.device_time_s, host);
                    pending.samples.push(Reading {
                        t_s,
                        accel: d.accel,
                        gyro: d.gyro,
                        temp_c: d.temp_c as f32,
                        mag: Mag::from(d.mag),
                    });
                    pending
                        .device_time_s
                        .push(d.device_time_s.unwrap_or(f64::NAN));
                    if let Some(v) = d.table_dps {
                        let n = pending.samples.len() - 1;
                        pending.table_dps.resize(n, f64::NAN);
                        pending.table_dps.push(v);
                    }
                }
            }
            Err(e) if e.kind() == ErrorKind::TimedOut || e.kind() == ErrorKind::Interrupted => {}
            Err(e) => {
                flush(&mut pending, batches, status);
                return Some(LinkError::Read(e));
            }
        }
        if last_flush.elapsed() >= interval {
            flush(&mut pending, batches, status);
            last_flush = Instant::now();
        }
        if last_status.elapsed() >= STATUS_EVERY {
            let st = decoder.stats();
            status.bytes = st.bytes;
            status.samples = st.samples;
            status.malformed = st.malformed;
            status.examples = st.examples.clone();
            status.clock = stamps.events();
            status.rate_hz =
                (status.samples - samples_at_status) as f64 / last_status.elapsed().as_secs_f64();
            samples_at_status = status.samples;
            last_status = Instant::now();
            let _ = events.try_send(Event::Status(status.clone()));
        }
    }
    flush(&mut pending, batches, status);
    None
}

fn flush(pending: &mut Batch, batches: &Sender<Batch>, status: &mut Status) {
    if pending.samples.is_empty() {
        return;
    }
    match batches.try_send(std::mem::take(pending)) {
        Ok(()) => {}
        Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
            status.dropped_batches += 1
        }
    }
}

/// Serial ports the OS lists, with what it says of them, for the port chooser.
pub fn list_ports() -> Vec<(String, String)> {
    serialport::available_ports()
        .unwrap_or_default()
        .into_iter()
        .map(|p| {
            let what = match p.port_type {
                serialport::SerialPortType::UsbPort(u) => format!(
                    "USB {:04x}:{:04x}{}{}",
                    u.vid,
                    u.pid,
                    u.product.map(|s| format!(" {s}")).unwrap_or_default(),
                    u.serial_number
                        .map(|s| format!(" SN {s}"))
                        .unwrap_or_default()
                ),
                serialport::SerialPortType::PciPort => "PCI".into(),
                serialport::SerialPortType::BluetoothPort => "Bluetooth".into(),
                serialport::SerialPortType::Unknown => String::new(),
            };
            (p.port_name, what)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lost_link_reads_as_before() {
        let e = LinkError::Write(std::io::Error::other("broken pipe"));
        assert_eq!(e.to_string(), "writing: broken pipe");
        let config = ReaderConfig::new(
            "/nonexistent/ttyX",
            115_200,
            Protocol::Text(Default::default()),
        );
        let Err(e) = open(&config) else {
            panic!("a port at /nonexistent/ttyX opened")
        };
        assert!(
            matches!(&e, LinkError::Reopen { path, .. } if path == "/nonexistent/ttyX"),
            "{e}"
        );
        assert!(e.to_string().starts_with("/nonexistent/ttyX: "), "{e}");
    }

    #[test]
    fn a_character_device_that_is_no_terminal_is_refused_in_words() {
        // /dev/null is a character device on every Unix, and no terminal.
        match preflight("/dev/null", 115_200) {
            Err(OpenError::NotSerial { reason, .. }) => {
                assert_eq!(reason, "the device is not a terminal")
            }
            Err(e) => panic!("another refusal: {e}"),
            Ok(_) => panic!("/dev/null opened as a serial port"),
        }
    }
}
