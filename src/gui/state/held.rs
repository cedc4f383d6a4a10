//! What a unit already holds before it is calibrated: a correction written into it earlier
//! (memscal's firmware, read from the unit) or one the history says was written into this
//! serial. Calibrating its output as if it were raw would undo it at the next write; the
//! technician chooses to calibrate on top of it (the write then composes the two) or to reset
//! the unit's correction first. No egui here.

use crate::calib::core::correction::Correction;
use crate::calib::core::model::TriadCalibration;
use crate::calib::plan::STANDARD_GRAVITY;

/// Where the knowledge of the unit's correction comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum HeldSource {
    /// Read from the unit (memscal's command set).
    Unit,
    /// The history's record of a write into this serial (a unit the wizard cannot read).
    History {
        /// When it was written, UTC.
        when: String,
        /// The calibration file's SHA-256 written then.
        sha256: String,
    },
}

/// A correction the unit applies before the capture starts.
#[derive(Clone, Debug, PartialEq)]
pub struct Held {
    /// The correction (read from the unit; `None` when only the history speaks of it).
    pub correction: Option<Correction>,
    /// Where it was found.
    pub source: HeldSource,
}

/// What the technician chose about it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HeldChoice {
    /// Calibrate the corrected output; the write into the unit composes the two.
    OnTop,
    /// The unit's correction was reset first: the capture is of its raw output.
    Reset,
}

/// Whether a triad's correction does nothing (as the unit left the factory).
pub fn is_identity(t: &TriadCalibration) -> bool {
    (t.corrected_from_raw - nalgebra::Matrix3::identity()).amax() < 1e-9 && t.offset.amax() < 1e-12
}

impl Held {
    /// A correction read from the unit, when it does something.
    pub fn read(c: Correction) -> Option<Held> {
        (!is_identity(&c.accel) || !is_identity(&c.gyro)).then_some(Held {
            correction: Some(c),
            source: HeldSource::Unit,
        })
    }

    /// The question's words: what the unit holds, in the units of Results.
    pub fn words(&self) -> Vec<String> {
        let mut out = vec![match &self.source {
            HeldSource::Unit => "This unit already corrects its output: it holds a calibration \
                                 written into it earlier."
                .to_string(),
            HeldSource::History { when, sha256 } => format!(
                "The history says a calibration was written into this serial on {when} UTC (file \
                 SHA-256 {}…): if the unit still applies it, its output is corrected already.",
                &sha256[..sha256.len().min(12)]
            ),
        }];
        if let Some(c) = &self.correction {
            let a = &c.accel;
            let g = &c.gyro;
            let scale = |t: &TriadCalibration| {
                (0..3)
                    .map(|i| format!("{:+.0}", (t.corrected_from_raw[(i, i)] - 1.0) * 1e6))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let mg = a.offset / STANDARD_GRAVITY * 1000.0;
            let dps = g.offset.map(f64::to_degrees);
            out.push(format!(
                "accelerometer: scale errors x, y, z {} ppm corrected, offsets {:+.2}, {:+.2}, \
                 {:+.2} mg",
                scale(a),
                mg.x,
                mg.y,
                mg.z
            ));
            out.push(format!(
                "gyroscope: scale errors x, y, z {} ppm corrected, biases {:+.3}, {:+.3}, {:+.3} °/s",
                scale(g),
                dps.x,
                dps.y,
                dps.z
            ));
        }
        out.push(
            "Calibrating that output as if it were raw would undo it at the next write. Calibrate \
             on top of it (Write to the unit then writes the two combined), or reset the unit's \
             correction first (the capture is then of its raw output)."
                .into(),
        );
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_factory_unit_holds_nothing_and_a_written_one_is_said_in_ppm_and_mg() {
        let id = Correction::new(TriadCalibration::identity(), TriadCalibration::identity());
        assert_eq!(Held::read(id), None);
        let mut a = TriadCalibration::identity();
        a.corrected_from_raw[(0, 0)] = 1.011743;
        a.offset.y = 0.0098066;
        let held = Held::read(Correction::new(a, TriadCalibration::identity())).unwrap();
        let words = held.words().join("\n");
        assert!(words.contains("+11743, +0, +0 ppm"), "{words}");
        assert!(words.contains("+0.00, +1.00, +0.00 mg"), "{words}");
    }
}
