//! What changed between two calibrations of a unit: each parameter's change against the 1σ of
//! that change (the two calibrations' 1σ combined), in the units people read — scale error in
//! ppm, misalignment in mrad, offsets in mg and °/s.

use crate::calib::core::model::{Triad, PARAM_NAMES};
use crate::calib::plan::STANDARD_GRAVITY;
use crate::io::calfile::{CalibrationFile, TriadBlock};

/// A change larger than this many σ is flagged as moved.
pub const MOVED_SIGMA: f64 = 3.0;

/// A parameter in the units people read: `shown = (value − zero) × scale`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeopleUnit {
    /// The parameter's nominal value, subtracted first: 1 for a scale, 0 otherwise.
    pub zero: f64,
    /// People's units per SI unit (1e6 for ppm, 1e3 for mrad, …).
    pub scale: f64,
    /// The unit's name: `ppm`, `mrad`, `mg` or `°/s`.
    pub name: &'static str,
}

/// Parameter `k` (in [`PARAM_NAMES`] order) of `triad`: k in ppm off 1, m in mrad, c in mg
/// (accelerometer) or °/s (gyroscope).
pub fn people_unit(triad: Triad, k: usize) -> PeopleUnit {
    let (zero, scale, name) = match (k, triad) {
        (0..=2, _) => (1.0, 1e6, "ppm"),
        (3..=8, _) => (0.0, 1e3, "mrad"),
        (_, Triad::Accelerometer) => (0.0, 1e3 / STANDARD_GRAVITY, "mg"),
        (_, Triad::Gyroscope) => (0.0, 180.0 / std::f64::consts::PI, "°/s"),
    };
    PeopleUnit { zero, scale, name }
}

/// One parameter of one triad, in people's units: value and 1σ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Param {
    /// Its triad.
    pub triad: Triad,
    /// Its name, as in [`PARAM_NAMES`] (`k_x` … `c_z`).
    pub name: &'static str,
    /// The value in `unit`: a scale's error off 1, a misalignment, an offset.
    pub value: f64,
    /// Its 1σ in `unit`; NaN when the file gives none (an uncalibrated triad).
    pub sigma: f64,
    /// [`PeopleUnit::name`] of the parameter.
    pub unit: &'static str,
}

/// The twelve parameters of a block, in people's units.
pub fn params(triad: Triad, block: &TriadBlock) -> Vec<Param> {
    let p = block.calibration().params();
    PARAM_NAMES
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let u = people_unit(triad, k);
            let sigma = block.std.get(*name).copied().unwrap_or(f64::NAN);
            Param {
                triad,
                name,
                value: (p[k] - u.zero) * u.scale,
                sigma: sigma * u.scale,
                unit: u.name,
            }
        })
        .collect()
}

/// Both triads' parameters, accelerometer first.
pub fn all_params(file: &CalibrationFile) -> Vec<Param> {
    let mut v = params(Triad::Accelerometer, &file.accelerometer);
    v.extend(params(Triad::Gyroscope, &file.gyroscope));
    v
}

/// A parameter's change from one calibration to the next.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Change {
    /// The parameter in the earlier calibration.
    pub before: Param,
    /// In the later one.
    pub after: Param,
    /// `after − before`, people's units.
    pub delta: f64,
    /// The 1σ of the change: `√(σ_before² + σ_after²)`.
    pub sigma: f64,
    /// `|delta| / sigma`; infinite for a change of a parameter both held fixed (σ = 0).
    pub ratio: f64,
}

impl Change {
    /// Whether it moved by more than [`MOVED_SIGMA`] (a parameter without a 1σ, NaN, is not
    /// judged).
    pub fn moved(&self) -> bool {
        self.ratio > MOVED_SIGMA
    }
}

/// Two calibrations in different frames (a free calibration's accelerometer frame against a
/// fixture's): their misalignments and offsets differ by the frame, not by the unit, so they
/// are not compared parameter by parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OtherFrame {
    /// The earlier calibration's frame.
    pub before: crate::io::calfile::Frame,
    /// The later one's.
    pub after: crate::io::calfile::Frame,
}

impl std::fmt::Display for OtherFrame {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = |fr: crate::io::calfile::Frame| match fr {
            crate::io::calfile::Frame::Fixture => "the fixture's",
            crate::io::calfile::Frame::Accelerometer => "the accelerometer's",
        };
        write!(
            f,
            "the earlier calibration is in {} frame, this one in {}: their parameters are not \
             compared one by one",
            name(self.before),
            name(self.after)
        )
    }
}

/// Whether parameter `k` (in [`PARAM_NAMES`] order) of a block was estimated: its scope
/// covers it (an `offset_only` block held `T = I`) and it has a 1σ (0 marks one held fixed, as
/// a free calibration's lower triangle of the accelerometer's `T`).
pub fn estimated(block: &TriadBlock, k: usize) -> bool {
    let in_scope = block.scope != "offset_only" || k >= 9;
    let sigma = block.std.get(PARAM_NAMES[k]).copied().unwrap_or(f64::NAN);
    in_scope && sigma > 0.0
}

/// Which of the 24 parameters (accelerometer's, then gyroscope's) both files estimated.
fn both_estimated(before: &CalibrationFile, after: &CalibrationFile) -> Vec<bool> {
    [
        (&before.accelerometer, &after.accelerometer),
        (&before.gyroscope, &after.gyroscope),
    ]
    .iter()
    .flat_map(|(b, a)| (0..12).map(|k| estimated(b, k) && estimated(a, k)))
    .collect()
}

/// The parameters one of the two did not estimate (a poses-only calibration's gyroscope scale
/// and misalignment): not compared, named.
pub fn not_compared(before: &CalibrationFile, after: &CalibrationFile) -> Vec<Param> {
    all_params(after)
        .into_iter()
        .zip(both_estimated(before, after))
        .filter(|(_, both)| !both)
        .map(|(p, _)| p)
        .collect()
}

/// The change of every parameter both estimated from `before` to `after`, when both are in
/// the same frame (a held parameter has no change to judge: see [`not_compared`]).
pub fn changes(
    before: &CalibrationFile,
    after: &CalibrationFile,
) -> Result<Vec<Change>, OtherFrame> {
    if before.frame != after.frame {
        return Err(OtherFrame {
            before: before.frame,
            after: after.frame,
        });
    }
    Ok(all_params(before)
        .into_iter()
        .zip(all_params(after))
        .zip(both_estimated(before, after))
        .filter(|(_, both)| *both)
        .map(|((b, a), _)| {
            let delta = a.value - b.value;
            let sigma = b.sigma.hypot(a.sigma);
            let ratio = if delta == 0.0 {
                0.0
            } else {
                delta.abs() / sigma
            };
            Change {
                before: b,
                after: a,
                delta,
                sigma,
                ratio,
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calibrations_in_other_frames_are_not_compared_one_by_one() {
        let json = include_str!("../../../tests/golden/cal.json");
        let fixture = CalibrationFile::from_json(json).unwrap();
        let mut free = fixture.clone();
        free.frame = crate::io::calfile::Frame::Accelerometer;
        assert_eq!(changes(&fixture, &fixture).unwrap().len(), 24);
        let other = changes(&fixture, &free).unwrap_err();
        assert_eq!(other.before, crate::io::calfile::Frame::Fixture);
        assert!(other.to_string().contains("the accelerometer's"), "{other}");
    }

    #[test]
    fn only_the_terms_both_estimated_are_compared() {
        let json = include_str!("../../../tests/golden/cal.json");
        let full = CalibrationFile::from_json(json).unwrap();
        // A poses-only calibration: its gyroscope's T held at I, 1σ 0, offset estimated.
        let mut poses = full.clone();
        poses.gyroscope.scope = "offset_only".into();
        poses.gyroscope.correction_matrix = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        for name in &PARAM_NAMES[..9] {
            poses.gyroscope.std.insert(name.to_string(), 0.0);
        }
        for (a, b) in [(&full, &poses), (&poses, &full)] {
            let c = changes(a, b).unwrap();
            assert_eq!(
                c.len(),
                12 + 3,
                "the accelerometer's 12 and the gyroscope's offsets"
            );
            assert!(c.iter().all(|c| !c.moved()), "nothing moved: {c:?}");
            let skipped = not_compared(a, b);
            assert_eq!(skipped.len(), 9);
            assert!(skipped.iter().all(|p| p.triad == Triad::Gyroscope));
        }
    }

    #[test]
    fn people_units_by_hand() {
        // k = 1.0005 is 500 ppm; 0.01 m/s² of offset is 1.0197 mg; 0.01 rad/s is 0.5730 °/s.
        let k = people_unit(Triad::Accelerometer, 0);
        assert!(((1.0005 - k.zero) * k.scale - 500.0).abs() < 1e-6);
        let c = people_unit(Triad::Accelerometer, 9);
        assert!((0.01 * c.scale - 1.019716).abs() < 1e-5);
        let w = people_unit(Triad::Gyroscope, 11);
        assert!((0.01 * w.scale - 0.572958).abs() < 1e-5);
        assert_eq!(people_unit(Triad::Gyroscope, 4).name, "mrad");
    }
}
