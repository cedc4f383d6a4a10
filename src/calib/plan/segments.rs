//! Segments: parts of a recording with a known reference (method.md §3.3).

use crate::calib::core::axis::SignedAxis;
use crate::calib::core::model::Triad;
use crate::calib::core::samples::Sample;
use crate::calib::plan::Plan;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// What a segment is, and so its reference: a static pose or a rate-table step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "lowercase")]
// `schemars(description = "")`: these docs stay out of the calibration file's schema (see
// the note on `Plan`).
#[schemars(description = "")]
pub enum SegmentKind {
    /// Static, with this axis pointing up.
    Pose {
        /// The axis pointing up.
        #[schemars(description = "")]
        pose: SignedAxis,
    },
    /// On the rate table, this axis up along the spin axis, turning at `rate_dps`
    /// (positive counter-clockwise seen from above).
    Rate {
        /// The axis up along the table's spin axis.
        #[schemars(description = "")]
        mounting: SignedAxis,
        /// The table's rate, °/s, positive counter-clockwise seen from above.
        #[schemars(description = "")]
        rate_dps: f64,
    },
}

impl SegmentKind {
    /// The axis that points up.
    pub fn up(&self) -> SignedAxis {
        match *self {
            SegmentKind::Pose { pose } => pose,
            SegmentKind::Rate { mounting, .. } => mounting,
        }
    }

    /// The kind as the operator reads it: `pose +x`, `rate +z -100 °/s` (at most three decimals).
    pub fn label(&self) -> String {
        match *self {
            SegmentKind::Pose { pose } => format!("pose {pose}"),
            SegmentKind::Rate { mounting, rate_dps } => {
                format!("rate {mounting} {} °/s", rate_text(rate_dps))
            }
        }
    }

    /// Whether it is a static pose (not a rate step).
    pub fn is_pose(&self) -> bool {
        matches!(self, SegmentKind::Pose { .. })
    }
}

/// Everything a plan asks for, as segment kinds: its poses, then each mounting at each rate.
pub fn planned(plan: &Plan) -> Vec<SegmentKind> {
    let mut out: Vec<SegmentKind> = plan
        .accelerometer
        .poses
        .iter()
        .map(|&pose| SegmentKind::Pose { pose })
        .collect();
    if let Some(g) = &plan.gyroscope {
        for &mounting in &g.mountings {
            out.extend(
                g.rates_dps
                    .iter()
                    .map(|&rate_dps| SegmentKind::Rate { mounting, rate_dps }),
            );
        }
    }
    out
}

/// A rate for people: signed, at most three decimals (a planned −100 stays "-100"; a hand turn's
/// mean rate of −114.130030… reads "-114.13").
fn rate_text(rate_dps: f64) -> String {
    let t = format!("{rate_dps:+.3}");
    let t = t.trim_end_matches('0').trim_end_matches('.');
    t.to_string()
}

/// A used interval of a recording: samples `start..end` (end exclusive).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Segment {
    /// What the segment is (its reference).
    #[schemars(description = "")]
    #[serde(flatten)]
    pub kind: SegmentKind,
    /// First sample, an index into the recording.
    #[schemars(description = "")]
    pub start: usize,
    /// One past the last sample.
    #[schemars(description = "")]
    pub end: usize,
}

impl Segment {
    /// Number of samples, `end − start` (0 when `end ≤ start`).
    pub fn len(&self) -> usize {
        self.end.saturating_sub(self.start)
    }

    /// Whether the segment holds no sample.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// What a perfect triad reads in this segment (method.md §3.1, §3.2).
    pub fn reference(&self, triad: Triad, plan: &Plan) -> Vector3<f64> {
        let up = self.kind.up().unit();
        match (triad, self.kind) {
            (Triad::Accelerometer, _) => up * plan.gravity(),
            (Triad::Gyroscope, SegmentKind::Pose { .. }) => up * plan.earth_rate_vertical(),
            (Triad::Gyroscope, SegmentKind::Rate { rate_dps, .. }) => {
                up * (rate_dps.to_radians() + plan.earth_rate_vertical())
            }
        }
    }

    /// Whether this segment carries information on `triad` under the estimator's rules: the
    /// accelerometer uses static poses only (a rate step adds centripetal terms when the unit is
    /// off the axis); the gyroscope uses both.
    pub fn used_for(&self, triad: Triad) -> bool {
        match triad {
            Triad::Accelerometer => self.kind.is_pose(),
            Triad::Gyroscope => true,
        }
    }
}

/// Sufficient statistics of one triad over one segment: count, mean and scatter
/// `Σ (u − ū)(u − ū)ᵀ`. Batch least squares and most quality figures need nothing else.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentStats {
    /// Number of readings.
    pub n: usize,
    /// Their mean `ū` on the raw axes, reading units (m/s² or rad/s); zero when there is none.
    pub mean: Vector3<f64>,
    /// `Σ (u − ū)(u − ū)ᵀ`, (reading units)²: symmetric, rows and columns the raw axes.
    pub scatter: Matrix3<f64>,
}

impl SegmentStats {
    /// One pass over the readings, shifted by the first one so the sums stay small.
    pub fn of(samples: &[Sample], triad: Triad) -> SegmentStats {
        let Some(first) = samples.first() else {
            return SegmentStats::empty();
        };
        let mut acc = Sums::new(first.reading(triad));
        for s in samples {
            acc.add(s.reading(triad));
        }
        acc.stats(samples.len())
    }

    /// The accelerometer's and the gyroscope's statistics in one pass: on a long session the
    /// passes are memory-bound, so reading each sample once for both halves the time.
    pub fn both(samples: &[Sample]) -> [SegmentStats; 2] {
        let Some(first) = samples.first() else {
            return [SegmentStats::empty(); 2];
        };
        let (mut acc, mut gyr) = (Sums::new(first.accel), Sums::new(first.gyro));
        for s in samples {
            acc.add(s.accel);
            gyr.add(s.gyro);
        }
        [acc.stats(samples.len()), gyr.stats(samples.len())]
    }

    fn empty() -> SegmentStats {
        SegmentStats {
            n: 0,
            mean: Vector3::zeros(),
            scatter: Matrix3::zeros(),
        }
    }

    /// Per-axis standard deviation of the readings.
    pub fn std(&self) -> Vector3<f64> {
        let d = if self.n > 1 { (self.n - 1) as f64 } else { 1.0 };
        self.scatter.diagonal().map(|v| (v.max(0.0) / d).sqrt())
    }
}

/// The running sums behind [`SegmentStats`], about a shift (the first reading).
struct Sums {
    shift: Vector3<f64>,
    sum: [f64; 3],
    sq: [f64; 6],
}

impl Sums {
    fn new(shift: Vector3<f64>) -> Sums {
        Sums {
            shift,
            sum: [0.0; 3],
            sq: [0.0; 6],
        }
    }

    fn add(&mut self, r: Vector3<f64>) {
        let d = r - self.shift;
        self.sum[0] += d.x;
        self.sum[1] += d.y;
        self.sum[2] += d.z;
        self.sq[0] += d.x * d.x;
        self.sq[1] += d.x * d.y;
        self.sq[2] += d.x * d.z;
        self.sq[3] += d.y * d.y;
        self.sq[4] += d.y * d.z;
        self.sq[5] += d.z * d.z;
    }

    fn stats(&self, count: usize) -> SegmentStats {
        let (sum, sq) = (&self.sum, &self.sq);
        let n = count as f64;
        let dm = Vector3::new(sum[0], sum[1], sum[2]) / n;
        let raw = Matrix3::new(
            sq[0], sq[1], sq[2], sq[1], sq[3], sq[4], sq[2], sq[4], sq[5],
        );
        SegmentStats {
            n: count,
            mean: self.shift + dm,
            scatter: raw - dm * dm.transpose() * n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_labels_are_short_and_keep_their_sign() {
        let label = |r: f64| {
            SegmentKind::Rate {
                mounting: "+x".parse().unwrap(),
                rate_dps: r,
            }
            .label()
        };
        assert_eq!(label(-100.0), "rate +x -100 °/s");
        assert_eq!(label(50.0), "rate +x +50 °/s");
        assert_eq!(label(-114.13003095975232), "rate +x -114.13 °/s");
        assert_eq!(label(0.5), "rate +x +0.5 °/s");
    }

    fn sample(a: [f64; 3]) -> Sample {
        Sample {
            t_s: 0.0,
            accel: Vector3::from(a),
            gyro: Vector3::zeros(),
        }
    }

    #[test]
    fn stats_match_two_pass_definition() {
        let s: Vec<Sample> = (0..7)
            .map(|i| {
                let x = i as f64;
                sample([9.8 + 0.01 * x, -0.02 * x * x, 1e-3 * (x - 3.0)])
            })
            .collect();
        let st = SegmentStats::of(&s, Triad::Accelerometer);
        let mean: Vector3<f64> = s.iter().map(|x| x.accel).sum::<Vector3<f64>>() / 7.0;
        let scatter: Matrix3<f64> = s
            .iter()
            .map(|x| (x.accel - mean) * (x.accel - mean).transpose())
            .sum();
        assert!((st.mean - mean).norm() < 1e-14);
        assert!((st.scatter - scatter).norm() < 1e-13);
    }

    #[test]
    fn references_follow_method_tables() {
        let plan = Plan::seed();
        let g = plan.gravity();
        let seg = Segment {
            kind: SegmentKind::Pose {
                pose: "-y".parse().unwrap(),
            },
            start: 0,
            end: 1,
        };
        assert_eq!(
            seg.reference(Triad::Accelerometer, &plan),
            Vector3::new(0.0, -g, 0.0)
        );
        assert_eq!(seg.reference(Triad::Gyroscope, &plan), Vector3::zeros());
        let rate = Segment {
            kind: SegmentKind::Rate {
                mounting: "+z".parse().unwrap(),
                rate_dps: -100.0,
            },
            start: 0,
            end: 1,
        };
        let w = rate.reference(Triad::Gyroscope, &plan);
        assert!((w - Vector3::new(0.0, 0.0, -100f64.to_radians())).norm() < 1e-15);
    }
}
