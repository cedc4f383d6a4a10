//! Unplug and replug on a pseudo-terminal. A test binary of its own: a pseudo-terminal's master
//! is inherited by any process another test spawns meanwhile, which would keep the terminal up.

use memscal::io::protocol::{encode, Protocol};
use memscal::io::reader::{Event, Reader, ReaderConfig};
use serialport::{SerialPort, TTYPort};
use std::io::Write;

mod common;
use common::{collect, sample};
use std::time::{Duration, Instant};

#[test]
fn a_port_closed_mid_capture_keeps_the_data_reports_and_reconnects() {
    for protocol in ["text", "mavlink", "witmotion"] {
        let dir = tempfile::tempdir().unwrap();
        let link = dir.path().join("imu");
        let p = Protocol::from_name(protocol).unwrap();
        let (mut master, slave) = TTYPort::pair().unwrap();
        std::os::unix::fs::symlink(slave.name().unwrap(), &link).unwrap();
        let reader = Reader::spawn(ReaderConfig::new(
            link.to_str().unwrap(),
            115_200,
            p.clone(),
        ))
        .unwrap();
        std::thread::sleep(Duration::from_millis(200));
        for k in 0..100 {
            master
                .write_all(&encode(&p, k, &sample(k as usize).into()))
                .unwrap();
        }
        let (first, _) = collect(&reader, 100, 3.0);
        assert_eq!(first.len(), 100, "{protocol}");
        // Unplug: the terminal goes away.
        drop(master);
        drop(slave);
        let (_, events) = collect(&reader, 1, 1.5);
        assert!(
            events
                .iter()
                .any(|e| matches!(e, Event::Disconnected { .. })),
            "{events:?}"
        );
        // The same name comes back.
        let (mut master, slave) = TTYPort::pair().unwrap();
        std::fs::remove_file(&link).unwrap();
        std::os::unix::fs::symlink(slave.name().unwrap(), &link).unwrap();
        let end = Instant::now() + Duration::from_secs(5);
        let mut events = Vec::new();
        while Instant::now() < end && !events.iter().any(|e| matches!(e, Event::Connected { .. })) {
            while let Ok(e) = reader.events.try_recv() {
                events.push(e);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        assert!(
            events.iter().any(|e| matches!(e, Event::Connected { .. })),
            "{events:?}"
        );
        for k in 100..150 {
            master
                .write_all(&encode(&p, k, &sample(k as usize).into()))
                .unwrap();
        }
        let (second, _) = collect(&reader, 50, 3.0);
        assert_eq!(second.len(), 50, "{protocol}");
        reader.stop();
        drop(slave);
    }
}
