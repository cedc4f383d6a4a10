//! The still span of a recording meant for noise figures: the longest stretch in which the unit
//! neither moves nor turns and the time column has no gap, with where it moved and where time
//! jumped, in seconds.
//!
//! An Allan curve assumes one still sensor sampled evenly. A calibration recording (poses and
//! rate steps) or a noise recording that was bumped breaks both: the poses' gravity steps and
//! the table's rates read as an enormous random walk. The recording is cut into blocks of about
//! a second; a block moves when any channel's variance in it is well above the recording's own
//! typical block variance (the median: a noise recording is still nearly throughout, a
//! calibration recording mostly), or when its mean jumps from the block before by far more than
//! the noise of two block means. Runs of still blocks are the candidate spans; a run whose gyro
//! mean is far from that of the quietest run is turning (a rate step), not still. Slow drifts of
//! the bias (random walk, temperature) change neither a block's variance nor its step to the
//! next beyond those bounds, so a still record stays whole.

use crate::calib::core::samples::{Sample, GAP_FACTOR, RESET_S};

/// A block moves when a channel's variance in it exceeds this many times the median block's.
const VARIANCE_FACTOR: f64 = 4.0;
/// A block's mean jumps when it differs from the last one's by this many standard deviations of
/// the difference of two block means.
const JUMP_SIGMAS: f64 = 12.0;
/// A still run turns when its gyro mean is this far from the quietest run's, rad/s (0.5 °/s:
/// far above any bias drift over a record, far below a rate table's steps).
const TURNING_RADS: f64 = 0.5 * std::f64::consts::PI / 180.0;
/// Fewest samples in a block.
const MIN_BLOCK: usize = 8;

/// A gap in the time column.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gap {
    /// The sample after the gap.
    pub sample: usize,
    /// The time before it, seconds.
    pub from_s: f64,
    /// The time after it, seconds.
    pub to_s: f64,
}

/// Why a stretch of the recording is not part of the still span.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Unsteady {
    /// The unit moved (a channel's variance or mean jumped), from–to seconds.
    Moved {
        /// Time of the first sample that moved, s (the time column's).
        from_s: f64,
        /// Time of the last, s.
        to_s: f64,
    },
    /// The unit turned steadily (a rate step), from–to seconds, at this rate (rad/s).
    Turned {
        /// Time of the run's first sample, s (the time column's).
        from_s: f64,
        /// Time of its last sample, s.
        to_s: f64,
        /// The magnitude of its mean gyro reading, rad/s (raw: the bias included).
        rate_rads: f64,
    },
}

/// What [`find`] found.
#[derive(Clone, Debug, PartialEq)]
pub struct StillSpan {
    /// The span: `samples[start..end]`.
    pub start: usize,
    /// One past its last sample.
    pub end: usize,
    /// Whether it is the whole recording.
    pub whole: bool,
    /// Where the unit moved or turned, in time order.
    pub unsteady: Vec<Unsteady>,
    /// The gaps of the time column, in order.
    pub gaps: Vec<Gap>,
}

/// A run of blocks with one state, as sample indices.
#[derive(Clone, Copy, Debug)]
struct Block {
    start: usize,
    end: usize,
    mean: [f64; 6],
    var: [f64; 6],
}

fn channels(s: &Sample) -> [f64; 6] {
    [
        s.accel.x, s.accel.y, s.accel.z, s.gyro.x, s.gyro.y, s.gyro.z,
    ]
}

fn block(samples: &[Sample], start: usize, end: usize) -> Block {
    let n = (end - start) as f64;
    let first = channels(&samples[start]);
    let (mut sum, mut sq) = ([0.0; 6], [0.0; 6]);
    for s in &samples[start..end] {
        for (j, v) in channels(s).iter().enumerate() {
            // About the first sample: no cancellation on an axis reading 9.8 m/s².
            let d = v - first[j];
            sum[j] += d;
            sq[j] += d * d;
        }
    }
    let mean = std::array::from_fn(|j| first[j] + sum[j] / n);
    let var =
        std::array::from_fn(|j| ((sq[j] - sum[j] * sum[j] / n) / (n - 1.0).max(1.0)).max(0.0));
    Block {
        start,
        end,
        mean,
        var,
    }
}

/// The gaps (steps over [`GAP_FACTOR`] sample periods) and clock resets of the time column.
fn gaps(samples: &[Sample], rate_hz: f64) -> Vec<Gap> {
    let limit = GAP_FACTOR / rate_hz;
    samples
        .windows(2)
        .enumerate()
        .filter(|(_, w)| {
            let dt = w[1].t_s - w[0].t_s;
            dt > limit || dt < -RESET_S
        })
        .map(|(k, w)| Gap {
            sample: k + 1,
            from_s: w[0].t_s,
            to_s: w[1].t_s,
        })
        .collect()
}

/// Blocks of about a second (at least [`MIN_BLOCK`] samples), none across a gap.
fn blocks(samples: &[Sample], rate_hz: f64, gaps: &[Gap]) -> Vec<Vec<Block>> {
    let len = ((rate_hz.round() as usize).max(MIN_BLOCK)).min((samples.len() / 8).max(MIN_BLOCK));
    let mut cuts: Vec<usize> = vec![0];
    cuts.extend(gaps.iter().map(|g| g.sample));
    cuts.push(samples.len());
    cuts.windows(2)
        .map(|c| {
            let (a, b) = (c[0], c[1]);
            let count = ((b - a) / len).max(1);
            (0..count)
                .map(|i| {
                    let end = if i + 1 == count { b } else { a + (i + 1) * len };
                    block(samples, a + i * len, end)
                })
                .filter(|bl| bl.end > bl.start)
                .collect()
        })
        .collect()
}

/// The median of each channel's block variances (the smallest non-zero one where the median is
/// zero: a quantised channel that rarely leaves one code).
fn typical_variance(pieces: &[Vec<Block>]) -> [f64; 6] {
    std::array::from_fn(|j| {
        let mut v: Vec<f64> = pieces.iter().flatten().map(|b| b.var[j]).collect();
        if v.is_empty() {
            return 0.0;
        }
        let mid = v.len() / 2;
        let (_, median, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
        let median = *median;
        if median > 0.0 {
            median
        } else {
            v.iter()
                .copied()
                .filter(|x| *x > 0.0)
                .fold(f64::INFINITY, f64::min)
        }
    })
}

/// Per channel, the standard deviation of the step between adjacent block means: the larger of
/// what the samples' variance gives for independent samples and what the steps themselves show
/// (their median absolute value / 0.6745), which also holds for filtered, correlated samples.
fn typical_step(pieces: &[Vec<Block>], typical: &[f64; 6]) -> [f64; 6] {
    let n = pieces
        .iter()
        .flatten()
        .map(|b| b.end - b.start)
        .min()
        .unwrap_or(1)
        .max(1) as f64;
    std::array::from_fn(|j| {
        let mut d: Vec<f64> = pieces
            .iter()
            .flat_map(|p| p.windows(2).map(|w| (w[1].mean[j] - w[0].mean[j]).abs()))
            .collect();
        let robust = if d.is_empty() {
            0.0
        } else {
            let mid = d.len() / 2;
            *d.select_nth_unstable_by(mid, f64::total_cmp).1 / 0.6745
        };
        (2.0 * typical[j].max(0.0) / n).sqrt().max(robust)
    })
}

/// Whether a block is still by itself (no channel's variance far above the typical), and
/// whether its mean follows on from the block before it.
fn steady(b: &Block, before: Option<&Block>, typical: &[f64; 6], step: &[f64; 6]) -> (bool, bool) {
    // A NaN variance (an empty channel) is no evidence of motion.
    let quiet = (0..6).all(|j| b.var[j].is_nan() || b.var[j] <= VARIANCE_FACTOR * typical[j]);
    let follows = before.is_none_or(|a| {
        (0..6).all(|j| {
            let jump = (b.mean[j] - a.mean[j]).abs();
            jump.is_nan() || jump <= JUMP_SIGMAS * step[j]
        })
    });
    (quiet, follows)
}

/// A run of still blocks: samples, and its gyro mean.
#[derive(Clone, Copy, Debug)]
struct Run {
    start: usize,
    end: usize,
    gyro: [f64; 3],
}

/// Runs of still blocks, and the stretches that moved (as sample ranges).
fn runs(pieces: &[Vec<Block>], typical: &[f64; 6]) -> (Vec<Run>, Vec<(usize, usize)>) {
    let step = typical_step(pieces, typical);
    let (mut runs, mut moved) = (Vec::new(), Vec::new());
    for piece in pieces {
        let mut current: Option<(Run, f64)> = None;
        let mut last_still: Option<&Block> = None;
        for b in piece {
            let (quiet, follows) = steady(b, last_still, typical, &step);
            if quiet && follows {
                let n = (b.end - b.start) as f64;
                let (run, weight) = current.get_or_insert((
                    Run {
                        start: b.start,
                        end: b.start,
                        gyro: [0.0; 3],
                    },
                    0.0,
                ));
                for j in 0..3 {
                    run.gyro[j] = (run.gyro[j] * *weight + b.mean[3 + j] * n) / (*weight + n);
                }
                *weight += n;
                run.end = b.end;
                last_still = Some(b);
                continue;
            }
            runs.extend(current.take().map(|(r, _)| r));
            if quiet {
                // Still, but not where the last still block was: a new run starts here.
                current = Some((
                    Run {
                        start: b.start,
                        end: b.end,
                        gyro: [b.mean[3], b.mean[4], b.mean[5]],
                    },
                    (b.end - b.start) as f64,
                ));
                last_still = Some(b);
            } else {
                match moved.last_mut() {
                    Some((_, end)) if *end == b.start => *end = b.end,
                    _ => moved.push((b.start, b.end)),
                }
                last_still = None;
            }
        }
        runs.extend(current.map(|(r, _)| r));
    }
    (runs, moved)
}

/// The still span of `samples` (see the module's description); `None` when no block is still.
pub fn find(samples: &[Sample], rate_hz: f64) -> Option<StillSpan> {
    if samples.is_empty() || !(rate_hz.is_finite() && rate_hz > 0.0) {
        return None;
    }
    let gaps = gaps(samples, rate_hz);
    let pieces = blocks(samples, rate_hz, &gaps);
    let typical = typical_variance(&pieces);
    let (runs, moved) = runs(&pieces, &typical);
    let rate = |r: &Run| r.gyro.iter().map(|g| g * g).sum::<f64>().sqrt();
    let rest = runs.iter().min_by(|a, b| rate(a).total_cmp(&rate(b)))?.gyro;
    let turning = |r: &Run| {
        let d: f64 = (0..3).map(|j| (r.gyro[j] - rest[j]).powi(2)).sum::<f64>();
        d.sqrt() > TURNING_RADS
    };
    let best = runs
        .iter()
        .filter(|r| !turning(r))
        .max_by_key(|r| r.end - r.start)?;
    let t = |k: usize| samples[k.min(samples.len() - 1)].t_s;
    let mut unsteady: Vec<(usize, Unsteady)> = moved
        .iter()
        .map(|&(a, b)| {
            (
                a,
                Unsteady::Moved {
                    from_s: t(a),
                    to_s: t(b - 1),
                },
            )
        })
        .collect();
    unsteady.extend(runs.iter().filter(|r| turning(r)).map(|r| {
        (
            r.start,
            Unsteady::Turned {
                from_s: t(r.start),
                to_s: t(r.end - 1),
                rate_rads: rate(r),
            },
        )
    }));
    unsteady.sort_by_key(|u| u.0);
    Some(StillSpan {
        start: best.start,
        end: best.end,
        whole: best.start == 0 && best.end == samples.len(),
        unsteady: unsteady.into_iter().map(|u| u.1).collect(),
        gaps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::sim::{SimConfig, SimImu, Truth};

    fn still(seconds: f64, seed: u64) -> Vec<Sample> {
        let config = SimConfig {
            rate_hz: 100.0,
            ..SimConfig::default()
        };
        SimImu::new(config, Truth::random(seed), seed)
            .still(seconds)
            .rows
    }

    #[test]
    fn a_still_record_is_one_span() {
        for seed in [1, 2, 3] {
            let s = still(600.0, seed);
            let span = find(&s, 100.0).unwrap();
            assert!(span.whole, "seed {seed}: {span:?}");
            assert!(span.unsteady.is_empty() && span.gaps.is_empty());
        }
    }

    #[test]
    fn a_bump_and_a_gap_cut_the_record_and_are_named() {
        let mut s = still(300.0, 4);
        // A knock at 150 s (half a second of 0.5 m/s² shaking), a 600 s gap at 200 s.
        for (k, x) in s.iter_mut().enumerate().skip(15_000).take(50) {
            x.accel.x += if k % 2 == 0 { 0.5 } else { -0.5 };
        }
        for x in s.iter_mut().skip(20_000) {
            x.t_s += 600.0;
        }
        let span = find(&s, 100.0).unwrap();
        assert!(!span.whole);
        assert_eq!((span.start, span.end), (0, 15_000), "{span:?}");
        assert_eq!(span.gaps.len(), 1);
        assert!((span.gaps[0].to_s - span.gaps[0].from_s - 600.01).abs() < 1e-6);
        match span.unsteady.as_slice() {
            [Unsteady::Moved { from_s, to_s }] => {
                assert!((*from_s - 150.0).abs() < 1.01 && (*to_s - 150.5).abs() < 1.01)
            }
            other => panic!("{other:?}"),
        }
    }
}
