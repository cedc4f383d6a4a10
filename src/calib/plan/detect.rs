//! Automatic segment detection (method.md §3.3).
//!
//! A sliding window of four blocks moves one block at a time. A window is steady when the
//! variance of both triads stays under `noise_factor` times their noise floor; the floor is read
//! off the recording itself (a low quantile of the window variances, since a calibration session
//! is mostly still), so no threshold is tied to one sensor. A block is steady when it is quiet
//! itself and some window over it is steady; runs of steady blocks, trimmed at both ends, are classified as a pose or a rate
//! step, or rejected with the reason.

use crate::calib::core::axis::SignedAxis;
use crate::calib::core::samples::{duration_s, Sample};
use crate::calib::plan::segments::{Segment, SegmentKind};
use crate::calib::plan::Plan;
use nalgebra::Vector3;

const BLOCKS_PER_WINDOW: usize = 4;
/// Quantile of the window variances taken as the noise floor.
const FLOOR_QUANTILE: f64 = 0.1;

/// A steady interval that was not used, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Rejected {
    /// First sample of the interval (after the trim), an index into the recording.
    pub start: usize,
    /// One past its last sample.
    pub end: usize,
    /// Why it is not used.
    pub reason: Unusable,
}

/// Why a steady interval is not a planned pose or rate step, with the figures that say so.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Unusable {
    /// The accelerometer reads nothing to take a direction from.
    NoGravity,
    /// Still, but further from the nearest axis than a pose allows.
    Tilted {
        /// The axis nearest to the measured gravity direction.
        up: SignedAxis,
        /// The angle between them, degrees.
        angle_deg: f64,
        /// The plan's `pose_tolerance_deg`, degrees.
        tolerance_deg: f64,
    },
    /// The specific force is far from 1 g: not resting.
    NotStatic {
        /// The mean specific force's magnitude over the plan's gravity, g (outside 0.8 … 1.2).
        norm_g: f64,
    },
    /// The rate changes across the hold (a table spinning up or down).
    Drifts {
        /// How far the mean rate moves between the hold's first and last fifth, °/s (the norm
        /// of the difference).
        drift_dps: f64,
    },
    /// Turning, but the plan has no rate steps.
    TurningWithoutRates {
        /// The mean rate's magnitude, °/s (over 30 °/s).
        rate_dps: f64,
    },
    /// Turning at a rate no planned step is near.
    UnplannedRate {
        /// The mean rate about the up axis, °/s, signed as the plan's rates.
        rate_dps: f64,
        /// The axis up (the mounting it would be).
        up: SignedAxis,
        /// The plan's `rate_tolerance`: the largest relative difference to a planned rate
        /// (0.2 = 20 %).
        tolerance: f64,
    },
    /// Turning with an axis up that the plan does not mount.
    UnplannedMounting {
        /// The axis up along the spin axis.
        up: SignedAxis,
    },
    /// Still with an axis up that the plan does not ask for.
    UnplannedPose {
        /// The axis up.
        pose: SignedAxis,
    },
    /// A planned pose or step, held for less than the detector needs.
    TooShort {
        /// The pose or rate step it would be.
        kind: SegmentKind,
        /// How long it was held, s (after the trim).
        held_s: f64,
        /// The shortest hold used: the planned hold times `min_hold_fraction`, s.
        needed_s: f64,
    },
}

impl Unusable {
    /// The pose or mounting the reason is about, where it names one.
    pub fn axis(&self) -> Option<SignedAxis> {
        match *self {
            Unusable::Tilted { up, .. }
            | Unusable::UnplannedRate { up, .. }
            | Unusable::UnplannedMounting { up } => Some(up),
            Unusable::UnplannedPose { pose } => Some(pose),
            Unusable::TooShort { kind, .. } => Some(kind.up()),
            _ => None,
        }
    }

    /// The planned pose or step the reason is about, where it is one.
    pub fn kind(&self) -> Option<SegmentKind> {
        match *self {
            Unusable::TooShort { kind, .. } => Some(kind),
            _ => None,
        }
    }
}

impl std::fmt::Display for Unusable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Unusable::NoGravity => write!(f, "no gravity reading"),
            Unusable::Tilted {
                up,
                angle_deg,
                tolerance_deg,
            } => write!(
                f,
                "still, but tilted {angle_deg:.1}° from {up} up (tolerance {tolerance_deg:.0}°)"
            ),
            Unusable::NotStatic { norm_g } => write!(f, "reads {norm_g:.3} g: not a static pose"),
            Unusable::Drifts { drift_dps } => {
                write!(f, "rate drifts by {drift_dps:.3} °/s across the hold")
            }
            Unusable::TurningWithoutRates { rate_dps } => write!(
                f,
                "turning at {rate_dps:.1} °/s, and the plan has no rate steps"
            ),
            Unusable::UnplannedRate {
                rate_dps,
                up,
                tolerance,
            } => write!(
                f,
                "turning at {rate_dps:+.1} °/s with {up} up: no planned rate within {:.0} %",
                tolerance * 100.0
            ),
            Unusable::UnplannedMounting { up } => {
                write!(f, "turning with {up} up, a mounting not in the plan")
            }
            Unusable::UnplannedPose { pose } => {
                write!(f, "still with {pose} up, a pose not in the plan")
            }
            Unusable::TooShort {
                kind,
                held_s,
                needed_s,
            } => {
                let what = if kind.is_pose() { "pose" } else { "rate step" };
                write!(
                    f,
                    "{} held {held_s:.1} s, shorter than the {needed_s:.1} s needed for a {what}",
                    kind.label()
                )
            }
        }
    }
}

/// What [`detect`] found in a recording: the poses and rate steps, the steady intervals it did
/// not use and why, the stillness limits it derived, and the hold still under way at the end.
#[derive(Clone, Debug, PartialEq)]
pub struct Detection {
    /// The poses and rate steps found, in recording order, as sample indices into the recording.
    pub segments: Vec<Segment>,
    /// The steady intervals not used, with why (pauses shorter than a quarter of the shortest
    /// planned hold are left out: handling is not worth a word).
    pub rejected: Vec<Rejected>,
    /// Variance thresholds used (sum over axes): accelerometer (m/s²)², gyroscope (rad/s)².
    pub accel_threshold: f64,
    /// The gyroscope's variance threshold, (rad/s)² summed over the three axes.
    pub gyro_threshold: f64,
    /// The steady run that reaches the end of the data: a hold still under way when the data is
    /// live. It may also stand in `segments` or `rejected`.
    pub open: Option<OpenHold>,
}

/// A hold under way: where it starts, what it is so far, and for how long.
#[derive(Clone, Debug, PartialEq)]
pub struct OpenHold {
    /// First sample of the hold (after the trim), an index into the recording.
    pub start: usize,
    /// What the hold is so far, judged whatever its length, or why it cannot be used.
    pub kind: Result<SegmentKind, Unusable>,
    /// How long it has been held so far, s.
    pub held_s: f64,
}

#[derive(Clone, Copy, Default)]
struct Moments {
    n: f64,
    mean: [f64; 6],
    m2: [f64; 6],
}

impl Moments {
    fn of(samples: &[Sample]) -> Moments {
        let mut m = Moments::default();
        let Some(first) = samples.first() else {
            return m;
        };
        let shift = channels(first);
        let mut sum = [0.0; 6];
        let mut sq = [0.0; 6];
        for s in samples {
            let c = channels(s);
            for k in 0..6 {
                let d = c[k] - shift[k];
                sum[k] += d;
                sq[k] += d * d;
            }
        }
        m.n = samples.len() as f64;
        for k in 0..6 {
            let dm = sum[k] / m.n;
            m.mean[k] = shift[k] + dm;
            m.m2[k] = (sq[k] - dm * sum[k]).max(0.0);
        }
        m
    }

    /// Chan's parallel combination.
    fn merge(&self, o: &Moments) -> Moments {
        if self.n == 0.0 {
            return *o;
        }
        let n = self.n + o.n;
        let mut r = Moments {
            n,
            ..Default::default()
        };
        for k in 0..6 {
            let d = o.mean[k] - self.mean[k];
            r.mean[k] = self.mean[k] + d * o.n / n;
            r.m2[k] = self.m2[k] + o.m2[k] + d * d * self.n * o.n / n;
        }
        r
    }

    fn var_sum(&self, from: usize) -> f64 {
        let d = (self.n - 1.0).max(1.0);
        (from..from + 3).map(|k| self.m2[k] / d).sum()
    }
}

fn channels(s: &Sample) -> [f64; 6] {
    [
        s.accel.x, s.accel.y, s.accel.z, s.gyro.x, s.gyro.y, s.gyro.z,
    ]
}

fn quantile(values: &[f64], q: f64) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Steady runs as sample ranges, before trimming.
fn steady_runs(samples: &[Sample], rate_hz: f64, plan: &Plan) -> (Vec<(usize, usize)>, f64, f64) {
    let d = &plan.detection;
    let block = ((d.window_s * rate_hz) as usize / BLOCKS_PER_WINDOW).max(2);
    let blocks: Vec<Moments> = samples.chunks(block).map(Moments::of).collect();
    if blocks.len() < BLOCKS_PER_WINDOW {
        return (Vec::new(), 0.0, 0.0);
    }
    let windows: Vec<Moments> = blocks
        .windows(BLOCKS_PER_WINDOW)
        .map(|w| w.iter().fold(Moments::default(), |a, b| a.merge(b)))
        .collect();
    let va: Vec<f64> = windows.iter().map(|w| w.var_sum(0)).collect();
    let vg: Vec<f64> = windows.iter().map(|w| w.var_sum(3)).collect();
    // The tiny absolute floors only matter for noise-free data, where the floor is zero.
    let thr_a = d.noise_factor * quantile(&va, FLOOR_QUANTILE) + 1e-12;
    let thr_g = d.noise_factor * quantile(&vg, FLOOR_QUANTILE) + 1e-14;
    let steady_window: Vec<bool> = va
        .iter()
        .zip(&vg)
        .map(|(a, g)| *a <= thr_a && *g <= thr_g)
        .collect();
    let nb = blocks.len();
    // A block is steady when it is quiet itself and some window over it is steady: only the
    // block where a move ends is lost, not the window's length on each side.
    let block_steady = |b: usize| {
        let quiet = blocks[b].var_sum(0) <= thr_a && blocks[b].var_sum(3) <= thr_g;
        let lo = b.saturating_sub(BLOCKS_PER_WINDOW - 1);
        let hi = b.min(steady_window.len() - 1);
        quiet && (lo..=hi).any(|w| steady_window[w])
    };
    let mut runs = Vec::new();
    let mut start = None;
    for b in 0..=nb {
        let steady = b < nb && block_steady(b);
        match (steady, start) {
            (true, None) => start = Some(b),
            (true, Some(s)) if jumps(&blocks[b - 1], &blocks[b], thr_a, thr_g) => {
                runs.push((s * block, b * block));
                start = Some(b);
            }
            (false, Some(s)) => {
                runs.push((s * block, (b * block).min(samples.len())));
                start = None;
            }
            _ => {}
        }
    }
    (runs, thr_a, thr_g)
}

/// Whether two consecutive steady blocks hold different things: their means differ by more than
/// a sample's noise at the steady threshold (`thr`, a variance summed over the three axes) on
/// either triad — hundreds of times the noise of a block mean. A rate step that ends in a dead
/// stop on a block boundary leaves every block quiet and a steady window on each side, so the
/// window test alone would make the step and the still after it one hold.
fn jumps(a: &Moments, b: &Moments, thr_a: f64, thr_g: f64) -> bool {
    let d2 = |from: usize| {
        (from..from + 3)
            .map(|k| (b.mean[k] - a.mean[k]).powi(2))
            .sum::<f64>()
    };
    d2(0) > thr_a || d2(3) > thr_g
}

fn mean_of(samples: &[Sample]) -> (Vector3<f64>, Vector3<f64>) {
    let n = samples.len().max(1) as f64;
    let (a, g) = samples
        .iter()
        .fold((Vector3::zeros(), Vector3::zeros()), |(a, g), s| {
            (a + s.accel, g + s.gyro)
        });
    (a / n, g / n)
}

/// Find and classify the steady intervals of a recording.
pub fn detect(samples: &[Sample], rate_hz: f64, plan: &Plan) -> Detection {
    let (runs, thr_a, thr_g) = steady_runs(samples, rate_hz, plan);
    let trim = (plan.detection.trim_s * rate_hz).round() as usize;
    let mut out = Detection {
        segments: Vec::new(),
        rejected: Vec::new(),
        accel_threshold: thr_a,
        gyro_threshold: thr_g,
        open: None,
    };
    if let Some(&(s, e)) = runs.last() {
        if e == samples.len() && e > s + trim + 2 {
            let mut any_length = plan.clone();
            any_length.detection.min_hold_fraction = 0.0;
            let start = s + trim;
            out.open = Some(OpenHold {
                start,
                kind: classify(&samples[start..e], rate_hz, &any_length, thr_g),
                held_s: duration_s(samples, start, e, rate_hz),
            });
        }
    }
    for (s, e) in runs {
        if e <= s + 2 * trim + 2 {
            continue;
        }
        let (start, end) = (s + trim, e - trim);
        match classify(&samples[start..end], rate_hz, plan, thr_g) {
            Ok(kind) => out.segments.push(Segment { kind, start, end }),
            Err(reason) => {
                // Pauses of a second or two while handling are normal: not worth a word.
                if duration_s(samples, start, end, rate_hz) >= 0.25 * plan.min_hold_s() {
                    out.rejected.push(Rejected { start, end, reason });
                }
            }
        }
    }
    out
}

/// What a steady interval is, or why it is not used.
pub fn classify(
    seg: &[Sample],
    rate_hz: f64,
    plan: &Plan,
    gyro_threshold: f64,
) -> Result<SegmentKind, Unusable> {
    let d = &plan.detection;
    let g = plan.gravity();
    let (acc, gyr) = mean_of(seg);
    let (up, angle) = SignedAxis::nearest(&acc).ok_or(Unusable::NoGravity)?;
    if angle.to_degrees() > d.pose_tolerance_deg {
        return Err(Unusable::Tilted {
            up,
            angle_deg: angle.to_degrees(),
            tolerance_deg: d.pose_tolerance_deg,
        });
    }
    let norm = acc.norm() / g;
    if !(0.8..=1.2).contains(&norm) {
        return Err(Unusable::NotStatic { norm_g: norm });
    }
    check_drift(seg, gyro_threshold)?;
    let dur = duration_s(seg, 0, seg.len(), rate_hz);
    let omega = gyr.dot(&up.unit()).to_degrees();
    let kind = match &plan.gyroscope {
        None => {
            if gyr.norm().to_degrees() > 30.0 {
                return Err(Unusable::TurningWithoutRates {
                    rate_dps: gyr.norm().to_degrees(),
                });
            }
            SegmentKind::Pose { pose: up }
        }
        Some(gp) => {
            let min_rate = gp
                .rates_dps
                .iter()
                .map(|r| r.abs())
                .fold(f64::INFINITY, f64::min);
            let nearest = gp
                .rates_dps
                .iter()
                .copied()
                .min_by(|a, b| (a - omega).abs().total_cmp(&(b - omega).abs()));
            if omega.abs() < 0.4 * min_rate && gyr.norm().to_degrees() < 0.4 * min_rate {
                SegmentKind::Pose { pose: up }
            } else {
                let rate = nearest.unwrap_or(0.0);
                if (omega - rate).abs() > d.rate_tolerance * rate.abs() {
                    return Err(Unusable::UnplannedRate {
                        rate_dps: omega,
                        up,
                        tolerance: d.rate_tolerance,
                    });
                }
                if !gp.mountings.contains(&up) {
                    return Err(Unusable::UnplannedMounting { up });
                }
                SegmentKind::Rate {
                    mounting: up,
                    rate_dps: rate,
                }
            }
        }
    };
    let hold = match kind {
        SegmentKind::Pose { pose } => {
            if !plan.accelerometer.poses.contains(&pose) {
                return Err(Unusable::UnplannedPose { pose });
            }
            plan.accelerometer.hold_s
        }
        SegmentKind::Rate { .. } => plan.gyroscope.as_ref().map_or(0.0, |g| g.hold_s),
    };
    let need = d.min_hold_fraction * hold;
    if dur < need {
        return Err(Unusable::TooShort {
            kind,
            held_s: dur,
            needed_s: need,
        });
    }
    Ok(kind)
}

/// A slow ramp can pass the variance test window by window: compare the first and last fifth.
fn check_drift(seg: &[Sample], gyro_threshold: f64) -> Result<(), Unusable> {
    let fifth = seg.len() / 5;
    if fifth < 2 {
        return Ok(());
    }
    let (_, g0) = mean_of(&seg[..fifth]);
    let (_, g1) = mean_of(&seg[seg.len() - fifth..]);
    // Noise of a difference of two means of `fifth` samples each, at the threshold level.
    let allowed =
        6.0 * (2.0 * gyro_threshold / fifth as f64).sqrt() + 1e-3 * g0.norm().max(g1.norm());
    let drift = (g1 - g0).norm();
    if drift > allowed {
        return Err(Unusable::Drifts {
            drift_dps: drift.to_degrees(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::plan::{GyroPlan, Plan};

    /// A sample at `k` (100 Hz) on +z up turning at `rate_dps` about z, with a small
    /// deterministic noise on every channel.
    fn sample(k: usize, rate_dps: f64) -> Sample {
        let n = |c: usize| ((k * 7919 + c * 104_729) % 1000) as f64 / 1000.0 - 0.5;
        Sample {
            t_s: k as f64 / 100.0,
            accel: Vector3::new(0.01 * n(0), 0.01 * n(1), 9.80665 + 0.01 * n(2)),
            gyro: Vector3::new(
                1e-3 * n(3),
                1e-3 * n(4),
                rate_dps.to_radians() + 1e-3 * n(5),
            ),
        }
    }

    #[test]
    fn a_dead_stop_on_a_block_boundary_splits_the_step_from_the_still_after_it() {
        let mut plan = Plan::quick();
        plan.gyroscope = Some(GyroPlan {
            mountings: vec![SignedAxis::new(2, true)],
            rates_dps: vec![300.0],
            hold_s: 10.0,
        });
        // Window 1 s at 100 Hz: blocks of 25 samples. The step is blocks 0–39, exactly, and the
        // table stands from sample 1000 (a block's first) on, for 150 s.
        let samples: Vec<Sample> = (0..16_000)
            .map(|k| sample(k, if k < 1000 { 300.0 } else { 0.0 }))
            .collect();
        let det = detect(&samples, 100.0, &plan);
        assert!(det.rejected.is_empty(), "{:?}", det.rejected);
        let kinds: Vec<SegmentKind> = det.segments.iter().map(|s| s.kind).collect();
        assert_eq!(
            kinds,
            vec![
                SegmentKind::Rate {
                    mounting: SignedAxis::new(2, true),
                    rate_dps: 300.0
                },
                SegmentKind::Pose {
                    pose: SignedAxis::new(2, true)
                }
            ]
        );
        // Each trimmed by 0.5 s on its own side of the stop.
        assert_eq!(det.segments[0].end, 1000 - 50);
        assert_eq!(det.segments[1].start, 1000 + 50);
    }
}
