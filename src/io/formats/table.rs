//! A small reader for delimited numeric tables with a header, shared by the foreign formats.
//! A row that does not parse is skipped and reported by line number, as in our own recordings.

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
                        self.header.join(", ")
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

/// Read a comma-separated table with a header line. Rows with the wrong number of fields are
/// skipped; the caller checks the values.
pub fn read_csv<R: BufRead>(reader: R) -> Result<Table, String> {
    let mut lines = reader.lines();
    let header = match lines.next() {
        Some(Ok(h)) => h,
        Some(Err(e)) => return Err(e.to_string()),
        None => return Err("the file is empty".into()),
    };
    let header: Vec<String> = header.split(',').map(|h| h.trim().to_string()).collect();
    let mut table = Table {
        header,
        rows: Vec::new(),
        lines: Vec::new(),
        bad_lines: Vec::new(),
        skipped: 0,
    };
    for (k, line) in lines.enumerate() {
        let line_no = k + 2;
        let line = match line {
            Ok(l) => l,
            Err(e) => {
                table.skip(line_no, format!("not text: {e}"));
                continue;
            }
        };
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<String> = line.split(',').map(|f| f.trim().to_string()).collect();
        if fields.len() != table.header.len() {
            let why = format!("{} fields, header has {}", fields.len(), table.header.len());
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
        Ok(_) => Err(format!("{column} is not finite ({field})")),
        Err(_) => Err(format!("{column} '{field}' is not a number")),
    }
}
