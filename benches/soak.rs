//! An hour of 1 kHz streaming (3.6 M samples) through a pseudo-terminal and the reader, as fast
//! as the terminal carries it, printing the process's resident memory along the way:
//! `cargo bench --bench soak`. Flat memory means nothing accumulates per sample.

use memscal::calib::core::samples::Reading;
use memscal::io::protocol::{encode, Protocol};
use memscal::io::reader::{Reader, ReaderConfig};
use serialport::{SerialPort, TTYPort};
use std::io::Write;
use std::time::{Duration, Instant};

fn rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

fn main() {
    const N: u64 = 3_600_000;
    let (mut master, slave) = TTYPort::pair().expect("a pseudo-terminal");
    let p = Protocol::from_name("text").unwrap();
    let reader = Reader::spawn(ReaderConfig::new(
        &slave.name().unwrap(),
        921_600,
        p.clone(),
    ))
    .unwrap();
    std::thread::sleep(Duration::from_millis(100));
    let writer = std::thread::spawn(move || {
        let mut chunk = Vec::with_capacity(1 << 16);
        for k in 0..N {
            let s = Reading {
                t_s: k as f64 * 0.001,
                accel: nalgebra::Vector3::new(0.01, -9.80665, 0.02),
                gyro: nalgebra::Vector3::new(0.001, 0.002, (k % 1000) as f64 * 1e-3),
                temp_c: f32::NAN,
                mag: memscal::calib::core::samples::Mag::NONE,
            };
            chunk.extend(encode(&p, k, &s));
            if chunk.len() > 60_000 {
                master.write_all(&chunk).unwrap();
                chunk.clear();
            }
        }
        master.write_all(&chunk).unwrap();
        master
    });
    let start = Instant::now();
    let mut got = 0u64;
    let mut next_report = N / 10;
    println!("start: {} KiB resident", rss_kib());
    while got < N && start.elapsed() < Duration::from_secs(300) {
        match reader.batches.recv_timeout(Duration::from_secs(2)) {
            Ok(b) => got += b.samples.len() as u64,
            Err(_) => break,
        }
        if got >= next_report {
            println!(
                "{:>3} % ({got} samples, {:.1} s): {} KiB resident",
                got * 100 / N,
                start.elapsed().as_secs_f64(),
                rss_kib()
            );
            next_report += N / 10;
        }
    }
    let _master = writer.join();
    println!(
        "received {got} of {N} samples in {:.1} s",
        start.elapsed().as_secs_f64()
    );
    reader.stop();
    drop(slave);
}
