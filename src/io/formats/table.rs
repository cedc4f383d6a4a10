//! A small reader for delimited numeric tables with a header, shared by the foreign formats.
//! A row that does not parse is skipped and reported by line number, as in our own recordings.

use crate::io::limits::{quote, quote_str, strip_bom, too_long, Line, LineReader};
use crate::io::recording::BadLine;
use std::io::BufRead;

const KEEP_BAD_LINES: usize = 20;

pub struct Table {
    pub header: Vec<String>,
    /// One entry per good row: its text fields, in header order.
    pub rows: Vec<Vec<String>>,
    /// 1-based line numbers of the good rows (for messages).
    pub lines: Vec<usize>,
    pub bad_lines: Vec<BadLine>,
    pub skipped: usize,
}

impl Table {
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// The index of each named column, or an error naming the first that is missing.
    pub fn columns(&self, names: &[&str]) -> Result<Vec<usize>, String> {
        names
            .iter()
            .map(|n| {
                self.column(n).ok_or_else(|| {
                    format!(
                        "header (line 1) has no column '{n}' (it has: {})",
                        quote_str(&self.header.join(", "))
                    )
                })
            })
            .collect()
    }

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
pub fn read_csv<R: BufRead>(reader: R) -> Result<Table, String> {
    let mut lines = LineReader::new(reader);
    let header = loop {
        match lines.next_line().map_err(|e| e.to_string())? {
            None => return Err("the file is empty: no header and no samples".into()),
            Some((_, Line::TooLong { start, len })) => {
                return Err(format!("line 1 is not a header: {}", too_long(start, len)))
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
    while let Some((line_no, line)) = lines.next_line().map_err(|e| e.to_string())? {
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

/// A finite number, or why not.
pub fn number(field: &str, column: &str) -> Result<f64, String> {
    match field.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!("{column} is not finite ({})", quote_str(field))),
        Err(_) => Err(format!("{column} {} is not a number", quote_str(field))),
    }
}
