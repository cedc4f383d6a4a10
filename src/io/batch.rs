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

/// Write the summary as `dir/batch.csv`, or the first of `batch-2.csv`, `batch-3.csv`, … not
/// there yet: an earlier one is never replaced. The path written.
pub fn write(dir: &Path, rows: &[Row]) -> std::io::Result<PathBuf> {
    let text = to_csv(rows);
    for k in 1..10_000 {
        let name = if k == 1 {
            "batch.csv".to_string()
        } else {
            format!("batch-{k}.csv")
        };
        let path = dir.join(name);
        match crate::io::files::write_new_bytes(&path, text.as_bytes()) {
            Ok(()) => return Ok(path),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
    Err(std::io::Error::other(
        "batch.csv … batch-9999.csv all exist: move the old summaries away",
    ))
}
