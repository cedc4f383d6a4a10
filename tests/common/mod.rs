//! Helpers shared by the pseudo-terminal tests.

use memscal::calib::core::samples::Sample;
use memscal::io::reader::{Event, Reader};
use std::time::{Duration, Instant};

/// Sample `k` of a 100 Hz stream, distinct enough to tell apart.
pub fn sample(k: usize) -> Sample {
    Sample {
        t_s: k as f64 * 0.01,
        accel: nalgebra::Vector3::new(0.0, 0.0, 9.8),
        gyro: nalgebra::Vector3::new(0.01 * k as f64, 0.0, 0.0),
    }
}

/// Collect batches until `n` samples or the deadline; events on the side.
pub fn collect(reader: &Reader, n: usize, secs: f64) -> (Vec<Sample>, Vec<Event>) {
    let mut samples = Vec::new();
    let mut events = Vec::new();
    let end = Instant::now() + Duration::from_secs_f64(secs);
    while samples.len() < n && Instant::now() < end {
        while let Ok(b) = reader.batches.try_recv() {
            samples.extend(b.samples.rows);
        }
        while let Ok(e) = reader.events.try_recv() {
            events.push(e);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    (samples, events)
}
