//! memscal's own firmware (the simulated unit's `io::device::memscal_cmd::Unit`, whose command
//! set docs/device.md section 4 specifies) on a pseudo-terminal: it answers `MC` lines and
//! streams nothing else, so a test can look at the correction it holds after a write.

use memscal::io::device::memscal_cmd::Unit;
use serialport::{SerialPort, TTYPort};
use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// A unit served until dropped, reachable at `link`.
pub struct Served {
    pub unit: Arc<Mutex<Unit>>,
    pub link: std::path::PathBuf,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
    _slave: TTYPort,
    _dir: tempfile::TempDir,
}

impl Drop for Served {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The unit of serial `serial`, as it leaves the factory (the identity held).
pub fn serve(serial: &str) -> Served {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("unit");
    let (mut master, slave) = TTYPort::pair().unwrap();
    std::os::unix::fs::symlink(slave.name().unwrap(), &link).unwrap();
    master.set_timeout(Duration::from_millis(5)).unwrap();
    let unit = Arc::new(Mutex::new(Unit::new(serial)));
    let stop = Arc::new(AtomicBool::new(false));
    let (u2, s2) = (unit.clone(), stop.clone());
    let thread = std::thread::spawn(move || {
        let mut line = Vec::new();
        let mut chunk = [0u8; 256];
        while !s2.load(Ordering::Relaxed) {
            if let Ok(n) = master.read(&mut chunk) {
                line.extend_from_slice(&chunk[..n]);
            }
            while let Some(i) = line.iter().position(|&b| b == b'\n') {
                let text = String::from_utf8_lossy(&line[..i]).into_owned();
                line.drain(..=i);
                if let Some(reply) = u2.lock().unwrap().handle(text.trim()) {
                    let _ = master.write_all(format!("{reply}\n").as_bytes());
                }
            }
        }
    });
    Served {
        unit,
        link,
        stop,
        thread: Some(thread),
        _slave: slave,
        _dir: dir,
    }
}
