//! The oscillating table's share of the gyro reading, exact, and the live unit's table.
//!
//! The gyro's response is computed exactly, not by stepping a filter: the oscillation at one
//! frequency lasts a whole number of cycles from `t₀` to `t₁`, so the table rate is
//! `A [s(t − t₀) − s(t − t₁)]` with `s(t) = sin(ωt)` switched on at `t = 0`. The low-pass's
//! response to a switched-on sine is known in closed form (the steady state `Im(G e^{iωt})`
//! plus the homogeneous transient that starts it from rest), and the delay shifts it in time.
//! The sample values are therefore exact at the sample instants, transient included, for any
//! sample rate. The recorded simulation ([`super::dynamic`]) and the live unit's
//! [`LiveTable`] both use it; this file names neither the unit nor the recorded simulation, so
//! the unit can hold a [`LiveTable`] without an import circle.

use crate::calib::dynamic::freqresp::LowPassModel;
use crate::calib::sim::truth::GyroDynamics;
use nalgebra::Vector3;
use std::f64::consts::PI;

/// Response of a low-pass (no delay) to `sin(ωt)` switched on at `t = 0`, from rest.
pub(super) fn switched_sine(m: &LowPassModel, freq_hz: f64, t: f64) -> f64 {
    if t < 0.0 {
        return 0.0;
    }
    let w = 2.0 * PI * freq_hz;
    let wn = 2.0 * PI * m.natural_hz;
    let zeta = m.damping.clamp(1e-6, 1.0 - 1e-9);
    let g = LowPassModel {
        delay_s: 0.0,
        gain: 1.0,
        ..*m
    }
    .response(freq_hz);
    let steady = (g * rustfft::num_complex::Complex64::from_polar(1.0, w * t)).im;
    let sigma = zeta * wn;
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    // y(0) = 0 and y'(0) = 0: the transient cancels the steady state's value and slope.
    let c1 = -g.im;
    let c2 = (-w * g.re + sigma * c1) / wd;
    steady + (-sigma * t).exp() * (c1 * (wd * t).cos() + c2 * (wd * t).sin())
}

/// A rest after a move before a commanded oscillation starts, seconds: the detector reads the
/// gyro's still level there, and a real table is not started under a unit still settling.
pub const LIVE_REST_S: f64 = 1.0;
/// How long a stopped oscillation's ringing is still computed, seconds (it has died away long
/// before: the slowest low-pass of [`GyroDynamics::random`] decays by e in under 10 ms).
const RING_S: f64 = 1.0;

/// One commanded oscillation of the live table: from `t0` to `t1` (a whole number of cycles).
#[derive(Clone, Copy, Debug, PartialEq)]
struct LiveRun {
    freq_hz: f64,
    amplitude_dps: f64,
    t0: f64,
    t1: f64,
    /// The raw channels' share of the table rate (`T⁻¹` times the spin axis in the body).
    share: Vector3<f64>,
}

/// An oscillation asked for, waiting for the unit to rest on the table.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Pending {
    freq_hz: f64,
    amplitude_dps: f64,
    cycles: u32,
    /// When the rest began (the unit no longer moving).
    rest_from: Option<f64>,
}

/// The live simulated unit's oscillating table ([`Command::Oscillate`](super::Command::Oscillate)): the table rate and the
/// gyro's exact response to it, with the unit's delay and low-pass (ideal without dynamics), by
/// the same switched-sine solution as the recorded simulation ([`super::dynamic::run_dynamic`]). Stopping early ends the
/// oscillation at the end of its current cycle, where the table rate is zero.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LiveTable {
    /// The gyro's dynamics; `None`: an ideal gyro (no delay, no low-pass).
    pub dynamics: Option<GyroDynamics>,
    pending: Option<Pending>,
    runs: Vec<LiveRun>,
}

impl LiveTable {
    /// Ask for `cycles` cycles at `freq_hz`, ±`amplitude_dps`; an oscillation under way stops at
    /// the end of its cycle first.
    pub fn request(&mut self, t: f64, freq_hz: f64, amplitude_dps: f64, cycles: u32) {
        self.stop(t);
        let ok = freq_hz.is_finite() && freq_hz > 0.0 && amplitude_dps.is_finite();
        self.pending = (ok && cycles > 0).then_some(Pending {
            freq_hz,
            amplitude_dps,
            cycles,
            rest_from: None,
        });
    }

    /// Stop at the end of the current cycle (a rate step, or a new oscillation).
    pub fn stop(&mut self, t: f64) {
        self.pending = None;
        for r in &mut self.runs {
            if t < r.t1 {
                let done = ((t - r.t0).max(0.0) * r.freq_hz).ceil();
                r.t1 = r.t1.min(r.t0 + done / r.freq_hz);
            }
        }
    }

    /// The unit is lifted off the table: nothing oscillates any more.
    pub fn lift(&mut self) {
        self.pending = None;
        self.runs.clear();
    }

    /// Before the sample at `t`: start a pending oscillation once the unit has rested
    /// [`LIVE_REST_S`] (`still`: no move under way), with the channels' `share` of the table rate.
    pub fn step(&mut self, t: f64, still: bool, share: Vector3<f64>) {
        self.runs.retain(|r| t < r.t1 + RING_S);
        let Some(p) = &mut self.pending else { return };
        if !still {
            p.rest_from = None;
            return;
        }
        let from = *p.rest_from.get_or_insert(t);
        if t - from < LIVE_REST_S {
            return;
        }
        self.runs.push(LiveRun {
            freq_hz: p.freq_hz,
            amplitude_dps: p.amplitude_dps,
            t0: t,
            t1: t + f64::from(p.cycles) / p.freq_hz,
            share,
        });
        self.pending = None;
    }

    /// Nothing asked for and nothing ringing.
    pub fn idle(&self) -> bool {
        self.pending.is_none() && self.runs.is_empty()
    }

    /// Whether an oscillation is asked for or under way at `t`.
    pub fn active(&self, t: f64) -> bool {
        self.pending.is_some() || self.runs.iter().any(|r| t < r.t1)
    }

    /// The table's rate at `t`, °/s.
    pub fn table_dps(&self, t: f64) -> f64 {
        self.runs
            .iter()
            .filter(|r| (r.t0..r.t1).contains(&t))
            .map(|r| r.amplitude_dps * (2.0 * PI * r.freq_hz * (t - r.t0)).sin())
            .sum()
    }

    /// What the oscillations add to the raw gyro reading at `t`, rad/s.
    pub fn gyro_extra(&self, t: f64) -> Vector3<f64> {
        let mut out = Vector3::zeros();
        for r in &self.runs {
            let amp = r.amplitude_dps.to_radians();
            out += Vector3::from_fn(|j, _| {
                let y = match &self.dynamics {
                    Some(d) => {
                        let m = &d.axes[j];
                        switched_sine(m, r.freq_hz, t - r.t0 - m.delay_s)
                            - switched_sine(m, r.freq_hz, t - r.t1 - m.delay_s)
                    }
                    None => ideal_sine(r.freq_hz, t - r.t0) - ideal_sine(r.freq_hz, t - r.t1),
                };
                r.share[j] * amp * y
            });
        }
        out
    }
}

/// `sin(2π f t)` switched on at `t = 0`.
fn ideal_sine(freq_hz: f64, t: f64) -> f64 {
    if t < 0.0 {
        0.0
    } else {
        (2.0 * PI * freq_hz * t).sin()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn switched_sine_starts_from_rest_and_settles_to_the_steady_state() {
        let m = LowPassModel {
            gain: 1.0,
            delay_s: 0.0,
            natural_hz: 60.0,
            damping: 0.6,
        };
        let f = 20.0;
        assert!(switched_sine(&m, f, 0.0).abs() < 1e-12);
        // Its slope at the start is zero too (a second-order system from rest).
        let h = 1e-7;
        assert!((switched_sine(&m, f, h) / h).abs() < 1e-3);
        // Against a fine Euler-free check: the ODE y'' + 2ζωn y' + ωn² y = ωn² sin ωt by RK4.
        let (wn, w) = (2.0 * PI * 60.0, 2.0 * PI * f);
        let rhs = |t: f64, y: [f64; 2]| {
            [
                y[1],
                wn * wn * ((w * t).sin() - y[0]) - 2.0 * 0.6 * wn * y[1],
            ]
        };
        let (mut y, mut t, dt) = ([0.0f64, 0.0], 0.0, 1e-6);
        while t < 0.05 - dt / 2.0 {
            let k1 = rhs(t, y);
            let k2 = rhs(
                t + dt / 2.0,
                [y[0] + dt / 2.0 * k1[0], y[1] + dt / 2.0 * k1[1]],
            );
            let k3 = rhs(
                t + dt / 2.0,
                [y[0] + dt / 2.0 * k2[0], y[1] + dt / 2.0 * k2[1]],
            );
            let k4 = rhs(t + dt, [y[0] + dt * k3[0], y[1] + dt * k3[1]]);
            for i in 0..2 {
                y[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            t += dt;
        }
        assert!((y[0] - switched_sine(&m, f, t)).abs() < 1e-9, "{y:?}");
    }
}
