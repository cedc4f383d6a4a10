//! The command line's value parsers: a number within its range, or a sentence saying which
//! range it must be in (clap shows it with the option's name). A leaf: it imports no command.

/// A number within `[lo, hi]` (finite), or a sentence saying which range it must be in.
pub fn number_in(s: &str, lo: f64, hi: f64, what: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| {
        let shown: String = s.chars().take(40).collect();
        format!("'{}' is not a number", shown.escape_debug())
    })?;
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v} is outside {lo} to {hi} {what}"))
    }
}

pub(super) fn rate_hz(s: &str) -> Result<f64, String> {
    number_in(s, 1e-3, 100_000.0, "Hz").and_then(|v| {
        if v > 0.0 {
            Ok(v)
        } else {
            Err("a rate must be positive".into())
        }
    })
}

pub(super) fn speed(s: &str) -> Result<f64, String> {
    number_in(s, 1e-3, 1000.0, "× real time")
}

pub(super) fn positive(s: &str) -> Result<f64, String> {
    number_in(s, 1e-9, 1e7, "seconds")
}

pub(super) fn wait_s(s: &str) -> Result<f64, String> {
    number_in(s, 0.0, 3600.0, "seconds")
}

pub(super) fn tilt_deg(s: &str) -> Result<f64, String> {
    number_in(s, 0.0, 45.0, "degrees")
}

pub(super) fn turn_deg(s: &str) -> Result<f64, String> {
    number_in(s, -3600.0, 3600.0, "degrees")
}

/// Gravity on the Earth's surface is 9.78–9.83 m/s²; a value outside 9.7–9.9 is a typo or
/// another unit (1 for g), and would silently skew every scale factor.
pub(super) fn gravity(s: &str) -> Result<f64, String> {
    number_in(s, 9.7, 9.9, "m/s² (local gravity on the Earth)")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_checked_with_their_range() {
        assert_eq!(gravity("9.81"), Ok(9.81));
        assert!(gravity("-1").unwrap_err().contains("9.7 to 9.9"));
        assert!(gravity("nan").unwrap_err().contains("outside"));
        assert!(rate_hz("1e9").unwrap_err().contains("100000"));
        assert!(rate_hz("0").is_err());
        assert!(positive("inf").is_err());
        assert!(speed("abc").unwrap_err().contains("not a number"));
    }
}
