//! A table's line-based conversation: a command written as one line ending CR LF, its answer
//! read back as lines within a bound. Whatever is pending before a command (a late prompt, a
//! status the table sent by itself) is read and dropped first, so an answer is always the
//! command's own.

use super::TableError;
use std::io::{Read, Write};
use std::time::{Duration, Instant};

/// A conversation with a table one line at a time: a serial port ([`LinePort`]) or the simulated
/// table in the same process ([`crate::io::livesim::LiveSim::table`]).
pub trait Lines: Send {
    /// Send `command` and return the lines that answer it, as [`LinePort::ask`] does.
    fn ask(
        &mut self,
        command: &str,
        protocol: &'static str,
        done: &dyn Fn(&[String]) -> bool,
        grace: Duration,
    ) -> Result<Vec<String>, TableError>;
    /// Write raw bytes with no answer awaited (GRBL's real-time feed hold).
    fn send_raw(&mut self, bytes: &[u8]) -> Result<(), TableError>;
    /// The port's name, for messages.
    fn name(&self) -> &str;
    /// The longest wait for an answer.
    fn bound(&self) -> Duration;
}

impl Lines for LinePort {
    fn ask(
        &mut self,
        command: &str,
        protocol: &'static str,
        done: &dyn Fn(&[String]) -> bool,
        grace: Duration,
    ) -> Result<Vec<String>, TableError> {
        LinePort::ask(self, command, protocol, done, grace)
    }
    fn send_raw(&mut self, bytes: &[u8]) -> Result<(), TableError> {
        LinePort::send_raw(self, bytes)
    }
    fn name(&self) -> &str {
        LinePort::name(self)
    }
    fn bound(&self) -> Duration {
        LinePort::bound(self)
    }
}

/// The table's serial port, spoken to one line at a time.
pub struct LinePort {
    port: Box<dyn serialport::SerialPort>,
    name: String,
    bound: Duration,
    pending: Vec<u8>,
}

/// A line that is longer than this is no table's answer.
const MAX_LINE: usize = 512;

impl LinePort {
    /// The port `name` (already open), answers waited for at most `bound`.
    pub fn new(mut port: Box<dyn serialport::SerialPort>, name: &str, bound: Duration) -> LinePort {
        let _ = port.set_timeout(Duration::from_millis(5));
        LinePort {
            port,
            name: name.to_string(),
            bound,
            pending: Vec::new(),
        }
    }

    /// The port's name, for messages.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The longest wait for an answer.
    pub fn bound(&self) -> Duration {
        self.bound
    }

    fn io(&self, e: std::io::Error) -> TableError {
        TableError::Io {
            port: self.name.clone(),
            error: e.to_string(),
        }
    }

    /// Read what the port holds now into `pending`; `Ok(false)` when nothing came.
    fn fill(&mut self) -> Result<bool, TableError> {
        let mut buf = [0u8; 256];
        match self.port.read(&mut buf) {
            Ok(0) => Ok(false),
            Ok(n) => {
                self.pending.extend_from_slice(&buf[..n]);
                Ok(true)
            }
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => Ok(false),
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => Ok(false),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(false),
            Err(e) => Err(self.io(e)),
        }
    }

    /// Drop whatever the table sent before this command.
    fn drain(&mut self) -> Result<(), TableError> {
        while self.fill()? {}
        self.pending.clear();
        Ok(())
    }

    /// One whole line from `pending`, without its CR/LF.
    fn take_line(&mut self) -> Option<String> {
        let i = self.pending.iter().position(|&b| b == b'\n')?;
        let line: Vec<u8> = self.pending.drain(..=i).collect();
        let text = String::from_utf8_lossy(&line);
        Some(text.trim_end_matches(['\r', '\n']).to_string())
    }

    /// Send `command` (CR LF added) and return the lines that answer it: reading stops when
    /// `done` says the lines so far are the whole answer, or after `grace` of quiet once at
    /// least one line came. No line within the bound is [`TableError::Silent`]; bytes that
    /// make no line (garbage) are [`TableError::NotATable`].
    pub fn ask(
        &mut self,
        command: &str,
        protocol: &'static str,
        done: &dyn Fn(&[String]) -> bool,
        grace: Duration,
    ) -> Result<Vec<String>, TableError> {
        self.drain()?;
        let mut bytes = command.as_bytes().to_vec();
        bytes.extend_from_slice(b"\r\n");
        self.port.write_all(&bytes).map_err(|e| self.io(e))?;
        let _ = self.port.flush();
        let start = Instant::now();
        let mut lines: Vec<String> = Vec::new();
        let mut last = Instant::now();
        loop {
            while let Some(l) = self.take_line() {
                // A table that echoes the command: the echo is not the answer.
                if lines.is_empty() && l.trim().eq_ignore_ascii_case(command.trim()) {
                    continue;
                }
                lines.push(l);
                last = Instant::now();
            }
            if !lines.is_empty() && (done(&lines) || last.elapsed() >= grace) {
                return Ok(lines);
            }
            if self.pending.len() > MAX_LINE {
                return Err(self.not_a_table(command, protocol));
            }
            if start.elapsed() >= self.bound {
                if !self.pending.is_empty() {
                    return Err(self.not_a_table(command, protocol));
                }
                if !lines.is_empty() {
                    return Ok(lines);
                }
                return Err(TableError::Silent {
                    port: self.name.clone(),
                    command: command.to_string(),
                    waited_ms: self.bound.as_millis() as u64,
                });
            }
            if !self.fill()? {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
    }

    fn not_a_table(&mut self, command: &str, protocol: &'static str) -> TableError {
        let reply = String::from_utf8_lossy(&self.pending).into_owned();
        self.pending.clear();
        TableError::NotATable {
            port: self.name.clone(),
            command: command.to_string(),
            reply: super::shown(&reply),
            protocol,
        }
    }

    /// Write raw bytes with no answer awaited (GRBL's real-time feed hold).
    pub fn send_raw(&mut self, bytes: &[u8]) -> Result<(), TableError> {
        self.port.write_all(bytes).map_err(|e| self.io(e))?;
        let _ = self.port.flush();
        Ok(())
    }
}
