//! A magnetometer at its full scale: a field stronger than the chip's range (or a hard iron that
//! pushes an axis there) reads the range's end, whatever the field is. Like the gyroscope's clip
//! runs ([`crate::calib::free::gyro::clip_runs`]), a level is found where a channel sits at its
//! extreme; unlike the gyroscope, a hand-held magnetometer reaches it slowly, so the sign is not a
//! step into the level but a flat top of the cloud: many samples at the one value while the two
//! other axes move over a good part of their span (a still hold at the extreme moves neither).
//! The clipped samples are left out of the fit; [`super::fit`] then checks that what is left
//! determines the correction and that the correction reaches past each level (else the readings
//! contradict it), and refuses otherwise.

use nalgebra::Vector3;

/// A level holds at least this fraction of the samples (and [`MIN_AT_LEVEL`])…
pub const MIN_FRACTION: f64 = 0.005;
/// …and at least this many.
pub const MIN_AT_LEVEL: usize = 10;
/// Samples within this fraction of the axis's span of its extreme are at the level.
pub const BAND: f64 = 1e-3;
/// The samples at a level span at least this fraction of another axis's span (a flat top, not
/// a still hold).
pub const MIN_SPREAD: f64 = 0.2;

/// One channel's full-scale level.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipLevel {
    /// 0, 1, 2 for x, y, z.
    pub axis: usize,
    /// The value it sits at, in the readings' unit.
    pub level: f64,
    /// The top of the range (else the bottom).
    pub high: bool,
    /// Samples at it.
    pub samples: usize,
}

impl ClipLevel {
    /// The axis's name.
    pub fn axis_name(&self) -> char {
        ['x', 'y', 'z'][self.axis]
    }

    fn band(&self, span: f64) -> f64 {
        (BAND * span).max(1e-9 * self.level.abs().max(1.0))
    }
}

fn span(raw: &[Vector3<f64>], axis: usize) -> (f64, f64) {
    raw.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
            (l.min(x[axis]), h.max(x[axis]))
        })
}

/// The full-scale levels of `raw` (readings in time order): flat tops of the cloud.
pub fn levels(raw: &[Vector3<f64>]) -> Vec<ClipLevel> {
    let spans: Vec<(f64, f64)> = (0..3).map(|a| span(raw, a)).collect();
    let need = MIN_AT_LEVEL.max((MIN_FRACTION * raw.len() as f64).ceil() as usize);
    let mut out = Vec::new();
    for axis in 0..3 {
        let (lo, hi) = spans[axis];
        let width = hi - lo;
        if !(width.is_finite() && width > 0.0) {
            continue;
        }
        for (level, high) in [(lo, false), (hi, true)] {
            let mut c = ClipLevel {
                axis,
                level,
                high,
                samples: 0,
            };
            let band = c.band(width);
            let at: Vec<&Vector3<f64>> = raw
                .iter()
                .filter(|x| (x[axis] - level).abs() <= band)
                .collect();
            if at.len() < need {
                continue;
            }
            // A flat top: the other axes move over a good part of their own span.
            let spread = (0..3).filter(|&o| o != axis).any(|o| {
                let (l, h) = at
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
                        (l.min(x[o]), h.max(x[o]))
                    });
                h - l >= MIN_SPREAD * (spans[o].1 - spans[o].0)
            });
            if spread {
                c.samples = at.len();
                out.push(c);
            }
        }
    }
    out
}

/// Whether `x` sits at one of `levels` (its span per axis from `raw`).
pub fn mask(raw: &[Vector3<f64>], levels: &[ClipLevel]) -> Vec<bool> {
    let widths: Vec<f64> = (0..3)
        .map(|a| {
            let (l, h) = span(raw, a);
            h - l
        })
        .collect();
    raw.iter()
        .map(|x| {
            levels
                .iter()
                .any(|c| (x[c.axis] - c.level).abs() <= c.band(widths[c.axis]))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn sphere(n: usize, seed: u64, centre: Vector3<f64>, r: f64) -> Vec<Vector3<f64>> {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let v = Vector3::from_fn(|_, _| rng.sample::<f64, _>(rand_distr::StandardNormal));
                let noise = Vector3::from_fn(|_, _| {
                    0.15 * rng.sample::<f64, _>(rand_distr::StandardNormal)
                });
                centre + v.normalize() * r + noise
            })
            .collect()
    }

    #[test]
    fn a_clipped_top_is_found_and_a_whole_cloud_has_none() {
        let whole = sphere(5000, 1, Vector3::new(10.0, -5.0, 2.0), 48.0);
        assert!(levels(&whole).is_empty(), "{:?}", levels(&whole));
        // A still hold at the extreme of x: 300 samples at one place, x at its largest.
        let mut held = whole.clone();
        held.extend(std::iter::repeat_n(Vector3::new(58.5, -5.0, 2.0), 300));
        assert!(levels(&held).is_empty(), "{:?}", levels(&held));
        let clipped: Vec<Vector3<f64>> = whole
            .iter()
            .map(|x| x.map(|v| v.clamp(-30.0, 30.0)))
            .collect();
        let found = levels(&clipped);
        let names: Vec<(usize, bool)> = found.iter().map(|c| (c.axis, c.high)).collect();
        // x spans −38…58, y −53…43, z −46…50: every axis passes ±30 on both sides.
        for want in [
            (0, true),
            (0, false),
            (1, true),
            (1, false),
            (2, true),
            (2, false),
        ] {
            assert!(names.contains(&want), "{want:?} not in {found:?}");
        }
        let m = mask(&clipped, &found);
        // Every clamped sample is at a level; besides them only those within the band of one.
        let truth: Vec<bool> = whole.iter().map(|x| x.amax() >= 30.0).collect();
        assert!(truth.iter().zip(&m).all(|(t, got)| !t || *got));
        let extra = truth
            .iter()
            .zip(&m)
            .filter(|(t, got)| !**t && **got)
            .count();
        assert!(
            extra < whole.len() / 100,
            "{extra} samples off the levels marked"
        );
    }
}
