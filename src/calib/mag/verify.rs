//! The magnetometer's checks on a fresh capture (`memscal verify`): the corrected
//! norm against the file's field over every sample with a field (a passing magnet's span left
//! out, as the fit leaves it out, and said), and, for a magnetometer aligned to the
//! accelerometer, each still window's inclination against the file's.

use super::robust::{outlier_runs, robust_sigma};
use super::MagWindow;
use crate::calib::core::samples::Samples;
use crate::calib::verify::{check, Check, CheckKind, CheckUnit, Tolerances};
use nalgebra::{Matrix3, Vector3};

/// The magnetometer's correction as a file gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MagCorrection {
    /// `W`.
    pub soft_iron: Matrix3<f64>,
    /// `b`, µT.
    pub hard_iron: Vector3<f64>,
    /// The corrected norm, µT.
    pub field_ut: f64,
    /// The inclination, degrees, when the file is aligned to the accelerometer.
    pub inclination_deg: Option<f64>,
}

/// The checks, and the spans left out as sentences.
pub fn checks(
    samples: &Samples,
    c: &MagCorrection,
    windows: &[MagWindow],
    tol: &Tolerances,
) -> (Vec<Check>, Vec<String>) {
    let with: Vec<(f64, Vector3<f64>)> = samples
        .iter()
        .zip(samples.mags(0..samples.len()))
        .filter_map(|(s, m)| m.get().map(|m| (s.t_s, c.soft_iron * (m - c.hard_iron))))
        .collect();
    if with.is_empty() {
        return (Vec::new(), Vec::new());
    }
    let r: Vec<f64> = with.iter().map(|(_, v)| v.norm() - c.field_ut).collect();
    let t: Vec<f64> = with.iter().map(|(t, _)| *t).collect();
    let sigma = robust_sigma(&r).max(1e-9);
    let runs = outlier_runs(&r, sigma, &t);
    let mut keep = vec![true; r.len()];
    let mut said = Vec::new();
    for &(a, e) in &runs {
        keep[a..e].iter_mut().for_each(|k| *k = false);
        said.push(format!(
            "magnetometer: the field bent at {:.2}–{:.2} s (a magnet or a tool passing?): left out of the norm check",
            t[a],
            t[e - 1]
        ));
    }
    let kept: Vec<f64> = r
        .iter()
        .zip(&keep)
        .filter(|(_, k)| **k)
        .map(|(v, _)| *v)
        .collect();
    let rms = (kept.iter().map(|v| v * v).sum::<f64>() / kept.len().max(1) as f64).sqrt();
    let mut out = vec![check(
        CheckKind::MagNormRms,
        format!(
            "magnetometer: rms |corrected field| − {:.2} µT over {} samples",
            c.field_ut,
            kept.len()
        ),
        rms,
        tol.mag_norm_rms_ut,
        CheckUnit::Ut,
    )];
    if let (Some(incl), false) = (c.inclination_deg, windows.is_empty()) {
        let dips: Vec<f64> = windows
            .iter()
            .filter_map(|w| {
                let ms: Vec<Vector3<f64>> = samples
                    .mags(w.start.min(samples.len())..w.end.min(samples.len()))
                    .filter_map(|m| m.get())
                    .collect();
                (!ms.is_empty()).then(|| {
                    let mean = ms.iter().sum::<Vector3<f64>>() / ms.len() as f64;
                    let v = (c.soft_iron * (mean - c.hard_iron)).normalize();
                    (-w.up.dot(&v)).clamp(-1.0, 1.0).asin().to_degrees() - incl
                })
            })
            .collect();
        if !dips.is_empty() {
            let rms = (dips.iter().map(|d| d * d).sum::<f64>() / dips.len() as f64).sqrt();
            out.push(check(
                CheckKind::MagDipRms,
                format!(
                    "magnetometer: rms inclination − {incl:.2}° over {} still windows",
                    dips.len()
                ),
                rms,
                tol.mag_dip_rms_deg,
                CheckUnit::Deg,
            ));
        }
    }
    (out, said)
}
