//! A batch's summary for the bench's records, one row per unit — its serial, port, status
//! (`PASS`, `FAIL` when the fit broke a sanity limit, `refused` when the fit could not be made,
//! `failed` when the capture did not end whole) and why, the parameter nearest its sanity
//! limit and how near, the residuals, and its files: `DIR/batch.csv` of `memscal calibrate`
//! with several ports, and of the wizard's export of several units (docs/units.md). Written
//! whole through `io::files`; an earlier summary in the folder is never replaced
//! (`batch-2.csv`, … instead).

use crate::calib::estimate::quality::Limits;
use crate::io::calfile::{CalibrationFile, TriadBlock};
use std::path::{Path, PathBuf};

/// One unit's row.
#[derive(Clone, Debug, Default)]
pub struct Row {
    /// The unit's serial.
    pub serial: String,
    /// Its port.
    pub port: String,
    /// `PASS`, `FAIL`, `refused` or `failed`.
    pub status: &'static str,
    /// Why it did not pass (empty when it did).
    pub why: String,
    /// The parameter nearest its sanity limit, its value and the limit.
    pub worst: String,
    /// How much of its limit that parameter uses, 0 … 1 (and more when broken).
    pub of_limit: Option<f64>,
    /// The largest residual RMS of each triad, SI.
    pub residual: Option<(f64, f64)>,
    /// Its calibration file (when written) and its recording.
    pub files: (Option<PathBuf>, PathBuf),
}

impl Row {
    /// A unit calibrated: its file's worst parameter and residuals.
    pub fn passed(serial: &str, port: &str, file: &CalibrationFile, out: &Path, rec: &Path) -> Row {
        let (worst, of_limit) = worst(&file.accelerometer, &file.gyroscope);
        Row {
            serial: serial.into(),
            port: port.into(),
            status: "PASS",
            why: String::new(),
            worst,
            of_limit: Some(of_limit),
            residual: Some(residuals(&file.accelerometer, &file.gyroscope)),
            files: (Some(out.to_path_buf()), rec.to_path_buf()),
        }
    }
}

/// The largest per-axis residual RMS of each triad, SI (accelerometer, gyroscope).
pub fn residuals(accel: &TriadBlock, gyro: &TriadBlock) -> (f64, f64) {
    let max = |b: &TriadBlock| b.residual_rms.iter().copied().fold(0.0, f64::max);
    (max(accel), max(gyro))
}

/// The parameter that uses most of its sanity limit (method.md §5): scale factors against
/// their band, misalignments and biases against their bounds; its words (value and limit)
/// and how much of the limit it uses.
pub fn worst(accel: &TriadBlock, gyro: &TriadBlock) -> (String, f64) {
    let l = Limits::default();
    let g = 9.80665;
    let mut all: Vec<(String, f64)> = Vec::new();
    for (name, b, bias_max) in [
        ("accelerometer", accel, l.accel_bias_max_g * g),
        ("gyroscope", gyro, l.gyro_bias_max_dps.to_radians()),
    ] {
        if b.scope == "not_calibrated" {
            continue;
        }
        let half = (l.scale_max - l.scale_min) / 2.0;
        let mid = (l.scale_max + l.scale_min) / 2.0;
        for (i, axis) in ["x", "y", "z"].iter().enumerate() {
            let k = b.scale_factors[i];
            all.push((
                format!(
                    "{name} k_{axis} {k:.5} (limits {}–{})",
                    l.scale_min, l.scale_max
                ),
                (k - mid).abs() / half,
            ));
            let c = b.bias[i];
            all.push((
                format!("{name} b_{axis} {c:.3e} {} (limit ±{bias_max:.3e})", b.unit),
                c.abs() / bias_max,
            ));
        }
        let m = &b.misalignment;
        for (key, v) in [
            ("xy", m.xy),
            ("xz", m.xz),
            ("yx", m.yx),
            ("yz", m.yz),
            ("zx", m.zx),
            ("zy", m.zy),
        ] {
            all.push((
                format!("{name} m_{key} {v:.5} (limit ±{})", l.misalignment_max),
                v.abs() / l.misalignment_max,
            ));
        }
    }
    all.into_iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or_default()
}

/// A CSV field: quoted when it holds a comma, a quote or a line end.
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\"").replace(['\n', '\r'], " "))
    } else {
        s.to_string()
    }
}

/// The summary's text: a header and one line per row.
pub fn to_csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "serial,port,status,why,worst_parameter,worst_of_limit,accel_residual_rms,gyro_residual_rms,calibration,recording\n",
    );
    for r in rows {
        let num = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.6}"));
        let line = [
            field(&r.serial),
            field(&r.port),
            r.status.to_string(),
            field(&r.why),
            field(&r.worst),
            num(r.of_limit),
            num(r.residual.map(|r| r.0)),
            num(r.residual.map(|r| r.1)),
            field(
                &r.files
                    .0
                    .as_ref()
                    .map_or(String::new(), |p| p.display().to_string()),
            ),
            field(&r.files.1.display().to_string()),
        ];
        s.push_str(&line.join(","));
        s.push('\n');
    }
    s
}

/// Write the summary as `dir/batch.csv` with its page `dir/batch.html` beside it (one row per
/// unit, to print with the certificates), or the first pair `batch-2.*`, `batch-3.*`, … of
/// which neither is there yet: an earlier one is never replaced. The CSV's path.
pub fn write(dir: &Path, rows: &[Row]) -> std::io::Result<PathBuf> {
    let text = to_csv(rows);
    let when = chrono::Utc::now().format("%Y-%m-%d %H:%M UTC").to_string();
    let page = to_html(rows, &when);
    for k in 1..10_000 {
        let stem = if k == 1 {
            "batch".to_string()
        } else {
            format!("batch-{k}")
        };
        let (path, html) = (
            dir.join(format!("{stem}.csv")),
            dir.join(format!("{stem}.html")),
        );
        if std::fs::symlink_metadata(&html).is_ok() {
            continue;
        }
        match crate::io::files::write_new_bytes(&path, text.as_bytes()) {
            Ok(()) => {
                crate::io::files::write_new_bytes(&html, page.as_bytes())?;
                return Ok(path);
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
    Err(std::io::Error::other(
        "batch.csv … batch-9999.csv all exist: move the old summaries away",
    ))
}

/// Where a summary's page is: beside its CSV, `batch.html` for `batch.csv`.
pub fn page_of(csv: &Path) -> PathBuf {
    csv.with_extension("html")
}

/// The summary as a page of the certificate's kind (HTML, A4, to print): the batch's count and
/// verdict, then one row per unit — serial, port, result and why, the parameter nearest its
/// limit, the residuals, its calibration file.
pub fn to_html(rows: &[Row], when: &str) -> String {
    use crate::io::report::escape;
    let passed = rows.iter().filter(|r| r.status == "PASS").count();
    let whole = passed == rows.len();
    let mut h = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>Batch \
         summary {when}</title><style>{PAGE_STYLE}</style></head><body><h1>Batch summary</h1>\
         <p>{when}: {} units on one fixture</p><div class=\"verdict {}\">{passed} of {} \
         calibrated{}</div><table><tr><th>unit</th><th>port</th><th>result</th><th>nearest \
         its limit</th><th>of the limit</th><th>residual RMS</th><th>calibration</th></tr>",
        rows.len(),
        if whole { "pass" } else { "fail" },
        rows.len(),
        if whole {
            ""
        } else {
            ": the batch is not whole"
        },
    );
    for r in rows {
        let result = match r.why.is_empty() {
            true => r.status.to_string(),
            false => format!("{}: {}", r.status, r.why),
        };
        let class = if r.status == "PASS" { "pass" } else { "fail" };
        let of = r
            .of_limit
            .map_or(String::new(), |f| format!("{:.0} %", f * 100.0));
        let res = r.residual.map_or(String::new(), |(a, g)| {
            format!("{:.2} mg, {:.3} °/s", a / 9.80665 * 1e3, g.to_degrees())
        });
        let cal = r
            .files
            .0
            .as_ref()
            .map_or("none written".to_string(), |p| p.display().to_string());
        h.push_str(&format!(
            "<tr><td><b>{}</b></td><td>{}</td><td class=\"{class}\">{}</td><td>{}</td>\
             <td class=\"num\">{of}</td><td class=\"num\">{res}</td><td>{}</td></tr>",
            escape(&r.serial),
            escape(&r.port),
            escape(&result),
            escape(&r.worst),
            escape(&cal)
        ));
    }
    h.push_str(
        "</table><p class=\"foot\">Each unit's own certificate is beside its calibration \
         (memscal report). Written by memscal.</p></body></html>\n",
    );
    h
}

/// The page's style: the certificate's A4 portrait, one table.
const PAGE_STYLE: &str = "@page { size: A4; margin: 15mm; } body { font-family: system-ui, \
    'DejaVu Sans', Arial, sans-serif; font-size: 10pt; color: #111; max-width: 180mm; margin: 0 \
    auto; } h1 { font-size: 18pt; } table { border-collapse: collapse; width: 100%; } th, td { \
    border: 1px solid #bbb; padding: 2px 5px; text-align: left; vertical-align: top; } th { \
    background: #f0f0f0; } tr { page-break-inside: avoid; } td.num { text-align: right; \
    white-space: nowrap; } .pass { color: #1e8449; } .fail { color: #c0392b; } .verdict { \
    border: 3px solid; padding: 6px 10px; margin: 6px 0 10px; font-size: 16pt; font-weight: \
    bold; } .foot { font-size: 8pt; color: #555; }";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_has_a_row_per_unit_says_a_batch_not_whole_and_escapes_a_serial() {
        let rows = [
            Row {
                serial: "A<1>".into(),
                port: "/dev/ttyUSB0".into(),
                status: "PASS",
                of_limit: Some(0.25),
                residual: Some((9.80665e-3, 0.01f64.to_radians())),
                files: (Some("cals/A1.json".into()), "recs/A1.csv".into()),
                ..Row::default()
            },
            Row {
                serial: "B2".into(),
                port: "/dev/ttyUSB1".into(),
                status: "failed",
                why: "unplugged at 4.6 s".into(),
                ..Row::default()
            },
        ];
        let h = to_html(&rows, "2026-12-24 09:00 UTC");
        assert_eq!(h.matches("<tr><td>").count(), 2, "{h}");
        assert!(h.contains("1 of 2 calibrated: the batch is not whole"));
        assert!(h.contains("<b>A&lt;1&gt;</b>") && !h.contains("A<1>"));
        assert!(h.contains("failed: unplugged at 4.6 s") && h.contains("none written"));
        assert!(
            h.contains("25 %") && h.contains("1.00 mg, 0.010 °/s"),
            "{h}"
        );
        // Beside the CSV, neither replaced: a second batch is batch-2.*.
        let dir = tempfile::tempdir().unwrap();
        let first = write(dir.path(), &rows).unwrap();
        std::fs::remove_file(&first).unwrap();
        let second = write(dir.path(), &rows).unwrap();
        assert_eq!(second, dir.path().join("batch-2.csv"));
        assert!(page_of(&second).exists() && page_of(&first).exists());
    }
}
