//! The thermal parts of `fit`, `apply` and `verify`: a chamber session fitted into a
//! calibration file with a `thermal` block, and every sample corrected at its own temperature.

use super::job::FitJob;
use super::{table, Failure};
use crate::calib::core::model::Triad;
use crate::calib::core::samples::Samples;
use crate::calib::estimate::fit::FitSettings;
use crate::calib::plan::coverage::Coverage;
use crate::calib::plan::segments::Segment;
use crate::calib::thermal::{
    self, Clamp, ThermalModel, ThermalPlan, ThermalTriad, EXTRAPOLATION_C,
};
use crate::io::calfile::CalibrationFile;
use crate::io::thermalblock::ThermalBlock;
use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;

/// Fit a chamber session, print the tables, write the calibration unless it is refused.
pub fn fit_and_write(
    samples: &Samples,
    rate: f64,
    segments: &[Segment],
    job: &FitJob,
    tp: &ThermalPlan,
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
    let report = thermal::calibrate(samples, rate, segments, plan, tp, &settings).map_err(|e| {
        Failure::refused(format!(
            "{e}\n(plan '{}' at {} plateau(s): {} segment(s) found)",
            plan.name,
            tp.temperatures_c.len(),
            segments.len()
        ))
    })?;
    let _ = writeln!(out);
    let _ = writeln!(out, "{}", table::report(&report.reference));
    let _ = writeln!(out, "{}", model_table(&report.model));
    for w in &report.warnings {
        let _ = writeln!(out, "warning: {w}");
    }
    let rejections = report.reference.rejections();
    if !rejections.is_empty() {
        let lines: Vec<String> = rejections.iter().map(|r| r.to_string()).collect();
        return Err(Failure::refused(format!(
            "calibration rejected:\n  {}",
            lines.join("\n  ")
        )));
    }
    let mut file = CalibrationFile::new(
        &report.reference,
        plan,
        job.method,
        rate,
        samples,
        job.metadata.clone(),
    );
    file.thermal = Some(ThermalBlock::new(&report.model));
    file.quality
        .warnings
        .extend(report.warnings.iter().cloned());
    if let Err(e) = file.check() {
        return Err(Failure::refused(format!("calibration rejected: {e}")));
    }
    let text = file.to_json().map_err(|e| Failure::error(e.to_string()))?;
    let mut files: Vec<(&Path, &[u8])> = vec![(job.out, text.as_bytes())];
    files.extend(job.also.as_ref().map(|(p, t)| (*p, t.as_bytes())));
    crate::io::files::write_all_or_none(&files).map_err(|e| Failure::writing(job.out, e))?;
    let _ = writeln!(
        out,
        "accepted: {} written (thermal model; {} result at {} °C in the top-level blocks)",
        job.out.display(),
        job.method.name(),
        report.model.reference_c
    );
    Ok(file)
}

/// The model's coefficients with their 1σ, then its residual per plateau.
pub fn model_table(m: &ThermalModel) -> String {
    let mut out = String::new();
    let o = m.accel.orders;
    let _ = writeln!(
        out,
        "thermal model: ΔT = T − {} °C, calibrated {:.2} … {:.2} °C; orders: offset {}, scale {}, misalignment {}",
        m.reference_c, m.range_c[0], m.range_c[1], o.offset, o.scale, o.misalignment
    );
    triad_table(&mut out, &m.accel, Triad::Accelerometer);
    triad_table(&mut out, &m.gyro, Triad::Gyroscope);
    let _ = writeln!(out, "residual per plateau (segment means):");
    for r in &m.residuals {
        let name = match r.plateau_c {
            Some(p) => format!("{p:>6} °C"),
            None => "  ramps".into(),
        };
        let g = r.gyroscope_rms.map(f64::to_degrees);
        let _ = writeln!(
            out,
            "  {name} (at {:>6.2} °C, {:>3} segments): accel rms {:.1e} {:.1e} {:.1e} m/s² (max {:.1e}), gyro rms {:.1e} {:.1e} {:.1e} °/s (max {:.1e})",
            r.measured_c, r.segments, r.accelerometer_rms[0], r.accelerometer_rms[1], r.accelerometer_rms[2],
            r.accelerometer_max, g[0], g[1], g[2], r.gyroscope_max_dps
        );
    }
    out
}

fn triad_table(out: &mut String, t: &ThermalTriad, triad: Triad) {
    let _ = writeln!(
        out,
        "  {} ({} per °C^k, ±1σ){}",
        triad.name(),
        triad.unit(),
        if t.full { "" } else { ", offset only" }
    );
    for (name, v, s) in t.coefficients() {
        if !t.full && !name.starts_with('c') {
            continue;
        }
        let cells: Vec<String> = v
            .iter()
            .zip(&s)
            .map(|(v, s)| format!("{v:>+13.6e} ±{s:<8.1e}"))
            .collect();
        let _ = writeln!(out, "    {name:<5} {}", cells.join(" "));
    }
}

/// The thermal model of a loaded memscal file, if it has one.
pub fn model_of(file: Option<&CalibrationFile>) -> Result<Option<ThermalModel>, Failure> {
    file.and_then(|f| f.thermal.as_ref())
        .map(|t| t.model().map_err(Failure::from))
        .transpose()
}

/// Every sample corrected at its own temperature, and the warnings: samples with no
/// temperature (the reference is used), samples further than [`EXTRAPOLATION_C`] outside the
/// calibrated range (the nearest valid temperature is used). `line_of` gives a sample's line.
pub fn correct_all(
    m: &ThermalModel,
    samples: &Samples,
    name: &str,
    line_of: impl Fn(usize) -> usize,
) -> (Samples, Vec<String>) {
    let mut missing = (0usize, None);
    let mut outside = (0usize, None, f64::INFINITY, f64::NEG_INFINITY);
    let corrected = samples
        .readings()
        .enumerate()
        .map(|(k, s)| {
            match m.valid_temperature(f64::from(s.temp_c)).1 {
                Clamp::Inside => {}
                Clamp::Missing => {
                    missing.0 += 1;
                    missing.1 = missing.1.or(Some(k));
                }
                Clamp::Outside => {
                    outside.0 += 1;
                    outside.1 = outside.1.or(Some(k));
                    outside.2 = outside.2.min(f64::from(s.temp_c));
                    outside.3 = outside.3.max(f64::from(s.temp_c));
                }
            }
            m.apply(&s)
        })
        .collect();
    let mut warnings = Vec::new();
    if missing.0 == samples.len() && !samples.is_empty() {
        warnings.push(format!(
            "{name} has no temperature (no temp_c column, or none is a number): the thermal calibration is applied at its reference temperature, {} °C, to every sample",
            m.reference_c
        ));
    } else if let Some(first) = missing.1 {
        warnings.push(format!(
            "{name}: {} sample(s) have no temperature (first at line {}): corrected at the reference temperature, {} °C",
            missing.0,
            line_of(first),
            m.reference_c
        ));
    }
    if let Some(first) = outside.1 {
        let [lo, hi] = m.range_c;
        warnings.push(format!(
            "{name}: {} sample(s) lie more than {EXTRAPOLATION_C} °C outside the calibrated range {lo:.1} … {hi:.1} °C (seen {:.1} … {:.1} °C, first at line {}): corrected at the nearest valid temperature, {:.1} or {:.1} °C",
            outside.0,
            outside.2,
            outside.3,
            line_of(first),
            lo - EXTRAPOLATION_C,
            hi + EXTRAPOLATION_C
        ));
    }
    (corrected, warnings)
}
