//! The JSON Schema of the memscal calibration file, generated from the types that write it, so
//! the schema in `docs/` cannot drift from the files (a test compares them).

use crate::io::calfile::CalibrationFile;

/// The JSON Schema of [`CalibrationFile`], pretty-printed with a final newline: the text of
/// `docs/calibration.schema.json`.
pub fn calibration_file() -> String {
    let schema = schemars::schema_for!(CalibrationFile);
    // The schema is built from our own types: serialising it cannot fail.
    serde_json::to_string_pretty(&schema).unwrap_or_default() + "\n"
}
