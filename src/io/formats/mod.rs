//! Other tools' files, and files for firmware: imucal (calibration JSON, session CSV, section
//! lists), imu_tk (count files), a C header, and loading any calibration file as a [`Correction`].
//!
//! [`Correction`]: crate::calib::core::correction::Correction

pub mod cheader;
pub mod cheader_thermal;
pub mod imu_tk;
pub mod imucal;
pub mod load;
pub mod schema;
pub mod table;

/// A float literal with enough digits for a `float` (9 significant).
pub(crate) fn literal(v: f64) -> String {
    format!("{v:.8e}f")
}
