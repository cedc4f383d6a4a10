//! What `memscal device write` checks before a value is sent, beyond the firmware's ranges:
//! that the unit is the file's (its own identity against `unit_serial`), that a file already
//! composed into this unit is not composed again (`--on-top`, from the history), that a triad
//! the file did not calibrate is left alone, and that a restore is a write like any other
//! (`io::device::restore`). docs/device.md, section 3.

use super::{Exit, Failure};
use crate::io::device::engine::{self, Backup, WritePlan};
use crate::io::device::restore::{part_of, Part};
use crate::io::device::Firmware;
use crate::io::device::ParamDevice;
use crate::io::history::Store;
use std::io::Write;

/// `serial` (a file's `unit_serial`) and `identity` (what the unit tells) name the same unit:
/// equal ignoring case, separators and a `0x`; or, for a board UID in hex, its decimal value.
pub fn same_unit(serial: &str, identity: &str) -> bool {
    let norm = |s: &str| {
        let s: String = s
            .trim()
            .chars()
            .filter(|c| !matches!(c, ':' | '-' | ' ' | '_'))
            .collect::<String>()
            .to_ascii_uppercase();
        let s = s.strip_prefix("0X").unwrap_or(&s).to_string();
        s.trim_start_matches('0').to_string()
    };
    if norm(serial) == norm(identity) {
        return true;
    }
    let hex = u64::from_str_radix(identity.trim(), 16).ok();
    let dec = serial.trim().parse::<u64>().ok();
    hex.is_some() && hex == dec
}

/// What the identity check found, for the output and the history.
pub struct UnitCheck {
    /// `Some(words)` when `--force-unit` wrote onto a unit that says it is another.
    pub forced: Option<String>,
}

/// The unit's own identity against the file's `unit_serial`, before anything is written: a
/// unit that tells another is refused (exit 1) naming both, unless `--force-unit`.
pub fn check_unit(
    dev: &dyn ParamDevice,
    serial: &str,
    force: bool,
    out: &mut dyn Write,
) -> Result<UnitCheck, Failure> {
    let Some(id) = dev.identity() else {
        return Ok(UnitCheck { forced: None });
    };
    if serial.trim().is_empty() {
        let _ = writeln!(
            out,
            "note: the unit says it is {id}; the calibration names no unit_serial, so it cannot be matched (fit --serial names it)"
        );
        return Ok(UnitCheck { forced: None });
    }
    if same_unit(serial, &id) {
        let _ = writeln!(out, "unit: {id}, the calibration's unit_serial");
        return Ok(UnitCheck { forced: None });
    }
    let words = format!("the calibration is of unit {serial}, the unit says it is {id}");
    if !force {
        return Err(Failure::error(format!(
            "{words}: nothing was written. Write the calibration made for {id}, or give --force-unit to write {serial}'s values into it on purpose"
        )));
    }
    let _ = writeln!(
        out,
        "--force-unit: {words}; writing anyway (recorded so in the history)"
    );
    Ok(UnitCheck {
        forced: Some(words),
    })
}

/// `--on-top` of a file whose SHA-256 the history says was already written into this unit
/// (same firmware, instance and device IDs): refused, it would compose the same correction
/// twice. Without a history it cannot be known, and is said.
pub fn check_composed_once(
    store: Option<&mut Store>,
    (on_top, firmware, imu): (bool, Firmware, u8),
    serial: &str,
    sha: &str,
    ids_json: &str,
    out: &mut dyn Write,
) -> Result<(), Failure> {
    if !on_top {
        return Ok(());
    }
    let Some(store) = store else {
        let _ = writeln!(
            out,
            "note: no history (--no-history): whether this file was composed into the unit before cannot be checked"
        );
        return Ok(());
    };
    let rows = store
        .device_writes(serial)
        .map_err(super::history::history_failure)?;
    let fw = firmware.name();
    let earlier = rows.iter().find(|r| {
        let e = &r.entry;
        e.calibration_sha256 == sha
            && e.outcome.starts_with("written")
            && e.firmware == fw
            && e.instance == imu as i64
            && e.ids_json == ids_json
    });
    match earlier {
        Some(r) => Err(Failure::refused(format!(
            "--on-top: this calibration file (SHA-256 {sha}) was already written into this unit on {} (history {}, device write {}): composing it again would apply it twice; nothing was written. If the unit was reset since, write it without --on-top",
            r.recorded_utc,
            store.target(),
            r.id
        ))),
        None => Ok(()),
    }
}

/// The device IDs of a backup as the history stores them: `{"NAME": value}`.
pub fn ids_json(b: &Backup) -> String {
    let ids: serde_json::Map<String, serde_json::Value> = b
        .ids
        .iter()
        .map(|h| (h.name.clone(), serde_json::json!(h.value)))
        .collect();
    serde_json::Value::Object(ids).to_string()
}

/// The plan without the parameters of a triad the file did not calibrate (`not_calibrated`):
/// those are never written, whatever the firmware. Refused when nothing is left to write.
pub fn only_calibrated(
    mut plan: WritePlan,
    calibrated: (bool, bool),
) -> Result<WritePlan, Failure> {
    plan.writes.retain(|s| match part_of(&s.name) {
        Part::Accelerometer => calibrated.0,
        Part::Gyroscope => calibrated.1,
        _ => true,
    });
    if plan.writes.is_empty() {
        return Err(Failure::refused(
            "nothing to write: the calibration calibrated no triad this firmware holds (its accelerometer and gyroscope are not_calibrated, and this unit takes no magnetometer memscal writes); the unit is unchanged",
        ));
    }
    Ok(plan)
}

/// Whether the unit holds every value of the plan already (to its own rounding).
pub fn holds_already(dev: &dyn ParamDevice, plan: &WritePlan, before: &Backup) -> bool {
    plan.writes
        .iter()
        .zip(&before.params)
        .all(|(s, h)| engine::same(h.value, dev.representable(&s.name, s.value)))
}

/// The exact command that puts `backup` back, for a message after a failed write.
pub fn restore_command(
    (firmware, port, imu): (Firmware, Option<&str>, u8),
    backup: &std::path::Path,
) -> String {
    let mut c = format!(
        "memscal device write --restore '{}' --firmware {}",
        backup.display(),
        firmware.name()
    );
    if let Some(p) = port {
        c += &format!(" --port '{p}'");
    }
    if imu != 0 {
        c += &format!(" --imu {imu}");
    }
    c
}

/// A backup refused before the unit is asked anything: exit 2 when only values are out of
/// range, else exit 1 (not a backup a write makes).
pub fn backup_refused(
    path: &std::path::Path,
    e: crate::io::device::restore::BackupRefused,
) -> Failure {
    let code = if e.only_ranges {
        Exit::Refused
    } else {
        Exit::Error
    };
    Failure::new(
        code,
        format!(
            "--restore {}: refused, nothing was written:\n  {}\nA restore is a write: it puts back only what a write of this firmware, IMU and compass changes, within the firmware's ranges, onto the board whose IDs it holds",
            path.display(),
            e.problems.join("\n  ")
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serials_match_in_their_usual_spellings() {
        assert!(same_unit("SIM-1", "SIM-1"));
        assert!(same_unit("sim1", "SIM-1"));
        assert!(!same_unit("U1", "SIM-1"));
        assert!(same_unit("0x00000000DEADBEEF", "00000000DEADBEEF"));
        assert!(same_unit(&0xDEAD_BEEFu64.to_string(), "00000000DEADBEEF"));
        assert!(!same_unit("12", "00000000DEADBEEF"));
    }
}
