//! The oscillating-table part of `memscal fit` and `memscal simulate` (issue 15): the dynamic
//! estimate and its printout (its block in the calibration file:
//! [`crate::io::calfile::CalibrationFile::attach_dynamic`]).

use crate::calib::dynamic::{estimate, DynamicInput, DynamicResult};
use crate::calib::model::PARAM_NAMES;
use crate::calib::plan::Plan;
use crate::calib::samples::Sample;
use std::fmt::Write as _;
use std::io::Write;

/// Run the dynamic estimate when the plan has a `[dynamic]` section and print it. A plan
/// without one gives `None`; a recording with no usable oscillation gives `None` and a warning.
pub fn run(
    samples: &[Sample],
    table_dps: Option<&[f64]>,
    rate_hz: f64,
    plan: &Plan,
    out: &mut dyn Write,
) -> Option<DynamicResult> {
    plan.dynamic.as_ref()?;
    let input = DynamicInput {
        samples,
        table_dps,
        rate_hz,
    };
    match estimate(&input, plan) {
        Ok(r) => {
            let _ = writeln!(out, "{}", report(&r, samples));
            if plan.gyroscope.is_none() && r.calibration.is_some() {
                let _ = writeln!(
                    out,
                    "  (no [gyroscope] rate steps: the file's gyroscope block takes these 12 parameters)"
                );
            }
            Some(r)
        }
        Err(e) => {
            let _ = writeln!(out, "warning: oscillating table: {e}");
            None
        }
    }
}

/// The dynamic result as text: the segments, then per axis the response and the model.
pub fn report(r: &DynamicResult, samples: &[Sample]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\noscillating table: {}", r.reference_note());
    for x in &r.detection.rejected {
        let _ = writeln!(
            s,
            "  ignored {:.1}–{:.1} s: {}",
            samples[x.start].t_s,
            samples[x.end.saturating_sub(1).max(x.start)].t_s,
            x.issue
        );
    }
    for (i, axis) in r.axes.iter().enumerate() {
        let Some(a) = axis else { continue };
        let name = crate::calib::axis::AXIS_NAMES[i];
        let _ = writeln!(s, "  gyro {name}:   f/Hz     gain      gain/dB   phase/°");
        for p in &a.samples {
            let phase = p.phase_deg.map_or("—".to_string(), |v| format!("{v:9.3}"));
            let _ = writeln!(
                s,
                "          {:8.3}  {:8.5}  {:8.3}  {phase}",
                p.freq_hz,
                p.gain,
                20.0 * p.gain.log10()
            );
        }
        if let Some(m) = a.model {
            let delay = if m.with_phase {
                format!(
                    "delay {:.4} ± {:.4} ms, group delay {:.4} ± {:.4} ms, ",
                    m.model.delay_s * 1e3,
                    m.std[1] * 1e3,
                    m.model.group_delay_s() * 1e3,
                    m.group_delay_std_s * 1e3
                )
            } else {
                "delay not measured (no table_dps), ".to_string()
            };
            let _ = writeln!(
                s,
                "          model: {delay}fn {:.3} ± {:.3} Hz, ζ {:.4} ± {:.4}, −3 dB at {:.3} ± {:.3} Hz",
                m.model.natural_hz,
                m.std[2],
                m.model.damping,
                m.std[3],
                m.model.bandwidth_hz(),
                m.bandwidth_std_hz
            );
        }
    }
    if let Some(c) = &r.calibration {
        let p = c.params();
        let line: Vec<String> = PARAM_NAMES
            .iter()
            .zip(p.iter())
            .map(|(n, v)| format!("{n} {v:.6}"))
            .collect();
        let _ = writeln!(s, "  gyro from the table: {}", line.join(", "));
    }
    s
}
