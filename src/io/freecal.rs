//! The calibration file of a free session: the same file as the six-pose plans' (so `apply`,
//! `verify` and every export read it), with `frame: accelerometer`, one method (`ls`: the
//! Levenberg–Marquardt least squares of the free fit), no segments, and `quality.free` holding
//! the judging figures, each window and each move.

use crate::calib::core::model::Triad;
use crate::calib::core::samples::Sample;
use crate::calib::estimate::fit::Method;
use crate::calib::free::FreeReport;
use crate::calib::plan::Plan;
use crate::io::calfile::{
    CalibrationFile, Frame, FreeQuality, Metadata, MoveRecord, Pair, Quality, TriadBlock,
    TriadQuality, WindowRecord, FORMAT, VERSION,
};
use std::collections::BTreeMap;

fn empty_quality() -> TriadQuality {
    TriadQuality {
        segments: Vec::new(),
        agreement_rls: BTreeMap::new(),
        agreement_ft: BTreeMap::new(),
        ft_bins: Vec::new(),
        ft_peak_bins: [0; 3],
    }
}

fn free_quality(report: &FreeReport, samples: &[Sample]) -> FreeQuality {
    let time = |i: usize| samples.get(i).map_or(f64::NAN, |s| s.t_s);
    let windows = report
        .windows
        .iter()
        .zip(&report.accel.norm_errors)
        .map(|(w, e)| WindowRecord {
            start: w.start,
            end: w.end,
            start_s: time(w.start),
            end_s: time(w.end.saturating_sub(1)),
            norm_error: *e,
        })
        .collect();
    let moves = report
        .gyro
        .moves
        .iter()
        .zip(&report.gyro.move_errors_deg)
        .map(|(m, e)| MoveRecord {
            from: m.from + 1,
            to: m.to + 1,
            start_s: time(m.start),
            end_s: time(m.end),
            turned_deg: m.turned_deg,
            error_deg: *e,
        })
        .collect();
    FreeQuality {
        figures: report.figures,
        windows,
        moves,
        dropped: report.dropped.iter().map(|d| d.to_string()).collect(),
        handedness: report.handedness.votes.map(|v| [v.reversed, v.of]),
        accel_chi2_dof: report.accel.chi2_dof,
        accel_widened: report.accel.widened,
    }
}

impl CalibrationFile {
    /// The file of a free fit.
    pub fn new_free(
        report: &FreeReport,
        plan: &Plan,
        rate_hz: f64,
        samples: &[Sample],
        metadata: Metadata,
    ) -> CalibrationFile {
        let rms = |e: &[f64]| {
            let s: f64 = e.iter().map(|x| x * x).sum();
            (s / e.len().max(1) as f64).sqrt()
        };
        // Per axis the accelerometer's residual is the norm's (the only one there is); the
        // gyroscope's is the moves' gravity-direction error as an angle in radians.
        let acc_rms = [rms(&report.accel.norm_errors); 3];
        let gyr_rms = [rms(&report.gyro.move_errors_deg).to_radians(); 3];
        let pair = Pair {
            accelerometer: TriadBlock::from_estimate(
                Triad::Accelerometer,
                &report.accel_estimate,
                acc_rms,
            ),
            gyroscope: TriadBlock::from_estimate(Triad::Gyroscope, &report.gyro_estimate, gyr_rms),
        };
        let warnings = report.warnings.clone();
        CalibrationFile {
            format: FORMAT.into(),
            version: VERSION,
            software: format!("memscal {}", env!("CARGO_PKG_VERSION")),
            created_utc: chrono::Utc::now().format("%Y-%m-%dT%H:%M:%SZ").to_string(),
            method: Method::Ls.name().into(),
            gravity_mps2: plan.gravity(),
            sample_rate_hz: rate_hz,
            metadata,
            plan: plan.clone(),
            accelerometer: pair.accelerometer.clone(),
            gyroscope: pair.gyroscope.clone(),
            methods: BTreeMap::from([(Method::Ls.name().to_string(), pair)]),
            segments: Vec::new(),
            quality: Quality {
                accelerometer: empty_quality(),
                gyroscope: empty_quality(),
                warnings,
                free: Some(free_quality(report, samples)),
            },
            frame: Frame::Accelerometer,
            magnetometer: None,
            noise: None,
            thermal: None,
        }
    }
}
