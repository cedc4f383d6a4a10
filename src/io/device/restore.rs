//! What a backup may put back into a unit. A restore is a write: only the parameters that a
//! write of the backup's firmware, instance and compass changes, each within the range the
//! firmware takes (the same [`ParamSpec`]s a write is checked with), and — for a flight stack —
//! the device IDs that write reads, so that the board can be matched before anything is sent.
//! A backup edited by hand (a value out of range, a parameter no write touches, another IMU's,
//! no IDs) is refused here, before the unit is asked anything.

use super::compass::{self, MagTarget};
use super::engine::{Backup, ParamSpec, WritePlan};
use super::flightstack::{self, PX4_SLOTS};
use super::session::{memscal_plan, witmotion_plan};
use super::whole_only;
use super::Firmware;
use crate::calib::core::correction::Correction;
use crate::calib::core::model::TriadCalibration;
use crate::calib::device::Reduced;
use nalgebra::{Matrix3, Vector3};
use std::collections::BTreeMap;

/// Which part of a unit's calibration a parameter holds, whatever its firmware.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// The accelerometer's offsets and scales (`INS_ACC*`, `CAL_ACCk_*`, `A?OFFSET`, `A.*`).
    Accelerometer,
    /// The gyroscope's (`INS_GYR*` with `INS_GYR_CAL`, `CAL_GYROk_*`, `G?OFFSET`, `G.*`).
    Gyroscope,
    /// The compass (`COMPASS_*`, `CAL_MAGk_*`).
    Compass,
    /// Anything else.
    Other,
}

/// The part of the calibration parameter `name` holds.
pub fn part_of(name: &str) -> Part {
    let starts = |p: &[&str]| p.iter().any(|s| name.starts_with(s));
    if starts(&["INS_ACC", "CAL_ACC", "A."]) || matches!(name, "AXOFFSET" | "AYOFFSET" | "AZOFFSET")
    {
        Part::Accelerometer
    } else if starts(&["INS_GYR", "CAL_GYRO", "G."])
        || matches!(name, "GXOFFSET" | "GYOFFSET" | "GZOFFSET")
    {
        Part::Gyroscope
    } else if starts(&["COMPASS_", "CAL_MAG"]) {
        Part::Compass
    } else {
        Part::Other
    }
}

/// Why a backup is not restored; nothing has been sent.
#[derive(Clone, Debug, PartialEq)]
pub struct BackupRefused {
    /// Each problem, in words, naming the parameter.
    pub problems: Vec<String>,
    /// Every problem is a value outside its range (the rest of the backup is well formed).
    pub only_ranges: bool,
}

fn identity_mag() -> MagTarget {
    MagTarget {
        hard_iron_ut: Vector3::zeros(),
        soft_iron: Matrix3::identity(),
        left_out_deg: 0.0,
    }
}

/// The slot number `kind` (`CAL_ACC`, `CAL_GYRO`, `CAL_MAG`) of a PX4 name, if it is one.
fn px4_slot(name: &str, kind: &str) -> Option<u8> {
    let rest = name.strip_prefix(kind)?;
    let d = rest.chars().next()?.to_digit(10)?;
    rest[1..].starts_with('_').then_some(d as u8)
}

/// The one slot (or compass) the backup's names use; a second one is a problem.
fn one_of(found: impl Iterator<Item = u8>, what: &str, problems: &mut Vec<String>) -> Option<u8> {
    let mut all: Vec<u8> = found.collect();
    all.sort_unstable();
    all.dedup();
    if all.len() > 1 {
        problems.push(format!(
            "the backup names {what} {all:?}: a write changes one; refused (was it edited?)"
        ));
    }
    all.first().copied()
}

/// The writes (with their ranges) and the IDs a write of this backup's firmware and instance
/// would make, for the compass (or slots) its names use.
fn allowed(b: &Backup, problems: &mut Vec<String>) -> (Vec<ParamSpec>, Vec<String>, Vec<String>) {
    let id = Reduced::identity();
    let mag = identity_mag();
    let names = || b.params.iter().map(|h| h.name.as_str());
    match b.firmware {
        Firmware::Ardupilot => {
            let Ok(p) = flightstack::ardupilot_plan(b.instance, &id, &id) else {
                problems.push(format!(
                    "instance {}: ArduPilot's IMUs are 0, 1 and 2",
                    b.instance
                ));
                return (Vec::new(), Vec::new(), Vec::new());
            };
            let mut writes = p.writes;
            let mut ids = p.ids.clone();
            let mut required = p.ids;
            let compasses = names()
                .filter(|n| n.starts_with("COMPASS_"))
                .filter_map(|n| {
                    (0..3).find(|&c| compass::ardupilot(c, &mag).0.iter().any(|s| s.name == n))
                });
            let chosen = one_of(compasses, "compasses", problems);
            for c in 0..3 {
                let (w, dev_id) = compass::ardupilot(c, &mag);
                if Some(c) == chosen {
                    writes.extend(w);
                    required.push(dev_id.clone());
                }
                ids.push(dev_id);
            }
            (writes, ids, required)
        }
        Firmware::Px4 => {
            let slot = |kind: &str, problems: &mut Vec<String>| {
                one_of(names().filter_map(|n| px4_slot(n, kind)), kind, problems)
            };
            let (a, g, m) = (
                slot("CAL_ACC", problems),
                slot("CAL_GYRO", problems),
                slot("CAL_MAG", problems),
            );
            let p = flightstack::px4_plan(
                (a.unwrap_or(0), g.unwrap_or(0)),
                Vec::new(),
                b.instance,
                &id,
                &id,
            );
            let mut writes: Vec<ParamSpec> = p
                .writes
                .into_iter()
                .filter(|s| match part_of(&s.name) {
                    Part::Accelerometer => a.is_some(),
                    _ => g.is_some(),
                })
                .collect();
            let mut required = Vec::new();
            for (kind, k) in [("CAL_ACC", a), ("CAL_GYRO", g), ("CAL_MAG", m)] {
                if let Some(k) = k {
                    required.push(format!("{kind}{k}_ID"));
                }
            }
            if let Some(k) = m {
                writes.extend(compass::px4(k, &mag));
            }
            let ids = ["CAL_ACC", "CAL_GYRO", "CAL_MAG"]
                .iter()
                .flat_map(|kind| (0..PX4_SLOTS).map(move |k| format!("{kind}{k}_ID")))
                .collect();
            (writes, ids, required)
        }
        Firmware::Witmotion => (witmotion_plan([0.0; 6]).writes, Vec::new(), Vec::new()),
        Firmware::Memscal => {
            let i = TriadCalibration::identity();
            let p = memscal_plan(&Correction::new(i, i));
            (p.writes, Vec::new(), Vec::new())
        }
    }
}

/// The write that puts `backup` back, each value checked as a write's would be; refused when
/// it holds anything a write of its firmware, instance and compass would not change, a value
/// the firmware does not take, or (a flight stack) not the device IDs to match the board with.
pub fn checked_plan(backup: &Backup) -> Result<WritePlan, BackupRefused> {
    let mut problems = Vec::new();
    let (specs, id_names, required) = allowed(backup, &mut problems);
    let fw = backup.firmware.name();
    let of = format!("{fw} IMU {}", backup.instance);
    let by_name: BTreeMap<&str, &ParamSpec> = specs.iter().map(|s| (s.name.as_str(), s)).collect();
    let mut writes = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    let mut ranges = 0;
    for h in &backup.params {
        if !seen.insert(h.name.as_str()) {
            problems.push(format!("{}: listed twice in the backup", h.name));
            continue;
        }
        let Some(spec) = by_name.get(h.name.as_str()) else {
            problems.push(format!(
                "{}: not a parameter a write of {of} changes (a restore puts back only what a write changed)",
                h.name
            ));
            continue;
        };
        let whole = whole_only(&h.name) && h.value.fract() != 0.0;
        if !(h.value.is_finite() && h.value >= spec.lo && h.value <= spec.hi) || whole {
            ranges += 1;
            let how = if whole { ", a whole number" } else { "" };
            problems.push(format!(
                "{} = {} ({}): outside {} … {}{how} ({})",
                h.name, h.value, spec.what, spec.lo, spec.hi, spec.limit_source
            ));
        }
        writes.push(ParamSpec {
            value: h.value,
            ..(*spec).clone()
        });
    }
    if backup.params.is_empty() {
        problems.push("the backup lists no parameters: nothing to put back".into());
    }
    for h in &backup.ids {
        if !id_names.contains(&h.name) {
            problems.push(format!("{}: not a device ID a write of {of} reads", h.name));
        }
    }
    let missing: Vec<&String> = required
        .iter()
        .filter(|n| !backup.ids.iter().any(|h| &h.name == *n))
        .collect();
    if !missing.is_empty() {
        problems.push(format!(
            "the backup lacks the device IDs {} (\"ids\" {}): without them the board cannot be matched",
            missing.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", "),
            if backup.ids.is_empty() { "is empty" } else { "is incomplete" }
        ));
    }
    if !problems.is_empty() {
        let only_ranges = problems.len() == ranges;
        return Err(BackupRefused {
            problems,
            only_ranges,
        });
    }
    Ok(WritePlan {
        firmware: backup.firmware,
        instance: backup.instance,
        slots: backup.slots.clone(),
        writes,
        ids: backup.ids.iter().map(|h| h.name.clone()).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::device::engine::{Held, BACKUP_FORMAT};

    fn backup(params: &[(&str, f64)], ids: &[(&str, f64)]) -> Backup {
        let held = |v: &[(&str, f64)]| {
            v.iter()
                .map(|(n, x)| Held {
                    name: n.to_string(),
                    value: *x,
                })
                .collect()
        };
        Backup {
            format: BACKUP_FORMAT.into(),
            version: 1,
            firmware: Firmware::Ardupilot,
            instance: 0,
            slots: "IMU 0".into(),
            device: "test".into(),
            created_utc: "2026-12-01T00:00:00Z".into(),
            unit: None,
            params: held(params),
            ids: held(ids),
        }
    }

    const IDS: [(&str, f64); 2] = [("INS_ACC_ID", 1.0), ("INS_GYR_ID", 2.0)];

    #[test]
    fn a_backup_a_write_would_make_is_restored_and_edits_are_refused() {
        let good = backup(&[("INS_ACCOFFS_X", 0.1), ("INS_GYR_CAL", 1.0)], &IDS);
        let p = checked_plan(&good).unwrap();
        assert_eq!(p.writes[0].hi, 3.5);
        for (params, ids, said, ranges) in [
            (
                vec![("INS_ACCOFFS_X", 1e30)],
                IDS.to_vec(),
                "outside -3.5 … 3.5",
                true,
            ),
            (
                vec![("INS_ACCSCAL_X", 5.0)],
                IDS.to_vec(),
                "outside 0.8 … 1.2",
                true,
            ),
            (
                vec![("INS_GYR_CAL", 7.0)],
                IDS.to_vec(),
                "INS_GYR_CAL = 7",
                true,
            ),
            (
                vec![("INS_GYR_CAL", 0.5)],
                IDS.to_vec(),
                "a whole number",
                true,
            ),
            (
                vec![("SYSID_THISMAV", 42.0)],
                IDS.to_vec(),
                "SYSID_THISMAV: not a parameter",
                false,
            ),
            (
                vec![("INS_ACC2OFFS_X", 0.1)],
                IDS.to_vec(),
                "INS_ACC2OFFS_X: not a parameter a write of ardupilot IMU 0",
                false,
            ),
            (
                vec![("INS_ACCOFFS_X", 0.1)],
                vec![],
                "\"ids\" is empty",
                false,
            ),
        ] {
            let e = checked_plan(&backup(&params, &ids)).unwrap_err();
            let text = e.problems.join("; ");
            assert!(text.contains(said), "{text}");
            assert_eq!(e.only_ranges, ranges, "{text}");
        }
    }

    #[test]
    fn parts_are_told_by_name() {
        assert_eq!(part_of("INS_GYR_CAL"), Part::Gyroscope);
        assert_eq!(part_of("CAL_ACC2_XSCALE"), Part::Accelerometer);
        assert_eq!(part_of("CAL_MAG0_XOFF"), Part::Compass);
        assert_eq!(part_of("GZOFFSET"), Part::Gyroscope);
        assert_eq!(part_of("A.m_xy"), Part::Accelerometer);
        assert_eq!(part_of("SYSID_THISMAV"), Part::Other);
        assert_eq!(px4_slot("CAL_ACC2_XOFF", "CAL_ACC"), Some(2));
        assert_eq!(px4_slot("CAL_ACC2_XOFF", "CAL_GYRO"), None);
    }
}
