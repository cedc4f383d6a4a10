//! The one write procedure every firmware goes through: refuse what the firmware cannot take
//! before anything is sent; read what the unit holds (the backup, saved by the caller before the
//! first write); write each value and compare its echo; store; read every written value back and
//! every device ID again; and when anything fails half-way, put back what had been changed and
//! say which parameter is in which state.

use super::{DeviceError, Firmware, ParamDevice};
use serde::{Deserialize, Serialize};

/// One value to write, with the range the firmware takes.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamSpec {
    /// The parameter or register (`INS_ACCOFFS_X`, `CAL_GYRO0_ZOFF`, `AXOFFSET`, `A.k_x`).
    pub name: String,
    /// The value to write, in the firmware's units.
    pub value: f64,
    /// The lowest value it takes.
    pub lo: f64,
    /// The highest value it takes.
    pub hi: f64,
    /// What it is, in words with its unit.
    pub what: String,
    /// Where the range comes from (the firmware's documentation, or memscal's own limit).
    pub limit_source: String,
}

/// What a write to one unit is.
#[derive(Clone, Debug, PartialEq)]
pub struct WritePlan {
    /// The unit's firmware.
    pub firmware: Firmware,
    /// `--imu N`.
    pub instance: u8,
    /// The slots written, in words (`IMU 1 (INS_ACC2*, INS_GYR2*)`, `CAL_ACC0_*, CAL_GYRO1_*`).
    pub slots: String,
    /// Every value written, in order.
    pub writes: Vec<ParamSpec>,
    /// Device IDs (and other parameters) read before and after and never written.
    pub ids: Vec<String>,
}

/// A parameter and its value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Held {
    /// The parameter or register.
    pub name: String,
    /// Its value, in the firmware's units.
    pub value: f64,
}

/// The `format` of a backup file.
pub const BACKUP_FORMAT: &str = "memscal-device-backup";

/// What the unit held before a write: the backup file (`device write --restore` puts it back).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Backup {
    /// Always [`BACKUP_FORMAT`].
    pub format: String,
    /// Always 1.
    pub version: u32,
    /// The unit's firmware.
    pub firmware: Firmware,
    /// `--imu N`.
    pub instance: u8,
    /// The slots, in words.
    pub slots: String,
    /// The unit, in words (port, system id).
    pub device: String,
    /// When it was read, UTC.
    pub created_utc: String,
    /// The unit's own identity when it tells one (memscal firmware's serial, a flight
    /// controller's board UID); a restore onto a unit that tells another is refused.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
    /// Every parameter the write changes, as it was.
    pub params: Vec<Held>,
    /// The device IDs, as they were (never written).
    pub ids: Vec<Held>,
}

/// How far a write has come, for a progress bar (the wizard) or a line (the command).
#[derive(Clone, Debug, PartialEq)]
pub enum Progress {
    /// Reading value `k` of `n` (the backup, or the IDs).
    Reading {
        /// The parameter.
        name: String,
        /// 1-based.
        k: usize,
        /// How many.
        n: usize,
    },
    /// Writing value `k` of `n`.
    Writing {
        /// The parameter.
        name: String,
        /// 1-based.
        k: usize,
        /// How many.
        n: usize,
    },
    /// Reading back value `k` of `n`.
    Checking {
        /// The parameter.
        name: String,
        /// 1-based.
        k: usize,
        /// How many.
        n: usize,
    },
    /// Putting a parameter back after a failure.
    Restoring {
        /// The parameter.
        name: String,
    },
}

/// Where one parameter stands after a write.
#[derive(Clone, Debug, PartialEq)]
pub enum State {
    /// Not changed (not reached, or the same value already).
    Untouched,
    /// Written, echoed and read back.
    Written,
    /// Written, then put back to its old value after a later failure.
    Restored,
    /// Changed and could not be put back: it holds something else than before (the reason).
    NotRestored(String),
}

/// One parameter's line in a write's account.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The parameter.
    pub name: String,
    /// Its value before.
    pub before: f64,
    /// The value asked.
    pub asked: f64,
    /// Where it stands.
    pub state: State,
}

/// A write that stopped half-way: why, and where each parameter stands.
#[derive(Debug, thiserror::Error)]
#[error("{cause}; {}", summary(.rows))]
pub struct WriteFailed {
    /// What stopped it.
    pub cause: DeviceError,
    /// Every parameter of the plan.
    pub rows: Vec<Row>,
}

/// Each parameter's state in words: `INS_ACCOFFS_X restored to 0.1, INS_ACCOFFS_Y untouched`.
pub fn summary(rows: &[Row]) -> String {
    let parts: Vec<String> = rows
        .iter()
        .map(|r| match &r.state {
            State::Untouched => format!("{} untouched ({})", r.name, r.before),
            State::Written => format!("{} written ({})", r.name, r.asked),
            State::Restored => format!("{} restored to {}", r.name, r.before),
            State::NotRestored(why) => {
                format!("{} NOT restored (was {}, {why})", r.name, r.before)
            }
        })
        .collect();
    format!("parameters: {}", parts.join(", "))
}

/// Whether the unit's value is the one wanted, to the unit's own rounding.
pub fn same(held: f64, wanted: f64) -> bool {
    (held - wanted).abs() <= 1e-9 + 1e-6 * wanted.abs()
}

/// Every value outside what the firmware takes, in words (empty when all are inside): checked
/// before anything is sent.
pub fn refusals(plan: &WritePlan) -> Vec<String> {
    plan.writes
        .iter()
        .filter(|s| {
            let whole = super::whole_only(&s.name) && s.value.fract() != 0.0;
            !(s.value.is_finite() && s.value >= s.lo && s.value <= s.hi) || whole
        })
        .map(|s| {
            format!(
                "{} = {} ({}): outside {} … {} ({}): nothing is written; check the calibration (memscal verify) or the instance",
                s.name, crate::io::device::shown(s.value), s.what, s.lo, s.hi, s.limit_source
            )
        })
        .collect()
}

/// Read every parameter the plan writes and every ID: the backup.
pub fn read_backup(
    dev: &mut dyn ParamDevice,
    plan: &WritePlan,
    progress: &mut dyn FnMut(Progress),
) -> Result<Backup, DeviceError> {
    let names: Vec<&String> = plan
        .writes
        .iter()
        .map(|s| &s.name)
        .chain(&plan.ids)
        .collect();
    let n = names.len();
    let mut held = Vec::new();
    for (k, name) in names.into_iter().enumerate() {
        progress(Progress::Reading {
            name: name.clone(),
            k: k + 1,
            n,
        });
        held.push(Held {
            name: name.clone(),
            value: dev.read(name)?,
        });
    }
    let ids = held.split_off(plan.writes.len());
    Ok(Backup {
        format: BACKUP_FORMAT.into(),
        version: 1,
        firmware: plan.firmware,
        instance: plan.instance,
        slots: plan.slots.clone(),
        device: dev.describe(),
        created_utc: crate::io::history::now_utc(),
        unit: dev.identity(),
        params: held,
        ids,
    })
}

/// Write the plan (its backup read first), compare each echo, store, read every value back and
/// every ID again. On a failure the parameters changed are put back and the error says where
/// each one stands.
pub fn write(
    dev: &mut dyn ParamDevice,
    plan: &WritePlan,
    backup: &Backup,
    progress: &mut dyn FnMut(Progress),
) -> Result<Vec<Row>, WriteFailed> {
    let mut rows: Vec<Row> = plan
        .writes
        .iter()
        .zip(&backup.params)
        .map(|(s, b)| Row {
            name: s.name.clone(),
            before: b.value,
            asked: dev.representable(&s.name, s.value),
            state: State::Untouched,
        })
        .collect();
    let n = rows.len();
    for k in 0..n {
        progress(Progress::Writing {
            name: rows[k].name.clone(),
            k: k + 1,
            n,
        });
        // Counted as changed before the answer: a lost echo may still have been applied.
        rows[k].state = State::Written;
        let result = dev.write(&rows[k].name, plan.writes[k].value);
        let failure = match result {
            Ok(echo) if same(echo, rows[k].asked) => None,
            Ok(echo) => Some(DeviceError::Mismatch {
                name: rows[k].name.clone(),
                asked: rows[k].asked,
                held: echo,
                tries: 1,
            }),
            Err(e) => {
                // A value the unit refused (its own answer, before taking it) was not applied:
                // nothing to put back for it.
                if matches!(e, DeviceError::Refused { .. }) {
                    rows[k].state = State::Untouched;
                }
                Some(e)
            }
        };
        if let Some(cause) = failure {
            return Err(roll_back(dev, rows, cause, progress));
        }
    }
    if let Err(cause) = dev.save() {
        return Err(roll_back(dev, rows, cause, progress));
    }
    if let Err(cause) = check(dev, &rows, backup, progress) {
        return Err(roll_back(dev, rows, cause, progress));
    }
    Ok(rows)
}

/// Every written value read back, every ID read again and compared with the backup.
fn check(
    dev: &mut dyn ParamDevice,
    rows: &[Row],
    backup: &Backup,
    progress: &mut dyn FnMut(Progress),
) -> Result<(), DeviceError> {
    let wanted: Vec<(&str, f64, bool)> = rows
        .iter()
        .map(|r| (r.name.as_str(), r.asked, false))
        .chain(backup.ids.iter().map(|h| (h.name.as_str(), h.value, true)))
        .collect();
    let n = wanted.len();
    for (k, (name, want, id)) in wanted.into_iter().enumerate() {
        progress(Progress::Checking {
            name: name.to_string(),
            k: k + 1,
            n,
        });
        let got = dev.read(name)?;
        if same(got, want) {
            continue;
        }
        return Err(match id {
            true => DeviceError::IdChanged {
                name: name.to_string(),
                before: want,
                now: got,
            },
            false => DeviceError::Mismatch {
                name: name.to_string(),
                asked: want,
                held: got,
                tries: 1,
            },
        });
    }
    Ok(())
}

/// Put back every parameter marked changed, newest first, then store.
fn roll_back(
    dev: &mut dyn ParamDevice,
    mut rows: Vec<Row>,
    cause: DeviceError,
    progress: &mut dyn FnMut(Progress),
) -> WriteFailed {
    for r in rows.iter_mut().rev().filter(|r| r.state == State::Written) {
        progress(Progress::Restoring {
            name: r.name.clone(),
        });
        r.state = match dev.write(&r.name, r.before) {
            Ok(echo) if same(echo, dev.representable(&r.name, r.before)) => State::Restored,
            Ok(echo) => State::NotRestored(format!("it holds {echo}")),
            Err(e) => State::NotRestored(e.to_string()),
        };
    }
    if let Err(e) = dev.save() {
        for r in rows.iter_mut().filter(|r| r.state == State::Restored) {
            r.state = State::NotRestored(format!("not stored: {e}"));
        }
    }
    WriteFailed { cause, rows }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    /// A unit whose `fail_at`th write is refused.
    struct Fake {
        values: BTreeMap<String, f64>,
        writes: usize,
        fail_at: Option<usize>,
    }

    impl ParamDevice for Fake {
        fn describe(&self) -> String {
            "fake".into()
        }
        fn read(&mut self, name: &str) -> Result<f64, DeviceError> {
            Ok(*self.values.get(name).unwrap_or(&0.0))
        }
        fn write(&mut self, name: &str, value: f64) -> Result<f64, DeviceError> {
            self.writes += 1;
            if Some(self.writes) == self.fail_at {
                return Err(DeviceError::NoReply {
                    what: name.into(),
                    tries: 3,
                    wait_ms: 1,
                });
            }
            self.values.insert(name.into(), value);
            Ok(value as f32 as f64)
        }
        fn save(&mut self) -> Result<(), DeviceError> {
            Ok(())
        }
    }

    fn plan() -> WritePlan {
        let spec = |n: &str, v: f64| ParamSpec {
            name: n.into(),
            value: v,
            lo: -1.0,
            hi: 2.0,
            what: "x".into(),
            limit_source: "test".into(),
        };
        WritePlan {
            firmware: Firmware::Ardupilot,
            instance: 0,
            slots: "IMU 0".into(),
            writes: vec![spec("A", 1.5), spec("B", 0.25), spec("C", -0.5)],
            ids: vec!["ID".into()],
        }
    }

    fn fake(fail_at: Option<usize>) -> Fake {
        let values = [("A", 1.0), ("B", 0.0), ("C", 0.0), ("ID", 77.0)]
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect();
        Fake {
            values,
            writes: 0,
            fail_at,
        }
    }

    #[test]
    fn a_whole_write_is_echoed_read_back_and_ids_kept() {
        let mut dev = fake(None);
        let b = read_backup(&mut dev, &plan(), &mut |_| {}).unwrap();
        assert_eq!(b.params[0].value, 1.0);
        assert_eq!(b.ids[0].value, 77.0);
        let rows = write(&mut dev, &plan(), &b, &mut |_| {}).unwrap();
        assert!(rows.iter().all(|r| r.state == State::Written));
        assert_eq!(dev.values["C"], -0.5);
    }

    #[test]
    fn a_failure_half_way_puts_back_what_changed_and_names_each_state() {
        let mut dev = fake(Some(3));
        let b = read_backup(&mut dev, &plan(), &mut |_| {}).unwrap();
        let e = write(&mut dev, &plan(), &b, &mut |_| {}).unwrap_err();
        assert_eq!(dev.values["A"], 1.0);
        assert_eq!(dev.values["B"], 0.0);
        let states: Vec<&State> = e.rows.iter().map(|r| &r.state).collect();
        assert_eq!(
            states,
            [&State::Restored, &State::Restored, &State::Restored]
        );
        let text = e.to_string();
        assert!(
            text.contains("A restored to 1") && text.contains("C restored to 0"),
            "{text}"
        );
    }

    #[test]
    fn out_of_range_values_are_named_before_anything() {
        let mut p = plan();
        p.writes[1].value = 7.0;
        let r = refusals(&p);
        assert_eq!(r.len(), 1);
        assert!(
            r[0].starts_with("B = 7 (x): outside -1 … 2 (test)"),
            "{}",
            r[0]
        );
    }
}
