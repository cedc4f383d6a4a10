//! The history's schema, one numbered migration at a time. A migration is never changed once
//! released: a later one alters what an earlier one made. Each backend has its own words for
//! the same tables (an auto-numbered key, 64-bit integers).

/// The schema version this memscal writes and reads.
pub const LATEST: i64 = 3;

/// The bookkeeping table, created before any migration.
pub const SCHEMA_TABLE: &str =
    "CREATE TABLE IF NOT EXISTS memscal_schema (version BIGINT NOT NULL, applied_utc TEXT NOT NULL)";

/// SQLite: migration `n` is `SQLITE[n - 1]`, statements separated by `;`.
pub const SQLITE: [&str; LATEST as usize] = [
    r"
CREATE TABLE calibrations (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    recorded_utc TEXT NOT NULL,
    serial TEXT NOT NULL,
    created_utc TEXT NOT NULL,
    operator TEXT NOT NULL,
    bench TEXT NOT NULL,
    site TEXT NOT NULL,
    plan TEXT NOT NULL,
    method TEXT NOT NULL,
    software TEXT NOT NULL,
    simulated INTEGER NOT NULL,
    calibration_json TEXT NOT NULL,
    calibration_sha256 TEXT NOT NULL,
    recording_sha256 TEXT NOT NULL,
    path TEXT NOT NULL
);
CREATE INDEX calibrations_serial ON calibrations (serial, created_utc);
CREATE INDEX calibrations_created ON calibrations (created_utc);
CREATE TABLE verifications (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    recorded_utc TEXT NOT NULL,
    serial TEXT NOT NULL,
    created_utc TEXT NOT NULL,
    operator TEXT NOT NULL,
    bench TEXT NOT NULL,
    calibration_sha256 TEXT NOT NULL,
    passed INTEGER NOT NULL,
    checks INTEGER NOT NULL,
    failures INTEGER NOT NULL,
    result_json TEXT NOT NULL,
    calibration_path TEXT NOT NULL
);
CREATE INDEX verifications_serial ON verifications (serial, created_utc)
",
    DEVICE_WRITES_SQLITE,
    VERIFICATION_SHA,
];

/// PostgreSQL: the same tables.
pub const POSTGRES: [&str; LATEST as usize] = [
    r"
CREATE TABLE calibrations (
    id BIGSERIAL PRIMARY KEY,
    recorded_utc TEXT NOT NULL,
    serial TEXT NOT NULL,
    created_utc TEXT NOT NULL,
    operator TEXT NOT NULL,
    bench TEXT NOT NULL,
    site TEXT NOT NULL,
    plan TEXT NOT NULL,
    method TEXT NOT NULL,
    software TEXT NOT NULL,
    simulated BIGINT NOT NULL,
    calibration_json TEXT NOT NULL,
    calibration_sha256 TEXT NOT NULL,
    recording_sha256 TEXT NOT NULL,
    path TEXT NOT NULL
);
CREATE INDEX calibrations_serial ON calibrations (serial, created_utc);
CREATE INDEX calibrations_created ON calibrations (created_utc);
CREATE TABLE verifications (
    id BIGSERIAL PRIMARY KEY,
    recorded_utc TEXT NOT NULL,
    serial TEXT NOT NULL,
    created_utc TEXT NOT NULL,
    operator TEXT NOT NULL,
    bench TEXT NOT NULL,
    calibration_sha256 TEXT NOT NULL,
    passed BIGINT NOT NULL,
    checks BIGINT NOT NULL,
    failures BIGINT NOT NULL,
    result_json TEXT NOT NULL,
    calibration_path TEXT NOT NULL
);
CREATE INDEX verifications_serial ON verifications (serial, created_utc)
",
    DEVICE_WRITES_POSTGRES,
    VERIFICATION_SHA,
];

/// Migration 2 for SQLite: what was written into which unit (`devices.rs`).
const DEVICE_WRITES_SQLITE: &str = r"
CREATE TABLE device_writes (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    recorded_utc TEXT NOT NULL,
    serial TEXT NOT NULL,
    firmware TEXT NOT NULL,
    instance BIGINT NOT NULL,
    slots TEXT NOT NULL,
    device TEXT NOT NULL,
    ids_json TEXT NOT NULL,
    values_json TEXT NOT NULL,
    outcome TEXT NOT NULL,
    calibration_sha256 TEXT NOT NULL,
    backup_path TEXT NOT NULL
);
CREATE INDEX device_writes_serial ON device_writes (serial, recorded_utc)
";

/// Migration 2 for PostgreSQL.
const DEVICE_WRITES_POSTGRES: &str = r"
CREATE TABLE device_writes (
    id BIGSERIAL PRIMARY KEY,
    recorded_utc TEXT NOT NULL,
    serial TEXT NOT NULL,
    firmware TEXT NOT NULL,
    instance BIGINT NOT NULL,
    slots TEXT NOT NULL,
    device TEXT NOT NULL,
    ids_json TEXT NOT NULL,
    values_json TEXT NOT NULL,
    outcome TEXT NOT NULL,
    calibration_sha256 TEXT NOT NULL,
    backup_path TEXT NOT NULL
);
CREATE INDEX device_writes_serial ON device_writes (serial, recorded_utc)
";

/// Migration 3, both backends: the SHA-256 of the verification file `verify` wrote (empty when
/// it wrote none), so that `report --db` can tell an edited file from the one recorded.
const VERIFICATION_SHA: &str =
    "ALTER TABLE verifications ADD COLUMN verification_sha256 TEXT NOT NULL DEFAULT ''";

/// A key for PostgreSQL's advisory lock: two benches migrating one server at once take turns.
pub const PG_LOCK: i64 = 0x6d656d7363616c; // "memscal"
