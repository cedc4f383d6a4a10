//! `memscal export`: a memscal calibration file as another format.

use super::{write_file, Failure};
use crate::io::calfile::CalibrationFile;
use crate::io::formats::{cheader, imucal};
use std::path::Path;

/// What `memscal export` writes (`--format`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ExportFormat {
    /// memscal JSON v1 (read strictly, written again: a check and a copy).
    Memscal,
    /// A C header: static const float correction matrix and offset per triad.
    C,
    /// imucal JSON, format 2.0.0, cal_type Ferraris.
    Imucal,
}

/// The file's text in `format`; imucal's refusal (an accelerometer not calibrated, a singular
/// matrix) is [`Exit::Error`](super::Exit::Error) (1).
pub fn render(file: &CalibrationFile, format: ExportFormat) -> Result<String, Failure> {
    match format {
        ExportFormat::Memscal => file.to_json().map_err(|e| Failure::error(e.to_string())),
        ExportFormat::C => Ok(cheader::write(file)),
        ExportFormat::Imucal => Ok(imucal::write(file)?),
    }
}

/// A memscal calibration file read strictly and checked (as every export reads it); a file that
/// cannot be read or is refused is exit 1, naming it.
pub fn read_memscal(path: &Path) -> Result<CalibrationFile, Failure> {
    let text = crate::io::limits::read_document(path, "calibration file")
        .map_err(|e| Failure::error(format!("{}: {e}", path.display())))?;
    CalibrationFile::from_json(&text)
        .map_err(|e| Failure::error(format!("{}: {e}", path.display())))
}

/// Read a memscal calibration and write it in `format` to `out` (never over the input).
pub fn run(cal: &Path, format: ExportFormat, out: &Path) -> Result<(), Failure> {
    crate::io::files::check_distinct(&[("the calibration", cal)], &[("--out", out)])?;
    let file = read_memscal(cal)?;
    write_file(out, &render(&file, format)?)
}
