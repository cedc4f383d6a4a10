//! What was written into which unit: one row per `device write` or restore, with the
//! firmware, the instance and slots, the device IDs, every value before and after, and the
//! time. A table of its own (migration 2), so the calibrations' tables are unchanged.

use super::store::Store;
use super::HistoryError;

const INSERT: &str = "INSERT INTO device_writes (recorded_utc, serial, firmware, instance, slots, \
    device, ids_json, values_json, outcome, calibration_sha256, backup_path) \
    VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11) RETURNING id";

const SELECT: &str = "SELECT id, recorded_utc, serial, firmware, instance, slots, device, \
    ids_json, values_json, outcome, calibration_sha256, backup_path FROM device_writes \
    WHERE serial = ?1 ORDER BY recorded_utc, id";

/// One write into a unit.
#[derive(Clone, Debug, PartialEq)]
pub struct DeviceWriteEntry {
    /// The unit's serial (the calibration's `metadata.unit_serial`; empty for a restore).
    pub serial: String,
    /// `ardupilot`, `px4`, `witmotion` or `memscal`.
    pub firmware: String,
    /// `--imu N`.
    pub instance: i64,
    /// The slots written, in words.
    pub slots: String,
    /// The unit, in words (port, system id).
    pub device: String,
    /// The device IDs read before and after, JSON `{"name": value}`.
    pub ids_json: String,
    /// Every value, JSON `[{"name", "before", "asked", "state"}]`.
    pub values_json: String,
    /// `written`, `restored` (a `--restore`), or `failed: …` (what was put back is in the values).
    pub outcome: String,
    /// SHA-256 of the calibration file written (empty for a restore).
    pub calibration_sha256: String,
    /// The backup file of the values before.
    pub backup_path: String,
}

/// A row read back, with its number and the time it was recorded.
#[derive(Clone, Debug, PartialEq)]
pub struct DeviceWriteRecord {
    /// The row's number.
    pub id: i64,
    /// When it was recorded, UTC.
    pub recorded_utc: String,
    /// The row.
    pub entry: DeviceWriteEntry,
}

fn text(s: &str) -> String {
    s.to_string()
}

impl Store {
    /// Record one write into a unit, in its own transaction; its number.
    pub fn add_device_write(&mut self, e: &DeviceWriteEntry) -> Result<i64, HistoryError> {
        let now = super::now_utc();
        let target = self.target().to_string();
        match self {
            Store::Sqlite { conn, .. } => {
                let mut run = || -> rusqlite::Result<i64> {
                    let tx = conn.transaction()?;
                    let id = tx.query_row(
                        INSERT,
                        rusqlite::params![
                            now,
                            e.serial,
                            e.firmware,
                            e.instance,
                            e.slots,
                            e.device,
                            e.ids_json,
                            e.values_json,
                            e.outcome,
                            e.calibration_sha256,
                            e.backup_path
                        ],
                        |r| r.get(0),
                    )?;
                    tx.commit()?;
                    Ok(id)
                };
                run().map_err(|source| HistoryError::Sqlite { target, source })
            }
            Store::Postgres { client, .. } => {
                let sql = INSERT.replace('?', "$");
                let mut run = || -> Result<i64, postgres::Error> {
                    let mut tx = client.transaction()?;
                    let row = tx.query_one(
                        &sql,
                        &[
                            &now,
                            &e.serial,
                            &e.firmware,
                            &e.instance,
                            &e.slots,
                            &e.device,
                            &e.ids_json,
                            &e.values_json,
                            &e.outcome,
                            &e.calibration_sha256,
                            &e.backup_path,
                        ],
                    )?;
                    let id: i64 = row.try_get(0)?;
                    tx.commit()?;
                    Ok(id)
                };
                run().map_err(|source| HistoryError::Postgres { target, source })
            }
        }
    }

    /// A unit's writes, oldest first.
    pub fn device_writes(&mut self, serial: &str) -> Result<Vec<DeviceWriteRecord>, HistoryError> {
        let target = self.target().to_string();
        match self {
            Store::Sqlite { conn, .. } => {
                let run = || -> rusqlite::Result<Vec<DeviceWriteRecord>> {
                    let mut st = conn.prepare(SELECT)?;
                    let rows = st.query_map([serial], |r| {
                        Ok(DeviceWriteRecord {
                            id: r.get(0)?,
                            recorded_utc: r.get(1)?,
                            entry: DeviceWriteEntry {
                                serial: r.get(2)?,
                                firmware: r.get(3)?,
                                instance: r.get(4)?,
                                slots: r.get(5)?,
                                device: r.get(6)?,
                                ids_json: r.get(7)?,
                                values_json: r.get(8)?,
                                outcome: r.get(9)?,
                                calibration_sha256: r.get(10)?,
                                backup_path: r.get(11)?,
                            },
                        })
                    })?;
                    rows.collect()
                };
                run().map_err(|source| HistoryError::Sqlite { target, source })
            }
            Store::Postgres { client, .. } => {
                let sql = SELECT.replace('?', "$");
                let mut run = || -> Result<Vec<DeviceWriteRecord>, postgres::Error> {
                    let rows = client.query(&sql, &[&text(serial)])?;
                    rows.iter()
                        .map(|r| {
                            Ok(DeviceWriteRecord {
                                id: r.try_get(0)?,
                                recorded_utc: r.try_get(1)?,
                                entry: DeviceWriteEntry {
                                    serial: r.try_get(2)?,
                                    firmware: r.try_get(3)?,
                                    instance: r.try_get(4)?,
                                    slots: r.try_get(5)?,
                                    device: r.try_get(6)?,
                                    ids_json: r.try_get(7)?,
                                    values_json: r.try_get(8)?,
                                    outcome: r.try_get(9)?,
                                    calibration_sha256: r.try_get(10)?,
                                    backup_path: r.try_get(11)?,
                                },
                            })
                        })
                        .collect()
                };
                run().map_err(|source| HistoryError::Postgres { target, source })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::history::Target;

    #[test]
    fn a_write_is_kept_and_listed_by_serial() {
        let dir = tempfile::tempdir().unwrap();
        let mut s = Store::open(&Target::Sqlite(dir.path().join("h.sqlite"))).unwrap();
        assert_eq!(
            s.schema_version().unwrap(),
            super::super::migrations::LATEST
        );
        let e = DeviceWriteEntry {
            serial: "SN1".into(),
            firmware: "px4".into(),
            instance: 1,
            slots: "CAL_ACC1_*".into(),
            device: "px4 on /dev/ttyACM0".into(),
            ids_json: r#"{"CAL_ACC1_ID":1310996}"#.into(),
            values_json: "[]".into(),
            outcome: "written".into(),
            calibration_sha256: "ab".into(),
            backup_path: "/tmp/b.json".into(),
        };
        s.add_device_write(&e).unwrap();
        let got = s.device_writes("SN1").unwrap();
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].entry, e);
        assert!(s.device_writes("SN2").unwrap().is_empty());
    }
}
