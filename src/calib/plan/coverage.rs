//! Which parameters the segments determine, and which they leave open (method.md §4.1, §5).
//!
//! Raw axis `j` enters the model through column `j` of `T`: `k_j` and the two `m_ij`. Those three
//! are determined only when axis `j` is seen at two or more levels (for the accelerometer, pointing
//! up and down; for the gyroscope, at rest and turning about it). With a single level on one side,
//! as with `+z` but no `−z`, they are determined but rest on that one pose alone: any error in it
//! passes into them unseen, with no residual to show it. `Coverage::Strict` refuses that too.

use crate::calib::core::axis::{SignedAxis, AXIS_NAMES};
use crate::calib::core::model::PARAM_NAMES;
use crate::calib::plan::segments::{Segment, SegmentKind};
use crate::calib::plan::Plan;
use std::collections::BTreeSet;

/// How strict the coverage check is: which gaps refuse the fit and which are only warned about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Coverage {
    /// Every planned pose and rate step present, every axis seen on both sides.
    #[default]
    Strict,
    /// Only what is really undetermined is refused; the rest is a warning.
    Partial,
}

/// The outcome of the coverage check for one triad.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CoverageReport {
    /// Gaps that leave parameters undetermined (or, with [`Coverage::Strict`], unchecked): the fit
    /// is refused while there is one.
    pub refusals: Vec<Gap>,
    /// Gaps the operator is told about with the result, which is still given.
    pub warnings: Vec<Gap>,
}

/// What the captured segments lack, with what it leaves undetermined or unchecked.
#[derive(Clone, Debug, PartialEq)]
pub enum Gap {
    /// Neither pose of an accelerometer axis: its column is not determined.
    AccelAxisMissing {
        /// The raw axis (0 = x, 1 = y, 2 = z) whose column `k_j`, `m_ij` is not determined.
        axis: usize,
        /// The axis's up pose (`+x`).
        pos: SignedAxis,
        /// The axis's down pose (`-x`).
        neg: SignedAxis,
    },
    /// One pose of an accelerometer axis: its column rests on the other alone.
    AccelOneSide {
        /// The raw axis (0 = x, 1 = y, 2 = z) whose column rests on one pose.
        axis: usize,
        /// The pose captured.
        have: SignedAxis,
        /// The opposite pose, missing.
        lack: SignedAxis,
    },
    /// Planned poses not captured.
    PosesMissing(Vec<SignedAxis>),
    /// Too few poses to separate offsets from scales.
    TooFewPoses(Vec<SignedAxis>),
    /// No rate step turns about a gyroscope axis.
    GyroAxisMissing {
        /// The gyroscope axis (0 = x, 1 = y, 2 = z) that no rate step turns about.
        axis: usize,
    },
    /// A gyroscope axis seen at only two rates: no residual checks its column.
    GyroTwoRates {
        /// The gyroscope axis (0 = x, 1 = y, 2 = z) seen at two rates only (rest counting as one).
        axis: usize,
    },
    /// Planned rate steps not captured: (mounting, °/s).
    StepsMissing(Vec<(SignedAxis, f64)>),
}

impl Gap {
    /// Whether redoing rate-table steps (rather than poses) fills it.
    pub fn needs_rate_steps(&self) -> bool {
        matches!(
            self,
            Gap::GyroAxisMissing { .. } | Gap::GyroTwoRates { .. } | Gap::StepsMissing(_)
        )
    }
}

impl std::fmt::Display for Gap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Gap::AccelAxisMissing { axis, pos, neg } => write!(
                f,
                "accelerometer: poses {pos} and {neg} missing: {} are not determined",
                column_params(*axis)
            ),
            Gap::AccelOneSide { axis, have, lack } => write!(
                f,
                "accelerometer: pose {lack} missing: {} rest on pose {have} alone, with no residual to check them",
                column_params(*axis)
            ),
            Gap::PosesMissing(missing) => {
                write!(f, "accelerometer: planned poses missing: {}", list(missing))
            }
            Gap::TooFewPoses(seen) => write!(
                f,
                "accelerometer: poses {} alone do not separate the offsets c_x, c_y, c_z from the scales",
                list(seen)
            ),
            Gap::GyroAxisMissing { axis } => write!(
                f,
                "gyroscope: no rate step turns about the {} axis: {} are not determined",
                AXIS_NAMES[*axis],
                column_params(*axis)
            ),
            Gap::GyroTwoRates { axis } => write!(
                f,
                "gyroscope: the {} axis is seen at only two rates: {} have no residual to check them",
                AXIS_NAMES[*axis],
                column_params(*axis)
            ),
            Gap::StepsMissing(steps) => {
                let names: Vec<String> = steps.iter().map(|(m, r)| format!("{m} {r:+} °/s")).collect();
                write!(f, "gyroscope: planned rate steps missing: {}", names.join(", "))
            }
        }
    }
}

/// Names of the three parameters of column `j`: `k_j` and the `m_ij`.
fn column_params(j: usize) -> String {
    let mut names = vec![PARAM_NAMES[j].to_string()];
    for i in (0..3).filter(|&i| i != j) {
        names.push(format!("m_{}{}", AXIS_NAMES[i], AXIS_NAMES[j]));
    }
    names.join(", ")
}

fn list<T: std::fmt::Display>(items: &[T]) -> String {
    items
        .iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(" ")
}

/// Which accelerometer parameters the static poses among `segments` determine: an axis with
/// neither pose is refused, one with a single pose refused in [`Coverage::Strict`] (else warned
/// about), as are the plan's missing poses; fewer than four distinct poses are always refused.
pub fn accelerometer(segments: &[Segment], plan: &Plan, mode: Coverage) -> CoverageReport {
    let mut rep = CoverageReport::default();
    let seen: BTreeSet<SignedAxis> = segments
        .iter()
        .filter_map(|s| match s.kind {
            SegmentKind::Pose { pose } => Some(pose),
            _ => None,
        })
        .collect();
    let missing: Vec<SignedAxis> = plan
        .accelerometer
        .poses
        .iter()
        .copied()
        .filter(|p| !seen.contains(p))
        .collect();
    for j in 0..3 {
        let (pos, neg) = (SignedAxis::new(j, true), SignedAxis::new(j, false));
        match (seen.contains(&pos), seen.contains(&neg)) {
            (false, false) => rep
                .refusals
                .push(Gap::AccelAxisMissing { axis: j, pos, neg }),
            (true, false) | (false, true) => {
                let (have, lack) = if seen.contains(&pos) {
                    (pos, neg)
                } else {
                    (neg, pos)
                };
                let msg = Gap::AccelOneSide {
                    axis: j,
                    have,
                    lack,
                };
                match mode {
                    Coverage::Strict => rep.refusals.push(msg),
                    Coverage::Partial => rep.warnings.push(msg),
                }
            }
            (true, true) => {}
        }
    }
    if mode == Coverage::Strict && !missing.is_empty() && rep.refusals.is_empty() {
        rep.refusals.push(Gap::PosesMissing(missing));
    }
    // Four points are needed to separate offsets from scales (an affine fit in 3-D).
    if rep.refusals.is_empty() && seen.len() < 4 {
        rep.refusals
            .push(Gap::TooFewPoses(seen.iter().copied().collect()));
    }
    rep
}

/// Empty when the plan has no gyroscope section (only the bias is estimated then).
pub fn gyroscope(segments: &[Segment], plan: &Plan, mode: Coverage) -> CoverageReport {
    let mut rep = CoverageReport::default();
    let Some(gp) = &plan.gyroscope else {
        return rep;
    };
    let steps: Vec<(SignedAxis, f64)> = segments
        .iter()
        .filter_map(|s| match s.kind {
            SegmentKind::Rate { mounting, rate_dps } => Some((mounting, rate_dps)),
            _ => None,
        })
        .collect();
    let has_static = segments.iter().any(|s| s.kind.is_pose());
    let mut missing = Vec::new();
    for &m in &gp.mountings {
        for &r in &gp.rates_dps {
            if !steps.iter().any(|&(sm, sr)| sm == m && sr == r) {
                missing.push((m, r));
            }
        }
    }
    for j in 0..3 {
        let mut levels: Vec<f64> = steps
            .iter()
            .filter(|(m, _)| m.index == j)
            .map(|(m, r)| r * m.sign())
            .collect();
        if has_static {
            levels.push(0.0);
        }
        levels.sort_by(f64::total_cmp);
        levels.dedup();
        let msg = match levels.len() {
            0 | 1 => Some((true, Gap::GyroAxisMissing { axis: j })),
            2 => Some((false, Gap::GyroTwoRates { axis: j })),
            _ => None,
        };
        match msg {
            Some((true, m)) => rep.refusals.push(m),
            Some((false, m)) if mode == Coverage::Strict => rep.refusals.push(m),
            Some((false, m)) => rep.warnings.push(m),
            None => {}
        }
    }
    if !missing.is_empty() {
        let msg = Gap::StepsMissing(missing);
        match mode {
            Coverage::Strict => rep.refusals.push(msg),
            Coverage::Partial => rep.warnings.push(msg),
        }
    }
    rep
}

/// Segments that share a kind: both are used, and the operator is told.
pub fn repeated(segments: &[Segment]) -> Vec<String> {
    let mut out = Vec::new();
    for (a, sa) in segments.iter().enumerate() {
        if let Some(b) = segments[..a].iter().position(|sb| sb.kind == sa.kind) {
            out.push(format!(
                "{} held twice (segments {} and {}): both are used",
                sa.kind.label(),
                b + 1,
                a + 1
            ));
        }
    }
    out
}
