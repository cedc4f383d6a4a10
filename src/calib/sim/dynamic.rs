//! The simulated oscillating table (issue 15): the table turns at `ω(t) = A sin(2π f t)` about
//! the mounting's vertical axis, and each raw gyro channel sees its share of that rate through a
//! pure delay and a second-order low-pass.
//!
//! The gyro's response is computed exactly, not by stepping a filter: the oscillation at one
//! frequency lasts a whole number of cycles from `t₀` to `t₁`, so the table rate is
//! `A [s(t − t₀) − s(t − t₁)]` with `s(t) = sin(ωt)` switched on at `t = 0`. The low-pass's
//! response to a switched-on sine is known in closed form (the steady state `Im(G e^{iωt})`
//! plus the homogeneous transient that starts it from rest), and the delay shifts it in time.
//! The sample values are therefore exact at the sample instants, transient included, for any
//! sample rate. The still parts, bias drift, noise, quantisation and saturation come from
//! [`SimImu`].

use crate::calib::core::axis::SignedAxis;
use crate::calib::core::samples::Sample;
use crate::calib::dynamic::freqresp::LowPassModel;
use crate::calib::plan::{DynamicPlan, Plan};
use crate::calib::sim::{plan_script, Command, Session, SimConfig, SimImu, Truth};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use std::f64::consts::PI;

/// The true dynamics of each raw gyro channel (static gain 1; the static error model is the
/// unit's [`Truth`]).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct GyroDynamics {
    pub axes: [LowPassModel; 3],
}

impl GyroDynamics {
    /// A plausible unit: delay 2–5 ms, damping 0.5–0.8, −3 dB bandwidth 50–90 Hz per axis.
    pub fn random(seed: u64) -> GyroDynamics {
        let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x6479_6e61);
        let axes = std::array::from_fn(|_| {
            let damping = rng.random_range(0.5..0.8);
            let unit = LowPassModel {
                gain: 1.0,
                delay_s: rng.random_range(0.002..0.005),
                natural_hz: 1.0,
                damping,
            };
            let bandwidth = rng.random_range(50.0..90.0);
            LowPassModel {
                natural_hz: bandwidth / unit.bandwidth_hz(),
                ..unit
            }
        });
        GyroDynamics { axes }
    }
}

/// Response of a low-pass (no delay) to `sin(ωt)` switched on at `t = 0`, from rest.
fn switched_sine(m: &LowPassModel, freq_hz: f64, t: f64) -> f64 {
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

/// One oscillation as simulated: where it is in the stream and what the table did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Oscillation {
    pub mounting: SignedAxis,
    pub freq_hz: f64,
    pub amplitude_dps: f64,
    /// Samples `start..end` of the stream.
    pub start: usize,
    pub end: usize,
}

/// A simulated recording with the table's rate (°/s, sampled with the IMU).
#[derive(Clone, Debug, Default)]
pub struct DynamicRecord {
    pub samples: Vec<Sample>,
    pub table_dps: Vec<f64>,
    pub oscillations: Vec<Oscillation>,
}

/// Still time before the first and after every oscillation, seconds.
pub const STILL_S: f64 = 1.5;

/// Run the `[dynamic]` part on `imu`: mount each axis, rest, then oscillate at each frequency in
/// turn (a whole number of cycles, at least one), resting between.
pub fn run_dynamic(
    imu: &mut SimImu,
    plan: &DynamicPlan,
    dynamics: &GyroDynamics,
    out: &mut DynamicRecord,
) {
    let rate = imu.config.rate_hz;
    for &mounting in &plan.mountings {
        imu.command(Command::Mount(mounting));
        while !imu.settled() {
            push(imu, out, Vector3::zeros(), 0.0);
        }
        rest(imu, out, STILL_S);
        for &f in &plan.frequencies_hz {
            let cycles = (plan.hold_s * f).round().max(1.0);
            let t0 = imu.time_s();
            let t1 = t0 + cycles / f;
            let start = out.samples.len();
            // The raw channels' share of the table rate: `T⁻¹` times the body's spin axis.
            let share = imu
                .truth
                .gyro
                .raw_from_true()
                .map_or(imu.spin_axis_body(), |g| g * imu.spin_axis_body());
            let amp = plan.amplitude_dps.to_radians();
            let n = ((t1 - t0) * rate).ceil() as usize;
            for _ in 0..n {
                let t = imu.time_s();
                let extra = Vector3::from_fn(|j, _| {
                    let m = &dynamics.axes[j];
                    let y = switched_sine(m, f, t - t0 - m.delay_s)
                        - switched_sine(m, f, t - t1 - m.delay_s);
                    share[j] * amp * y
                });
                let table = if t < t1 {
                    plan.amplitude_dps * (2.0 * PI * f * (t - t0)).sin()
                } else {
                    0.0
                };
                push(imu, out, extra, table);
            }
            out.oscillations.push(Oscillation {
                mounting,
                freq_hz: f,
                amplitude_dps: plan.amplitude_dps,
                start,
                end: out.samples.len(),
            });
            // The rest lets the gyro's ringing after the stop die away; it is simulated too.
            let t_rest = imu.time_s() + STILL_S;
            while imu.time_s() < t_rest {
                let t = imu.time_s();
                let extra = Vector3::from_fn(|j, _| {
                    let m = &dynamics.axes[j];
                    let y = switched_sine(m, f, t - t0 - m.delay_s)
                        - switched_sine(m, f, t - t1 - m.delay_s);
                    share[j] * amp * y
                });
                push(imu, out, extra, 0.0);
            }
        }
    }
}

fn push(imu: &mut SimImu, out: &mut DynamicRecord, extra: Vector3<f64>, table_dps: f64) {
    out.samples.push(imu.next_sample_with(extra));
    out.table_dps.push(table_dps);
}

fn rest(imu: &mut SimImu, out: &mut DynamicRecord, seconds: f64) {
    let end = imu.time_s() + seconds;
    while imu.time_s() < end {
        push(imu, out, Vector3::zeros(), 0.0);
    }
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

/// The live simulated unit's oscillating table ([`Command::Oscillate`]): the table rate and the
/// gyro's exact response to it, with the unit's delay and low-pass (ideal without dynamics), by
/// the same switched-sine solution as the recorded simulation above. Stopping early ends the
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

/// A whole plan: the scripted poses and rate steps (the table column reads the rate table),
/// then the `[dynamic]` part when the plan has one.
pub fn simulate_plan_dynamic(
    plan: &Plan,
    config: &SimConfig,
    truth: Truth,
    dynamics: &GyroDynamics,
    seed: u64,
) -> DynamicRecord {
    let mut config = config.clone();
    config.gravity = plan.gravity();
    let mut session = Session::new(SimImu::new(config, truth, seed), plan_script(plan, None));
    let mut out = DynamicRecord::default();
    while let Some(s) = session.next() {
        out.samples.push(s);
        out.table_dps.push(session.imu().table_rate_dps());
    }
    if let Some(d) = &plan.dynamic {
        run_dynamic(session.imu_mut(), d, dynamics, &mut out);
    }
    out
}

#[cfg(test)]
pub(crate) mod tests {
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

    use crate::calib::dynamic::freqresp::sine_fit;
    use crate::calib::dynamic::{estimate, DynamicInput};
    use crate::calib::plan::AccelPlan;
    use rustfft::num_complex::Complex64;

    /// `e^{−iωτ} / (1 − r² + 2iζr)`, `r = f/fn`, written out by hand (the tests' truth of a
    /// simulated gyro's response).
    pub(crate) fn truth_response(m: &LowPassModel, f: f64) -> Complex64 {
        let r = f / m.natural_hz;
        Complex64::from_polar(1.0, -2.0 * PI * f * m.delay_s)
            / Complex64::new(1.0 - r * r, 2.0 * m.damping * r)
    }

    /// Noise-free samples of a live unit: times, gyro z, and the table column.
    fn live(imu: &mut SimImu, seconds: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = (seconds * imu.config.rate_hz) as usize;
        let mut out = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..n {
            let s = imu.next_sample();
            out.0.push(s.t_s);
            out.1.push(s.gyro.z);
            out.2.push(imu.table_dps_at(s.t_s));
        }
        out
    }

    fn live_unit(seed: u64) -> (SimImu, GyroDynamics) {
        let d = GyroDynamics::random(seed);
        let imu =
            SimImu::new(SimConfig::noise_free(1000.0), Truth::random(seed), seed).with_dynamics(d);
        (imu, d)
    }

    #[test]
    fn the_live_table_oscillates_whole_cycles_seen_through_the_gyros_dynamics() {
        let (mut imu, d) = live_unit(5);
        imu.command(Command::Oscillate {
            freq_hz: 20.0,
            amplitude_dps: 100.0,
            cycles: 40,
        });
        let (t, gz, table) = live(&mut imu, 4.0);
        // A rest first, then 40 cycles (2 s) of ±100 °/s, then nothing.
        let moving: Vec<usize> = (0..t.len()).filter(|&k| table[k] != 0.0).collect();
        let (first, last) = (moving[0], *moving.last().unwrap());
        assert!(
            (t[first] - LIVE_REST_S).abs() < 2e-3,
            "starts at {}",
            t[first]
        );
        assert!(
            (t[last] - t[first] - 2.0).abs() < 3e-3,
            "ends at {}",
            t[last]
        );
        let peak = table.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        // The nearest sample to a crest at 50 samples per cycle is within half a sample.
        assert!(
            peak <= 100.0 && peak > 100.0 * (PI / 50.0).cos() - 1e-9,
            "{peak}"
        );
        // Over 30 whole cycles after the transient: gyro z over the table rate is the raw
        // channel's share of the spin axis times the low-pass and the delay.
        let (a, b) = (first + 500, first + 2000);
        let g = sine_fit(&t[a..b], &gz[a..b], 20.0).unwrap().value;
        let w: Vec<f64> = table[a..b].iter().map(|v| v.to_radians()).collect();
        let w = sine_fit(&t[a..b], &w, 20.0).unwrap().value;
        let share = imu.truth.gyro.raw_from_true().unwrap()[(2, 2)];
        let want = truth_response(&d.axes[2], 20.0) * share;
        assert!(((g / w) / want - 1.0).norm() < 1e-6, "{} vs {want}", g / w);
    }

    #[test]
    fn a_stop_ends_the_live_oscillation_at_the_end_of_its_cycle() {
        let (mut imu, _) = live_unit(6);
        let rest = imu.next_sample().gyro;
        imu.command(Command::Oscillate {
            freq_hz: 5.0,
            amplitude_dps: 100.0,
            cycles: 50,
        });
        let (t, _, table) = live(&mut imu, LIVE_REST_S + 0.33);
        let t0 = t[table.iter().position(|v| *v != 0.0).unwrap()];
        // 1.65 cycles in: the table finishes its second cycle, then stands.
        imu.command(Command::Rate(0.0));
        let (t, _, table) = live(&mut imu, 1.0);
        let (mut before, mut after) = (0.0f64, 0.0f64);
        for (t, v) in t.iter().zip(&table) {
            let since = t - t0;
            if since < 0.395 {
                before = before.max(v.abs());
            } else if since > 0.402 {
                after = after.max(v.abs());
            }
        }
        assert!(before > 50.0, "the cycle under way is finished: {before}");
        assert_eq!(after, 0.0, "then the table stands");
        assert!(!imu.oscillating());
        // The ringing dies away: the gyro reads its rest value again.
        let after = imu.next_sample().gyro;
        assert!((after - rest).amax() < 1e-9, "{after} vs {rest}");
    }

    #[test]
    fn the_highest_frequency_the_wizard_allows_meets_the_tolerances() {
        // 50 Hz at 400 Hz: the fewest samples per cycle the wizard accepts.
        let rate = 400.0;
        let mut plan = Plan::poses();
        plan.accelerometer = AccelPlan {
            poses: vec!["+z".parse().unwrap()],
            hold_s: 1.0,
        };
        let dynamic = DynamicPlan {
            frequencies_hz: vec![1.0, 10.0, 25.0, 50.0],
            hold_s: 4.0,
            ..DynamicPlan::example()
        };
        assert!(dynamic.check_rate(rate).is_ok());
        let refused = dynamic.check_rate(rate - 1.0).unwrap_err().to_string();
        assert!(
            refused.starts_with("50 Hz needs at least 400 Hz samples"),
            "{refused}"
        );
        plan.dynamic = Some(Box::new(dynamic));
        let config = SimConfig {
            rate_hz: rate,
            transition_s: 0.5,
            ..SimConfig::default()
        };
        let d = GyroDynamics::random(8);
        let rec = simulate_plan_dynamic(&plan, &config, Truth::random(8), &d, 8);
        let input = DynamicInput {
            samples: &rec.samples,
            table_dps: Some(&rec.table_dps),
            rate_hz: rate,
        };
        let r = estimate(&input, &plan).unwrap();
        for (i, m) in d.axes.iter().enumerate() {
            let axis = r.axes[i].as_ref().unwrap();
            assert_eq!(axis.samples.len(), 4);
            for s in &axis.samples {
                let h = truth_response(m, s.freq_hz);
                let gain = s.gain / h.norm() - 1.0;
                let phase = s.phase_deg.unwrap() - h.arg().to_degrees();
                let phase = (phase + 180.0).rem_euclid(360.0) - 180.0;
                assert!(
                    gain.abs() < 0.005,
                    "axis {i} {} Hz: gain off {gain}",
                    s.freq_hz
                );
                assert!(
                    phase.abs() < 0.5,
                    "axis {i} {} Hz: phase off {phase}°",
                    s.freq_hz
                );
            }
        }
    }
}
