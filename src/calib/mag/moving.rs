//! The heading check of a session without still windows: a unit turned by hand throughout
//! (a mag-only plan, or a free session with too few faces). The field is constant in the world,
//! so between two instants the field read at the second, turned back by the rotation the
//! gyroscope integrates between them, points where the field read at the first does; the angle
//! between the two about gravity (the accelerometer's mean there, raw) is that move's heading
//! error, as between still windows ([`super::heading`]). The gyroscope is taken as read, less its
//! bias over the session's quietest stretch: a few per cent of scale error is a fraction of a
//! degree over the short moves between instants, the same for every calibration compared.
//!
//! Instants are [`INSTANT_S`] long, at least [`INSTANT_EVERY_S`] apart, each where the unit turns
//! slowly; a move that turns the unit by
//! less than [`MIN_TURN_DEG`] says nothing of a calibration (every one reads it alike) and is
//! left out, as is one that starts or ends where the unit turns faster than [`MAX_RATE_DPS`]. The shapes are then fitted without each part of the moves and scored on it, as for
//! still windows; the result is declined when it does not beat the raw readings.

use super::heading::{self, Turn, MIN_TURNS};
use super::*;
use crate::calib::core::samples::{Sample, Samples};
use nalgebra::UnitQuaternion;

/// Length of an instant the field and gravity are averaged over, s.
pub const INSTANT_S: f64 = 0.01;
/// The least time between consecutive instants, s.
pub const INSTANT_EVERY_S: f64 = 1.0;
/// A move turning the unit less than this, degrees, is left out.
pub const MIN_TURN_DEG: f64 = 5.0;
/// An instant where the unit turns faster than this, °/s, is no end of a move: a magnetometer
/// sampled a little before or after the gyroscope (its own filter, a slower rate held) reads the
/// field of another attitude there, by the rate times the skew (10° at 500 °/s and 20 ms), which
/// a calibration cannot hold and the comparison would take for its error.
pub const MAX_RATE_DPS: f64 = 30.0;
/// The quiet stretch the gyroscope's bias is read over, s.
pub const QUIET_S: f64 = 0.5;

/// The gyroscope's bias: its mean over the quietest [`QUIET_S`] (the least variance of the
/// rate), `None` when the session has no gyroscope (every rate zero) or is shorter than that.
pub fn gyro_bias(samples: &[Sample]) -> Option<Vector3<f64>> {
    if samples.len() < 3 || samples.iter().all(|s| s.gyro == Vector3::zeros()) {
        return None;
    }
    let span = samples[samples.len() - 1].t_s - samples[0].t_s;
    let rate = (samples.len() - 1) as f64 / span;
    let n = (QUIET_S * rate).round() as usize;
    if !(rate.is_finite() && n >= 2 && n <= samples.len()) {
        return None;
    }
    let mut best: Option<(f64, Vector3<f64>)> = None;
    for start in (0..=samples.len() - n).step_by((n / 2).max(1)) {
        let block = &samples[start..start + n];
        let mean = block.iter().map(|s| s.gyro).sum::<Vector3<f64>>() / n as f64;
        let var = block
            .iter()
            .map(|s| (s.gyro - mean).norm_squared())
            .sum::<f64>();
        if best.is_none_or(|(v, _)| var < v) {
            best = Some((var, mean));
        }
    }
    best.map(|(_, m)| m)
}

/// The instants (as windows: samples, and gravity's raw direction there) and the moves between
/// consecutive ones, each with the turn the gyroscope less `bias` integrates over it.
pub fn instants(samples: &[Sample], bias: &Vector3<f64>) -> (Vec<MagWindow>, Vec<Turn>) {
    let clips = crate::calib::free::gyro::clip_runs(samples);
    // The body's attitude at each sample against the first, integrated once.
    let mut att = Vec::with_capacity(samples.len());
    let mut q = UnitQuaternion::identity();
    for (i, s) in samples.iter().enumerate() {
        att.push(q);
        if let Some(next) = samples.get(i + 1) {
            let dt = next.t_s - s.t_s;
            if dt.is_finite() && dt > 0.0 && dt < 1.0 {
                q *= UnitQuaternion::from_scaled_axis((s.gyro - bias) * dt);
            }
        }
    }
    let mut windows: Vec<MagWindow> = Vec::new();
    let mut turns = Vec::new();
    let mut next_t = samples.first().map_or(0.0, |s| s.t_s);
    let mut i = 0;
    while i < samples.len() {
        // Each instant where the unit turns slowly ([`MAX_RATE_DPS`]).
        if samples[i].t_s < next_t || (samples[i].gyro - bias).norm().to_degrees() > MAX_RATE_DPS {
            i += 1;
            continue;
        }
        let end = samples[i..]
            .iter()
            .position(|s| s.t_s >= samples[i].t_s + INSTANT_S)
            .map_or(samples.len(), |k| i + k);
        let a: Vector3<f64> = samples[i..end].iter().map(|s| s.accel).sum();
        if end >= i + 2 && a.norm() > 0.0 {
            let w = MagWindow {
                start: i,
                end,
                up: a.normalize(),
                up_var: 0.0,
            };
            if let Some(prev) = windows.last() {
                // From the middle of one instant to the middle of the next: the means are there.
                let (lo, hi) = ((prev.start + prev.end) / 2, (w.start + w.end) / 2);
                let rel = att[lo].inverse() * att[hi];
                let calm = |k: usize| (samples[k].gyro - bias).norm().to_degrees() <= MAX_RATE_DPS;
                if rel.angle().to_degrees() >= MIN_TURN_DEG
                    && calm(lo)
                    && calm(hi)
                    && samples[hi].t_s - samples[lo].t_s <= heading::MAX_MOVE_S
                    && !clips.iter().any(|r| r.start < hi && r.end > lo)
                {
                    turns.push(Turn {
                        from: windows.len() - 1,
                        to: windows.len(),
                        delta: rel.to_rotation_matrix().into_inner().transpose(),
                    });
                }
            }
            windows.push(w);
        }
        next_t = samples[i].t_s + INSTANT_EVERY_S;
        i = end.max(i + 1);
    }
    (windows, turns)
}

/// The magnetometer of a session without still windows, checked on heading against the
/// gyroscope between instants of its moves (`heading::checked`, the fits unaligned: `W`
/// symmetric or reduced); declined ([`MagError::WorseThanRaw`]) when no shape beats the raw
/// readings. Without a gyroscope it is [`fit`], said unchecked; with one that turns the unit
/// between fewer than [`MIN_TURNS`] instants it is declined ([`MagError::TooFewTurns`]).
pub fn fit_checked_moving(samples: &Samples, settings: &MagSettings) -> Result<MagFit, MagError> {
    let Some(bias) = gyro_bias(samples) else {
        let mut f = fit(samples, &[], settings)?;
        f.warnings
            .push("magnetometer: not checked on heading (the recording has no gyroscope)".into());
        return Ok(f);
    };
    let (windows, turns) = instants(samples, &bias);
    if turns.len() < MIN_TURNS {
        return Err(MagError::TooFewTurns {
            turns: turns.len(),
            needed: MIN_TURNS,
            min_deg: MIN_TURN_DEG,
        });
    }
    heading::checked(samples, (&windows, false), settings, &turns)
}
