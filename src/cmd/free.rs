//! `fit`, `simulate` and `calibrate` with a free plan (no fixture, no rate table): the still
//! windows found in the recording, the 9 + 12 parameter fit, the judging figures, the file.

use super::Failure;
use crate::calib::core::model::{Triad, PARAM_NAMES};
use crate::calib::core::samples::{Sample, Samples};
use crate::calib::estimate::ls::Estimate;
use crate::calib::estimate::quality::Limits;
use crate::calib::free::still::{still_windows, StillWindow};
use crate::calib::free::{self, FreeRefusal, FreeReport};
use crate::calib::plan::{FreePlan, Plan};
use crate::io::calfile::{CalibrationFile, Metadata};
use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;

/// What to fit and where to write it.
pub struct FreeJob<'a> {
    /// A plan with a `[free]` section.
    pub plan: &'a Plan,
    /// The calibration file.
    pub out: &'a Path,
    /// Written into the file.
    pub metadata: Metadata,
    /// The gyroscope was read in raw counts without a scale (imu_tk without `--gyro-scale`):
    /// its scale is found from the moves and the readings rescaled before the final fit.
    pub gyro_in_counts: bool,
    /// The local field, µT, for the magnetometer when the recording has one.
    pub field_ut: Option<f64>,
}

pub(super) fn free_of(plan: &Plan) -> Result<&FreePlan, Failure> {
    plan.free
        .as_deref()
        .ok_or_else(|| Failure::error(format!("plan '{}' has no [free] section", plan.name)))
}

fn refused(r: Vec<FreeRefusal>, windows: usize) -> Failure {
    let lines: Vec<String> = r.iter().map(|x| x.to_string()).collect();
    Failure::refused(format!(
        "calibration refused:\n  {}\n(plan kind free: {windows} still window(s) found)",
        lines.join("\n  ")
    ))
}

/// Fit a free session and write the file; `segments` must be `auto` (the windows are found in
/// the data: there are no poses to label).
pub fn fit_recording(
    samples: &Samples,
    rate: f64,
    segments: &super::job::Segments,
    job: &FreeJob,
    out: &mut dyn Write,
) -> Result<CalibrationFile, Failure> {
    if *segments != super::job::Segments::Auto {
        return Err(Failure::error(format!(
            "--segments {segments}: a free plan finds its still windows in the data: use --segments auto"
        )));
    }
    let free = free_of(job.plan)?;
    let g = job.plan.gravity();
    let mut samples = samples.clone();
    let mut windows = still_windows(&samples, rate, free, &job.plan.detection);
    let limits = Limits::default();
    let mut report = free::fit(&samples, rate, &windows, free, g, &limits)
        .map_err(|r| refused(r, windows.len()))?;
    if job.gyro_in_counts {
        // The first fit ran on counts; its start scale is counts → rad/s from the moves.
        let s = report.gyro.start_scale;
        let _ = writeln!(
            out,
            "gyroscope counts per rad/s found from the moves: {:.1} (pass --gyro-scale {0:.1},{0:.1},{0:.1} to apply this calibration to the count files)",
            1.0 / s
        );
        samples.iter_mut().for_each(|x| x.gyro *= s);
        windows = still_windows(&samples, rate, free, &job.plan.detection);
        report = free::fit(&samples, rate, &windows, free, g, &limits)
            .map_err(|r| refused(r, windows.len()))?;
    }
    let _ = writeln!(out, "{}", windows_table(&samples, &windows, &report));
    let _ = writeln!(out, "{}", report_text(&report));
    if !report.rejections.is_empty() {
        let lines: Vec<String> = report.rejections.iter().map(|r| r.to_string()).collect();
        return Err(Failure::refused(format!(
            "calibration rejected:\n  {}",
            lines.join("\n  ")
        )));
    }
    let mut file =
        CalibrationFile::new_free(&report, job.plan, rate, &samples, job.metadata.clone());
    if super::mag::has_mag(&samples) {
        let settings = super::mag::settings(job.plan, job.field_ut);
        match super::mag::fit_free(&samples, &report, &settings, out) {
            Ok(fit) => {
                file.quality.warnings.extend(fit.warnings.iter().cloned());
                file.magnetometer = Some(crate::io::magblock::MagBlock::of(&fit));
            }
            Err(why) => file.quality.warnings.push(why),
        }
    }
    let text = file.to_json().map_err(|e| Failure::error(e.to_string()))?;
    crate::io::files::write_all_or_none(&[(job.out, text.as_bytes())])
        .map_err(|e| Failure::writing(job.out, e))?;
    let _ = writeln!(
        out,
        "accepted: {} written (frame: accelerometer)",
        job.out.display()
    );
    Ok(file)
}

fn windows_table(samples: &[Sample], windows: &[StillWindow], r: &FreeReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} still window(s), {} distinct orientation(s):",
        windows.len(),
        r.orientations
    );
    for (k, (w, e)) in windows.iter().zip(&r.accel.norm_errors).enumerate() {
        let d = r.accel.cal.apply(&w.accel.mean).normalize();
        let _ = writeln!(
            s,
            "  window {:>3}: {:>8.1}–{:<8.1} s  gravity ({:+.3} {:+.3} {:+.3})  |a| − g {:+.5} m/s²",
            k + 1,
            samples[w.start].t_s,
            samples[w.end - 1].t_s,
            d.x,
            d.y,
            d.z,
            e
        );
    }
    s
}

fn params(s: &mut String, triad: Triad, est: &Estimate) {
    let p = est.cal.params();
    let _ = writeln!(s, "{} (frame: accelerometer)", triad.name());
    for k in 0..12 {
        let (f, unit) = match (k, triad) {
            (0..=8, _) => (1.0, ""),
            (_, Triad::Accelerometer) => (1.0, " m/s²"),
            (_, Triad::Gyroscope) => (180.0 / std::f64::consts::PI, " °/s"),
        };
        let fixed = if est.std[k] == 0.0 { " (fixed)" } else { "" };
        let _ = writeln!(
            s,
            "  {:<5} {:>+13.7}{unit} ±{:.2e}{fixed}",
            PARAM_NAMES[k],
            p[k] * f,
            est.std[k] * f
        );
    }
}

/// The fit's parameters, moves, handedness and the two judging figures, for the operator.
pub fn report_text(r: &FreeReport) -> String {
    let mut s = String::new();
    params(&mut s, Triad::Accelerometer, &r.accel_estimate);
    params(&mut s, Triad::Gyroscope, &r.gyro_estimate);
    let _ = writeln!(
        s,
        "moves: {} used, {} dropped; gravity direction after each move predicted to (°): {}",
        r.gyro.moves.len(),
        r.dropped.len(),
        r.gyro
            .move_errors_deg
            .iter()
            .map(|e| format!("{e:.2}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    let votes: Vec<String> = (0..3)
        .map(|k| {
            let v = r.handedness.votes[k];
            let how = if v.reversed == 0 {
                "as wired"
            } else {
                "reversed"
            };
            format!(
                "{} {how} ({} of {})",
                ['x', 'y', 'z'][k],
                v.of - v.reversed,
                v.of
            )
        })
        .collect();
    let _ = writeln!(
        s,
        "handedness: {} move(s) checked: {}",
        r.handedness.moves.len(),
        votes.join(", ")
    );
    for w in &r.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    let f = &r.figures;
    let _ = write!(
        s,
        "figures: rms |corrected mean accel| − g over {} still windows: {:.5} m/s²; rms angle between gravity after each move and the gyro's prediction over {} moves: {:.3}°",
        f.windows, f.norm_rms_mps2, f.moves, f.move_rms_deg
    );
    if let Some(d) = &r.accel_drift {
        // The session's figures hold each window's offset at its time; the file holds one.
        let _ = write!(
            s,
            " (with the offset's drift; the file as written, one offset: {:.5} m/s²)",
            d.norm_rms_as_written
        );
    }
    s
}
