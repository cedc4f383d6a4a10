//! MotionCal's four figures of a magnetometer calibration (Paul Stoffregen's MotionCal, its
//! `quality.c`; thresholds as MotionCal judges them), computed here on the corrected samples:
//!
//! - **gaps**: the unit sphere in 100 regions of equal area (a polar cap of one region above
//!   78.52° of latitude, 15 regions between 42.84° and 78.52°, 34 between the equator and 42.84°,
//!   the same in the south); each region adds 1 with no sample, 0.2 with one, 0.01 with two and
//!   nothing with three or more: a percentage of the sphere not covered.
//! - **magnitude variance**: the standard deviation of the corrected norm over its mean, %.
//! - **wobble**: the mean over the occupied regions of (the region's mean point − the region's
//!   centre on a sphere of the mean radius), as a fraction of that radius, %: what a centre left
//!   off makes.
//! - **fit error**: the rms of the norm's residual against the fitted field over the field, %
//!   (Freescale's fit error `√(Σ(|x|² − F²)²/n)/(2F²)` to first order).
//!
//! MotionCal computes them over its buffer of at most 650 points; memscal over every sample the
//! fit used, which gives the same figures on a well-covered sphere.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// MotionCal's threshold of the gaps figure, %.
pub const GAPS_MAX_PCT: f64 = 15.0;
/// MotionCal's threshold of the magnitude variance, %.
pub const VARIANCE_MAX_PCT: f64 = 4.5;
/// MotionCal's threshold of the wobble, %.
pub const WOBBLE_MAX_PCT: f64 = 4.0;
/// MotionCal's threshold of the fit error, %.
pub const FIT_ERROR_MAX_PCT: f64 = 5.0;

/// Latitude of the polar caps' edge, radians (78.52°).
const CAP_LAT: f64 = 1.37046;
/// Latitude between the temperate and tropical bands, radians (42.84°).
const BAND_LAT: f64 = 0.74776;
/// The mean latitudes of the temperate and tropical bands' centres, radians.
const TEMPERATE_MID: f64 = 1.05911;
const TROPIC_MID: f64 = 0.37388;

/// MotionCal's four figures, each in %.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema, Default)]
pub struct MotionCalFigures {
    /// The sphere's surface not covered, % (MotionCal: < 15 %).
    pub gaps_pct: f64,
    /// The corrected norm's standard deviation over its mean, % (< 4.5 %).
    pub variance_pct: f64,
    /// The regions' mean offset from a centred sphere over its radius, % (< 4 %).
    pub wobble_pct: f64,
    /// The norm's rms residual over the field, % (< 5 %).
    pub fit_error_pct: f64,
}

impl MotionCalFigures {
    /// Each figure that breaks MotionCal's threshold, said.
    pub fn breaks(&self) -> Vec<String> {
        [
            (
                "gaps",
                self.gaps_pct,
                GAPS_MAX_PCT,
                "turn the unit through the attitudes not yet covered",
            ),
            (
                "magnitude variance",
                self.variance_pct,
                VARIANCE_MAX_PCT,
                "a field that changed during the session, or iron near",
            ),
            (
                "wobble",
                self.wobble_pct,
                WOBBLE_MAX_PCT,
                "too few attitudes on one side",
            ),
            (
                "fit error",
                self.fit_error_pct,
                FIT_ERROR_MAX_PCT,
                "the points are not on an ellipsoid",
            ),
        ]
        .into_iter()
        .filter(|(_, v, max, _)| v.is_nan() || *v >= *max)
        .map(|(name, v, max, why)| {
            format!("MotionCal's {name} is {v:.1} % (its limit {max} %): {why}")
        })
        .collect()
    }
}

/// The number of MotionCal's regions of the sphere.
pub const REGIONS: usize = 100;

/// The region (0 to [`REGIONS`] − 1) of a direction: 0 the north cap, 1–15 the northern
/// temperate band, 16–49 and 50–83 the tropical bands north and south, 84–98 the southern
/// temperate band, 99 the south cap.
pub fn region(v: &Vector3<f64>) -> usize {
    let lon = v.y.atan2(v.x) + std::f64::consts::PI;
    let lat = std::f64::consts::FRAC_PI_2 - (v.x.hypot(v.y)).atan2(v.z);
    let slot = |n: f64| ((lon * n / std::f64::consts::TAU).floor()).clamp(0.0, n - 1.0) as usize;
    if lat > CAP_LAT {
        0
    } else if lat < -CAP_LAT {
        99
    } else if lat > BAND_LAT {
        1 + slot(15.0)
    } else if lat < -BAND_LAT {
        84 + slot(15.0)
    } else if lat >= 0.0 {
        16 + slot(34.0)
    } else {
        50 + slot(34.0)
    }
}

/// The centre of region `k` on the unit sphere.
pub fn centre(k: usize) -> Vector3<f64> {
    let at = |lat: f64, i: usize, n: f64| {
        // Region longitudes start at −π (atan2 + π = 0).
        let lon = (i as f64 + 0.5) * std::f64::consts::TAU / n - std::f64::consts::PI;
        Vector3::new(lon.cos() * lat.cos(), lon.sin() * lat.cos(), lat.sin())
    };
    match k {
        0 => Vector3::z(),
        99 => -Vector3::z(),
        1..=15 => at(TEMPERATE_MID, k - 1, 15.0),
        16..=49 => at(TROPIC_MID, k - 16, 34.0),
        50..=83 => at(-TROPIC_MID, k - 50, 34.0),
        _ => at(-TEMPERATE_MID, k - 84, 15.0),
    }
}

/// MotionCal's gaps figure of the samples counted in each region (`count[k]` in region `k`),
/// %: 1 for a region with no sample, 0.2 with one, 0.01 with two, nothing with three or more.
pub fn gaps_pct(count: &[usize]) -> f64 {
    count
        .iter()
        .map(|&c| match c {
            0 => 1.0,
            1 => 0.2,
            2 => 0.01,
            _ => 0.0,
        })
        .sum()
}

/// The four figures of corrected samples against the fitted field `field` (µT).
pub fn figures(corrected: &[Vector3<f64>], field: f64) -> MotionCalFigures {
    if corrected.is_empty() {
        return MotionCalFigures {
            gaps_pct: 100.0,
            variance_pct: 100.0,
            wobble_pct: 100.0,
            fit_error_pct: 100.0,
        };
    }
    let n = corrected.len() as f64;
    let mut count = [0usize; 100];
    let mut sum = [Vector3::zeros(); 100];
    for v in corrected {
        let k = region(v);
        count[k] += 1;
        sum[k] += v;
    }
    let gaps = gaps_pct(&count);
    let norms: Vec<f64> = corrected.iter().map(|v| v.norm()).collect();
    let mean = norms.iter().sum::<f64>() / n;
    let var = norms.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
    let (off, occupied) = (0..100)
        .filter(|&k| count[k] > 0)
        .fold((Vector3::zeros(), 0usize), |(o, m), k| {
            (o + sum[k] / count[k] as f64 - centre(k) * mean, m + 1)
        });
    let fit = (norms.iter().map(|x| (x - field).powi(2)).sum::<f64>() / n).sqrt();
    MotionCalFigures {
        gaps_pct: gaps,
        variance_pct: 100.0 * var.sqrt() / mean,
        wobble_pct: 100.0 * (off / occupied.max(1) as f64).norm() / mean,
        fit_error_pct: 100.0 * fit / field,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points spread evenly over a sphere of radius `r` centred at `c` (a Fibonacci lattice).
    fn sphere(n: usize, r: f64, c: Vector3<f64>) -> Vec<Vector3<f64>> {
        (0..n)
            .map(|k| {
                let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
                let th = k as f64 * 2.399_963_229_728_653;
                let s = (1.0 - z * z).sqrt();
                c + Vector3::new(s * th.cos(), s * th.sin(), z) * r
            })
            .collect()
    }

    #[test]
    fn every_region_centre_lies_in_its_region() {
        for k in 0..100 {
            assert_eq!(region(&centre(k)), k);
        }
    }

    #[test]
    fn a_covered_centred_sphere_passes_and_an_offset_one_wobbles() {
        let f = figures(&sphere(5000, 48.0, Vector3::zeros()), 48.0);
        assert_eq!(f.gaps_pct, 0.0);
        assert!(f.variance_pct < 1e-9 && f.fit_error_pct < 1e-9, "{f:?}");
        assert!(f.wobble_pct < 1.0, "{f:?}");
        // Half the sphere only: half its regions empty.
        let half: Vec<_> = sphere(5000, 48.0, Vector3::zeros())
            .into_iter()
            .filter(|v| v.z > 0.0)
            .collect();
        assert!((figures(&half, 48.0).gaps_pct - 50.0).abs() < 1.0);
        // A centre 4.8 µT off (10 % of the radius) shows as about 10 % wobble.
        let off = figures(&sphere(5000, 48.0, Vector3::new(4.8, 0.0, 0.0)), 48.0);
        // MotionCal's regions are by direction from the origin, so their means follow the offset
        // part way: a tenth of the radius reads a few per cent.
        assert!(
            off.wobble_pct > 2.5 && off.wobble_pct > 10.0 * f.wobble_pct,
            "{off:?} {f:?}"
        );
    }
}
