//! `memscal simulate` with a magnetometer: `--mag` gives a free session `mx,my,mz`,
//! `--plan mag` writes a mag-only recording (`t_s,mx,my,mz`) of the unit turned by hand through
//! random attitudes, `--magnet` passes a magnet by once; the truth file names the correction.

use super::Failure;
use crate::calib::free::sim::{simulate_free, FreeSim};
use crate::calib::plan::{FreePlan, Plan};
use crate::calib::sim::mag::{MagSim, Magnet};
use crate::calib::sim::{SimConfig, Truth};
use nalgebra::Vector3;
use serde::Serialize;

/// The chip's turn against the accelerometer of `--mag`, degrees (the judged sessions).
pub const TURN_DEG: f64 = 2.0;

/// The magnetometer's truth as the truth file has it.
#[derive(Serialize)]
pub struct MagTruthFile {
    /// `W`: the body (the accelerometer's true frame) from the raw reading, `W (raw − b)`, µT.
    soft_iron: [[f64; 3]; 3],
    /// `b`, µT.
    hard_iron: [f64; 3],
    /// The field, µT.
    field_ut: f64,
    /// Its inclination, degrees.
    inclination_deg: f64,
    /// White noise per axis, µT.
    noise_ut: f64,
    /// Magnets passing: start, duration (s) and peak (µT, world frame).
    magnets: Vec<Magnet>,
}

impl MagTruthFile {
    /// The truth of `mag`.
    pub fn new(mag: &MagSim) -> MagTruthFile {
        let (w, b) = mag.correction();
        MagTruthFile {
            soft_iron: [0, 1, 2].map(|i| [0, 1, 2].map(|j| w[(i, j)])),
            hard_iron: b.into(),
            field_ut: mag.field_ut,
            inclination_deg: mag.dip_deg,
            noise_ut: mag.noise_ut,
            magnets: mag.magnets.clone(),
        }
    }
}

/// What `simulate` asks of the magnetometer.
#[derive(Clone, Copy, Debug)]
pub struct MagAsk {
    /// `--mag`.
    pub mag: bool,
    /// `--magnet`.
    pub magnet: bool,
    /// `--noise-free`.
    pub noise_free: bool,
}

/// Give `config` a magnetometer when asked (`--mag`, or a mag-only plan), of the unit's seed.
pub fn configure(config: &mut SimConfig, plan: &Plan, args: MagAsk, unit_seed: u64) {
    if !(args.mag || plan.is_mag_only()) {
        return;
    }
    let mut mag = MagSim::random(unit_seed, TURN_DEG);
    if let Some(f) = plan.magnetometer.as_ref().and_then(|m| m.field_ut) {
        mag.field_ut = f;
    }
    if args.noise_free {
        mag.noise_ut = 0.0;
    }
    if args.magnet {
        // A third of the way into a free session's still start and first faces.
        mag.magnets.push(Magnet {
            start_s: 35.0,
            duration_s: 1.5,
            peak_ut: Vector3::new(18.0, -12.0, 20.0),
        });
    }
    config.mag = Some(mag);
}

/// A mag-only plan's recording to `out`: the unit turned by hand through random faces for the
/// plan's `turn_s`, written `t_s,mx,my,mz`, at most `max_samples`; returns the samples written.
pub fn simulate_mag_only(
    plan: &Plan,
    (config, truth, seed): (SimConfig, Truth, u64),
    out: &std::path::Path,
    max_samples: f64,
) -> Result<usize, Failure> {
    let turn_s = plan.magnetometer.as_ref().map_or(60.0, |m| m.turn_s);
    let n = turn_s * config.rate_hz;
    if n > max_samples {
        return Err(Failure::error(format!(
            "--rate-hz {}: the mag plan would be {n:.2e} samples, over the {max_samples:.0e} a recording may hold",
            config.rate_hz
        )));
    }
    // Short holds and quick moves: about one face every two seconds.
    let free = FreePlan {
        init_s: 1.0,
        poses: ((turn_s / 2.0).ceil() as usize).max(1),
        hold_s: 0.3,
        max_move_s: 10.0,
    };
    let mut sim = FreeSim::for_plan(&free, config);
    sim.move_s = 1.5;
    let session = simulate_free(&sim, truth, seed);
    let n = session
        .samples
        .iter()
        .take_while(|s| s.t_s < turn_s)
        .count();
    let samples = session.samples.range(0..n);
    crate::io::files::write_with(out, |f| {
        let mut w = std::io::BufWriter::new(f);
        crate::io::magrec::write_mag_csv(&mut w, &samples)?;
        std::io::Write::flush(&mut w)
    })
    .map_err(|e| Failure::writing(out, e))?;
    Ok(samples.len())
}
