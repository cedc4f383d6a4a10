//! `memscal apply`: a calibration (memscal or imucal JSON) applied to a recording, written as a
//! corrected recording in memscal's CSV (SI units).

use super::input::{self, Input};
use super::Failure;
use crate::calib::core::samples::Mag;
use crate::io::formats::load;
use crate::io::recording::CsvWriter;
use std::io::Write;
use std::path::Path;

/// Correct every sample of the recording with the calibration; write the result atomically.
pub fn run(
    cal: &Path,
    input: &Input,
    out_path: &Path,
    out: &mut dyn Write,
) -> Result<usize, Failure> {
    let mut ins = super::input_paths(input);
    ins.push(("the calibration", cal));
    crate::io::files::check_distinct(&ins, &[("--out", out_path)])?;
    let loaded = load::from_file(cal)?;
    for w in &loaded.warnings {
        let _ = writeln!(out, "warning: {w}");
    }
    if !loaded.correction.is_finite() {
        return Err(Failure::error(format!(
            "{}: the correction has a non-finite coefficient",
            cal.display()
        )));
    }
    let rec = input::load(input)?;
    for n in &rec.notes {
        let _ = writeln!(out, "{}: {n}", rec.name);
    }
    if let Some(s) = rec.recording.skipped_summary() {
        let _ = writeln!(out, "warning: {}: {s}", rec.name);
    }
    let has_temperature = rec.recording.has_temperature;
    // A thermal calibration corrects each sample at its own temperature.
    let thermal = super::thermal::model_of(loaded.memscal.as_ref())?.map(|m| {
        let r = &rec.recording;
        let (corrected, warnings) =
            super::thermal::correct_all(&m, &r.samples, &rec.name, |k| r.line_of(k));
        for w in &warnings {
            let _ = writeln!(out, "warning: {w}");
        }
        corrected
    });
    // The magnetometer: corrected `mx,my,mz` when the file has its block and the
    // recording its columns; raw readings pass through when the file has no block (said).
    let mag = loaded
        .memscal
        .as_ref()
        .and_then(|m| m.magnetometer.as_ref());
    let has_mag = rec.recording.has_mag;
    if has_mag && mag.is_none() {
        let _ = writeln!(
            out,
            "warning: {}: the calibration has no magnetometer block: mx,my,mz are written as read",
            cal.display()
        );
    }
    let fix_mag = |mut s: crate::calib::core::samples::Reading| {
        if let (Some(m), Some(b)) = (s.mag.get(), mag) {
            s.mag = Mag::new(b.apply(&m));
        }
        s
    };
    crate::io::files::write_with(out_path, |f| {
        if rec.recording.mag_only {
            let mut w = std::io::BufWriter::new(f);
            let fixed: crate::calib::core::samples::Samples =
                rec.recording.samples.readings().map(fix_mag).collect();
            crate::io::magrec::write_mag_csv(&mut w, &fixed)?;
            return w.flush();
        }
        let mut w = if has_mag {
            CsvWriter::with_mag(f, has_temperature)?
        } else {
            CsvWriter::new(f, has_temperature)?
        };
        match &thermal {
            Some(corrected) => corrected
                .readings()
                .try_for_each(|s| w.write(&fix_mag(s)))?,
            None => {
                for s in rec.recording.samples.readings() {
                    w.write(&fix_mag(loaded.correction.apply_reading(&s)))?;
                }
            }
        }
        w.flush()
    })
    .map_err(|e| Failure::writing(out_path, e))?;
    let n = rec.recording.samples.len();
    let _ = writeln!(
        out,
        "{}: {n} samples corrected with {} ({})",
        out_path.display(),
        cal.display(),
        loaded.format
    );
    Ok(n)
}
