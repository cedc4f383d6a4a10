//! The checks of a verification: tolerances, each check and its outcome, and the primitives
//! that make them from a capture (shared with the chamber plan's per-plateau verification).

use crate::calib::core::axis::{SignedAxis, AXIS_NAMES};
use crate::calib::core::correction::Correction;
use crate::calib::core::model::Triad;
use crate::calib::core::samples::Sample;
use crate::calib::plan::segments::{planned, Segment, SegmentKind};
use crate::calib::plan::Plan;
use crate::calib::verify::unit::CheckUnit;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// What a calibrated unit must meet. Defaults suit a consumer MEMS unit on a fixture: about
/// 2 mg of gravity norm, 0.1 °/s plus 0.5 % of rate, 0.05 °/s of gyro bias.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Tolerances {
    /// Largest `| |a| − g |` of a pose's mean corrected specific force, m/s².
    pub gravity_norm_mps2: f64,
    /// Largest rate error along the spin axis: this many °/s …
    pub rate_abs_dps: f64,
    /// … plus this fraction of the step's rate.
    pub rate_rel: f64,
    /// Largest residual accelerometer bias per axis (mean of a ± pose pair), m/s².
    pub accel_bias_mps2: f64,
    /// Largest residual gyroscope bias per axis over the static poses, °/s.
    pub gyro_bias_dps: f64,
    /// A free (by hand) calibration: largest RMS over its still windows of
    /// `|corrected mean specific force| − g`, m/s².
    pub free_norm_rms_mps2: f64,
    /// A free calibration: largest RMS over its moves of the angle between gravity after the
    /// move and where the corrected gyroscope carried it, degrees.
    pub free_move_rms_deg: f64,
    /// The magnetometer: largest rms of `|W (raw − b)| − F` over the capture, µT.
    pub mag_norm_rms_ut: f64,
    /// The magnetometer aligned to the accelerometer: largest rms over the still windows of
    /// each window's inclination about the file's, degrees.
    pub mag_dip_rms_deg: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            gravity_norm_mps2: 0.02,
            rate_abs_dps: 0.1,
            rate_rel: 0.005,
            accel_bias_mps2: 0.02,
            gyro_bias_dps: 0.05,
            free_norm_rms_mps2: 0.02,
            free_move_rms_deg: 1.0,
            mag_norm_rms_ut: 1.0,
            mag_dip_rms_deg: 0.5,
        }
    }
}

/// Why a tolerance file cannot be used.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ToleranceError {
    /// Not TOML of the expected keys (the parser's own words).
    #[error("tolerance file: {0}")]
    Syntax(String),
    /// A tolerance that is negative, infinite or NaN.
    #[error("tolerance file: {key} = {value} must be a finite number ≥ 0")]
    Invalid {
        /// The key as the file spells it (`rate_abs_dps`).
        key: &'static str,
        /// Its value.
        value: f64,
    },
}

impl Tolerances {
    /// Read a tolerance file; every tolerance must be a finite number ≥ 0.
    pub fn from_toml(text: &str) -> Result<Tolerances, ToleranceError> {
        let t: Tolerances =
            toml::from_str(text).map_err(|e| ToleranceError::Syntax(e.to_string()))?;
        let fields = [
            ("gravity_norm_mps2", t.gravity_norm_mps2),
            ("rate_abs_dps", t.rate_abs_dps),
            ("rate_rel", t.rate_rel),
            ("accel_bias_mps2", t.accel_bias_mps2),
            ("gyro_bias_dps", t.gyro_bias_dps),
            ("free_norm_rms_mps2", t.free_norm_rms_mps2),
            ("free_move_rms_deg", t.free_move_rms_deg),
            ("mag_norm_rms_ut", t.mag_norm_rms_ut),
            ("mag_dip_rms_deg", t.mag_dip_rms_deg),
        ];
        if let Some((key, value)) = fields
            .into_iter()
            .find(|(_, v)| !(v.is_finite() && *v >= 0.0))
        {
            return Err(ToleranceError::Invalid { key, value });
        }
        Ok(t)
    }

    /// The tolerances as a tolerance file, which [`Tolerances::from_toml`] reads back.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }
}

/// What a check is about, so that pages can group and word checks without reading their names.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum CheckKind {
    /// |corrected mean specific force| − g over a pose.
    GravityNorm,
    /// Corrected rate about the mounting axis − the reference, over a rate step.
    RateError {
        /// The step's planned rate, °/s.
        rate_dps: f64,
    },
    /// Accelerometer bias left after the correction (from a ± pose pair).
    AccelBias,
    /// Gyroscope bias left after the correction (over the still poses).
    GyroBias,
    /// A free calibration's RMS gravity-norm error over its still windows.
    FreeNormRms,
    /// A free calibration's RMS gravity-direction error over its moves.
    FreeMoveRms,
    /// The magnetometer's rms norm error over the capture.
    MagNormRms,
    /// The rms of the still windows' inclination about the file's.
    MagDipRms,
    /// A planned pose or step absent from the capture: not measured, never a failure.
    Missing {
        /// What was planned: a pose or a rate step.
        of: Planned,
    },
}

/// What a planned segment is, for a check that could not be made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Planned {
    /// A static pose.
    Pose,
    /// A rate-table step.
    RateStep,
}

/// A check's outcome, from its numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Within `±limit`.
    Pass,
    /// Outside it, or not a number.
    Fail,
    /// Its pose or step was not captured.
    NotMeasured,
}

impl Outcome {
    /// The outcome of a value against a limit: within `±limit` passes; a value that is not a
    /// number (a measured NaN) fails; `None` for a measured value means not measured.
    pub fn of(value: Option<f64>, limit: f64) -> Outcome {
        match value {
            None => Outcome::NotMeasured,
            Some(v) if v.is_finite() && limit.is_finite() && v.abs() <= limit => Outcome::Pass,
            Some(_) => Outcome::Fail,
        }
    }

    /// How a page or table says it.
    pub fn word(self) -> &'static str {
        match self {
            Outcome::Pass => "PASS",
            Outcome::Fail => "FAIL",
            Outcome::NotMeasured => "not measured",
        }
    }
}

/// What a set of checks covers and how many failed: the verdict's words.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Tally {
    /// Checks made (on captured segments), and of those, how many failed.
    pub measured: usize,
    /// How many of the measured checks failed.
    pub failing: usize,
    /// Pose checks made and planned poses not captured.
    pub poses_measured: usize,
    /// Planned poses not in the capture.
    pub poses_missing: usize,
    /// Rate-step checks made and planned rate steps not captured.
    pub rates_measured: usize,
    /// Planned rate steps not in the capture.
    pub rates_missing: usize,
}

impl Tally {
    /// Count one check by its kind and outcome.
    pub fn add(&mut self, kind: CheckKind, outcome: Outcome) {
        match kind {
            CheckKind::Missing { of: Planned::Pose } => self.poses_missing += 1,
            CheckKind::Missing {
                of: Planned::RateStep,
            } => self.rates_missing += 1,
            CheckKind::GravityNorm => self.poses_measured += 1,
            CheckKind::RateError { .. } => self.rates_measured += 1,
            CheckKind::AccelBias
            | CheckKind::GyroBias
            | CheckKind::FreeNormRms
            | CheckKind::FreeMoveRms
            | CheckKind::MagNormRms
            | CheckKind::MagDipRms => {}
        }
        if outcome != Outcome::NotMeasured {
            self.measured += 1;
            self.failing += usize::from(outcome == Outcome::Fail);
        }
    }

    /// Every measured check within its limit, and at least one measured.
    pub fn passed(&self) -> bool {
        self.measured > 0 && self.failing == 0
    }

    /// Every planned pose and step captured.
    pub fn complete(&self) -> bool {
        self.poses_missing == 0 && self.rates_missing == 0
    }

    /// What was not measured: "rate steps not measured", "2 of 6 poses not measured".
    pub fn coverage(&self) -> Option<String> {
        let part = |missing: usize, measured: usize, many: &str| {
            (missing > 0).then(|| match measured {
                0 => format!("{many} not measured"),
                _ => format!("{missing} of {} {many} not measured", missing + measured),
            })
        };
        let parts: Vec<String> = [
            part(self.poses_missing, self.poses_measured, "poses"),
            part(self.rates_missing, self.rates_measured, "rate steps"),
        ]
        .into_iter()
        .flatten()
        .collect();
        (!parts.is_empty()).then(|| parts.join(", "))
    }

    /// The verdict in one line, saying what it covers: "PASS: all 36 checks within tolerance",
    /// "PASS on 12 of 12 measured checks; rate steps not measured", "FAIL: 3 of 12 measured
    /// checks out of tolerance; rate steps not measured", "NOT MEASURED: …".
    pub fn text(&self) -> String {
        let (m, f) = (self.measured, self.failing);
        let head = match (m, f, self.complete()) {
            (0, _, _) => "NOT MEASURED: no check could be made".to_string(),
            (_, 0, true) => format!("PASS: all {m} checks within tolerance"),
            (_, 0, false) => format!("PASS on {m} of {m} measured checks"),
            (_, _, true) => format!("FAIL: {f} of {m} checks out of tolerance"),
            (_, _, false) => format!("FAIL: {f} of {m} measured checks out of tolerance"),
        };
        match self.coverage() {
            Some(c) => format!("{head}; {c}"),
            None => head,
        }
    }
}

/// One check: what, the measured value, its limit, in one unit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Check {
    /// What the check is about.
    #[serde(flatten)]
    pub kind: CheckKind,
    /// What was checked, for people: the segment's label, the check, the plateau
    /// (`pose +x at 50 °C: gravity norm error`).
    pub name: String,
    /// The measured value, in `unit`; NaN when not measured.
    pub value: f64,
    /// The tolerance, in `unit`: the check passes when `|value| ≤ limit`.
    pub limit: f64,
    /// The unit of `value` and `limit` ([`CheckUnit::NotMeasured`] for a segment not captured).
    pub unit: CheckUnit,
    /// Whether the value is a number within the limit (false when not measured: see
    /// [`Check::outcome`]).
    pub pass: bool,
    /// The chamber plateau or temperature it was made at (a plan with `[thermal]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub at: Option<At>,
}

/// Where on the temperature scale a check was made: the plateau of a thermal plan its segments
/// lie on (`None`: on none), and their measured mean temperature.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct At {
    /// The planned plateau, °C.
    pub plateau_c: Option<f64>,
    /// Mean `temp_c` of its samples, °C (`None`: nothing captured there).
    pub temp_c: Option<f64>,
}

impl At {
    /// How a check's name says it: " at 50 °C" (a plateau), " at 37.2 °C" (measured).
    fn suffix(at: Option<At>) -> String {
        match at {
            Some(At {
                plateau_c: Some(p), ..
            }) => format!(" at {p} °C"),
            Some(At {
                temp_c: Some(t), ..
            }) => format!(" at {t:.1} °C"),
            _ => String::new(),
        }
    }
}

impl std::fmt::Display for Check {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let verdict = match self.outcome() {
            Outcome::Pass => "pass",
            Outcome::Fail => "FAIL",
            Outcome::NotMeasured => {
                return write!(f, "--    {:<38} not measured", self.name);
            }
        };
        if self.value.is_finite() {
            write!(
                f,
                "{verdict}  {:<38} {:>+11.5} {} (limit ±{} {})",
                self.name, self.value, self.unit, self.limit, self.unit
            )
        } else {
            write!(f, "{verdict}  {:<38} not measured", self.name)
        }
    }
}

impl Check {
    /// Pass, fail or not measured, from the value and the limit (a check of a planned segment
    /// that was not captured is not measured).
    pub fn outcome(&self) -> Outcome {
        match self.kind {
            CheckKind::Missing { .. } => Outcome::NotMeasured,
            _ => Outcome::of(Some(self.value), self.limit),
        }
    }
}

/// The checks of one verification.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verification {
    /// Every check made: each captured segment's, the planned poses and steps not captured,
    /// the biases; for a thermal plan those of each plateau in turn, then the segments on none.
    pub checks: Vec<Check>,
}

impl Verification {
    /// What the checks cover and how many failed.
    pub fn tally(&self) -> Tally {
        let mut t = Tally::default();
        for c in &self.checks {
            t.add(c.kind, c.outcome());
        }
        t
    }

    /// Every measured check within tolerance (at least one measured); what was not captured
    /// is not measured, not failed: see [`Verification::complete`].
    pub fn passed(&self) -> bool {
        self.tally().passed()
    }

    /// Every planned pose and step was captured.
    pub fn complete(&self) -> bool {
        self.tally().complete()
    }

    /// The measured checks out of tolerance.
    pub fn failures(&self) -> Vec<&Check> {
        self.checks
            .iter()
            .filter(|c| c.outcome() == Outcome::Fail)
            .collect()
    }

    /// The planned poses and steps that were not captured.
    pub fn not_measured(&self) -> Vec<&Check> {
        self.checks
            .iter()
            .filter(|c| c.outcome() == Outcome::NotMeasured)
            .collect()
    }

    /// The verdict in one line, saying what it covers ([`Tally::text`]).
    pub fn verdict(&self) -> String {
        self.tally().text()
    }
}

/// A check of `value` against `limit`.
pub fn check(kind: CheckKind, name: String, value: f64, limit: f64, unit: CheckUnit) -> Check {
    Check {
        kind,
        pass: value.is_finite() && value.abs() <= limit,
        name,
        value,
        limit,
        unit,
        at: None,
    }
}

/// Mean corrected specific force and rate over a segment, in one pass.
pub(crate) fn mean_corrected(samples: &[Sample], c: &Correction) -> (Vector3<f64>, Vector3<f64>) {
    let (a, w) = samples
        .iter()
        .map(|s| c.apply(s))
        .fold((Vector3::zeros(), Vector3::zeros()), |(a, w), s| {
            (a + s.accel, w + s.gyro)
        });
    let n = samples.len().max(1) as f64;
    (a / n, w / n)
}

/// The mean corrected readings of a pose: the segment, specific force and rate.
pub(crate) type PoseMean = (Segment, Vector3<f64>, Vector3<f64>);

/// Every check of one group of segments (all of them, or one plateau's), named with `at`.
pub(crate) fn checks_at(
    samples: &[Sample],
    segments: &[Segment],
    plan: &Plan,
    c: &Correction,
    tol: &Tolerances,
    at: Option<At>,
) -> Vec<Check> {
    let (mut checks, pose_means) = segment_checks(samples, segments, plan, c, tol, at);
    let sfx = At::suffix(at);
    checks.extend(missing(segments, plan, &sfx));
    checks.extend(accel_bias(&pose_means, tol, &sfx));
    checks.extend(gyro_bias(&pose_means, plan, tol, &sfx));
    for c in &mut checks {
        c.at = at;
    }
    checks
}

/// The check of each pose and rate step, and the poses' mean corrected readings.
pub(crate) fn segment_checks(
    samples: &[Sample],
    segments: &[Segment],
    plan: &Plan,
    c: &Correction,
    tol: &Tolerances,
    at: Option<At>,
) -> (Vec<Check>, Vec<PoseMean>) {
    let sfx = At::suffix(at);
    let mut checks = Vec::new();
    let mut pose_means: Vec<PoseMean> = Vec::new();
    for seg in segments
        .iter()
        .filter(|s| s.end <= samples.len() && s.start < s.end)
    {
        let (a, w) = mean_corrected(&samples[seg.start..seg.end], c);
        match seg.kind {
            SegmentKind::Pose { .. } => {
                let e = a.norm() - plan.gravity();
                checks.push(check(
                    CheckKind::GravityNorm,
                    format!("{}{sfx}: gravity norm error", seg.kind.label()),
                    e,
                    tol.gravity_norm_mps2,
                    CheckUnit::Mps2,
                ));
                pose_means.push((*seg, a, w));
            }
            SegmentKind::Rate { mounting, rate_dps } => {
                let reference = seg.reference(Triad::Gyroscope, plan);
                let e = (w - reference).dot(&mounting.unit()).to_degrees();
                let limit = tol.rate_abs_dps + tol.rate_rel * rate_dps.abs();
                checks.push(check(
                    CheckKind::RateError { rate_dps },
                    format!("{}{sfx}: rate error", seg.kind.label()),
                    e,
                    limit,
                    CheckUnit::Dps,
                ));
            }
        }
    }
    for c in &mut checks {
        c.at = at;
    }
    (checks, pose_means)
}

/// A planned pose or step absent from the capture: a check not measured (value NaN, written
/// `null`; its limit, 0, means nothing and is not shown).
pub(crate) fn missing(segments: &[Segment], plan: &Plan, sfx: &str) -> Vec<Check> {
    let has = |k: &SegmentKind| segments.iter().any(|s| &s.kind == k);
    planned(plan)
        .iter()
        .filter(|k| !has(k))
        .map(|k| Check {
            kind: CheckKind::Missing {
                of: if k.is_pose() {
                    Planned::Pose
                } else {
                    Planned::RateStep
                },
            },
            name: format!("{}{sfx}: not in the capture", k.label()),
            value: f64::NAN,
            limit: 0.0,
            unit: CheckUnit::NotMeasured,
            pass: false,
            at: None,
        })
        .collect()
}

/// Residual accelerometer bias of axis i: the mean of the ± pose pair's i readings.
pub(crate) fn accel_bias(poses: &[PoseMean], tol: &Tolerances, sfx: &str) -> Vec<Check> {
    let mean_of = |pose: SignedAxis| {
        let found: Vec<Vector3<f64>> = poses
            .iter()
            .filter(|(s, _, _)| s.kind.up() == pose)
            .map(|p| p.1)
            .collect();
        (!found.is_empty()).then(|| found.iter().sum::<Vector3<f64>>() / found.len() as f64)
    };
    AXIS_NAMES
        .iter()
        .enumerate()
        .filter_map(|(i, a)| {
            let p = mean_of(SignedAxis::new(i, true))?;
            let n = mean_of(SignedAxis::new(i, false))?;
            let bias = (p[i] + n[i]) / 2.0;
            Some(check(
                CheckKind::AccelBias,
                format!("accelerometer residual bias {a}{sfx}"),
                bias,
                tol.accel_bias_mps2,
                CheckUnit::Mps2,
            ))
        })
        .collect()
}

/// Residual gyroscope bias per axis: the mean corrected rate over the static poses, less the
/// Earth's rate the plan includes.
pub(crate) fn gyro_bias(
    poses: &[PoseMean],
    plan: &Plan,
    tol: &Tolerances,
    sfx: &str,
) -> Vec<Check> {
    if poses.is_empty() {
        return Vec::new();
    }
    let residual: Vector3<f64> = poses
        .iter()
        .map(|(s, _, w)| w - s.reference(Triad::Gyroscope, plan))
        .sum::<Vector3<f64>>()
        / poses.len() as f64;
    AXIS_NAMES
        .iter()
        .enumerate()
        .map(|(i, a)| {
            check(
                CheckKind::GyroBias,
                format!("gyroscope residual bias {a}{sfx}"),
                residual[i].to_degrees(),
                tol.gyro_bias_dps,
                CheckUnit::Dps,
            )
        })
        .collect()
}
