//! The simulated oscillating table: the table turns at `ω(t) = A sin(2π f t)` about
//! the mounting's vertical axis, and each raw gyro channel sees its share of that rate through a
//! pure delay and a second-order low-pass.
//!
//! The gyro's response is exact at the sample instants, transient included
//! ([`super::table`]'s switched sine). The still parts, bias drift, noise, quantisation and
//! saturation come from [`SimImu`].

pub use crate::calib::sim::truth::GyroDynamics;

use crate::calib::core::axis::SignedAxis;
use crate::calib::core::samples::Samples;
use crate::calib::plan::{DynamicPlan, Plan};
use crate::calib::sim::table::switched_sine;
use crate::calib::sim::truth::{plan_script, Command, SimConfig, Truth};
use crate::calib::sim::{Session, SimImu};
use nalgebra::Vector3;
use std::f64::consts::PI;

/// One oscillation as simulated: where it is in the stream and what the table did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Oscillation {
    /// The axis up along the spin axis.
    pub mounting: SignedAxis,
    /// The oscillation's frequency, Hz.
    pub freq_hz: f64,
    /// The table rate's amplitude `A`, °/s.
    pub amplitude_dps: f64,
    /// Samples `start..end` of the stream.
    pub start: usize,
    /// One past its last sample (its whole cycles; the rest after it is not included).
    pub end: usize,
}

/// A simulated recording with the table's rate (°/s, sampled with the IMU).
#[derive(Clone, Debug, Default)]
pub struct DynamicRecord {
    /// Every sample, in order.
    pub samples: Samples,
    /// The table's rate at each sample, °/s (what an encoder column reads); as long as `samples`.
    pub table_dps: Vec<f64>,
    /// Where each oscillation lies, in order.
    pub oscillations: Vec<Oscillation>,
}

/// Still time before the first and after every oscillation, seconds.
pub const STILL_S: f64 = 1.5;

/// How long the simulated table rests around its oscillations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DynamicTiming {
    /// Still time after each mounting, before its first oscillation, s.
    pub still_before_s: f64,
    /// Rest after each oscillation, s (0: the next frequency starts as this one ends, the
    /// gyro's ringing from the stop running on into it).
    pub rest_between_s: f64,
}

impl Default for DynamicTiming {
    /// [`STILL_S`] before each mounting's oscillations and after each one.
    fn default() -> Self {
        DynamicTiming {
            still_before_s: STILL_S,
            rest_between_s: STILL_S,
        }
    }
}

/// How long an oscillation's ringing after its stop is still computed, s.
const TAIL_S: f64 = 1.5;
/// The shortest rest after a mounting's last oscillation, s.
const MIN_END_REST_S: f64 = 0.2;

/// Run the `[dynamic]` part on `imu`: mount each axis, rest, then oscillate at each frequency in
/// turn (a whole number of cycles, at least one), resting between ([`DynamicTiming::default`]).
pub fn run_dynamic(
    imu: &mut SimImu,
    plan: &DynamicPlan,
    dynamics: &GyroDynamics,
    out: &mut DynamicRecord,
) {
    run_dynamic_timed(imu, plan, dynamics, DynamicTiming::default(), out);
}

/// [`run_dynamic`] with the rests of `timing`.
pub fn run_dynamic_timed(
    imu: &mut SimImu,
    plan: &DynamicPlan,
    dynamics: &GyroDynamics,
    timing: DynamicTiming,
    out: &mut DynamicRecord,
) {
    let rate = imu.config.rate_hz;
    let amp = plan.amplitude_dps.to_radians();
    for &mounting in &plan.mountings {
        imu.command(Command::Mount(mounting));
        while !imu.settled() {
            push(imu, out, Vector3::zeros(), 0.0);
        }
        rest(imu, out, timing.still_before_s);
        // The raw channels' share of the table rate: `T⁻¹` times the body's spin axis.
        let share = imu
            .truth
            .gyro
            .raw_from_true()
            .map_or(imu.spin_axis_body(), |g| g * imu.spin_axis_body());
        // Each oscillation of this mounting, `(f, t0, t1)`: its response, ringing included, is
        // added while it lasts and for [`TAIL_S`] after its stop.
        let mut active: Vec<(f64, f64, f64)> = Vec::new();
        let response = |active: &[(f64, f64, f64)], t: f64| {
            Vector3::from_fn(|j, _| {
                let m = &dynamics.axes[j];
                let y: f64 = active
                    .iter()
                    .map(|&(f, t0, t1)| {
                        switched_sine(m, f, t - t0 - m.delay_s)
                            - switched_sine(m, f, t - t1 - m.delay_s)
                    })
                    .sum();
                share[j] * amp * y
            })
        };
        for &f in &plan.frequencies_hz {
            let cycles = (plan.hold_s * f).round().max(1.0);
            let t0 = imu.time_s();
            let t1 = t0 + cycles / f;
            let start = out.samples.len();
            active.retain(|a| a.2 + TAIL_S > t0);
            active.push((f, t0, t1));
            let n = ((t1 - t0) * rate).ceil() as usize;
            for _ in 0..n {
                let t = imu.time_s();
                let table = if t < t1 {
                    plan.amplitude_dps * (2.0 * PI * f * (t - t0)).sin()
                } else {
                    0.0
                };
                push(imu, out, response(&active, t), table);
            }
            out.oscillations.push(Oscillation {
                mounting,
                freq_hz: f,
                amplitude_dps: plan.amplitude_dps,
                start,
                end: out.samples.len(),
            });
            // The rest lets the gyro's ringing after the stop die away; it is simulated too.
            let t_rest = imu.time_s() + timing.rest_between_s;
            while imu.time_s() < t_rest {
                let t = imu.time_s();
                push(imu, out, response(&active, t), 0.0);
            }
        }
        // The table stands at least [`MIN_END_REST_S`] after a mounting's last oscillation
        // before the unit is lifted, its ringing simulated.
        let t_end = imu.time_s() + (MIN_END_REST_S - timing.rest_between_s).max(0.0);
        while imu.time_s() < t_end {
            let t = imu.time_s();
            push(imu, out, response(&active, t), 0.0);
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

/// A whole plan: the scripted poses and rate steps (the table column reads the rate table),
/// then the `[dynamic]` part when the plan has one.
pub fn simulate_plan_dynamic(
    plan: &Plan,
    config: &SimConfig,
    truth: Truth,
    dynamics: &GyroDynamics,
    seed: u64,
) -> DynamicRecord {
    simulate_plan_dynamic_timed(
        plan,
        config,
        truth,
        dynamics,
        DynamicTiming::default(),
        seed,
    )
}

/// [`simulate_plan_dynamic`] with the oscillations' rests of `timing`.
pub fn simulate_plan_dynamic_timed(
    plan: &Plan,
    config: &SimConfig,
    truth: Truth,
    dynamics: &GyroDynamics,
    timing: DynamicTiming,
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
        run_dynamic_timed(session.imu_mut(), d, dynamics, timing, &mut out);
    }
    out
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    use crate::calib::dynamic::freqresp::{sine_fit, LowPassModel};
    use crate::calib::dynamic::{estimate, DynamicInput};
    use crate::calib::plan::AccelPlan;
    use crate::calib::sim::table::LIVE_REST_S;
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
