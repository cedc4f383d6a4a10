//! The oscillating-table part of `memscal fit` and `memscal simulate`: the dynamic
//! estimate and its printout (its block in the calibration file:
//! [`crate::io::calfile::CalibrationFile::attach_dynamic`]).

use super::Failure;
use crate::calib::core::model::PARAM_NAMES;
use crate::calib::core::samples::Sample;
use crate::calib::dynamic::{estimate, DynamicInput, DynamicResult};
use crate::calib::plan::Plan;
use crate::io::calfile::{CalibrationFile, Metadata, NoiseBlock, NOT_CALIBRATED_NOTE};
use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;

/// Where a gyro-only oscillating-table fit ([`Plan::is_dynamic_only`]) writes its calibration.
pub struct DynamicJob<'a> {
    /// The plan, with its `[dynamic]` section.
    pub plan: &'a Plan,
    /// The calibration file to write (`--out`).
    pub out: &'a Path,
    /// Serial, operator, notes, site and bench, and the recording and its SHA-256.
    pub metadata: Metadata,
    /// Whether and where the calibration is recorded in the history.
    pub history: &'a super::history::Recording,
    /// The noise file's blocks, copied into the calibration (`fit --noise`).
    pub noise: Option<NoiseBlock>,
}

/// `memscal fit` of a gyro-only oscillating-table plan ([`Plan::is_dynamic_only`]): no
/// segments, the gyroscope from the oscillations.
pub fn fit_recording(
    args: &super::job::FitArgs,
    loaded: &super::input::Loaded,
    input: &super::input::Input,
    plan: &Plan,
    noise: Option<&crate::io::noisefile::NoiseFile>,
    out: &mut dyn Write,
) -> Result<CalibrationFile, Failure> {
    if args.segments != super::job::Segments::Auto || args.save_segments.is_some() {
        let _ = writeln!(
            out,
            "warning: --segments and --save-segments ignored: plan '{}' has no poses nor rate steps, only oscillations (found in the recording)",
            plan.name
        );
    }
    let rec = &loaded.recording;
    let mut metadata = args.metadata.clone();
    metadata.recording = loaded.name.clone();
    metadata.recording_sha256 = input
        .recording
        .as_deref()
        .and_then(|p| crate::io::sha::of_file(p).ok());
    let job = DynamicJob {
        plan,
        out: &args.out,
        metadata,
        history: &args.history,
        noise: noise.map(NoiseBlock::of_file),
    };
    let rate = loaded.rate_or_error(input)?;
    fit_and_write(&rec.samples, rec.table_dps.as_deref(), rate, &job, out)
}

/// Fit a gyro-only oscillating-table session: the gyroscope's 12 parameters and frequency
/// response from the oscillations, the accelerometer marked not calibrated; print the result and
/// write the file (and the history record), or refuse with the reason.
pub fn fit_and_write(
    samples: &[Sample],
    table_dps: Option<&[f64]>,
    rate_hz: f64,
    job: &DynamicJob,
    out: &mut dyn Write,
) -> Result<CalibrationFile, Failure> {
    let plan = job.plan;
    // Before the fit: an unreachable history stops the command with nothing written.
    let mut history = super::history::open(job.history)?;
    let input = DynamicInput {
        samples,
        table_dps,
        rate_hz,
    };
    let r = estimate(&input, plan).map_err(|e| {
        Failure::refused(format!(
            "oscillating table: {e}\n(plan '{}' calibrates the gyroscope from [dynamic] alone)",
            plan.name
        ))
    })?;
    let _ = writeln!(out, "{}", report(&r, samples));
    let mut file = CalibrationFile::dynamic_only(&r, plan, rate_hz, job.metadata.clone())
        .ok_or_else(|| {
            let driven: Vec<&str> = (0..3)
                .filter(|&i| r.axes[i].is_some())
                .map(|i| crate::calib::core::axis::AXIS_NAMES[i])
                .collect();
            Failure::refused(format!(
                "calibration rejected: the 12 gyro parameters need an oscillation about each of x, y and z; found about {}",
                if driven.is_empty() { "none".to_string() } else { driven.join(", ") }
            ))
        })?;
    file.noise = job.noise.clone();
    let _ = writeln!(out, "{NOT_CALIBRATED_NOTE}");
    let text = file.to_json().map_err(|e| Failure::error(e.to_string()))?;
    crate::io::files::write_all_or_none(&[(job.out, text.as_bytes())])
        .map_err(|e| Failure::writing(job.out, e))?;
    let _ = writeln!(
        out,
        "accepted: {} written (gyroscope from the oscillating table; accelerometer not calibrated)",
        job.out.display()
    );
    super::history::record_calibration(history.as_mut(), &file, &text, job.out, out)?;
    Ok(file)
}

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
    let mut result = estimate(&input, plan);
    // A table column empty during the oscillations (a table whose rate is polled, read too
    // seldom to follow a sinusoid: `calibrate --table`) is no phase reference: the gains
    // come from the planned amplitude, as without the column.
    if matches!(
        result,
        Err(crate::calib::dynamic::DynamicError::NoOscillation)
    ) && table_dps.is_some_and(|t| t.iter().any(|v| !v.is_finite()))
    {
        let _ = writeln!(
            out,
            "note: oscillating table: table_dps is empty during the oscillations; gain only, from the planned amplitude_dps"
        );
        let without = DynamicInput {
            table_dps: None,
            ..input
        };
        result = estimate(&without, plan);
    }
    match result {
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
    for line in r.offset_disagreements(samples) {
        let _ = writeln!(s, "  warning: {line}");
    }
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
        let name = crate::calib::core::axis::AXIS_NAMES[i];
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
