//! Which parts of an oscillating-table recording are still, by tests that do not depend on how
//! much of the session is still (docs/estimators.md, "Stillness on the oscillating table").
//!
//! A block of about 0.1 s is still when the table's own rate stands at zero over it (where the
//! `table_dps` column is recorded) and each gyro channel reads white noise about a constant
//! there: the spread about the block's line no larger than the channel's white noise allows, and
//! the line's change over the block no larger than that noise explains. The white noise is read
//! from the oscillations themselves: the residual variance of each channel's whole-cycle sine fit
//! (level, trend and the sine at the excitation), the least over the oscillations. A lone block
//! can pass at the crest of a slow sine; still blocks must come [`MIN_RUN_BLOCKS`] in a row at a
//! level steady from block to block.

use super::{freqresp, DynamicInput, OscillationSegment};
use crate::calib::core::axis::SignedAxis;
use nalgebra::Vector3;

/// How many standard deviations of its white noise a block's statistics may stray by.
const Z: f64 = 5.0;
/// The fewest consecutive still blocks that make a still run (about 0.3 s).
const MIN_RUN_BLOCKS: usize = 3;
/// The table stands when its recorded rate is within this fraction of the planned amplitude.
const TABLE_STILL_FRACTION: f64 = 1e-3;

/// A still block: its first sample, the gyro's mean, the axis up (from gravity).
pub(super) type StillBlock = (usize, Vector3<f64>, Option<SignedAxis>);

/// Samples per block: about 0.1 s, at least 4.
pub(super) fn block_len(rate_hz: f64) -> usize {
    ((rate_hz * 0.1) as usize).max(4)
}

/// Each gyro channel's white-noise variance, (rad/s)²: the least residual variance of its
/// whole-cycle sine fits over `segments`; `None` without a segment that fits.
pub(super) fn white_noise(
    input: &DynamicInput,
    segments: &[OscillationSegment],
) -> Option<Vector3<f64>> {
    let mut best: Option<Vector3<f64>> = None;
    for seg in segments {
        let part = &input.samples[seg.start..seg.end];
        let t: Vec<f64> = part.iter().map(|s| s.t_s).collect();
        let mut v = Vector3::zeros();
        let mut ok = true;
        for j in 0..3 {
            let x: Vec<f64> = part.iter().map(|s| s.gyro[j]).collect();
            match freqresp::sine_fit_residual_var(&t, &x, seg.freq_hz) {
                Ok(r) if r.is_finite() => v[j] = r,
                _ => ok = false,
            }
        }
        if ok {
            best = Some(best.map_or(v, |b| b.inf(&v)));
        }
    }
    best
}

/// One block's statistics per channel: mean, change of its fitted line over the block, and
/// variance about that line.
struct BlockStats {
    start: usize,
    mean: Vector3<f64>,
    change: Vector3<f64>,
    var: Vector3<f64>,
    accel: Vector3<f64>,
    table_still: bool,
}

fn block_stats(input: &DynamicInput, start: usize, len: usize, table_limit: f64) -> BlockStats {
    let c = &input.samples[start..start + len];
    let n = len as f64;
    let mid = (n - 1.0) / 2.0;
    let sxx: f64 = (0..len).map(|k| (k as f64 - mid).powi(2)).sum();
    let mean: Vector3<f64> = c.iter().map(|s| s.gyro).sum::<Vector3<f64>>() / n;
    let sxy: Vector3<f64> = c
        .iter()
        .enumerate()
        .map(|(k, s)| (s.gyro - mean) * (k as f64 - mid))
        .sum();
    let slope = sxy / sxx;
    let var = c
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let r = s.gyro - mean - slope * (k as f64 - mid);
            r.component_mul(&r)
        })
        .sum::<Vector3<f64>>()
        / (n - 2.0).max(1.0);
    let table_still = input.table_dps.is_none_or(|tab| {
        tab[start..start + len]
            .iter()
            .all(|v| v.abs() <= table_limit)
    });
    BlockStats {
        start,
        mean,
        change: slope * n,
        var,
        accel: c.iter().map(|s| s.accel).sum::<Vector3<f64>>() / n,
        table_still,
    }
}

/// Whether the block reads white noise of variance `floor` about a constant.
fn quiet(b: &BlockStats, floor: &Vector3<f64>, n: usize) -> bool {
    let spread = 1.0 + Z * (2.0 / (n as f64 - 2.0).max(1.0)).sqrt();
    (0..3).all(|j| {
        let v = floor[j].max(1e-14);
        b.var[j] <= v * spread && b.change[j].abs() <= Z * (12.0 * v / n as f64).sqrt()
    })
}

/// The still blocks of `input`: the table standing, the gyro quiet against its white noise (read
/// from `segments`' sine fits, else the quietest tenth of the blocks), in runs of at least
/// [`MIN_RUN_BLOCKS`] whose consecutive means agree. Without the table's column a steady rate
/// step is quiet too: the blocks far from the median still level are left out.
pub(super) fn still_blocks(
    input: &DynamicInput,
    segments: &[OscillationSegment],
    amplitude_dps: f64,
) -> Vec<StillBlock> {
    let len = block_len(input.rate_hz);
    let table_limit = TABLE_STILL_FRACTION * amplitude_dps.abs();
    let stats: Vec<BlockStats> = (0..input.samples.len() / len)
        .map(|b| block_stats(input, b * len, len, table_limit))
        .collect();
    let floor = white_noise(input, segments).unwrap_or_else(|| quietest_tenth(&stats));
    let mean_limit = floor.map(|v| Z * (2.0 * v.max(1e-14) / len as f64).sqrt());
    let mut runs: Vec<Vec<&BlockStats>> = Vec::new();
    let mut current: Vec<&BlockStats> = Vec::new();
    for b in &stats {
        let joins = b.table_still && quiet(b, &floor, len);
        let continues = current.last().is_some_and(|p| {
            p.start + len == b.start
                && SignedAxis::nearest(&p.accel).map(|a| a.0)
                    == SignedAxis::nearest(&b.accel).map(|a| a.0)
                && (0..3).all(|j| (b.mean[j] - p.mean[j]).abs() <= mean_limit[j])
        });
        if !current.is_empty() && (!joins || !continues) {
            runs.push(std::mem::take(&mut current));
        }
        if joins {
            current.push(b);
        }
    }
    runs.push(current);
    let kept: Vec<&BlockStats> = runs
        .into_iter()
        .filter(|r| r.len() >= MIN_RUN_BLOCKS)
        .flatten()
        .collect();
    let kept = if input.table_dps.is_some() {
        kept
    } else {
        near_median(kept, floor)
    };
    kept.into_iter()
        .map(|b| (b.start, b.mean, SignedAxis::nearest(&b.accel).map(|a| a.0)))
        .collect()
}

/// Without the table's column: the blocks near the median level of the quiet ones (a steady
/// rate step is quiet, and lies far from the stills).
fn near_median(quiet: Vec<&BlockStats>, floor: Vector3<f64>) -> Vec<&BlockStats> {
    let med = Vector3::from_fn(|i, _| {
        let mut v: Vec<f64> = quiet.iter().map(|b| b.mean[i]).collect();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    });
    let near = 0.5f64.to_radians() + 10.0 * floor.sum().sqrt();
    quiet
        .into_iter()
        .filter(|b| (b.mean - med).amax() <= near)
        .collect()
}

/// Each channel's variance in the quietest tenth of the blocks: the white noise's stand-in when
/// no oscillation was fitted.
fn quietest_tenth(stats: &[BlockStats]) -> Vector3<f64> {
    Vector3::from_fn(|j, _| {
        let mut v: Vec<f64> = stats.iter().map(|b| b.var[j]).collect();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 10).copied().unwrap_or(0.0)
    })
}
