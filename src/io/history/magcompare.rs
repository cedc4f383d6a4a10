//! What changed in a unit's magnetometer between two calibrations: the hard iron
//! (µT) always, the soft iron's cells when both are in the same frame, each change against the
//! 1σ of that change. (The rotation of a free session's frame is not the magnetometer's: two
//! calibrations aligned to their accelerometers are compared as they stand.)

use crate::io::calfile::CalibrationFile;
use crate::io::magblock::MagBlock;

/// One magnetometer parameter's change.
#[derive(Clone, Debug, PartialEq)]
pub struct MagChange {
    /// `b_x` … `b_z`, `W_xx` … `W_zz`, `field`.
    pub name: String,
    /// Before and after.
    pub before: f64,
    /// See `before`.
    pub after: f64,
    /// `√(σ₁² + σ₂²)`.
    pub sigma: f64,
    /// µT or `` (soft iron).
    pub unit: &'static str,
}

impl MagChange {
    /// `|after − before| / σ`.
    pub fn ratio(&self) -> f64 {
        (self.after - self.before).abs() / self.sigma
    }

    /// Whether it moved by more than [`super::compare::MOVED_SIGMA`].
    pub fn moved(&self) -> bool {
        self.ratio() > super::compare::MOVED_SIGMA
    }
}

fn change(name: String, a: (f64, f64), b: (f64, f64), unit: &'static str) -> MagChange {
    MagChange {
        name,
        before: a.0,
        after: b.0,
        sigma: a.1.hypot(b.1),
        unit,
    }
}

/// The changes between the magnetometer blocks of two files; `None` unless both have one.
pub fn changes(before: &CalibrationFile, after: &CalibrationFile) -> Option<Vec<MagChange>> {
    let (a, b): (&MagBlock, &MagBlock) =
        (before.magnetometer.as_ref()?, after.magnetometer.as_ref()?);
    let axes = ['x', 'y', 'z'];
    let mut out: Vec<MagChange> = (0..3)
        .map(|k| {
            change(
                format!("b_{}", axes[k]),
                (a.hard_iron[k], a.std.hard_iron[k]),
                (b.hard_iron[k], b.std.hard_iron[k]),
                "µT",
            )
        })
        .collect();
    if a.frame == b.frame && a.field_given == b.field_given {
        for i in 0..3 {
            for j in 0..3 {
                out.push(change(
                    format!("W_{}{}", axes[i], axes[j]),
                    (a.soft_iron[i][j], a.std.soft_iron[i][j]),
                    (b.soft_iron[i][j], b.std.soft_iron[i][j]),
                    "",
                ));
            }
        }
    }
    // The field has a 1σ only where a file says one (older files, under det W = 1).
    if let (false, false, Some(sa), Some(sb)) =
        (a.field_given, b.field_given, a.std.field_ut, b.std.field_ut)
    {
        out.push(change(
            "field".into(),
            (a.field_ut, sa),
            (b.field_ut, sb),
            "µT",
        ));
    }
    Some(out)
}
