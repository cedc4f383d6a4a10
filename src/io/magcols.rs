//! The magnetometer's `mx,my,mz` columns of a recording's line: where they are and
//! their values, for the recording reader and the mag-only reader alike.

use nalgebra::Vector3;

/// A reading beyond this, µT, is not the Earth's field through any magnetometer (a typo or the
/// wrong unit): it reads as no field (a mag-only recording skips its line).
pub const MAX_MAG_UT: f64 = 1.0e5;

/// Where `mx,my,mz` sit in a header's names (trimmed, lower-case), when all three are there.
pub fn mag_columns(names: &[String]) -> Option<[usize; 3]> {
    let find = |n: &str| names.iter().position(|x| x == n);
    Some([find("mx")?, find("my")?, find("mz")?])
}

/// The three fields of `cols` into `out` (µT), NaN where a field is empty or not a number.
pub fn parse_mag(parts: &[&[u8]], cols: Option<[usize; 3]>, out: &mut [f64]) {
    for (k, slot) in out.iter_mut().enumerate() {
        *slot = cols
            .and_then(|c| parts.get(c[k]))
            .and_then(|f| fast_float2::parse::<f64, _>(f.trim_ascii()).ok())
            .filter(|v| v.is_finite() && v.abs() <= MAX_MAG_UT)
            .unwrap_or(f64::NAN);
    }
}

/// A field from three parsed values, `None` unless all three are numbers.
pub fn mag_of(v: &[f64]) -> Option<Vector3<f64>> {
    (v.len() == 3 && v.iter().all(|x| x.is_finite())).then(|| Vector3::new(v[0], v[1], v[2]))
}
