//! The byte pipe to a unit: a serial port (or pseudo-terminal), or, for tests and the wizard's
//! simulated unit, an in-memory pair.

use super::DeviceError;
use crossbeam_channel::{unbounded, Receiver, RecvTimeoutError, Sender};
use std::io::{Read, Write};
use std::time::Duration;

/// Bytes to and from a unit.
pub trait Link: Send {
    /// Send all of `bytes`.
    fn send(&mut self, bytes: &[u8]) -> Result<(), DeviceError>;
    /// Bytes that came within `timeout` (an empty vector when none did).
    fn recv(&mut self, timeout: Duration) -> Result<Vec<u8>, DeviceError>;
    /// The port's name, for messages.
    fn name(&self) -> String;
}

/// A serial port or pseudo-terminal.
pub struct SerialLink {
    port: Box<dyn serialport::SerialPort>,
    name: String,
}

/// Open `path` at `baud`.
pub fn open_serial(path: &str, baud: u32) -> Result<SerialLink, DeviceError> {
    // The reader's checks first (missing, a file, permission, not a terminal), in its words.
    let mut port = crate::io::reader::preflight(path, baud)
        .map_err(DeviceError::Port)?
        .into_inner();
    port.set_timeout(Duration::from_millis(20))
        .map_err(|e| DeviceError::Open {
            port: path.to_string(),
            reason: e.description,
        })?;
    Ok(SerialLink {
        port,
        name: path.to_string(),
    })
}

impl Link for SerialLink {
    fn send(&mut self, bytes: &[u8]) -> Result<(), DeviceError> {
        self.port
            .write_all(bytes)
            .and_then(|_| self.port.flush())
            .map_err(|source| DeviceError::Io {
                port: self.name.clone(),
                source,
            })
    }

    fn recv(&mut self, timeout: Duration) -> Result<Vec<u8>, DeviceError> {
        let _ = self.port.set_timeout(timeout.max(Duration::from_millis(1)));
        let mut buf = [0u8; 1024];
        match self.port.read(&mut buf) {
            Ok(n) => Ok(buf[..n].to_vec()),
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => Ok(Vec::new()),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(Vec::new()),
            Err(source) => Err(DeviceError::Io {
                port: self.name.clone(),
                source,
            }),
        }
    }

    fn name(&self) -> String {
        self.name.clone()
    }
}

/// One end of an in-memory link.
pub struct MemoryLink {
    tx: Sender<Vec<u8>>,
    rx: Receiver<Vec<u8>>,
    name: String,
}

/// Two connected ends: what one sends, the other receives.
pub fn memory_pair(name: &str) -> (MemoryLink, MemoryLink) {
    let (a_tx, b_rx) = unbounded();
    let (b_tx, a_rx) = unbounded();
    (
        MemoryLink {
            tx: a_tx,
            rx: a_rx,
            name: name.to_string(),
        },
        MemoryLink {
            tx: b_tx,
            rx: b_rx,
            name: format!("{name} (device end)"),
        },
    )
}

impl Link for MemoryLink {
    fn send(&mut self, bytes: &[u8]) -> Result<(), DeviceError> {
        self.tx.send(bytes.to_vec()).map_err(|_| DeviceError::Io {
            port: self.name.clone(),
            source: std::io::Error::new(std::io::ErrorKind::BrokenPipe, "the other end is gone"),
        })
    }

    fn recv(&mut self, timeout: Duration) -> Result<Vec<u8>, DeviceError> {
        match self.rx.recv_timeout(timeout) {
            Ok(mut b) => {
                while let Ok(more) = self.rx.try_recv() {
                    b.extend(more);
                }
                Ok(b)
            }
            Err(RecvTimeoutError::Timeout) => Ok(Vec::new()),
            Err(RecvTimeoutError::Disconnected) => Err(DeviceError::Io {
                port: self.name.clone(),
                source: std::io::Error::new(
                    std::io::ErrorKind::BrokenPipe,
                    "the other end is gone",
                ),
            }),
        }
    }

    fn name(&self) -> String {
        self.name.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_memory_pair_carries_bytes_both_ways() {
        let (mut a, mut b) = memory_pair("mem");
        a.send(b"ab").unwrap();
        a.send(b"c").unwrap();
        assert_eq!(b.recv(Duration::from_millis(10)).unwrap(), b"abc");
        assert!(a.recv(Duration::from_millis(1)).unwrap().is_empty());
        b.send(b"x").unwrap();
        assert_eq!(a.recv(Duration::from_millis(10)).unwrap(), b"x");
    }
}
