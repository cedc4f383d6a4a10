//! The readable tables `memscal fit` prints.

use crate::calib::core::model::{Triad, PARAM_NAMES};
use crate::calib::estimate::fit::{FitReport, TriadFit};
use crate::calib::estimate::ls::ModelScope;
use crate::calib::estimate::quality::agreement;
use std::fmt::Write;

/// Value and 1σ in a unit that reads well: scales and misalignments as numbers, offsets in
/// mg (accelerometer) or °/s (gyroscope).
fn show(triad: Triad, k: usize, v: f64, s: f64) -> String {
    if k < 9 {
        return format!("{v:>+12.7} ±{s:<9.2e}");
    }
    let (f, unit) = match triad {
        Triad::Accelerometer => (1000.0 / crate::calib::plan::STANDARD_GRAVITY, "mg"),
        Triad::Gyroscope => (180.0 / std::f64::consts::PI, "°/s"),
    };
    format!("{:>+10.5}{unit:<3}±{:<8.2e}", v * f, s * f)
}

/// One triad's fit as the terminal shows it: each parameter by LS, RLS and FT with its 1σ
/// (scales and misalignments as numbers, offsets in mg or °/s), their agreement in σ, the sensor-form
/// bias, and each segment's residual.
pub fn triad(fit: &TriadFit) -> String {
    let mut out = String::new();
    let t = fit.triad;
    let _ = writeln!(
        out,
        "{} ({} samples{})",
        t.name(),
        fit.ls.n,
        if fit.ls.scope == ModelScope::OffsetOnly {
            ", offset only"
        } else {
            ""
        }
    );
    let _ = writeln!(
        out,
        "  {:<5} {:<24} {:<24} {:<24} {:>6} {:>6}",
        "param", "LS ±1σ", "RLS ±1σ", "FT ±1σ", "RLS/σ", "FT/σ"
    );
    let methods = [&fit.ls, &fit.rls.estimate, &fit.ft.refined];
    let ag_rls = agreement(&fit.ls, &fit.rls.estimate);
    let ag_ft = agreement(&fit.ls, &fit.ft.refined);
    for k in 0..12 {
        if fit.ls.scope == ModelScope::OffsetOnly && k < 9 {
            continue;
        }
        let cells: Vec<String> = methods
            .iter()
            .map(|e| show(t, k, e.cal.params()[k], e.std[k]))
            .collect();
        let _ = writeln!(
            out,
            "  {:<5} {} {} {} {:>6.2} {:>6.2}",
            PARAM_NAMES[k], cells[0], cells[1], cells[2], ag_rls[k], ag_ft[k]
        );
    }
    if let Some(b) = fit.ls.cal.bias() {
        let (f, unit) = match t {
            Triad::Accelerometer => (1000.0 / crate::calib::plan::STANDARD_GRAVITY, "mg"),
            Triad::Gyroscope => (180.0 / std::f64::consts::PI, "°/s"),
        };
        let _ = writeln!(
            out,
            "  sensor-form bias b = −T⁻¹c (LS): x {:+.4} {unit}, y {:+.4} {unit}, z {:+.4} {unit}",
            b.x * f,
            b.y * f,
            b.z * f
        );
    }
    let _ = writeln!(out, "  residuals per segment (LS), {}:", t.unit());
    for r in &fit.residuals {
        let extra = match (r.norm_error, r.rate_error_dps) {
            (Some(e), _) => format!("  |g| error {:+.2e} m/s²", e),
            (_, Some(e)) => format!(
                "  rate error {:+.2e} °/s ({:+.1} ppm FS)",
                e,
                r.rate_error_ppm_fs.unwrap_or(0.0)
            ),
            _ => String::new(),
        };
        let _ = writeln!(
            out,
            "    {:>3} {:<22} n={:<8} mean [{:+.1e} {:+.1e} {:+.1e}]  rms [{:.2e} {:.2e} {:.2e}]{extra}",
            r.segment + 1,
            r.label,
            r.samples,
            r.mean[0], r.mean[1], r.mean[2], r.rms[0], r.rms[1], r.rms[2]
        );
    }
    let rms = fit.residual_rms;
    let _ = writeln!(
        out,
        "  residual RMS (LS): x {:.3e}  y {:.3e}  z {:.3e} {}",
        rms[0],
        rms[1],
        rms[2],
        t.unit()
    );
    out
}

/// Both triads' tables, the accelerometer's first.
pub fn report(r: &FitReport) -> String {
    let mut out = triad(&r.accel);
    out.push('\n');
    out.push_str(&triad(&r.gyro));
    let _ = writeln!(out, "\n{}", handedness(&r.handedness));
    let warnings: Vec<&String> = r
        .warnings
        .iter()
        .chain(&r.accel.warnings)
        .chain(&r.gyro.warnings)
        .collect();
    if !warnings.is_empty() {
        out.push_str("\nwarnings:\n");
        for w in warnings {
            let _ = writeln!(out, "  - {w}");
        }
    }
    out
}

/// One line: how many moves checked the gyroscope's axis signs, and what each axis got.
pub fn handedness(h: &crate::calib::estimate::handedness::Handedness) -> String {
    h.to_string()
}
