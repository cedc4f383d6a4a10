//! A still recording from the simulated IMU, for `memscal noise` and its benchmark:
//! `cargo run --release --example still_record -- OUT.csv SECONDS [RATE_HZ] [SEED]`.
//! White noise as `memscal simulate` makes it, plus a bias random walk and a Gauss–Markov
//! bias on every axis (the values are printed).

use memscal::calib::sim::{GaussMarkov, SimConfig, SimImu, Truth};
use memscal::io::recording::CsvWriter;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let out = args
        .get(1)
        .ok_or("usage: still_record OUT.csv SECONDS [RATE_HZ] [SEED]")?;
    let seconds: f64 = args.get(2).ok_or("SECONDS missing")?.parse()?;
    let rate: f64 = args.get(3).map_or(Ok(200.0), |s| s.parse())?;
    let seed: u64 = args.get(4).map_or(Ok(1), |s| s.parse())?;
    let mut c = SimConfig {
        rate_hz: rate,
        ..SimConfig::default()
    };
    c.accel.bias_walk = 1e-4;
    c.gyro.bias_walk = 2e-5;
    c.accel.gauss_markov = Some(GaussMarkov {
        sigma: 1e-4,
        correlation_s: 30.0,
    });
    c.gyro.gauss_markov = Some(GaussMarkov {
        sigma: 2e-5,
        correlation_s: 30.0,
    });
    eprintln!("{:?}\n{:?}", c.accel, c.gyro);
    let mut imu = SimImu::new(c, Truth::random(seed), seed);
    let n = (seconds * rate).round() as usize;
    memscal::io::files::write_with(std::path::Path::new(out), |f| {
        let mut w = CsvWriter::new(f, false)?;
        for _ in 0..n {
            w.write(&imu.next_sample())?;
        }
        w.flush()
    })?;
    eprintln!("{out}: {n} samples");
    Ok(())
}
