//! How far a certificate believes the verification file it is given: whether the capture was
//! the calibration's own recording (in-sample, never "a fresh capture"), whether the history
//! holds this very file (`report --db`) or the checks are as the file states, whether the file
//! holds a check for every pose and rate step of its plan, and the limits recomputed from the
//! tolerance file when one is given.

use super::verification::VerifyFile;
use crate::calib::plan::Plan;
use crate::calib::verify::{CheckKind, CheckUnit, Outcome, Planned, Tolerances};
use crate::io::calfile::CalibrationFile;
use std::path::Path;

/// What the certificate says of its verification.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Notes {
    /// The verification's recording is the calibration's own (by SHA-256).
    pub in_sample: bool,
    /// `Some(history)`: the history holds this very file; `None`: the checks are as the file
    /// states, not recomputed.
    pub confirmed: Option<String>,
    /// With `--tolerance`: the limits recomputed from it, in words.
    pub tolerance: Option<String>,
}

impl Notes {
    /// What the verification is, in words: in-sample or a fresh capture, and how far its
    /// checks are believed.
    pub fn words(&self) -> String {
        let what = match self.in_sample {
            true => "in-sample verification, on the calibration's own recording (the data it was fitted to)",
            false => "verification on a fresh capture",
        };
        let trust = match &self.confirmed {
            Some(h) => format!("the file as memscal verify recorded it in the history {h}"),
            None => "checks as the file states, not recomputed".to_string(),
        };
        match &self.tolerance {
            Some(t) => format!("{what}; {trust}; {t}"),
            None => format!("{what}; {trust}"),
        }
    }
}

/// The plan a verification names: the calibration's own when the names agree, else a preset.
fn named_plan(v: &VerifyFile, cal: &CalibrationFile) -> Option<Plan> {
    let name = v.sources.plan.trim();
    if name.is_empty() || name == cal.plan.name {
        return Some(cal.plan.clone());
    }
    Plan::preset(name)
}

/// A verification holding fewer checks than its plan has poses or rate steps.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {found} {what} checks (made or not captured), the plan '{plan}' has {planned}: checks were deleted from the file; verify again")]
pub struct Deleted {
    /// The verification file, as given.
    pub path: String,
    /// Pose or rate-step.
    pub what: String,
    /// How many the file holds.
    pub found: usize,
    /// How many the plan has.
    pub planned: usize,
    /// The plan's name.
    pub plan: String,
}

/// Every pose and rate step of the plan the verification names has its check (made, or "not
/// captured"): a file with checks deleted is refused. A thermal or free plan is not counted.
pub fn check_count(v: &VerifyFile, cal: &CalibrationFile, path: &str) -> Result<(), Deleted> {
    let Some(plan) = named_plan(v, cal) else {
        return Ok(());
    };
    if plan.thermal.is_some() || plan.free.is_some() {
        return Ok(());
    }
    let poses = plan.accelerometer.poses.len();
    let steps = plan
        .gyroscope
        .as_ref()
        .map_or(0, |g| g.mountings.len() * g.rates_dps.len());
    let count = |f: &dyn Fn(&CheckKind) -> bool| v.checks.iter().filter(|c| f(&c.kind)).count();
    let found_poses = count(&|k| {
        matches!(
            k,
            CheckKind::GravityNorm | CheckKind::Missing { of: Planned::Pose }
        )
    });
    let found_steps = count(&|k| {
        matches!(
            k,
            CheckKind::RateError { .. }
                | CheckKind::Missing {
                    of: Planned::RateStep
                }
        )
    });
    // A gyro-only file is not checked on its poses (verify leaves those checks out).
    let accel_checked = cal.accelerometer.is_calibrated();
    for (what, found, planned) in [
        ("pose", found_poses, if accel_checked { poses } else { 0 }),
        ("rate-step", found_steps, steps),
    ] {
        if found < planned {
            return Err(Deleted {
                path: path.to_string(),
                what: what.into(),
                found,
                planned,
                plan: plan.name.clone(),
            });
        }
    }
    Ok(())
}

/// A check's limit under `tol`, in its own unit; `None` for one not measured or in another unit.
fn limit(kind: &CheckKind, unit: CheckUnit, tol: &Tolerances) -> Option<f64> {
    let (l, u) = match kind {
        CheckKind::GravityNorm => (tol.gravity_norm_mps2, CheckUnit::Mps2),
        CheckKind::RateError { rate_dps } => (
            tol.rate_abs_dps + tol.rate_rel * rate_dps.abs(),
            CheckUnit::Dps,
        ),
        CheckKind::AccelBias => (tol.accel_bias_mps2, CheckUnit::Mps2),
        CheckKind::GyroBias => (tol.gyro_bias_dps, CheckUnit::Dps),
        CheckKind::FreeNormRms => (tol.free_norm_rms_mps2, CheckUnit::Mps2),
        CheckKind::FreeMoveRms => (tol.free_move_rms_deg, CheckUnit::Deg),
        CheckKind::MagNormRms => (tol.mag_norm_rms_ut, CheckUnit::Ut),
        CheckKind::MagDipRms => (tol.mag_dip_rms_deg, CheckUnit::Deg),
        CheckKind::Missing { .. } => return None,
    };
    (u == unit).then_some(l)
}

/// Every check's limit recomputed from the tolerance file `path` (its values `tol`) and its
/// verdict judged again; what changed, in words.
pub fn rejudge(v: &mut VerifyFile, tol: &Tolerances, path: &Path) -> String {
    let mut changed = 0;
    for c in &mut v.checks {
        let Some(l) = limit(&c.kind, c.unit, tol) else {
            continue;
        };
        if (c.limit - l).abs() > 1e-12 * l.abs().max(1.0) {
            changed += 1;
        }
        c.limit = l;
        c.pass = c.outcome() == Outcome::Pass;
    }
    let sha = crate::io::sha::of_file(path).ok();
    let same = sha.is_some() && sha == v.sources.tolerance_sha256;
    let from = match (same, &v.sources.tolerance_sha256) {
        (true, _) => "the tolerance file the verification used".to_string(),
        (false, Some(_)) => "another tolerance file than the verification used".to_string(),
        (false, None) => "a tolerance file (the verification used memscal's defaults)".to_string(),
    };
    format!(
        "limits recomputed from {} ({from}): {changed} of {} differed from the file's",
        path.display(),
        v.checks.len()
    )
}
