//! A small reader for delimited numeric tables with a header, shared by the foreign formats.
//! A row that does not parse is skipped and reported by line number, as in our own recordings.

use crate::io::limits::{quote, quote_str, strip_bom, too_long, Line, LineReader};
use crate::io::recording::BadLine;
use std::io::BufRead;

const KEEP_BAD_LINES: usize = 20;

/// Why a table could not be read at all (a bad row is skipped instead, see [`Table::skip`]).
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// The file could not be read.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// No bytes, or only blank lines: no header.
    #[error("the file is empty: no header and no samples")]
    Empty,
    /// The first line that is not blank is over [`MAX_LINE_BYTES`](crate::io::limits::MAX_LINE_BYTES).
    #[error("line 1 is not a header: {}", too_long(.start, *.len))]
    HeaderTooLong {
        /// The line's first bytes, as read (quoted in the message).
        start: Vec<u8>,
        /// The line's whole length, bytes.
        len: u64,
    },
    /// The header names no column of that name (exact, case-sensitive).
    #[error("header (line 1) has no column '{column}' (it has: {})", quote_str(&.header.join(", ")))]
    MissingColumn {
        /// The column asked for.
        column: String,
        /// The header's column names, in file order.
        header: Vec<String>,
    },
}

/// Why one field is not a usable number: the reason its row is skipped.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum NumberError {
    /// The field is not a number at all.
    #[error("{column} {} is not a number", quote_str(.field))]
    NotANumber {
        /// The field's column, as messages name it.
        column: String,
        /// The field's text.
        field: String,
    },
    /// The field parses, as an infinity or NaN.
    #[error("{column} is not finite ({})", quote_str(.field))]
    NotFinite {
        /// The field's column, as messages name it.
        column: String,
        /// The field's text.
        field: String,
    },
}

/// A delimited table read whole: its header and the rows that had as many fields.
pub struct Table {
    /// The header's column names, trimmed, in file order (a byte-order mark dropped).
    pub header: Vec<String>,
    /// One entry per good row: its text fields, in header order.
    pub rows: Vec<Vec<String>>,
    /// 1-based line numbers of the good rows (for messages).
    pub lines: Vec<usize>,
    /// The first skipped rows (at most 20), with why.
    pub bad_lines: Vec<BadLine>,
    /// How many rows were skipped in all.
    pub skipped: usize,
}

impl Table {
    /// The index of the column named exactly `name`, or `None` when the header has none.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// The index of each named column, or an error naming the first that is missing.
    pub fn columns(&self, names: &[&str]) -> Result<Vec<usize>, TableError> {
        names
            .iter()
            .map(|n| {
                self.column(n).ok_or_else(|| TableError::MissingColumn {
                    column: n.to_string(),
                    header: self.header.clone(),
                })
            })
            .collect()
    }

    /// Count row `line` (1-based) as skipped for `reason`, keeping the first few.
    pub fn skip(&mut self, line: usize, reason: String) {
        self.skipped += 1;
        if self.bad_lines.len() < KEEP_BAD_LINES {
            self.bad_lines.push(BadLine { line, reason });
        }
    }
}

/// Read a table with a header line, fields separated by `,` (or `;` or tabs, when the header
/// uses them). Rows with the wrong number of fields, or over the line limit, are skipped; the
/// caller checks the values. An empty file is an error saying so.
pub fn read_csv<R: BufRead>(reader: R) -> Result<Table, TableError> {
    let mut lines = LineReader::new(reader);
    let header = loop {
        match lines.next_line()? {
            None => return Err(TableError::Empty),
            Some((_, Line::TooLong { start, len })) => {
                return Err(TableError::HeaderTooLong {
                    start: start.to_vec(),
                    len,
                })
            }
            Some((_, Line::Text(t))) if t.trim_ascii().is_empty() => continue,
            Some((_, Line::Text(t))) => break String::from_utf8_lossy(t).into_owned(),
        }
    };
    let header = strip_bom(header.trim());
    let sep = [',', ';', '\t']
        .into_iter()
        .max_by_key(|&c| header.matches(c).count())
        .unwrap_or(',');
    let header: Vec<String> = header.split(sep).map(|h| h.trim().to_string()).collect();
    let mut table = Table {
        header,
        rows: Vec::new(),
        lines: Vec::new(),
        bad_lines: Vec::new(),
        skipped: 0,
    };
    while let Some((line_no, line)) = lines.next_line()? {
        let line = match line {
            Line::Text(t) => t.trim_ascii(),
            Line::TooLong { start, len } => {
                table.skip(line_no, too_long(start, len));
                continue;
            }
        };
        if line.is_empty() {
            continue;
        }
        let Ok(line) = std::str::from_utf8(line) else {
            table.skip(line_no, format!("not text: {}", quote(line)));
            continue;
        };
        let fields: Vec<String> = line.split(sep).map(|f| f.trim().to_string()).collect();
        if fields.len() != table.header.len() {
            let why = format!(
                "{} fields, header has {}: {}",
                fields.len(),
                table.header.len(),
                quote_str(line)
            );
            table.skip(line_no, why);
            continue;
        }
        table.rows.push(fields);
        table.lines.push(line_no);
    }
    Ok(table)
}

/// The field as a finite number, or why not (`column` names it in the reason).
pub fn number(field: &str, column: &str) -> Result<f64, NumberError> {
    let owned = || (column.to_string(), field.to_string());
    match field.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => {
            let (column, field) = owned();
            Err(NumberError::NotFinite { column, field })
        }
        Err(_) => {
            let (column, field) = owned();
            Err(NumberError::NotANumber { column, field })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refusals_name_the_column_and_the_field() {
        let t = read_csv("a,b\n1,2\n".as_bytes()).unwrap();
        let e = t.columns(&["a", "c"]).unwrap_err();
        assert!(matches!(&e, TableError::MissingColumn { column, .. } if column == "c"));
        assert_eq!(
            e.to_string(),
            "header (line 1) has no column 'c' (it has: 'a, b')"
        );
        assert!(matches!(read_csv(&b"\n\n"[..]), Err(TableError::Empty)));
        assert_eq!(
            number("x1", "gyr_y").unwrap_err().to_string(),
            "gyr_y 'x1' is not a number"
        );
        assert!(matches!(
            number("inf", "acc_x"),
            Err(NumberError::NotFinite { .. })
        ));
    }
}
