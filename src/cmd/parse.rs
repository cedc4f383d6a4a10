//! The command line's value parsers: a number within its range, or a sentence saying which
//! range it must be in (clap shows it with the option's name). A leaf: it imports no command.

/// The most characters of a refused value a message quotes.
const SHOWN_CHARS: usize = 40;

/// Why a value given on the command line is refused (clap prints it after the option's name).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ValueError {
    /// Not a number at all.
    #[error("'{}' is not a number", shown(.0))]
    NotANumber(String),
    /// A number outside its range, or not finite.
    #[error("{value} is outside {lo} to {hi} {unit}")]
    OutOfRange {
        /// The number given.
        value: f64,
        /// The smallest accepted.
        lo: f64,
        /// The largest accepted.
        hi: f64,
        /// What the range is in: a unit, and what it is ("m/s² (local gravity on the Earth)").
        unit: &'static str,
    },
    /// A rate of zero or below.
    #[error("a rate must be positive")]
    NotPositive(f64),
    /// A per-axis scale (`--accel-scale`, `--gyro-scale`) that is not numbers between commas.
    #[error("scale '{0}': expected three numbers x,y,z")]
    ScaleNotNumbers(String),
    /// A per-axis scale of another count than three, or with one not finite and positive.
    #[error("scale '{0}': expected three positive numbers x,y,z")]
    ScaleNotThree(String),
    /// `--since` that is neither a date nor an RFC 3339 time.
    #[error("'{}' is not a date (YYYY-MM-DD) or an RFC 3339 time", shown(.0.trim()))]
    NotADate(String),
}

/// What a message shows of a value: its first [`SHOWN_CHARS`] characters, escaped.
fn shown(s: &str) -> String {
    let first: String = s.chars().take(SHOWN_CHARS).collect();
    first.escape_debug().to_string()
}

/// A number within `[lo, hi]` (finite) in `unit`, or why not.
pub fn number_in(s: &str, lo: f64, hi: f64, unit: &'static str) -> Result<f64, ValueError> {
    let value: f64 = s
        .trim()
        .parse()
        .map_err(|_| ValueError::NotANumber(s.to_string()))?;
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(value)
    } else {
        Err(ValueError::OutOfRange {
            value,
            lo,
            hi,
            unit,
        })
    }
}

/// A sample rate, Hz: 0.001 to 100 000.
pub(super) fn rate_hz(s: &str) -> Result<f64, ValueError> {
    number_in(s, 1e-3, 100_000.0, "Hz").and_then(|v| {
        if v > 0.0 {
            Ok(v)
        } else {
            Err(ValueError::NotPositive(v))
        }
    })
}

/// A replay or simulation speed, × real time: 0.001 to 1000.
pub(super) fn speed(s: &str) -> Result<f64, ValueError> {
    number_in(s, 1e-3, 1000.0, "× real time")
}

/// A duration, seconds: 1 ns to 10⁷ s (about four months).
pub(super) fn positive(s: &str) -> Result<f64, ValueError> {
    number_in(s, 1e-9, 1e7, "seconds")
}

/// A wait, seconds: 0 to an hour.
pub(super) fn wait_s(s: &str) -> Result<f64, ValueError> {
    number_in(s, 0.0, 3600.0, "seconds")
}

/// A tilt, degrees: 0 to 45.
pub(super) fn tilt_deg(s: &str) -> Result<f64, ValueError> {
    number_in(s, 0.0, 45.0, "degrees")
}

/// A turn, degrees, signed: at most ten turns either way.
pub(super) fn turn_deg(s: &str) -> Result<f64, ValueError> {
    number_in(s, -3600.0, 3600.0, "degrees")
}

/// Gravity on the Earth's surface is 9.78–9.83 m/s²; a value outside 9.7–9.9 is a typo or
/// another unit (1 for g), and would silently skew every scale factor.
pub(super) fn gravity(s: &str) -> Result<f64, ValueError> {
    number_in(s, 9.7, 9.9, "m/s² (local gravity on the Earth)")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_checked_with_their_range() {
        assert_eq!(gravity("9.81"), Ok(9.81));
        let e = gravity("-1").unwrap_err();
        assert!(
            matches!(
                e,
                ValueError::OutOfRange {
                    value: -1.0,
                    lo: 9.7,
                    hi: 9.9,
                    ..
                }
            ),
            "{e}"
        );
        // The words a user reads (after clap's "invalid value '-1' for '--gravity <G>': ").
        assert_eq!(
            e.to_string(),
            "-1 is outside 9.7 to 9.9 m/s² (local gravity on the Earth)"
        );
        assert!(matches!(gravity("nan"), Err(ValueError::OutOfRange { .. })));
        assert!(matches!(
            rate_hz("1e9"),
            Err(ValueError::OutOfRange { hi: 100_000.0, .. })
        ));
        assert!(rate_hz("0").is_err());
        assert!(positive("inf").is_err());
        let e = speed("abc\u{1b}").unwrap_err();
        assert_eq!(e, ValueError::NotANumber("abc\u{1b}".into()));
        assert_eq!(e.to_string(), "'abc\\u{1b}' is not a number");
    }
}
