//! `memscal verify`: apply a calibration to a fresh capture of the plan (a recording or a live
//! port) and report every check against its tolerance. Exit 0 when all pass, 5 when one fails.

use super::calibrate::{self, Link};
use super::input::{self, Input, Units};
use super::{load_plan, Failure};
use crate::calib::core::correction::Correction;
use crate::calib::core::model::TriadCalibration;
use crate::calib::core::samples::Samples;
use crate::calib::plan::detect::detect;
use crate::calib::plan::segments::Segment;
use crate::calib::plan::Plan;
use crate::calib::verify::{verify, Verification};
use crate::io::formats::load;
use std::io::Write;
use std::path::PathBuf;

/// Where the capture to verify comes from.
pub enum Source {
    /// A recording (any `--format`), segmented as `fit` segments it.
    Recording {
        /// The recording and how to read it.
        input: Input,
        /// Where its segments come from (`--segments`).
        segments: super::job::Segments,
    },
    /// A live unit on a serial port (`--port`), captured until the plan is complete.
    Port {
        /// The port's path.
        port: String,
        /// How to read it and how long to wait.
        link: Link,
        /// The units of its readings.
        units: Units,
    },
}

/// `memscal verify`'s arguments.
pub struct VerifyArgs {
    /// The calibration to verify: memscal's JSON or imucal's.
    pub calibration: PathBuf,
    /// The capture it is applied to.
    pub source: Source,
    /// The plan the capture follows: a preset (`seed`, `quick`, `poses`, `free`) or a TOML file.
    pub plan: String,
    /// Local gravity, m/s² (`--gravity`), overriding the plan's; `None` keeps the plan's.
    pub gravity: Option<f64>,
    /// A tolerance file (TOML, `--tolerance`); `None` takes the defaults.
    pub tolerance: Option<PathBuf>,
    /// Where to write the checks (JSON), if anywhere.
    pub out: Option<PathBuf>,
    /// Whether and where the verification is recorded in the history.
    pub history: super::history::Recording,
}

/// The capture: its samples, its segments, and the SHA-256 of the recording it came from (a
/// live capture's only when it was recorded).
type Captured = (Samples, Vec<Segment>, Option<String>);

fn capture(args: &VerifyArgs, plan: &Plan, out: &mut dyn Write) -> Result<Captured, Failure> {
    match &args.source {
        Source::Port { port, link, units } => {
            let mut ins = vec![("the calibration", args.calibration.as_path())];
            ins.extend(args.tolerance.as_deref().map(|t| ("--tolerance", t)));
            calibrate::check_paths(port, &args.plan, link, &ins, None)?;
            let got = calibrate::capture(port, link, units, plan, out)?;
            let sha = link
                .record
                .as_deref()
                .and_then(|r| crate::io::sha::of_file(r).ok());
            Ok((got.samples, got.segments, sha))
        }
        Source::Recording { input, segments } => {
            let loaded = input::load(input)?;
            for n in &loaded.notes {
                let _ = writeln!(out, "{}: {n}", loaded.name);
            }
            if let Some(s) = loaded.recording.skipped_summary() {
                let _ = writeln!(out, "warning: {}: {s}", loaded.name);
            }
            let rate = loaded.rate_or_error(input);
            let sha = loaded.recording.sha256.clone();
            let samples = loaded.recording.samples;
            use super::job::Segments;
            let segs = match segments {
                Segments::Auto => {
                    let rate = rate?;
                    detect(&samples, rate, plan).segments
                }
                Segments::Parts if loaded.sections.is_empty() => {
                    return Err(Failure::error(format!(
                        "--segments parts: {} names no sections (only imucal's pre-cut files, with a 'part' column, do)",
                        loaded.name
                    )))
                }
                Segments::Parts => loaded.sections,
                Segments::File(path) => {
                    let rate = rate?;
                    super::fit::read_segments(path, &samples, rate, input.turn_deg)?
                }
            };
            Ok((samples, segs, sha))
        }
    }
}

/// Every path verify reads and writes, the history database included (cmd::paths), checked
/// before the first byte or sample; the history, opened.
fn check_paths(args: &VerifyArgs) -> Result<super::paths::Ready, Failure> {
    let mut paths = super::paths::Paths::new();
    paths
        .input("the calibration", &args.calibration)
        .plan(&args.plan);
    if let Some(t) = &args.tolerance {
        paths.input("--tolerance", t);
    }
    match &args.source {
        Source::Recording { input, segments } => {
            for (role, p) in super::input_paths(input) {
                paths.input(role, p);
            }
            if let Some(f) = segments.file() {
                paths.input("--segments", f);
            }
        }
        Source::Port { port, link, .. } => {
            paths.input("--port", std::path::Path::new(port));
            if let Some(r) = &link.record {
                paths.new_file("--record", r);
            }
        }
    }
    if let Some(o) = &args.out {
        paths.output("--out", o);
    }
    paths.history(&args.history)?.check()
}

/// Verify: load the plan, tolerances and calibration (read once, so the verification file's
/// SHA-256 names the very bytes applied), capture, apply (a thermal calibration at each sample's
/// temperature), check, write `--out` and the history. A failed or incomplete verification is
/// [`Exit::VerifyFailed`](super::Exit::VerifyFailed) (5).
pub fn run(args: &VerifyArgs, out: &mut dyn Write) -> Result<Verification, Failure> {
    let mut plan = load_plan(&args.plan)?;
    if let Some(g) = args.gravity {
        plan.gravity_mps2 = Some(g);
    }
    let tol = load::tolerances(args.tolerance.as_deref())?;
    let mut history = check_paths(args)?.history;
    // Read once: what is applied is what the verification file's SHA-256 names.
    let (cal, binding) = crate::io::report::verification::load_calibration(&args.calibration)?;
    for w in &cal.warnings {
        let _ = writeln!(out, "warning: {w}");
    }
    let (samples, segments, recording_sha) = capture(args, &plan, out)?;
    // A thermal calibration: each sample corrected at its own temperature, then checked as is.
    let v = match super::thermal::model_of(cal.memscal.as_ref())? {
        Some(m) => {
            let (corrected, warnings) =
                super::thermal::correct_all(&m, &samples, "the capture", |k| k + 2);
            for w in &warnings {
                let _ = writeln!(out, "warning: {w}");
            }
            let identity =
                Correction::new(TriadCalibration::identity(), TriadCalibration::identity());
            verify(&corrected, &segments, &plan, &identity, &tol)
        }
        None => verify(&samples, &segments, &plan, &cal.correction, &tol),
    };
    let mut v = v;
    v.checks.extend(super::mag::verify_checks(
        &samples,
        cal.memscal.as_ref(),
        &plan,
        &tol,
        out,
    ));
    let v = without_uncalibrated(v, cal.memscal.as_ref(), out)?;
    let _ = writeln!(
        out,
        "verification of {} ({}) on {} segment(s), plan '{}':",
        args.calibration.display(),
        cal.format,
        segments.len(),
        plan.name
    );
    for c in &v.checks {
        let _ = writeln!(out, "  {c}");
    }
    let in_sample = recording_sha.is_some()
        && recording_sha.as_ref()
            == cal
                .memscal
                .as_ref()
                .and_then(|f| f.metadata.recording_sha256.as_ref());
    if in_sample {
        let _ = writeln!(
            out,
            "note: this is the calibration's own recording (its SHA-256 is the file's recording_sha256): the verification is in-sample, a check of the data it was fitted to"
        );
    }
    let sources = crate::io::report::verification::Sources {
        plan: args.plan.clone(),
        recording_sha256: recording_sha,
        tolerance_sha256: args
            .tolerance
            .as_deref()
            .and_then(|t| crate::io::sha::of_file(t).ok()),
    };
    let mut entry = crate::io::history::VerificationEntry::of(&v, &args.calibration);
    if let Some(o) = &args.out {
        let text = crate::io::report::verification::to_json_with(&v, &binding, &sources);
        super::write_file(o, &text)?;
        entry.verification_sha256 = crate::io::sha::of_bytes(text.as_bytes());
        let _ = writeln!(out, "{}: written", o.display());
    }
    if let Some(store) = history.as_mut() {
        let id = store.add_verification(&entry).map_err(|e| {
            Failure::error(format!("verification not recorded in the history: {e}"))
        })?;
        let _ = writeln!(out, "recorded in the history {} (#{id})", store.target());
    }
    conclude(v, out)
}

/// Exit 0 only when every planned check was made and passed; a failed check, or a capture that
/// does not cover the plan, exits 5 (what was not captured is not measured, not failed).
fn conclude(v: Verification, out: &mut dyn Write) -> Result<Verification, Failure> {
    let t = v.tally();
    let names = |cs: Vec<&crate::calib::verify::Check>| {
        cs.iter()
            .map(|c| c.name.clone())
            .collect::<Vec<_>>()
            .join("; ")
    };
    if !t.passed() {
        let failed = names(v.failures());
        return Err(Failure::new(
            super::Exit::VerifyFailed,
            format!("verification {}: {failed}", t.text()),
        ));
    }
    if !t.complete() {
        let missing = names(v.not_measured());
        return Err(Failure::new(
            super::Exit::VerifyFailed,
            format!(
                "verification incomplete, {}: {missing}; capture them and verify again, or give \
                 --plan poses to check the poses alone",
                t.text()
            ),
        ));
    }
    let _ = writeln!(out, "{}", t.text());
    Ok(v)
}

/// A calibration whose accelerometer is not calibrated (a gyro-only oscillating-table plan) is
/// not judged on the accelerometer's checks; with nothing left to check it is refused.
fn without_uncalibrated(
    mut v: Verification,
    file: Option<&crate::io::calfile::CalibrationFile>,
    out: &mut dyn Write,
) -> Result<Verification, Failure> {
    use crate::calib::verify::CheckKind;
    if file.is_none_or(|f| f.accelerometer.is_calibrated()) {
        return Ok(v);
    }
    v.checks
        .retain(|c| !matches!(c.kind, CheckKind::GravityNorm | CheckKind::AccelBias));
    let _ = writeln!(
        out,
        "note: the accelerometer is not calibrated by this file: its checks (gravity norm, bias) are not made"
    );
    if v.checks.is_empty() {
        return Err(Failure::refused(
            "nothing to verify: the file calibrates the gyroscope alone, and the plan gives no rate step nor still pose for it (verify with --plan naming a plan with rate steps)",
        ));
    }
    Ok(v)
}
