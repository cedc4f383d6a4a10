//! The magnetometer in `fit`: a mag-only plan (`--plan mag`) fits it alone; a free
//! plan fits it beside the accelerometer and gyroscope whenever the recording has `mx,my,mz`,
//! aligned to the accelerometer's frame by the still windows.

use super::Failure;
use crate::calib::core::model::Triad;
use crate::calib::core::samples::Samples;
use crate::calib::free::FreeReport;
use crate::calib::mag::{self, MagFit, MagSettings};
use crate::calib::plan::Plan;
use crate::io::calfile::{
    CalibrationFile, Frame, Metadata, Pair, Quality, TriadBlock, TriadQuality, FORMAT, VERSION,
};
use crate::io::magblock::MagBlock;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;

/// What the six-pose plans say of a recording with a magnetometer: they do not fit it.
pub const SIX_POSE_NOTE: &str = "the recording has a magnetometer (mx,my,mz), which a six-pose or \
     rate-table plan does not calibrate: six attitudes a quarter-turn apart leave the soft iron's \
     cross terms and the hard iron poorly determined, and a fixture's own iron bends the field. \
     Fit it with --plan free (the still windows align it to the accelerometer) or --plan mag";

/// Whether any sample has a field.
pub fn has_mag(samples: &Samples) -> bool {
    samples.has_mag()
}

/// The field the fit is told: `--field-ut`, else the plan's `[magnetometer] field_ut`.
pub fn settings(plan: &Plan, field_ut: Option<f64>) -> MagSettings {
    MagSettings {
        field_ut: field_ut.or(plan.magnetometer.as_ref().and_then(|m| m.field_ut)),
    }
}

/// The magnetometer of a free session, aligned by its still windows and checked on heading by
/// the gyroscope between them; printed. `Err` is why the magnetometer is not calibrated (the
/// accelerometer and gyroscope still are), said already.
pub fn fit_free(
    samples: &Samples,
    report: &FreeReport,
    settings: &MagSettings,
    out: &mut dyn Write,
) -> Result<MagFit, String> {
    let windows = mag::windows::from_still(&report.windows, &report.accel.cal);
    match mag::fit_checked(samples, &windows, settings, &report.gyro.cal) {
        Ok(fit) => {
            let _ = writeln!(out, "{}", report_text(&fit));
            Ok(fit)
        }
        Err(e) => {
            let said = format!("{e} (the accelerometer and gyroscope are calibrated without it)");
            let _ = writeln!(out, "{said}");
            Err(said)
        }
    }
}

fn matrix(s: &mut String, name: &str, m: &nalgebra::Matrix3<f64>, std: &nalgebra::Matrix3<f64>) {
    for i in 0..3 {
        let lead = if i == 0 { name } else { "" };
        let _ = writeln!(
            s,
            "  {lead:<10} [{:+.6} {:+.6} {:+.6}]  ±[{:.1e} {:.1e} {:.1e}]",
            m[(i, 0)],
            m[(i, 1)],
            m[(i, 2)],
            std[(i, 0)],
            std[(i, 1)],
            std[(i, 2)]
        );
    }
}

/// The magnetometer's result for the operator.
pub fn report_text(f: &MagFit) -> String {
    let mut s = String::new();
    let frame = match f.frame {
        mag::MagFrame::Accelerometer => "accelerometer",
        mag::MagFrame::Magnetometer => "magnetometer (symmetric soft iron)",
    };
    let _ = writeln!(
        s,
        "magnetometer (frame: {frame}), corrected = W (raw − b), µT"
    );
    matrix(&mut s, "W", &f.soft_iron, &f.soft_iron_std);
    let (b, bs) = (f.hard_iron, f.hard_iron_std);
    let _ = writeln!(
        s,
        "  b          ({:+.3} {:+.3} {:+.3}) µT ±({:.3} {:.3} {:.3})",
        b.x, b.y, b.z, bs.x, bs.y, bs.z
    );
    if let Some(d) = &f.iron_drift {
        let (c, cs) = (d.change(), d.change_std());
        let keep = mag::drift::F_KEEP;
        let verdict = if d.found() {
            format!("over {keep}: found, b is its mean over the session")
        } else {
            format!("not over {keep}: not beyond chance, modelled with its 1σ in b's")
        };
        let _ = writeln!(
            s,
            "  b's drift  ({:+.3} {:+.3} {:+.3}) µT ±({:.3} {:.3} {:.3}) over {:.0} s (F = {:.1}, {verdict})",
            c.x,
            c.y,
            c.z,
            cs.x,
            cs.y,
            cs.z,
            d.span_s.1 - d.span_s.0,
            d.f_stat
        );
    }
    let scale = if f.field_given {
        crate::io::magblock::MagScale::GivenField
    } else {
        crate::io::magblock::MagScale::UnitDeterminant
    };
    let _ = writeln!(s, "  field      {:.3} µT ({})", f.field_ut, scale.note());
    if let (Some(i), Some(is)) = (f.inclination_deg, f.inclination_std) {
        let _ = writeln!(
            s,
            "  inclination {i:.3}° ±{is:.3}; the chip turned {:.2}° against the accelerometer; dip over {} still windows: rms {:.3}° (χ²/dof {:.2})",
            f.rotation_deg,
            f.window_dips_deg.len(),
            f.dip_rms_deg,
            f.dip_chi2_dof
        );
    }
    if let Some(h) = &f.heading {
        let _ = writeln!(
            s,
            "  heading against the gyroscope over {} moves, each fitted without its part: {:.3}° rms ({}), the raw readings {:.3}° ({})",
            h.moves,
            h.held_out_deg,
            h.shape.name(),
            h.raw_deg,
            h.scores
                .iter()
                .map(|c| format!(
                    "{} {}",
                    c.shape.name(),
                    c.held_out_deg.map_or("did not fit".into(), |d| format!("{d:.3}°"))
                ))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let m = &f.motioncal;
    let _ = writeln!(
        s,
        "  norm rms {:.3} µT over {} of {} samples (Li & Griffiths alone: {:.3} µT); MotionCal: gaps {:.1} %, variance {:.2} %, wobble {:.2} %, fit error {:.2} %",
        f.norm_rms_ut, f.used, f.samples, f.algebraic_norm_rms_ut, m.gaps_pct, m.variance_pct, m.wobble_pct, m.fit_error_pct
    );
    for w in &f.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    s.trim_end().to_string()
}

fn empty_quality() -> TriadQuality {
    TriadQuality {
        segments: Vec::new(),
        agreement_rls: BTreeMap::new(),
        agreement_ft: BTreeMap::new(),
        ft_bins: Vec::new(),
        ft_peak_bins: [0; 3],
    }
}

/// What a mag-only plan's file says about the accelerometer and gyroscope.
pub const MAG_ONLY_NOTE: &str = "accelerometer and gyroscope not calibrated: a mag-only plan \
     (--plan mag); their blocks are the identity, marked not_calibrated";

/// The file of a mag-only plan: both triads [`TriadBlock::not_calibrated`], the
/// `magnetometer` block.
pub fn mag_only_file(
    fit: &MagFit,
    plan: &Plan,
    rate_hz: f64,
    metadata: Metadata,
) -> CalibrationFile {
    let accelerometer = TriadBlock::not_calibrated(Triad::Accelerometer);
    let gyroscope = TriadBlock::not_calibrated(Triad::Gyroscope);
    let pair = Pair {
        accelerometer: accelerometer.clone(),
        gyroscope: gyroscope.clone(),
    };
    let method = crate::calib::estimate::fit::Method::Ls.name();
    CalibrationFile {
        format: FORMAT.into(),
        version: VERSION,
        software: format!("memscal {}", env!("CARGO_PKG_VERSION")),
        created_utc: chrono::Utc::now().format("%Y-%m-%dT%H:%M:%SZ").to_string(),
        method: method.into(),
        gravity_mps2: plan.gravity(),
        sample_rate_hz: rate_hz,
        metadata,
        plan: plan.clone(),
        accelerometer,
        gyroscope,
        methods: BTreeMap::from([(method.to_string(), pair)]),
        segments: Vec::new(),
        quality: Quality {
            accelerometer: empty_quality(),
            gyroscope: empty_quality(),
            warnings: std::iter::once(MAG_ONLY_NOTE.to_string())
                .chain(fit.warnings.iter().cloned())
                .collect(),
            free: None,
        },
        thermal: None,
        noise: None,
        frame: Frame::Fixture,
        magnetometer: Some(MagBlock::of(fit)),
    }
}

/// Fit a mag-only plan's recording and write the file.
pub fn fit_recording(
    samples: &Samples,
    rate_hz: f64,
    plan: &Plan,
    field_ut: Option<f64>,
    (path, metadata): (&Path, Metadata),
    out: &mut dyn Write,
) -> Result<CalibrationFile, Failure> {
    let fit = mag::fit_checked_moving(samples, &settings(plan, field_ut))
        .map_err(|e| Failure::refused(format!("calibration refused:\n  {e}")))?;
    let _ = writeln!(out, "{}", report_text(&fit));
    let file = mag_only_file(&fit, plan, rate_hz, metadata);
    let text = file.to_json().map_err(|e| Failure::error(e.to_string()))?;
    crate::io::files::write_all_or_none(&[(path, text.as_bytes())])
        .map_err(|e| Failure::writing(path, e))?;
    let _ = writeln!(
        out,
        "accepted: {} written (magnetometer alone)",
        path.display()
    );
    Ok(file)
}

/// `--field-ut`: a field of 1 to 1000 µT.
pub fn field_ut(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && (1.0..=1000.0).contains(&v) => Ok(v),
        _ => Err(format!(
            "'{s}': the local field in µT, 1 to 1000 (the Earth's is 20 to 70)"
        )),
    }
}

/// The magnetometer's checks of `memscal verify` on a capture ([`crate::io::magverify`]),
/// the spans left out said as warnings.
pub fn verify_checks(
    samples: &Samples,
    file: Option<&CalibrationFile>,
    plan: &Plan,
    tol: &crate::calib::verify::Tolerances,
    out: &mut dyn Write,
) -> Vec<crate::calib::verify::Check> {
    let Some(file) = file else {
        return Vec::new();
    };
    let (checks, said) = crate::io::magverify::checks(samples, file, plan, tol);
    for s in said {
        let _ = writeln!(out, "warning: {s}");
    }
    checks
}
