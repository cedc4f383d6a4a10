//! Calibration without a fixture (plan kind `free`, method.md §6): still windows in any
//! attitude give the accelerometer's 9 parameters in its own frame; the moves between them give
//! the gyroscope's 12 in the same frame; the handedness check and the two judging figures
//! (norm residual over the windows, gravity-direction error after each move) come with them.

pub mod accel;
pub mod drift;
pub mod gyro;
pub mod live;
pub mod sim;
pub mod still;

use self::accel::{AccelError, AccelFit, MeanReading};
use self::gyro::{Dropped, GyroError, GyroFit, GyroInput, MoveSpan};
use self::still::StillWindow;
use crate::calib::core::model::{Params, Triad, TriadCalibration};
use crate::calib::core::samples::Sample;
use crate::calib::estimate::handedness::{self, Handedness, Reversed, Window};
use crate::calib::estimate::ls::{Estimate, ModelScope};
use crate::calib::estimate::quality::{self, LimitBreak, Limits};
use crate::calib::plan::{FreePlan, MIN_FREE_POSES};
use nalgebra::Vector3;

/// Two windows whose gravity directions are closer than this are one orientation held twice.
pub const DISTINCT_DEG: f64 = 10.0;

/// One reason a free session cannot give a calibration.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FreeRefusal {
    /// Too few distinct still orientations.
    #[error("only {found} distinct still orientation(s) (windows at least {distinct_deg:.0}° apart), at least {needed} are needed")]
    TooFewOrientations {
        /// Distinct still orientations found.
        found: usize,
        /// The fewest accepted, [`MIN_FREE_POSES`].
        needed: usize,
        /// How far apart two windows' gravity directions must be to count twice, degrees
        /// ([`DISTINCT_DEG`]).
        distinct_deg: f64,
    },
    /// The accelerometer fit.
    #[error("accelerometer: {0}")]
    Accel(AccelError),
    /// The gyroscope fit.
    #[error("gyroscope: {0}")]
    Gyro(GyroError),
    /// A gyroscope axis turns the other way from what the accelerometer saw.
    #[error("{0}")]
    Reversed(Reversed),
    /// A mirrored result: no rotation of a right-handed unit gives it.
    #[error("{}: det T = {det:.4} < 0: the triad reads mirrored (an axis wired with the wrong sign); a calibration with a negative determinant is never accepted", .triad.name())]
    Mirrored {
        /// The triad whose `T` is mirrored.
        triad: Triad,
        /// `det T`: zero or negative (or NaN).
        det: f64,
    },
}

/// The two figures a free calibration is judged by.
#[derive(
    Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
pub struct Figures {
    /// Still windows the norm figure is over.
    pub windows: usize,
    /// RMS over the windows of `|T ū + c| − g`, m/s².
    pub norm_rms_mps2: f64,
    /// Moves the angle figure is over.
    pub moves: usize,
    /// RMS over the moves of the angle between the gravity direction after the move and the one
    /// the corrected gyroscope predicts through it, degrees.
    pub move_rms_deg: f64,
}

/// Everything a free fit says.
#[derive(Clone, Debug)]
pub struct FreeReport {
    /// The still windows used, in time order.
    pub windows: Vec<StillWindow>,
    /// Distinct orientations among them.
    pub orientations: usize,
    /// The accelerometer's 9 parameters.
    pub accel: AccelFit,
    /// The accelerometer offset's drift during the session, where the windows show one
    /// ([`drift`]): `accel`'s offset is then the session's mean and its figures are with the
    /// drift.
    pub accel_drift: Option<drift::OffsetDrift>,
    /// The gyroscope's 12.
    pub gyro: GyroFit,
    /// Both, as estimates in the 12-parameter layout (`T`'s lower triangle of the accelerometer
    /// held at 0, its 1σ 0).
    pub accel_estimate: Estimate,
    /// See `accel_estimate`.
    pub gyro_estimate: Estimate,
    /// Moves not used for the gyroscope, with the reason.
    pub dropped: Vec<Dropped>,
    /// The moves' handedness votes.
    pub handedness: Handedness,
    /// The judging figures.
    pub figures: Figures,
    /// Said with the result.
    pub warnings: Vec<String>,
    /// Broken sanity limits: a non-empty list rejects the result.
    pub rejections: Vec<LimitBreak>,
}

/// Distinct orientations among window directions (greedy, in time order).
pub fn distinct_orientations(directions: &[Vector3<f64>]) -> usize {
    let mut seen: Vec<Vector3<f64>> = Vec::new();
    for d in directions {
        if seen.iter().all(|s| s.angle(d).to_degrees() >= DISTINCT_DEG) {
            seen.push(*d);
        }
    }
    seen.len()
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        (s / n as f64).sqrt()
    }
}

/// The judging figures of any calibration on a free session's windows and moves.
pub fn figures(
    samples: &[Sample],
    rate_hz: f64,
    windows: &[StillWindow],
    moves: &[MoveSpan],
    accel: &TriadCalibration,
    gyro: &TriadCalibration,
    g: f64,
) -> Figures {
    let norms = windows
        .iter()
        .map(|w| accel.apply(&w.accel.mean).norm() - g);
    let angles = gyro::move_errors_deg(samples, rate_hz, windows, moves, accel, gyro);
    Figures {
        windows: windows.len(),
        norm_rms_mps2: rms(norms),
        moves: angles.len(),
        move_rms_deg: rms(angles.into_iter()),
    }
}

/// Per-sample noise variance of each corrected axis over the windows.
fn noise_var(windows: &[StillWindow], t: &nalgebra::Matrix3<f64>, accel: bool) -> Vector3<f64> {
    let (sum, dof) = windows
        .iter()
        .fold((nalgebra::Matrix3::zeros(), 0usize), |(s, d), w| {
            let st = if accel { &w.accel } else { &w.gyro };
            (s + st.scatter, d + st.n.saturating_sub(1))
        });
    (t * sum * t.transpose()).diagonal() / dof.max(1) as f64
}

fn accel_estimate(fit: &AccelFit, windows: &[StillWindow]) -> Estimate {
    let mut std = Params::zeros();
    for (k, &(i, j)) in [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]
        .iter()
        .enumerate()
    {
        std[crate::calib::core::model::param_index(i, j)] = fit.std[k];
    }
    for i in 0..3 {
        std[9 + i] = fit.std[6 + i];
    }
    Estimate {
        cal: fit.cal,
        std,
        scope: ModelScope::Full,
        noise_var: noise_var(windows, &fit.cal.corrected_from_raw, true),
        misfit: Vector3::repeat(fit.chi2_dof),
        n: windows.iter().map(|w| w.accel.n).sum(),
    }
}

fn gyro_estimate(fit: &GyroFit, windows: &[StillWindow]) -> Estimate {
    let mut std = Params::zeros();
    for i in 0..3 {
        for j in 0..3 {
            std[crate::calib::core::model::param_index(i, j)] = fit.t_std[(i, j)];
        }
        std[9 + i] = fit.offset_std[i];
    }
    Estimate {
        cal: fit.cal,
        std,
        scope: ModelScope::Full,
        noise_var: noise_var(windows, &fit.cal.corrected_from_raw, false),
        misfit: Vector3::zeros(),
        n: fit.moves.iter().map(|m| m.end - m.start).sum(),
    }
}

/// Fit a free session's windows (from [`still::still_windows`] or given).
pub fn fit(
    samples: &[Sample],
    rate_hz: f64,
    windows: &[StillWindow],
    free: &FreePlan,
    g: f64,
    limits: &Limits,
) -> Result<FreeReport, Vec<FreeRefusal>> {
    let hand_windows: Vec<Window> = windows
        .iter()
        .map(|w| Window {
            start: w.start,
            end: w.end,
            still: true,
        })
        .collect();
    let handedness = handedness::check(samples, &hand_windows, rate_hz);
    let mut refusals: Vec<FreeRefusal> = handedness
        .reversed()
        .into_iter()
        .map(FreeRefusal::Reversed)
        .collect();
    let raw_dirs: Vec<Vector3<f64>> = windows.iter().map(|w| w.accel.mean.normalize()).collect();
    let orientations = distinct_orientations(&raw_dirs);
    if orientations < MIN_FREE_POSES {
        refusals.push(FreeRefusal::TooFewOrientations {
            found: orientations,
            needed: MIN_FREE_POSES,
            distinct_deg: DISTINCT_DEG,
        });
        return Err(refusals);
    }
    let means: Vec<MeanReading> = windows.iter().map(MeanReading::of).collect();
    let accel = accel::fit(&means, g).map_err(|e| {
        let mut r = refusals.clone();
        r.push(FreeRefusal::Accel(e));
        r
    })?;
    let times: Vec<f64> = windows
        .iter()
        .map(|w| 0.5 * (samples[w.start].t_s + samples[w.end.max(w.start + 1) - 1].t_s))
        .collect();
    let counts: Vec<usize> = windows.iter().map(|w| w.accel.n).collect();
    let (accel, accel_drift) = match drift::fit(&accel, &means, &times, &counts, g) {
        Some((fit, d)) => (fit, Some(d)),
        None => (accel, None),
    };
    let raw_means: Vec<Vector3<f64>> = means.iter().map(|m| m.mean).collect();
    let directions = drift::directions(&accel.cal, accel_drift.as_ref(), &raw_means, &times);
    let (moves, dropped) = gyro::moves(samples, windows, &directions, free.max_move_s);
    let input = GyroInput {
        samples,
        rate_hz,
        windows,
        directions: &directions,
        moves: &moves,
    };
    let gyro = gyro::fit(&input).map_err(|e| {
        let mut r = refusals.clone();
        r.push(FreeRefusal::Gyro(e));
        r
    })?;
    for (triad, cal) in [
        (Triad::Accelerometer, &accel.cal),
        (Triad::Gyroscope, &gyro.cal),
    ] {
        let det = cal.corrected_from_raw.determinant();
        if det.is_nan() || det <= 0.0 {
            refusals.push(FreeRefusal::Mirrored { triad, det });
        }
    }
    if !refusals.is_empty() {
        return Err(refusals);
    }
    Ok(finish(
        samples,
        rate_hz,
        windows,
        orientations,
        (accel, accel_drift),
        gyro,
        dropped,
        handedness,
        g,
        limits,
    ))
}

/// Clipping outside the moves between windows (before the first or after the last): said, not
/// used.
fn clips_elsewhere(samples: &[Sample], windows: &[StillWindow]) -> Vec<String> {
    let (Some(first), Some(last)) = (windows.first(), windows.last()) else {
        return Vec::new();
    };
    gyro::clip_runs(samples)
        .into_iter()
        .filter(|r| r.end <= first.start || r.start >= last.end)
        .map(|r| {
            format!(
                "gyroscope {} clips at {:.1}–{:.1} s ({} samples), outside the moves between still windows: not used",
                ['x', 'y', 'z'][r.axis],
                samples[r.start].t_s,
                samples[r.end - 1].t_s,
                r.end - r.start
            )
        })
        .collect()
}

#[allow(clippy::too_many_arguments)]
fn finish(
    samples: &[Sample],
    rate_hz: f64,
    windows: &[StillWindow],
    orientations: usize,
    (accel, accel_drift): (AccelFit, Option<drift::OffsetDrift>),
    gyro: GyroFit,
    dropped: Vec<Dropped>,
    handedness: Handedness,
    g: f64,
    limits: &Limits,
) -> FreeReport {
    let mut figures = figures(
        samples,
        rate_hz,
        windows,
        &gyro.moves,
        &accel.cal,
        &gyro.cal,
        g,
    );
    if accel_drift.is_some() {
        // The session's own figures: each window and move with the offset at its time.
        figures.norm_rms_mps2 = rms(accel.norm_errors.iter().copied());
        figures.move_rms_deg = rms(gyro.move_errors_deg.iter().copied());
    }
    let accel_estimate = accel_estimate(&accel, windows);
    let gyro_estimate = gyro_estimate(&gyro, windows);
    let mut rejections = quality::check_limits(&accel_estimate, Triad::Accelerometer, limits, g);
    rejections.extend(quality::check_limits(
        &gyro_estimate,
        Triad::Gyroscope,
        limits,
        g,
    ));
    let mut warnings: Vec<String> = dropped.iter().map(|d| d.to_string()).collect();
    warnings.extend(clips_elsewhere(samples, windows));
    if accel.widened > 1.5 {
        warnings.push(format!(
            "accelerometer: the windows' norms scatter {:.1}× more than their noise explains \
             (non-linearity, temperature or a drifting offset): fitted with a misfit of {:.4} m/s² \
             per window beside each window's noise, so the windows weigh nearly alike; its 1σ \
             figures are widened by {:.1}×",
            accel.chi2_dof, accel.misfit_mps2, accel.widened
        ));
    }
    if let Some(d) = &accel_drift {
        warnings.push(drift_warning(d, &figures));
    }
    FreeReport {
        windows: windows.to_vec(),
        orientations,
        accel,
        accel_drift,
        gyro,
        accel_estimate,
        gyro_estimate,
        dropped,
        handedness,
        figures,
        warnings,
        rejections,
    }
}

/// What the drift is, how much it explains, and what to do.
fn drift_warning(d: &drift::OffsetDrift, figures: &Figures) -> String {
    let c = d.change();
    format!(
        "accelerometer: the offset drifts during the session by ({:+.4}, {:+.4}, {:+.4}) m/s² \
         over {:.0}–{:.0} s (F = {:.0} for its three terms; a unit warming up): fitted as a \
         linear drift in time, the norm residual {:.5} m/s² against {:.5} with one offset; the \
         file holds one offset, the session's mean (at {:.0} s), and read as written this \
         session's windows give {:.5} m/s² (the drift is in them, not in the file). Let the unit \
         warm up before the session, or calibrate it over temperature",
        c[0],
        c[1],
        c[2],
        d.span_s.0,
        d.span_s.1,
        d.f_stat,
        figures.norm_rms_mps2,
        d.norm_rms_constant,
        d.t_mid_s,
        d.norm_rms_as_written
    )
}

#[cfg(test)]
mod tests {
    use super::sim::{simulate_free, FreeSim};
    use super::*;
    use crate::calib::plan::Detection;
    use crate::calib::sim::Truth;

    fn run(sim: &FreeSim, truth: Truth, seed: u64) -> Result<FreeReport, Vec<FreeRefusal>> {
        let s = simulate_free(sim, truth, seed);
        let free = sim.plan();
        let w = still::still_windows(&s.samples, sim.config.rate_hz, &free, &Detection::default());
        fit(
            &s.samples,
            sim.config.rate_hz,
            &w,
            &free,
            sim.config.gravity,
            &Limits::default(),
        )
    }

    #[test]
    fn a_simulated_session_gives_the_truth_frame_free() {
        let truth = Truth::random(21);
        let r = run(&FreeSim::default(), truth, 21).unwrap();
        let (ta, tg) = (
            r.accel.cal.corrected_from_raw,
            r.gyro.cal.corrected_from_raw,
        );
        let (xa, xg) = (
            truth.accel.corrected_from_raw,
            truth.gyro.corrected_from_raw,
        );
        let metric = (ta.transpose() * ta - xa.transpose() * xa).amax();
        assert!(metric < 5e-4, "TᵀT off by {metric:.2e}");
        let db = (r.accel.cal.bias().unwrap() - truth.accel.bias().unwrap()).amax();
        assert!(db < 3e-3, "accel bias off by {db:.2e} m/s²");
        let rel = ta.try_inverse().unwrap() * tg - xa.try_inverse().unwrap() * xg;
        assert!(rel.amax() < 3e-3, "T_a⁻¹T_g off by {:.2e}", rel.amax());
        let dg = (r.gyro.cal.bias().unwrap() - truth.gyro.bias().unwrap()).amax();
        assert!(dg < 3.5e-4, "gyro bias off by {dg:.2e} rad/s");
        assert!(r.rejections.is_empty(), "{:?}", r.rejections);
        assert!(r.figures.norm_rms_mps2 < 3e-3, "{:?}", r.figures);
        assert!(r.figures.move_rms_deg < 1.0, "{:?}", r.figures);
    }
}
