//! Quoting input in messages: short, control bytes escaped, long lists summarised. Pure string
//! functions, here so that every layer words its messages alike.

/// The most characters of an input a message quotes.
pub const QUOTE_CHARS: usize = 80;
/// The most items of a list a message spells out before "and N more".
pub const LIST_ITEMS: usize = 5;

/// `'text'` of at most [`QUOTE_CHARS`] characters, control characters and invalid UTF-8 escaped,
/// `…` when cut.
pub fn quote(bytes: &[u8]) -> String {
    let text = String::from_utf8_lossy(&bytes[..bytes.len().min(4 * QUOTE_CHARS)]);
    let mut out = String::with_capacity(QUOTE_CHARS + 8);
    out.push('\'');
    let mut shown = 0;
    let mut cut = bytes.len() > 4 * QUOTE_CHARS;
    for c in text.chars() {
        // Count what is printed: an escaped byte is several characters.
        let piece: String = if c.is_control() || c == '\u{fffd}' {
            c.escape_default().collect()
        } else {
            c.to_string()
        };
        let n = piece.chars().count();
        if shown + n > QUOTE_CHARS {
            cut = true;
            break;
        }
        shown += n;
        out.push_str(&piece);
    }
    if cut {
        out.push('…');
    }
    out.push('\'');
    out
}

/// [`quote`] of a string.
pub fn quote_str(s: &str) -> String {
    quote(s.as_bytes())
}

/// Whether `c` reorders the text around it: the bidirectional embeddings, overrides and isolates
/// (U+202A–U+202E, U+2066–U+2069) and the direction marks (U+200E, U+200F, U+061C). Shown raw,
/// a serial holding U+202E reads backwards, as another unit's.
pub fn is_bidi_control(c: char) -> bool {
    matches!(c, '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}' | '\u{200e}' | '\u{200f}' | '\u{61c}')
}

/// Untrusted text (a serial, an operator's name, notes) made visible as it is: every control
/// character and every bidirectional control written as `\u{1b}`, `\u{202e}`; nothing else
/// changes and nothing is cut. `keep` lists controls that stay as they are (a page's line
/// breaks).
pub fn visible_keeping(s: &str, keep: &[char]) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if (c.is_control() || is_bidi_control(c)) && !keep.contains(&c) {
            out.push_str(&format!("\\u{{{:x}}}", c as u32));
        } else {
            out.push(c);
        }
    }
    out
}

/// [`visible_keeping`] with nothing kept: for one line of a terminal or a CSV cell.
pub fn visible(s: &str) -> String {
    visible_keeping(s, &[])
}

/// The first [`LIST_ITEMS`] items joined by `sep`, then "and N more" when there are more.
pub fn summarise<T: std::fmt::Display>(items: &[T], sep: &str) -> String {
    let shown: Vec<String> = items
        .iter()
        .take(LIST_ITEMS)
        .map(|i| i.to_string())
        .collect();
    let mut out = shown.join(sep);
    if items.len() > LIST_ITEMS {
        out.push_str(&format!("{sep}and {} more", items.len() - LIST_ITEMS));
    }
    out
}

/// Another library's error message (a parser's, which may echo the input) made safe to print:
/// control characters escaped, each line cut to [`QUOTE_CHARS`] characters, at most 8 lines.
pub fn clip(message: &str) -> String {
    let lines: Vec<String> = message
        .lines()
        .take(8)
        .map(|l| {
            let q = quote_str(l);
            q[1..q.len() - 1].to_string()
        })
        .collect();
    lines.join("\n")
}

/// A time in seconds for a message: plain up to a million seconds (eleven days), else in
/// scientific notation (`1e308` is not printed as 309 digits).
pub fn seconds(t: f64) -> String {
    if t.is_finite() && t.abs() < 1e6 {
        format!("{t:.3}")
    } else {
        format!("{t:.3e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quote_is_short_and_escapes_control_bytes() {
        assert_eq!(quote(b"a,b"), "'a,b'");
        assert_eq!(quote(b"\x00\x01x\x1b"), "'\\u{0}\\u{1}x\\u{1b}'");
        let long = vec![b'7'; 10_000];
        let q = quote(&long);
        assert!(q.chars().count() <= QUOTE_CHARS + 3, "{q}");
        let q = quote(&[0u8; 1000]);
        assert!(q.chars().count() <= QUOTE_CHARS + 3, "{q}");
        assert!(q.ends_with("…'"));
        assert!(quote(b"\xff\xfe").contains("\\u{fffd}"));
    }

    #[test]
    fn clip_cuts_every_line() {
        let long = format!("invalid type: string \"{}\"\n\x1b[2J", "x".repeat(100_000));
        let c = clip(&long);
        assert!(c.len() < 300, "{}", c.len());
        assert!(c.contains("\\u{1b}"), "{c}");
    }

    #[test]
    fn visible_escapes_controls_and_bidi_overrides_only() {
        assert_eq!(visible("SN-1\x1b[2J\r"), "SN-1\\u{1b}[2J\\u{d}");
        assert_eq!(visible("AB\u{202e}CD"), "AB\\u{202e}CD");
        assert_eq!(visible("\u{2066}x\u{2069}"), "\\u{2066}x\\u{2069}");
        assert_eq!(
            visible("Müller, O'Brien \\ 5 °C"),
            "Müller, O'Brien \\ 5 °C"
        );
        assert_eq!(visible_keeping("a\nb\x07", &['\n']), "a\nb\\u{7}");
    }

    #[test]
    fn summarise_names_the_first_few() {
        let v: Vec<usize> = (1..=12).collect();
        assert_eq!(summarise(&v, ", "), "1, 2, 3, 4, 5, and 7 more");
        assert_eq!(summarise(&v[..2], ", "), "1, 2");
    }
}
