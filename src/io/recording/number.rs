//! The numbers of a recording read at the speed of their shape: `-?digits(.digits)?` with an
//! optional `e-?digits`, as memscal writes them (ryu's shortest round trip) and as devices and
//! spreadsheets do. The digits go straight into one integer `w` and the point into one power of
//! ten `p`, so the value is `w / 10^p`; that quotient is rounded correctly (to the same `f64` as
//! any correct parser gives):
//!
//! - exactly, by one IEEE division, when `w < 2^53` and `p ≤ 22` (both operands exact: Clinger's
//!   fast path);
//! - else from that division's neighbour within an ulp, checked against the exact quotient in
//!   128-bit integers (the candidate's midpoints with its neighbours, ties to even), for the
//!   17-digit numbers a simulator or a float64 logger writes.
//!
//! Anything else (more than 19 digits, an exponent far out, a value below 2^-12 that needs more
//! than 128 bits to check, `inf`, `nan`, a `+`) is `None`: the caller reads it with the general
//! parser. So every value read here is the general parser's, bit for bit (proptested below).

/// Powers of ten exact in `f64` (up to 10^22).
const POW10_F64: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// 10^p as an integer, for the exact check.
const fn pow10_u128(p: usize) -> u128 {
    let mut v = 1u128;
    let mut k = 0;
    while k < p {
        v *= 10;
        k += 1;
    }
    v
}

const POW10_U128: [u128; 23] = {
    let mut t = [0u128; 23];
    let mut p = 0;
    while p < 23 {
        t[p] = pow10_u128(p);
        p += 1;
    }
    t
};

/// A number at the start of `b`: its value and how many bytes it took, or `None` when it is not
/// of the shape read here (the caller then asks the general parser).
#[inline]
pub fn parse_prefix(b: &[u8]) -> Option<(f64, usize)> {
    let mut i = 0usize;
    let neg = b.first() == Some(&b'-');
    i += neg as usize;
    let mut w = 0u64;
    let mut digits = 0u32;
    let start = i;
    while let Some(&c) = b.get(i) {
        let d = c.wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        w = w.wrapping_mul(10).wrapping_add(d as u64);
        digits += (w != 0) as u32;
        i += 1;
    }
    let int_end = i;
    let mut p = 0i32;
    if b.get(i) == Some(&b'.') {
        i += 1;
        let frac = i;
        while let Some(&c) = b.get(i) {
            let d = c.wrapping_sub(b'0');
            if d > 9 {
                break;
            }
            w = w.wrapping_mul(10).wrapping_add(d as u64);
            digits += (w != 0) as u32;
            i += 1;
        }
        if i == frac {
            return None;
        }
        p = (i - frac) as i32;
    }
    if int_end == start {
        return None;
    }
    // Leading zeros do not count; more than 19 significant digits may not fit.
    if digits > 19 {
        return None;
    }
    if matches!(b.get(i), Some(b'e' | b'E')) {
        i += 1;
        let eneg = b.get(i) == Some(&b'-');
        i += eneg as usize;
        let from = i;
        let mut e = 0i32;
        while let Some(&c) = b.get(i) {
            let d = c.wrapping_sub(b'0');
            if d > 9 || i - from >= 4 {
                break;
            }
            e = e * 10 + d as i32;
            i += 1;
        }
        if i == from || b.get(i).is_some_and(u8::is_ascii_digit) {
            return None;
        }
        p += if eneg { e } else { -e };
    }
    let v = value(w, p)?;
    Some((if neg { -v } else { v }, i))
}

/// `w / 10^p` rounded correctly, or `None` where this cannot tell it cheaply.
#[inline]
fn value(w: u64, p: i32) -> Option<f64> {
    if w == 0 {
        return Some(0.0);
    }
    if p < 0 {
        // A whole number times a power of ten: exact while the product is.
        let m = w.checked_mul(10u64.checked_pow((-p) as u32)?)?;
        return (m < 1 << 53).then_some(m as f64);
    }
    let p = p as usize;
    if p > 22 {
        return None;
    }
    let q = w as f64 / POW10_F64[p];
    if w < 1 << 53 {
        return Some(q);
    }
    checked(q, w, p)
}

/// The correctly rounded `w / 10^p` from `q`, a candidate within an ulp of it.
fn checked(mut q: f64, w: u64, p: usize) -> Option<f64> {
    for _ in 0..3 {
        let bits = q.to_bits();
        let biased = (bits >> 52) as i32;
        if biased == 0 || biased == 0x7ff {
            return None;
        }
        let m = (bits & ((1u64 << 52) - 1)) | (1u64 << 52);
        // q = m · 2^e; its midpoint with the next is (2m+1) · 2^(e-1). Compare w / 10^p with
        // it as w · 2^(1-e) against (2m+1) · 10^p.
        let e = biased - 1075;
        let shift = 1 - e;
        if !(2..=63).contains(&shift) {
            return None;
        }
        let lhs = (w as u128) << shift;
        let up = (2 * m as u128 + 1) * POW10_U128[p];
        if lhs > up || (lhs == up && m & 1 == 1) {
            q = f64::from_bits(bits + 1);
            continue;
        }
        // The midpoint with the one before: (2m-1) · 2^(e-1), or at a power of two (m = 2^52,
        // whose predecessor is half as far) (4m-1) · 2^(e-2).
        let (lhs, down) = if m == 1 << 52 {
            (
                (w as u128) << (shift + 1),
                (4 * m as u128 - 1) * POW10_U128[p],
            )
        } else {
            (lhs, (2 * m as u128 - 1) * POW10_U128[p])
        };
        if lhs < down || (lhs == down && m & 1 == 1) {
            q = f64::from_bits(bits - 1);
            continue;
        }
        return Some(q);
    }
    None
}

#[cfg(test)]
mod tests {
    use super::parse_prefix;
    use proptest::prelude::*;

    fn general(s: &str) -> f64 {
        fast_float2::parse(s).unwrap()
    }

    /// Bit for bit the general parser's value, or not taken here.
    fn same(s: &str) -> Result<(), TestCaseError> {
        if let Some((v, n)) = parse_prefix(s.as_bytes()) {
            prop_assert_eq!(n, s.len(), "{} took {} bytes", s, n);
            prop_assert_eq!(v.to_bits(), general(s).to_bits(), "{}", s);
        }
        Ok(())
    }

    #[test]
    fn the_forms_memscal_writes_and_reads() {
        for s in [
            "0.0",
            "-0.0",
            "9.80665",
            "-0.22026655273437498",
            "9.528922607421874",
            "-0.0010652644360316954",
            "0.005",
            "406.33",
            "1e-5",
            "-1.5e-7",
            "3.4028235e38",
            "25.5",
            "12",
            "-7",
            "0.1",
            "0.30000000000000004",
            "1.7976931348623157e308",
            "2.2250738585072014e-308",
            "123456789012345678",
            "0.000244140625",
        ] {
            same(s).unwrap();
        }
        // What it reads, it reads (not all of them fall back).
        for s in ["-0.22026655273437498", "9.80665", "406.33", "0.0", "12"] {
            assert!(parse_prefix(s.as_bytes()).is_some(), "{s}");
        }
        for s in [
            "", "-", ".5", "5.", "+1", "inf", "nan", "1e", "1e+5", "0x10",
        ] {
            assert!(
                parse_prefix(s.as_bytes()).is_none_or(|(_, n)| n < s.len()),
                "{s}"
            );
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 20000, ..ProptestConfig::default() })]

        /// memscal's own writing: ryu's shortest round trip of any finite f64 and f32.
        #[test]
        fn ryu_of_any_double_and_float_reads_back_to_it(bits in any::<u64>(), b32 in any::<u32>()) {
            let x = f64::from_bits(bits);
            if x.is_finite() {
                let s = ryu::Buffer::new().format(x).to_string();
                same(&s)?;
                if let Some((v, _)) = parse_prefix(s.as_bytes()) {
                    prop_assert_eq!(v.to_bits(), x.to_bits());
                }
            }
            let y = f32::from_bits(b32);
            if y.is_finite() {
                same(ryu::Buffer::new().format(y))?;
            }
        }

        /// Sensor-sized values as a recording holds them, in ryu's form and in fixed decimals.
        #[test]
        fn recording_sized_values_are_the_general_parsers(v in -2000.0f64..2000.0, scale in 0i32..7, d in 0usize..20) {
            let x = v * 10f64.powi(-scale);
            same(ryu::Buffer::new().format(x))?;
            same(&format!("{x:.d$}"))?;
            same(&format!("{x}"))?;
            same(&format!("{x:e}"))?;
        }

        /// Any digits in the shape: integer part, fraction, exponent.
        #[test]
        fn any_digits_in_the_shape_are_the_general_parsers(
            neg in any::<bool>(), int in "[0-9]{1,12}", frac in proptest::option::of("[0-9]{1,22}"),
            exp in proptest::option::of(-30i32..30),
        ) {
            let mut s = String::new();
            if neg { s.push('-'); }
            s.push_str(&int);
            if let Some(f) = frac { s.push('.'); s.push_str(&f); }
            if let Some(e) = exp { s.push_str(&format!("e{e}")); }
            same(&s)?;
        }
    }
}
