//! Signed body axes: the six poses of the accelerometer plan and the gyro mountings.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// One of the six signed body axes (`+x`, `-x`, …).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct SignedAxis {
    /// 0 = x, 1 = y, 2 = z.
    pub index: usize,
    /// `true` for the axis itself (`+x`), `false` for its opposite (`-x`).
    pub positive: bool,
}

/// The axes' letters by index (0 = x, 1 = y, 2 = z), as printed in `+x` and in the figures.
pub const AXIS_NAMES: [&str; 3] = ["x", "y", "z"];

impl SignedAxis {
    /// The six signed axes in the order `+x -x +y -y +z -z`: the six poses of the standard
    /// accelerometer plan (method.md §3.1).
    pub const ALL: [SignedAxis; 6] = [
        SignedAxis::new(0, true),
        SignedAxis::new(0, false),
        SignedAxis::new(1, true),
        SignedAxis::new(1, false),
        SignedAxis::new(2, true),
        SignedAxis::new(2, false),
    ];

    /// The axis `index` (0 = x, 1 = y, 2 = z; not checked, and anything above 2 panics when the
    /// axis is printed or turned into a vector), pointing along it when `positive`.
    pub const fn new(index: usize, positive: bool) -> Self {
        SignedAxis { index, positive }
    }

    /// `+1.0` for a positive axis, `−1.0` for a negative one.
    pub fn sign(self) -> f64 {
        if self.positive {
            1.0
        } else {
            -1.0
        }
    }

    /// Unit vector of this axis in the body frame.
    pub fn unit(self) -> Vector3<f64> {
        let mut v = Vector3::zeros();
        v[self.index] = self.sign();
        v
    }

    /// The same axis pointing the other way (`+x` ↔ `-x`): the pose upside down.
    pub fn opposite(self) -> Self {
        SignedAxis::new(self.index, !self.positive)
    }

    /// The signed axis nearest to `v`, and the angle between them in radians.
    /// `None` for a zero or non-finite vector.
    pub fn nearest(v: &Vector3<f64>) -> Option<(SignedAxis, f64)> {
        let norm = v.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return None;
        }
        let index = v.iamax();
        let axis = SignedAxis::new(index, v[index] > 0.0);
        let cos = (v[index].abs() / norm).clamp(-1.0, 1.0);
        Some((axis, cos.acos()))
    }
}

impl fmt::Display for SignedAxis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let sign = if self.positive { '+' } else { '-' };
        write!(f, "{sign}{}", AXIS_NAMES[self.index])
    }
}

impl FromStr for SignedAxis {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let t = s.trim().to_ascii_lowercase();
        // Accept the typographic minus that plans copied from documents carry.
        let t = t.replace('\u{2212}', "-");
        let (positive, rest) = match t.as_bytes().first() {
            Some(b'+') => (true, &t[1..]),
            Some(b'-') => (false, &t[1..]),
            _ => (true, t.as_str()),
        };
        let index = match rest {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => {
                return Err(format!(
                    "'{s}' is not an axis: expected one of +x -x +y -y +z -z"
                ))
            }
        };
        Ok(SignedAxis::new(index, positive))
    }
}

impl TryFrom<String> for SignedAxis {
    type Error = String;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

impl From<SignedAxis> for String {
    fn from(a: SignedAxis) -> String {
        a.to_string()
    }
}

impl schemars::JsonSchema for SignedAxis {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "SignedAxis".into()
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "type": "string",
            "description": "A signed body axis.",
            "enum": ["+x", "-x", "+y", "-y", "+z", "-z"]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_prints_every_axis() {
        for a in SignedAxis::ALL {
            assert_eq!(a.to_string().parse::<SignedAxis>().unwrap(), a);
        }
        assert_eq!(
            "−z".parse::<SignedAxis>().unwrap(),
            SignedAxis::new(2, false)
        );
        assert!("+w".parse::<SignedAxis>().is_err());
    }

    #[test]
    fn nearest_axis_and_angle() {
        let (a, ang) = SignedAxis::nearest(&Vector3::new(0.1, -1.0, 0.0)).unwrap();
        assert_eq!(a, SignedAxis::new(1, false));
        assert!((ang - 0.1f64.atan()).abs() < 1e-12);
        assert!(SignedAxis::nearest(&Vector3::zeros()).is_none());
    }
}
