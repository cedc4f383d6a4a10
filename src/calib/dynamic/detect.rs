//! Finding the oscillations in a stream: whole cycles of the table's rate (or the gyro's, without
//! its column), each run classified by mounting and planned frequency, or refused with the reason.

use super::*;

/// Hysteresis of the zero-crossing detector, as a fraction of the planned amplitude: a gyro
/// axis attenuated to a tenth of the table's rate still counts, a cross axis (a misalignment of
/// a few per cent) never does.
const HYSTERESIS: f64 = 0.1;

/// Upward zero crossings (interpolated times, seconds) of `x` with hysteresis `h`.
pub(super) fn up_crossings(t: &[f64], x: &[f64], h: f64) -> Vec<f64> {
    let mut out = Vec::new();
    let mut low = false;
    let mut zero: Option<f64> = None;
    for k in 0..x.len() {
        if x[k] < -h {
            low = true;
            zero = None;
        } else if low && k > 0 && x[k - 1] <= 0.0 && x[k] > 0.0 {
            let frac = -x[k - 1] / (x[k] - x[k - 1]);
            zero = Some(t[k - 1] + frac * (t[k] - t[k - 1]));
        }
        if low && x[k] > h {
            if let Some(z) = zero {
                out.push(z);
            }
            low = false;
        }
    }
    out
}

/// Runs of consecutive cycles whose frequency matches one planned frequency:
/// `(planned, first crossing, last crossing, cycles)`.
/// A cycle between two upward crossings counts only when its downward crossing lies near its
/// middle: a pair of crossings around a rest, or across two oscillations, is no cycle.
fn cycle_runs(
    crossings: &[f64],
    downs: &[f64],
    plan: &DynamicPlan,
    tolerance: f64,
) -> Vec<(f64, f64, f64, usize)> {
    let nearest = |f: f64| {
        plan.frequencies_hz
            .iter()
            .copied()
            .filter(|p| (f / p - 1.0).abs() <= tolerance)
            .min_by(|a, b| (f / a - 1.0).abs().total_cmp(&(f / b - 1.0).abs()))
    };
    let mut runs: Vec<(f64, f64, f64, usize)> = Vec::new();
    for w in crossings.windows(2) {
        let (mid, period) = ((w[0] + w[1]) / 2.0, w[1] - w[0]);
        let k = downs.partition_point(|&d| d < mid - 0.15 * period);
        if downs.get(k).is_none_or(|&d| d > mid + 0.15 * period) {
            continue;
        }
        let Some(p) = nearest(1.0 / period) else {
            continue;
        };
        match runs.last_mut() {
            Some(r) if r.0 == p && r.2 == w[0] => {
                r.2 = w[1];
                r.3 += 1;
            }
            _ => runs.push((p, w[0], w[1], 1)),
        }
    }
    runs
}

/// The gyro's still level per axis: the median of the still blocks' means (rad/s), their
/// white noise not yet known from the oscillations (the quietest tenth of the blocks stands in:
/// the level needs to be good only to the crossings' hysteresis).
fn still_level(input: &DynamicInput, amplitude_dps: f64) -> Vector3<f64> {
    let blocks = super::still::still_blocks(input, &[], amplitude_dps);
    Vector3::from_fn(|i, _| {
        let mut v: Vec<f64> = blocks.iter().map(|b| b.1[i]).collect();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    })
}

/// Find every oscillation of a planned frequency (any order), trim the settling and keep a
/// whole number of cycles.
pub fn detect_oscillations(
    input: &DynamicInput,
    plan: &Plan,
) -> Result<OscillationDetection, DynamicError> {
    let dy = plan.dynamic.as_ref().ok_or(DynamicError::NotPlanned)?;
    let samples = input.samples;
    if let Some(t) = input.table_dps {
        if t.len() != samples.len() {
            return Err(DynamicError::TableLength {
                table: t.len(),
                samples: samples.len(),
            });
        }
    }
    if let Some(&f) = dy
        .frequencies_hz
        .iter()
        .find(|&&f| f >= input.rate_hz / 2.0)
    {
        return Err(DynamicError::AboveNyquist {
            freq_hz: f,
            rate_hz: input.rate_hz,
        });
    }
    let t: Vec<f64> = samples.iter().map(|s| s.t_s).collect();
    let h = HYSTERESIS * dy.amplitude_dps;
    let level = if input.table_dps.is_some() {
        Vector3::zeros()
    } else {
        still_level(input, dy.amplitude_dps)
    };
    // The reference for the crossings: the table, else each gyro axis about its still level.
    let signals: Vec<Vec<f64>> = match input.table_dps {
        Some(tab) => vec![tab
            .iter()
            .map(|v| if v.is_finite() { *v } else { 0.0 })
            .collect()],
        None => (0..3)
            .map(|i| {
                samples
                    .iter()
                    .map(|s| (s.gyro[i] - level[i]).to_degrees())
                    .collect()
            })
            .collect(),
    };
    let mut out = OscillationDetection::default();
    for x in &signals {
        let crossings = up_crossings(&t, x, h);
        let neg: Vec<f64> = x.iter().map(|v| -v).collect();
        let downs = up_crossings(&t, &neg, h);
        let tolerance = plan.detection.rate_tolerance;
        for (planned, first, last, _) in cycle_runs(&crossings, &downs, dy, tolerance) {
            classify_run(input, plan, x, (planned, first, last), &mut out);
        }
    }
    out.segments.sort_by_key(|s| s.start);
    Ok(out)
}

/// One run of matching cycles: trimmed, refined in frequency, its mounting checked.
fn classify_run(
    input: &DynamicInput,
    plan: &Plan,
    reference: &[f64],
    (planned, first, last): (f64, f64, f64),
    out: &mut OscillationDetection,
) {
    let samples = input.samples;
    let index_at = |time: f64| samples.partition_point(|s| s.t_s < time);
    let rough = (cycles_between(first, last, planned) as f64 / (last - first)).max(1e-9);
    let (first, last) = extend_run(input, reference, (first, last), 1.0 / rough);
    let (run_start, run_end) = (index_at(first), index_at(last));
    let trim = plan.detection.trim_s.min((last - first) / 4.0);
    let begin = first + trim;
    let cycles = ((last - trim - begin) * rough).floor() as usize;
    let reject = |issue| RejectedOscillation {
        start: run_start,
        end: run_end,
        issue,
    };
    if cycles < 2 {
        out.rejected.push(reject(OscillationIssue::TooShort {
            planned_hz: planned,
            cycles,
        }));
        return;
    }
    let start = index_at(begin);
    let end = index_at(begin + cycles as f64 / rough).max(start + 6);
    let t: Vec<f64> = samples[start..end].iter().map(|s| s.t_s).collect();
    let freq = freqresp::peak_frequency(&t, &reference[start..end], rough, 0.3 / cycles as f64);
    let accel: Vector3<f64> = samples[start..end].iter().map(|s| s.accel).sum();
    let Some((up, _)) = SignedAxis::nearest(&accel) else {
        out.rejected.push(reject(OscillationIssue::NoMounting {
            planned_hz: planned,
        }));
        return;
    };
    let dy = plan.dynamic.as_ref();
    if !dy.is_some_and(|d| d.mountings.contains(&up)) {
        out.rejected
            .push(reject(OscillationIssue::UnplannedMounting { up }));
        return;
    }
    let amps: Vec<f64> = (0..3)
        .map(|i| {
            let g: Vec<f64> = samples[start..end].iter().map(|s| s.gyro[i]).collect();
            freqresp::sine_fit(&t, &g, freq).map_or(0.0, |p| p.value.norm())
        })
        .collect();
    let driven = (0..3)
        .max_by(|&a, &b| amps[a].total_cmp(&amps[b]))
        .unwrap_or(0);
    if driven != up.index {
        out.rejected
            .push(reject(OscillationIssue::AxisMismatch { driven, up }));
        return;
    }
    let amplitude_dps =
        freqresp::sine_fit(&t, &reference[start..end], freq).map_or(0.0, |p| p.value.norm());
    out.segments.push(OscillationSegment {
        mounting: up,
        planned_hz: planned,
        freq_hz: freq,
        amplitude_dps,
        start,
        end,
        cycles,
    });
}

/// The crossings miss the part of an oscillation before the first and after the last upward
/// crossing: extend the run by whole periods while the signal keeps its amplitude at the run's
/// frequency.
fn extend_run(
    input: &DynamicInput,
    x: &[f64],
    (mut first, mut last): (f64, f64),
    period: f64,
) -> (f64, f64) {
    let samples = input.samples;
    let peak = |a: f64, b: f64| {
        let (i, j) = (
            samples.partition_point(|s| s.t_s < a),
            samples.partition_point(|s| s.t_s < b),
        );
        // The amplitude at the run's frequency: a window over a rest or another frequency
        // has little of it.
        let t: Vec<f64> = samples[i..j].iter().map(|s| s.t_s).collect();
        freqresp::sine_fit(&t, &x[i..j], 1.0 / period).map_or(0.0, |p| p.value.norm())
    };
    let level = peak(first, first + period);
    let (t_min, t_max) = match (samples.first(), samples.last()) {
        (Some(a), Some(b)) => (a.t_s, b.t_s),
        _ => return (first, last),
    };
    while first - period >= t_min && peak(first - period, first) > 0.8 * level {
        first -= period;
    }
    while last + period <= t_max && peak(last, last + period) > 0.8 * level {
        last += period;
    }
    (first, last)
}

fn cycles_between(first: f64, last: f64, planned: f64) -> usize {
    ((last - first) * planned).round().max(1.0) as usize
}
