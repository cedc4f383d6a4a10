//! The one rounding of a check's figures, for Results' card and the certificate alike: a
//! limit to two significant digits ("2.0 mg", not "2.0394 mg"), a measured value beside it to
//! at least the limit's digits.

/// Digits that show the 1σ to two significant figures, at most six.
pub fn digits(sigma: f64) -> usize {
    if !(sigma.is_finite() && sigma > 0.0) {
        return 3;
    }
    (1.0 - sigma.abs().log10().floor()).clamp(0.0, 6.0) as usize
}

/// A figure to two significant digits: what a limit set as "0.02 m/s²" or "1°" supports once
/// in mg or mrad ("2.0", "17"), not "2.0394".
pub fn to_two(x: f64) -> String {
    let d = digits(x.abs());
    format!("{x:.d$}")
}

/// A measured figure beside its limit: two significant digits of its own, and at least the
/// limit's, so that a value well within it does not read "0.0".
pub fn against(value: f64, limit: f64, unit: &str) -> String {
    let d = digits(value.abs()).max(digits(limit.abs()));
    format!("{value:.d$} {unit}")
}

/// A signed measured figure beside its limit, as [`against`] counts its digits, and never
/// "-0.000" (a value a rounding below zero): "+0.000".
pub fn signed_against(value: f64, limit: f64) -> String {
    let d = digits(value.abs()).max(digits(limit.abs()));
    let t = format!("{value:+.d$}");
    match t.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => format!("+{rest}"),
        _ => t,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_limit_has_two_digits_and_a_value_at_least_as_many() {
        assert_eq!(to_two(2.0394), "2.0");
        assert_eq!(to_two(17.45), "17");
        assert_eq!(signed_against(0.0123, 2.0394), "+0.012");
        assert_eq!(signed_against(-1e-9, 2.0), "+0.000000");
        assert_eq!(against(1.5, 2.0394, "mg"), "1.5 mg");
    }
}
