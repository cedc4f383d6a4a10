//! The numbers of a recording's columns, remembered: a reading is an ADC's count times a scale,
//! so each column of a long recording holds a few hundred distinct strings, each written
//! thousands of times. A field seen before is looked up by its bytes (a hash of at most three
//! words and one comparison) instead of being parsed again with the correctly rounded parser.
//!
//! The value looked up is the one `fast_float2::parse_partial` gave on the same bytes, so what
//! is read is bit for bit what parsing every field gives. A column whose fields seldom repeat
//! (the time) stops being looked up after a few thousand of them.

/// Slots per column (a power of two): the distinct readings of a column at rest and at each
/// rate fit with few collisions, and twelve columns' tables stay within a core's L2 cache.
const SLOT_BITS: u32 = 9;
/// The columns of a line [`super::parse_fast`] reads: its slots 0–11.
pub(super) const COLUMNS: usize = 12;
/// The longest field remembered, bytes (the last byte of a key holds the length): memscal's
/// shortest round-trip digits of a reading are at most 22.
const MAX_FIELD: usize = 23;
/// Lookups a column is judged over: more than half of them missing, it is parsed from then on.
const WINDOW: u32 = 4096;

/// A field's bytes (zero past its end, its length in the last byte) and the value read.
#[derive(Clone, Copy)]
struct Entry {
    key: [u64; 3],
    value: f64,
}

/// How one column's lookups are going.
#[derive(Clone, Copy, Default)]
struct Use {
    looked: u32,
    missed: u32,
    off: bool,
}

/// The remembered numbers of one reading thread.
pub(super) struct Memo {
    table: Vec<Entry>,
    uses: [Use; COLUMNS],
}

impl Memo {
    /// Nothing remembered yet.
    pub(super) fn new() -> Memo {
        // No field's key is all ones: its length byte is at most MAX_FIELD.
        let empty = Entry {
            key: [u64::MAX; 3],
            value: 0.0,
        };
        Memo {
            table: vec![empty; COLUMNS << SLOT_BITS],
            uses: [Use::default(); COLUMNS],
        }
    }

    /// The number at the start of `rest`, a field of `column` ending at the first `sep` or at
    /// the end: what `fast_float2::parse_partial` reads there, and the bytes it took.
    #[inline]
    pub(super) fn number(&mut self, rest: &[u8], column: usize, sep: u8) -> Option<(f64, usize)> {
        let general = |rest: &[u8]| fast_float2::parse_partial::<f64, _>(rest).ok();
        let Some(u) = self.uses.get_mut(column) else {
            return general(rest);
        };
        if u.off {
            return general(rest);
        }
        let Some((key, len)) = key_of(rest, sep) else {
            return general(rest);
        };
        let slot = (column << SLOT_BITS) | slot_of(&key);
        let entry = &mut self.table[slot];
        u.looked += 1;
        // Word by word: the key stays in registers.
        let same = (entry.key[0] ^ key[0]) | (entry.key[1] ^ key[1]) | (entry.key[2] ^ key[2]);
        let found = if same == 0 {
            Some((entry.value, len))
        } else {
            u.missed += 1;
            let read = general(rest);
            // Only a whole field is remembered: its value depends on its bytes alone.
            if let Some((value, n)) = read {
                if n == len {
                    *entry = Entry { key, value };
                }
            }
            read
        };
        if u.looked == WINDOW {
            u.off = u.missed > WINDOW / 2;
            (u.looked, u.missed) = (0, 0);
        }
        found
    }
}

/// The field at the start of `rest` as a key, and its length: `None` when it is longer than
/// [`MAX_FIELD`].
#[inline]
fn key_of(rest: &[u8], sep: u8) -> Option<([u64; 3], usize)> {
    // Whole words where the slice has them; the last field of a line is gathered byte by byte
    // (copied into a padded buffer, its words were read back before the copy had settled).
    let word = |k: usize| match rest.get(8 * k..8 * k + 8) {
        Some(b) => {
            let mut w = [0u8; 8];
            w.copy_from_slice(b);
            u64::from_le_bytes(w)
        }
        None => rest
            .iter()
            .skip(8 * k)
            .enumerate()
            .fold(0u64, |w, (i, &b)| w | (u64::from(b) << (8 * i))),
    };
    let words = [word(0), word(1), word(2)];
    let seps = words.map(|w| bytes_equal(w, sep));
    let at = |k: usize| 8 * k + (seps[k].trailing_zeros() as usize >> 3);
    let len = if seps[0] != 0 {
        at(0)
    } else if seps[1] != 0 {
        at(1)
    } else if seps[2] != 0 {
        at(2)
    } else {
        24
    };
    let len = len.min(rest.len());
    if len > MAX_FIELD {
        return None;
    }
    // The bytes of word `k` that are the field's.
    let keep = |k: usize| match len.saturating_sub(8 * k).min(8) {
        8 => u64::MAX,
        n => (1u64 << (8 * n)) - 1,
    };
    let key = [
        words[0] & keep(0),
        words[1] & keep(1),
        (words[2] & keep(2)) | ((len as u64) << 56),
    ];
    Some((key, len))
}

/// The high bit of each byte of `w` that equals `b` (and possibly of a byte above one that does,
/// which the lowest set bit never is).
#[inline]
fn bytes_equal(w: u64, b: u8) -> u64 {
    const ONES: u64 = 0x0101_0101_0101_0101;
    let x = w ^ (ONES * u64::from(b));
    x.wrapping_sub(ONES) & !x & (ONES << 7)
}

/// A key's slot in its column's table.
#[inline]
fn slot_of(key: &[u64; 3]) -> usize {
    let h = key[0] ^ key[1].rotate_left(21) ^ key[2].rotate_left(42);
    (h.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> (64 - SLOT_BITS)) as usize
}

#[cfg(test)]
mod tests {
    use super::Memo;

    /// What the general parser reads at the start of `rest`.
    fn general(rest: &[u8]) -> Option<(u64, usize)> {
        fast_float2::parse_partial::<f64, _>(rest)
            .ok()
            .map(|(v, n)| (v.to_bits(), n))
    }

    /// A field as memscal writes one (ryu's shortest digits of an f64 or f32 reading, of a
    /// count times a scale so that they repeat), or an edge of the float grammar.
    fn any_field() -> impl proptest::strategy::Strategy<Value = String> {
        use proptest::prelude::*;
        prop_oneof![
            4 => (-300i32..300, 1e-6f64..1e2).prop_map(|(c, s)| ryu::Buffer::new().format(f64::from(c) * s).to_string()),
            2 => (-300i32..300, 1e-3f32..1e2).prop_map(|(c, s)| ryu::Buffer::new().format(c as f32 * s).to_string()),
            2 => any::<f64>().prop_map(|v| ryu::Buffer::new().format(v).to_string()),
            1 => any::<f32>().prop_map(|v| ryu::Buffer::new().format(v).to_string()),
            1 => (-1e3f64..1e3, 0usize..24).prop_map(|(v, d)| format!("{v:.d$}")),
            1 => proptest::sample::select(vec![
                "", "1", "-0", "0.0", "-0.0", ".5", "5.", "1e", "1e+", "1e-400", "1e400", "inf",
                "-inf", "NaN", "infinity", "1.5", "1.50", "1.500", "0.1", "0.10", "1.2.3", "1e4",
                "x", "1x", "00000000000000000000001", "0.000000000000000000001",
                "1234567890123456789012", "12345678901234567890123", "123456789012345678901234",
            ])
            .prop_map(str::to_string),
            1 => "[-+0-9.eE]{0,26}",
        ]
    }

    proptest::proptest! {
        /// Fields read through the memo, in any order, repeated, after a separator or at the
        /// end, read to what the general parser reads on each: the same bits, the same length.
        #[test]
        fn the_memo_reads_every_field_as_the_general_parser(
            fields in proptest::collection::vec(any_field(), 1..40),
            picks in proptest::collection::vec((0usize..40, 0usize..3, proptest::bool::ANY), 1..400),
            sep in proptest::sample::select(vec![b',', b';', b'\t']),
        ) {
            let mut memo = Memo::new();
            for (pick, column, last) in picks {
                let field = fields[pick % fields.len()].as_bytes();
                let mut rest = field.to_vec();
                if !last {
                    rest.push(sep);
                    rest.extend_from_slice(b"2.5");
                }
                let got = memo.number(&rest, column, sep).map(|(v, n)| (v.to_bits(), n));
                proptest::prop_assert_eq!(got, general(&rest), "{:?}", String::from_utf8_lossy(&rest));
            }
        }
    }

    #[test]
    fn fields_that_differ_in_length_or_in_one_byte_are_not_confused() {
        let mut memo = Memo::new();
        // Keys that agree on their leading bytes, or differ only past a word's end.
        let fields = [
            "1.5",
            "1.50",
            "1.5000000",
            "1.50000000",
            "1.500000000000000",
            "1.5000000000000001",
            "-1.5",
            "1.25",
            "12.5",
            "9.999999999999999",
            "9.9999999999999999",
            "0.1",
            "0.10",
        ];
        for round in 0..3 {
            for f in fields {
                let got = memo
                    .number(f.as_bytes(), 0, b',')
                    .map(|(v, n)| (v.to_bits(), n));
                assert_eq!(got, general(f.as_bytes()), "{f} in round {round}");
            }
        }
        // More fields alike in their first two words than a column has slots: some share one.
        let alike: Vec<String> = (0..2000).map(|k| format!("1.50000000000000{k}")).collect();
        for round in 0..2 {
            for f in alike.iter().chain(alike.iter().rev()) {
                let got = memo
                    .number(f.as_bytes(), 1, b',')
                    .map(|(v, n)| (v.to_bits(), n));
                assert_eq!(got, general(f.as_bytes()), "{f} in round {round}");
            }
        }
    }

    #[test]
    fn a_column_that_never_repeats_is_parsed_and_still_read_right() {
        let mut memo = Memo::new();
        for k in 0..3 * super::WINDOW {
            let t = ryu::Buffer::new().format(f64::from(k) * 1e-3).to_string();
            let got = memo
                .number(t.as_bytes(), 6, b',')
                .map(|(v, n)| (v.to_bits(), n));
            assert_eq!(got, general(t.as_bytes()), "{t}");
        }
        assert!(
            memo.uses[6].off,
            "every time stamp missed: the column is parsed"
        );
        assert!(!memo.uses[0].off);
    }
}
