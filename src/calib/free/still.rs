//! Still windows of a free session: stretches where the unit lies still in any attitude.
//!
//! The record is cut into blocks of a quarter window. A block is still when the variance of
//! both triads stays under `noise_factor` times their noise floor and its mean rate is close to
//! the still start's. The floor is read off the still start (the plan's `init_s`), where the
//! operator is asked to keep the unit still, so no threshold is tied to one sensor; a record
//! shorter than that falls back to a low quantile of all blocks. Runs of still blocks, trimmed
//! at both ends, are windows when they last at least `min_hold_fraction × hold_s`.

use crate::calib::core::model::Triad;
use crate::calib::core::samples::{duration_s, Sample};
use crate::calib::plan::segments::SegmentStats;
use crate::calib::plan::{Detection, FreePlan};
use nalgebra::Vector3;

/// One still window: samples `start..end` and both triads' statistics over it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StillWindow {
    /// First sample.
    pub start: usize,
    /// One past the last sample.
    pub end: usize,
    /// Accelerometer count, mean and scatter.
    pub accel: SegmentStats,
    /// Gyroscope count, mean and scatter.
    pub gyro: SegmentStats,
}

impl StillWindow {
    /// The statistics of `samples[start..end]`.
    pub fn of(samples: &[Sample], start: usize, end: usize) -> StillWindow {
        let part = &samples[start..end];
        StillWindow {
            start,
            end,
            accel: SegmentStats::of(part, Triad::Accelerometer),
            gyro: SegmentStats::of(part, Triad::Gyroscope),
        }
    }
}

/// Blocks per detection window (as the six-pose detector).
const BLOCKS_PER_WINDOW: usize = 4;
/// The most trimmed from each end of a still run, seconds.
const MAX_TRIM_S: f64 = 0.25;
/// Quantile of the block variances taken as the floor when there is no still start to read.
const FLOOR_QUANTILE: f64 = 0.1;

#[derive(Clone, Copy)]
struct Block {
    var_a: f64,
    var_g: f64,
    mean_g: Vector3<f64>,
}

fn block_of(samples: &[Sample]) -> Block {
    let a = SegmentStats::of(samples, Triad::Accelerometer);
    let g = SegmentStats::of(samples, Triad::Gyroscope);
    let d = (samples.len().max(2) - 1) as f64;
    Block {
        var_a: a.scatter.trace() / d,
        var_g: g.scatter.trace() / d,
        mean_g: g.mean,
    }
}

fn quantile(values: &mut [f64], q: f64) -> f64 {
    values.sort_by(f64::total_cmp);
    values
        .get(((values.len().max(1) - 1) as f64 * q).round() as usize)
        .copied()
        .unwrap_or(0.0)
}

/// Noise floors (variance sums) and the still rate, from the still start when there is one.
fn floors(blocks: &[Block], init_blocks: usize) -> (f64, f64, Vector3<f64>) {
    let (part, q) = if init_blocks >= BLOCKS_PER_WINDOW && init_blocks <= blocks.len() {
        (&blocks[..init_blocks], 0.5)
    } else {
        (blocks, FLOOR_QUANTILE)
    };
    let mut va: Vec<f64> = part.iter().map(|b| b.var_a).collect();
    let mut vg: Vec<f64> = part.iter().map(|b| b.var_g).collect();
    let (fa, fg) = (quantile(&mut va, q), quantile(&mut vg, q));
    let quiet: Vec<&Block> = part.iter().filter(|b| b.var_g <= 2.0 * fg).collect();
    let rate = quiet.iter().map(|b| b.mean_g).sum::<Vector3<f64>>() / quiet.len().max(1) as f64;
    (fa, fg, rate)
}

/// The still windows of a free session, in time order.
pub fn still_windows(
    samples: &[Sample],
    rate_hz: f64,
    free: &FreePlan,
    detection: &Detection,
) -> Vec<StillWindow> {
    let block = ((detection.window_s * rate_hz) as usize / BLOCKS_PER_WINDOW).max(2);
    let blocks: Vec<Block> = samples.chunks(block).map(block_of).collect();
    if blocks.len() < BLOCKS_PER_WINDOW {
        return Vec::new();
    }
    let init_blocks = (free.init_s * rate_hz) as usize / block;
    let (fa, fg, rate) = floors(&blocks, init_blocks);
    let k = detection.noise_factor;
    // The tiny absolute floors only matter for noise-free data, whose floor is zero.
    let (thr_a, thr_g) = (k * fa + 1e-12, k * fg + 1e-14);
    // A slow steady turn passes the variance test: its mean rate does not (3 × the threshold's
    // σ of one sample, far above a block mean's noise).
    let thr_rate = 3.0 * thr_g.sqrt() + 1e-6;
    let still: Vec<bool> = blocks
        .iter()
        .map(|b| b.var_a <= thr_a && b.var_g <= thr_g && (b.mean_g - rate).norm() <= thr_rate)
        .collect();
    // A hand comes to rest within a fraction of a second, and the first still block already
    // starts past the move: a quarter second is trimmed at most (the fixture plans' half second
    // would take half of a two-second hold).
    let trim = (detection.trim_s.min(MAX_TRIM_S) * rate_hz).round() as usize;
    let need_s = detection.min_hold_fraction * free.hold_s;
    let mut out = Vec::new();
    let mut run_start = None;
    for b in 0..=blocks.len() {
        let here = b < blocks.len() && still[b];
        match (here, run_start) {
            (true, None) => run_start = Some(b),
            (false, Some(s)) => {
                run_start = None;
                let (lo, hi) = (s * block + trim, (b * block).min(samples.len()));
                let hi = hi.saturating_sub(trim);
                let held = duration_s(samples, lo, hi, rate_hz) + 0.5 / rate_hz;
                if hi > lo + 2 && held >= need_s {
                    out.push(StillWindow::of(samples, lo, hi));
                }
            }
            _ => {}
        }
    }
    out
}

/// The gyroscope's reading while still: the count-weighted mean over the windows (the sensor-form
/// offset), and its 1σ per axis from the scatter of the window means (which a drifting offset
/// widens, as it should).
pub fn still_gyro(windows: &[StillWindow]) -> (Vector3<f64>, Vector3<f64>) {
    let n: f64 = windows.iter().map(|w| w.gyro.n as f64).sum();
    if n == 0.0 {
        return (Vector3::zeros(), Vector3::repeat(f64::NAN));
    }
    let mean = windows
        .iter()
        .map(|w| w.gyro.mean * w.gyro.n as f64)
        .sum::<Vector3<f64>>()
        / n;
    let spread = windows
        .iter()
        .map(|w| (w.gyro.mean - mean).map(|d| d * d) * w.gyro.n as f64)
        .sum::<Vector3<f64>>()
        / n;
    let m = windows.len().max(2) as f64;
    (mean, spread.map(|v| (v / (m - 1.0)).sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::free::sim::{simulate_free, FreeSim};
    use crate::calib::sim::Truth;

    #[test]
    fn finds_every_hold_and_nothing_in_the_moves() {
        let sim = FreeSim::default();
        let s = simulate_free(&sim, Truth::random(3), 3);
        let free = sim.plan();
        let w = still_windows(&s.samples, sim.config.rate_hz, &free, &Detection::default());
        // The still start and every orientation.
        assert_eq!(
            w.len(),
            sim.poses + 1,
            "{:?}\n{:?}",
            w.iter().map(|w| (w.start, w.end)).collect::<Vec<_>>(),
            s.holds
        );
        for (win, hold) in w.iter().zip(&s.holds) {
            assert!(
                win.start >= hold.0 && win.end <= hold.1,
                "{win:?} outside {hold:?}"
            );
        }
    }
}
