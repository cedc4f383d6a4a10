//! `memscal fit`: a recording in, a calibration file out, with the reasons when it is refused.

use super::{load_plan, table, write_file, Failure};
use crate::calib::coverage::Coverage;
use crate::calib::detect::detect;
use crate::calib::fit::{fit, FitError, FitSettings, Method};
use crate::calib::plan::Plan;
use crate::calib::samples::duration_s;
use crate::calib::samples::Sample;
use crate::calib::segments::Segment;
use crate::io::calfile::{CalibrationFile, Metadata};
use crate::io::recording::read_csv_file;
use crate::io::segfile;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Clone, Debug)]
pub struct FitArgs {
    pub recording: PathBuf,
    pub plan: String,
    /// `auto` or a JSON file.
    pub segments: String,
    pub method: Method,
    pub gravity: Option<f64>,
    pub rate_hz: Option<f64>,
    pub allow_partial: bool,
    pub out: PathBuf,
    pub save_segments: Option<PathBuf>,
    pub metadata: Metadata,
}

pub fn run(args: &FitArgs, out: &mut dyn Write) -> Result<CalibrationFile, Failure> {
    let mut plan = load_plan(&args.plan)?;
    if let Some(g) = args.gravity {
        plan.gravity_mps2 = Some(g);
        plan.validate()
            .map_err(|e| Failure::error(format!("--gravity: {e}")))?;
    }
    let rec = read_csv_file(&args.recording, args.rate_hz)
        .map_err(|e| Failure::error(format!("{}: {e}", args.recording.display())))?;
    let say = |out: &mut dyn Write, s: String| {
        // The printout is for the operator; a closed stdout must not stop the fit.
        let _ = writeln!(out, "{s}");
    };
    if let Some(s) = rec.skipped_summary() {
        say(out, format!("warning: {}: {s}", args.recording.display()));
    }
    let rate = rec
        .rate_hz(if rec.has_time { None } else { args.rate_hz })
        .ok_or_else(|| Failure::error("cannot tell the sample rate: pass --rate-hz"))?;
    if let (true, Some(given)) = (rec.has_time, args.rate_hz) {
        if (given - rate).abs() > 0.01 * rate {
            say(
                out,
                format!("warning: --rate-hz {given} ignored: the time column says {rate:.3} Hz"),
            );
        }
    }
    let samples = &rec.samples;
    say(
        out,
        format!(
            "{}: {} samples at {rate:.2} Hz ({:.1} s), plan '{}', g = {} m/s²",
            args.recording.display(),
            samples.len(),
            duration_s(samples, 0, samples.len(), rate),
            plan.name,
            plan.gravity()
        ),
    );
    let segments = if args.segments == "auto" {
        let det = detect(samples, rate, &plan);
        for r in &det.rejected {
            say(
                out,
                format!(
                    "  ignored {:.1}–{:.1} s: {}",
                    samples[r.start].t_s,
                    samples[r.end - 1].t_s,
                    r.reason
                ),
            );
        }
        det.segments
    } else {
        let text = std::fs::read_to_string(&args.segments)
            .map_err(|e| Failure::error(format!("{}: {e}", args.segments)))?;
        segfile::parse(&text, samples)
            .map_err(|e| Failure::error(format!("{}: {e}", args.segments)))?
    };
    for (k, s) in segments.iter().enumerate() {
        say(
            out,
            format!(
                "  segment {:>2}: {:<22} {:>9.1}–{:<9.1} s ({} samples)",
                k + 1,
                s.kind.label(),
                samples[s.start].t_s,
                samples[s.end - 1].t_s,
                s.len()
            ),
        );
    }
    if let Some(path) = &args.save_segments {
        write_file(path, &segfile::to_json(&segments, samples))?;
    }
    let mut metadata = args.metadata.clone();
    metadata.recording = args.recording.display().to_string();
    let job = FitJob {
        plan: &plan,
        method: args.method,
        allow_partial: args.allow_partial,
        out: &args.out,
        metadata,
    };
    fit_and_write(samples, rate, &segments, &job, out)
}

/// What to fit and where to write it: shared by `fit` and `calibrate`.
pub struct FitJob<'a> {
    pub plan: &'a Plan,
    pub method: Method,
    pub allow_partial: bool,
    pub out: &'a Path,
    pub metadata: Metadata,
}

/// Fit, print the tables, and write the calibration file unless the result is refused.
pub fn fit_and_write(
    samples: &[Sample],
    rate: f64,
    segments: &[Segment],
    job: &FitJob,
    out: &mut dyn Write,
) -> Result<CalibrationFile, Failure> {
    let plan = job.plan;
    let settings = FitSettings {
        coverage: if job.allow_partial {
            Coverage::Partial
        } else {
            Coverage::Strict
        },
        ..Default::default()
    };
    let report = fit(samples, rate, segments, plan, &settings).map_err(|e| match e {
        FitError::Refused(_) => Failure::refused(format!(
            "{e}\n(plan '{}': {} segment(s) found{})",
            plan.name,
            segments.len(),
            if job.allow_partial {
                ""
            } else {
                "; --allow-partial accepts poses on one side of an axis"
            }
        )),
    })?;
    let _ = writeln!(out);
    let _ = writeln!(out, "{}", table::report(&report));
    let rejections = report.rejections();
    if !rejections.is_empty() {
        return Err(Failure::refused(format!(
            "calibration rejected:\n  {}",
            rejections.join("\n  ")
        )));
    }
    let file = CalibrationFile::new(
        &report,
        plan,
        job.method,
        rate,
        samples,
        job.metadata.clone(),
    );
    let text = file.to_json().map_err(|e| Failure::error(e.to_string()))?;
    write_file(job.out, &text)?;
    let _ = writeln!(
        out,
        "accepted: {} written ({} result in the top-level blocks)",
        job.out.display(),
        job.method.name()
    );
    Ok(file)
}
