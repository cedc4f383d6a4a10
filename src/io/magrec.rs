//! The magnetometer's columns of a recording: `mx,my,mz` in µT beside the six
//! channels (optional, like `temp_c`: an empty field is a sample without a field), and the
//! mag-only recording, `t_s,mx,my,mz` with no accelerometer or gyroscope column, that a
//! magnetometer plan (`--plan mag`) reads.

pub use super::magcols::{mag_columns, mag_of, parse_mag, MAX_MAG_UT};
use super::recording::{Recording, RecordingError};
use crate::calib::core::samples::Mag;
use crate::calib::core::samples::{Reading, Samples};
use nalgebra::Vector3;
use std::io::{BufRead, Read};

/// Whether a header line names `mx,my,mz` and no accelerometer column: a mag-only recording.
pub fn is_mag_only_header(line: &str) -> bool {
    let names = header_names(line).0;
    mag_columns(&names).is_some() && !names.iter().any(|n| n == "ax")
}

fn header_names(line: &str) -> (Vec<String>, u8) {
    let line = line.trim_start_matches('\u{feff}').trim();
    let sep = [b',', b';', b'\t']
        .into_iter()
        .find(|&s| line.bytes().any(|b| b == s))
        .unwrap_or(b',');
    let names = line
        .split(sep as char)
        .map(|s| s.trim().to_ascii_lowercase())
        .collect();
    (names, sep)
}

/// Whether the file at `path` is a mag-only recording (its first line says so).
pub fn is_mag_only_file(path: &std::path::Path) -> bool {
    let Ok(f) = std::fs::File::open(path) else {
        return false;
    };
    let mut first = Vec::new();
    let mut r = std::io::BufReader::new(f).take(64 * 1024);
    if r.read_until(b'\n', &mut first).is_err() {
        return false;
    }
    is_mag_only_header(&String::from_utf8_lossy(&first))
}

/// Read a mag-only recording: `t_s` (or `t`; without it, times from `rate_hz`) and `mx,my,mz`
/// in µT. The accelerometer and gyroscope read zero; a line that does not parse is skipped and
/// counted by its number, as in any recording.
pub fn read_mag_csv<R: BufRead>(
    mut reader: R,
    rate_hz: Option<f64>,
) -> Result<Recording, RecordingError> {
    let mut header = Vec::new();
    let mut line_no = 0usize;
    while header.iter().all(|b: &u8| b.is_ascii_whitespace()) {
        header.clear();
        if reader.read_until(b'\n', &mut header)? == 0 {
            return Err(RecordingError::EmptyFile);
        }
        line_no += 1;
    }
    let (names, sep) = header_names(&String::from_utf8_lossy(&header));
    let cols = mag_columns(&names).ok_or_else(|| RecordingError::MissingColumn {
        column: "mx",
        found: names.clone(),
    })?;
    let time = names.iter().position(|n| n == "t_s" || n == "t");
    let period = match (time, rate_hz) {
        (Some(_), _) => 0.0,
        (None, Some(r)) if r > 0.0 && r.is_finite() => 1.0 / r,
        (None, _) => return Err(RecordingError::NoRate),
    };
    let mut rec = Recording {
        has_time: time.is_some(),
        has_mag: true,
        mag_only: true,
        ..Default::default()
    };
    let mut line = Vec::new();
    loop {
        line.clear();
        if reader.read_until(b'\n', &mut line)? == 0 {
            break;
        }
        line_no += 1;
        let text = line.trim_ascii();
        if text.is_empty() {
            continue;
        }
        let parts: Vec<&[u8]> = text.split(|&b| b == sep).collect();
        let mut m = [0.0; 3];
        parse_mag(&parts, Some(cols), &mut m);
        let t = time.map(|k| {
            parts
                .get(k)
                .and_then(|f| fast_float2::parse::<f64, _>(f.trim_ascii()).ok())
                .filter(|v| v.is_finite())
        });
        let (Some(mag), true) = (mag_of(&m), parts.len() == names.len()) else {
            rec.skip(
                line_no,
                format!(
                    "{} field(s), expected {} numbers in mx,my,mz",
                    parts.len(),
                    names.len()
                ),
            );
            continue;
        };
        let t_s = match t {
            Some(Some(t)) => t,
            Some(None) => {
                rec.skip(line_no, "the time is not a number".into());
                continue;
            }
            None => rec.samples.len() as f64 * period,
        };
        let k = rec.samples.len();
        rec.note_line(k, line_no);
        rec.samples.push(Reading {
            t_s,
            accel: Vector3::zeros(),
            gyro: Vector3::zeros(),
            temp_c: f32::NAN,
            mag: Mag::new(mag),
        });
    }
    if rec.samples.is_empty() {
        return Err(RecordingError::Empty {
            skipped: rec.skipped,
            first: rec.bad_lines.first().cloned(),
        });
    }
    Ok(rec)
}

/// Write a mag-only recording's header and lines: `t_s,mx,my,mz`.
pub fn write_mag_csv<W: std::io::Write>(out: &mut W, samples: &Samples) -> std::io::Result<()> {
    out.write_all(b"t_s,mx,my,mz\n")?;
    let mut fmt = ryu::Buffer::new();
    for s in samples.readings() {
        let Some(m) = s.mag.axes() else { continue };
        let mut line = String::new();
        line.push_str(fmt.format(s.t_s));
        for v in m.iter() {
            line.push(',');
            line.push_str(fmt.format(*v));
        }
        line.push('\n');
        out.write_all(line.as_bytes())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mag_only_recording_reads_and_skips_a_bad_line() {
        let text = "t_s,mx,my,mz\n0,10,20,30\n0.02,11,x,31\n0.04,12,22,32\n";
        assert!(is_mag_only_header(text.lines().next().unwrap()));
        let rec = read_mag_csv(text.as_bytes(), None).unwrap();
        assert_eq!(rec.samples.len(), 2);
        assert_eq!(rec.skipped, 1);
        assert_eq!(rec.bad_lines[0].line, 3);
        assert_eq!(
            rec.samples.mag(1).get(),
            Some(Vector3::new(12.0, 22.0, 32.0))
        );
        assert_eq!(rec.samples[1].t_s, 0.04);
        let mut out = Vec::new();
        write_mag_csv(&mut out, &rec.samples).unwrap();
        let back = read_mag_csv(&out[..], None).unwrap();
        let key = |r: &Recording| {
            r.samples
                .readings()
                .map(|s| (s.t_s, s.mag.get()))
                .collect::<Vec<_>>()
        };
        assert_eq!(key(&back), key(&rec));
    }

    #[test]
    fn a_nine_axis_recording_carries_its_field() {
        let text =
            "t_s,ax,ay,az,gx,gy,gz,mx,my,mz\n0,0,0,9.8,0,0,0,1.5,-2,40\n0.01,0,0,9.8,0,0,0,,,\n";
        let rec = crate::io::recording::read_csv(text.as_bytes(), None).unwrap();
        assert!(rec.has_mag);
        assert_eq!(
            rec.samples.mag(0).get(),
            Some(Vector3::new(1.5, -2.0, 40.0))
        );
        assert!(rec.samples.mag(1).is_none());
        let mut w = crate::io::recording::CsvWriter::with_mag(Vec::new(), false).unwrap();
        for s in rec.samples.readings() {
            w.write(&s).unwrap();
        }
        let back = crate::io::recording::read_csv(&w.into_inner()[..], None).unwrap();
        let key = |r: &Recording| {
            r.samples
                .readings()
                .map(|s| (s.t_s, s.mag.get()))
                .collect::<Vec<_>>()
        };
        assert_eq!(key(&back), key(&rec));
    }
}
