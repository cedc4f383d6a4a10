//! Decoder throughput and port-to-consumer latency: `cargo bench --bench decoders`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use memscal::calib::core::samples::Reading;
use memscal::io::protocol::{encode, Protocol};
use memscal::io::reader::{Reader, ReaderConfig};
use serialport::{SerialPort, TTYPort};
use std::hint::black_box;
use std::io::Write;
use std::time::{Duration, Instant};

fn stream(p: &Protocol, n: usize) -> Vec<u8> {
    (0..n)
        .flat_map(|k| {
            let s = Reading {
                t_s: k as f64 * 0.001,
                accel: nalgebra::Vector3::new(0.0123 * k as f64 % 3.0, -9.80665, 0.25),
                gyro: nalgebra::Vector3::new(0.001, -0.0123 * k as f64 % 2.0, 5.1),
                temp_c: 25.5,
                mag: memscal::calib::core::samples::Mag::NONE,
            };
            encode(p, k as u64, &s)
        })
        .collect()
}

fn throughput(c: &mut Criterion) {
    let mut g = c.benchmark_group("decode");
    for name in ["text", "mavlink", "witmotion"] {
        let p = Protocol::from_name(name).unwrap();
        let bytes = stream(&p, 20_000);
        g.throughput(Throughput::Bytes(bytes.len() as u64));
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut d = p.decoder();
                let mut out = Vec::with_capacity(20_000);
                // Reads of 4 KiB, as from a port.
                for chunk in bytes.chunks(4096) {
                    d.feed(chunk, &mut out);
                }
                black_box(out.len())
            })
        });
    }
    g.finish();
}

/// One line written to a pseudo-terminal until its sample arrives on the reader's channel.
fn latency(c: &mut Criterion) {
    let (mut master, slave) = TTYPort::pair().unwrap();
    let p = Protocol::from_name("text").unwrap();
    let reader = Reader::spawn(ReaderConfig::new(
        &slave.name().unwrap(),
        115_200,
        p.clone(),
    ))
    .unwrap();
    std::thread::sleep(Duration::from_millis(100));
    let line = stream(&p, 1);
    let mut g = c.benchmark_group("port_to_consumer");
    g.sample_size(100);
    g.bench_function("text_line_latency", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let t0 = Instant::now();
                master.write_all(&line).unwrap();
                let batch = reader.batches.recv_timeout(Duration::from_secs(1)).unwrap();
                total += t0.elapsed();
                black_box(batch);
            }
            total
        })
    });
    g.finish();
    drop(slave);
}

criterion_group!(benches, throughput, latency);
criterion_main!(benches);
