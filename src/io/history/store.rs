//! An open history database, SQLite or PostgreSQL, behind one set of calls. The SQL is written
//! once with `?N` placeholders; PostgreSQL gets them as `$N`.

use super::migrations::{self, LATEST, PG_LOCK, SCHEMA_TABLE};
use super::{
    CalibrationEntry, CalibrationRecord, Filter, HistoryError, Target, VerificationEntry,
    VerificationRecord,
};
use std::time::Duration;

/// How long a SQLite writer waits for another bench's transaction to finish.
const SQLITE_WAIT: Duration = Duration::from_secs(60);

/// After this long waiting for SQLite's lock, the wait is said on standard error.
const SQLITE_SAY_AFTER: Duration = Duration::from_secs(2);

/// Each pause while SQLite's lock is held by another writer.
const SQLITE_PAUSE: Duration = Duration::from_millis(20);

/// The longest a PostgreSQL server may take to take the connection and answer the handshake
/// (a host that accepts TCP and never answers would otherwise hang the command for good).
pub const PG_WAIT: Duration = Duration::from_secs(10);

/// A statement the server takes longer than this over is cancelled by the server itself.
const PG_STATEMENT_MS: u64 = 30_000;

/// The database named in the lock-wait message (the busy handler takes no context).
static WAITING_ON: std::sync::Mutex<String> = std::sync::Mutex::new(String::new());

/// SQLite's busy handler: pause and retry, say what it waits for after a couple of seconds, and
/// give up after [`SQLITE_WAIT`] (the error then names the bound).
fn sqlite_busy(count: i32) -> bool {
    let waited = SQLITE_PAUSE * count.max(0) as u32;
    if waited >= SQLITE_WAIT {
        return false;
    }
    if waited == SQLITE_SAY_AFTER {
        let name = WAITING_ON.lock().map(|n| n.clone()).unwrap_or_default();
        eprintln!(
            "memscal: history database {name}: locked by another program (another bench writing?): waiting for it, at most {} s",
            SQLITE_WAIT.as_secs()
        );
    }
    std::thread::sleep(SQLITE_PAUSE);
    true
}

/// An open history, migrated to the latest schema (`LATEST`).
pub enum Store {
    /// A SQLite file.
    Sqlite {
        /// The open connection (its busy handler waits for another writer's lock).
        conn: rusqlite::Connection,
        /// The file's path, for messages.
        target: String,
    },
    /// A PostgreSQL server.
    Postgres {
        /// The connected client.
        client: Box<postgres::Client>,
        /// The URL with its password hidden, for messages.
        target: String,
    },
}

const INSERT_CALIBRATION: &str = "INSERT INTO calibrations (recorded_utc, serial, created_utc, \
    operator, bench, site, plan, method, software, simulated, calibration_json, \
    calibration_sha256, recording_sha256, path) \
    VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14) RETURNING id";

const SELECT_CALIBRATIONS: &str = "SELECT id, recorded_utc, serial, created_utc, operator, \
    bench, site, plan, method, software, simulated, calibration_json, calibration_sha256, \
    recording_sha256, path FROM calibrations \
    WHERE (CAST(?1 AS TEXT) IS NULL OR serial = CAST(?1 AS TEXT)) \
    AND (CAST(?2 AS TEXT) IS NULL OR created_utc >= CAST(?2 AS TEXT)) \
    ORDER BY created_utc, id";

const INSERT_VERIFICATION: &str = "INSERT INTO verifications (recorded_utc, serial, created_utc, \
    operator, bench, calibration_sha256, passed, checks, failures, result_json, \
    calibration_path, verification_sha256) \
    VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12) RETURNING id";

const SELECT_VERIFICATIONS: &str = "SELECT id, recorded_utc, serial, created_utc, operator, \
    bench, calibration_sha256, passed, checks, failures, result_json, calibration_path, \
    verification_sha256 FROM verifications WHERE serial = ?1 ORDER BY created_utc, id";

/// Either backend's own error, before it is named.
enum Raw {
    Sqlite(rusqlite::Error),
    Postgres(postgres::Error),
}

impl From<rusqlite::Error> for Raw {
    fn from(e: rusqlite::Error) -> Raw {
        Raw::Sqlite(e)
    }
}

impl From<postgres::Error> for Raw {
    fn from(e: postgres::Error) -> Raw {
        Raw::Postgres(e)
    }
}

/// `?N` as PostgreSQL's `$N`.
fn pg(sql: &str) -> String {
    sql.replace('?', "$")
}

impl Store {
    /// Open (creating a SQLite file and its folder when missing) and migrate.
    pub fn open(target: &Target) -> Result<Store, HistoryError> {
        let name = target.describe();
        let mut store = match target {
            Target::Sqlite(path) => {
                super::ensure_folder(path)?;
                let sq = |source| HistoryError::Sqlite {
                    target: name.clone(),
                    source,
                };
                let conn = rusqlite::Connection::open(path).map_err(sq)?;
                if let Ok(mut n) = WAITING_ON.lock() {
                    n.clone_from(&name);
                }
                conn.busy_handler(Some(sqlite_busy)).map_err(sq)?;
                if let Some(tables) = foreign_tables(&conn).map_err(sq)? {
                    return Err(HistoryError::Foreign {
                        target: name,
                        tables,
                    });
                }
                Store::Sqlite {
                    conn,
                    target: name.clone(),
                }
            }
            Target::Postgres(url) => Store::Postgres {
                client: Box::new(connect_pg(url, &name)?),
                target: name.clone(),
            },
        };
        store.migrate()?;
        Ok(store)
    }

    /// [`Store::open`], then a write tried and rolled back: a read-only file or folder, a
    /// read-only mount or a user without INSERT is found before the command writes anything.
    pub fn open_for_writing(target: &Target) -> Result<Store, HistoryError> {
        let mut store = Store::open(target)?;
        let name = store.target().to_string();
        let read_only = |why: String| HistoryError::ReadOnly {
            target: name.clone(),
            why,
        };
        let probe = "INSERT INTO memscal_schema (version, applied_utc) VALUES (-1, 'probe')";
        let tried = match &mut store {
            Store::Sqlite { conn, .. } => {
                if conn.is_readonly(rusqlite::MAIN_DB).unwrap_or(false) {
                    return Err(read_only(
                        "is read-only (its permissions forbid writing)".into(),
                    ));
                }
                let tx = conn.transaction().map_err(Raw::from);
                tx.and_then(|tx| tx.execute(probe, []).map_err(Raw::from))
                    .map(drop)
            }
            Store::Postgres { client, .. } => {
                let tx = client.transaction().map_err(Raw::from);
                tx.and_then(|mut tx| tx.execute(probe, &[]).map_err(Raw::from))
                    .map(drop)
            }
        };
        match tried {
            Ok(()) => Ok(store),
            Err(Raw::Sqlite(e)) if is_busy(&e) => Err(store.wrap(Raw::Sqlite(e))),
            Err(Raw::Sqlite(e)) => Err(read_only(format!("takes no write ({e})"))),
            Err(Raw::Postgres(e)) => Err(read_only(format!(
                "takes no write ({})",
                super::pg_cause(&e)
            ))),
        }
    }

    /// The database in words.
    pub fn target(&self) -> &str {
        match self {
            Store::Sqlite { target, .. } | Store::Postgres { target, .. } => target,
        }
    }

    /// A backend's error, naming the database.
    fn wrap(&self, e: Raw) -> HistoryError {
        let target = self.target().to_string();
        match e {
            Raw::Sqlite(source) if is_busy(&source) => HistoryError::Locked {
                target,
                secs: SQLITE_WAIT.as_secs(),
            },
            Raw::Sqlite(source) => HistoryError::Sqlite { target, source },
            Raw::Postgres(source) => HistoryError::Postgres { target, source },
        }
    }

    /// The schema version now in force (0 for a new database).
    pub fn schema_version(&mut self) -> Result<i64, HistoryError> {
        let sql = "SELECT COALESCE(MAX(version), 0) FROM memscal_schema";
        let got = match self {
            Store::Sqlite { conn, .. } => conn
                .query_row(sql, [], |r| r.get::<_, i64>(0))
                .map_err(Raw::from),
            Store::Postgres { client, .. } => client
                .query_one(sql, &[])
                .and_then(|r| r.try_get::<_, i64>(0))
                .map_err(Raw::from),
        };
        got.map_err(|e| self.wrap(e))
    }

    /// Apply the migrations not yet applied, each with its version, in one transaction that
    /// holds the database's write lock (so two benches starting at once migrate once).
    fn migrate(&mut self) -> Result<(), HistoryError> {
        let target = self.target().to_string();
        let too_new = |found: i64| HistoryError::TooNew {
            target: target.clone(),
            found,
            known: LATEST,
        };
        let result = match self {
            Store::Sqlite { conn, .. } => migrate_sqlite(conn).map_err(Raw::from),
            Store::Postgres { client, .. } => migrate_pg(client).map_err(Raw::from),
        };
        match result {
            Ok(found) if found > LATEST => Err(too_new(found)),
            Ok(_) => Ok(()),
            Err(e) => Err(self.wrap(e)),
        }
    }

    /// Write one calibration, in its own transaction; its number.
    pub fn add_calibration(&mut self, e: &CalibrationEntry) -> Result<i64, HistoryError> {
        let now = super::now_utc();
        let sim = i64::from(e.simulated);
        let p: [&dyn ToBoth; 14] = [
            &now,
            &e.serial,
            &e.created_utc,
            &e.operator,
            &e.bench,
            &e.site,
            &e.plan,
            &e.method,
            &e.software,
            &sim,
            &e.calibration_json,
            &e.calibration_sha256,
            &e.recording_sha256,
            &e.path,
        ];
        let result = match self {
            Store::Sqlite { conn, .. } => sqlite_insert(conn, INSERT_CALIBRATION, &p),
            Store::Postgres { client, .. } => pg_insert(client, INSERT_CALIBRATION, &p),
        };
        result.map_err(|e| self.wrap(e))
    }

    /// Write one verification, in its own transaction; its number.
    pub fn add_verification(&mut self, e: &VerificationEntry) -> Result<i64, HistoryError> {
        let now = super::now_utc();
        let passed = i64::from(e.passed);
        let p: [&dyn ToBoth; 12] = [
            &now,
            &e.serial,
            &e.created_utc,
            &e.operator,
            &e.bench,
            &e.calibration_sha256,
            &passed,
            &e.checks,
            &e.failures,
            &e.result_json,
            &e.calibration_path,
            &e.verification_sha256,
        ];
        let result = match self {
            Store::Sqlite { conn, .. } => sqlite_insert(conn, INSERT_VERIFICATION, &p),
            Store::Postgres { client, .. } => pg_insert(client, INSERT_VERIFICATION, &p),
        };
        result.map_err(|e| self.wrap(e))
    }

    /// The calibrations `filter` selects, oldest first.
    pub fn calibrations(
        &mut self,
        filter: &Filter,
    ) -> Result<Vec<CalibrationRecord>, HistoryError> {
        let (serial, since) = (filter.serial.clone(), filter.since.clone());
        let p: [&dyn ToBoth; 2] = [&serial, &since];
        let result = match self {
            Store::Sqlite { conn, .. } => sqlite_select(conn, SELECT_CALIBRATIONS, &p, |r| {
                calibration_row(&|i| r.get::<_, String>(i), &|i| r.get::<_, i64>(i))
            }),
            Store::Postgres { client, .. } => pg_select(client, SELECT_CALIBRATIONS, &p, |r| {
                calibration_row(&|i| r.try_get::<_, String>(i), &|i| r.try_get::<_, i64>(i))
            }),
        };
        result.map_err(|e| self.wrap(e))
    }

    /// A unit's verifications, oldest first.
    pub fn verifications(&mut self, serial: &str) -> Result<Vec<VerificationRecord>, HistoryError> {
        let serial = serial.to_string();
        let p: [&dyn ToBoth; 1] = [&serial];
        let result = match self {
            Store::Sqlite { conn, .. } => sqlite_select(conn, SELECT_VERIFICATIONS, &p, |r| {
                verification_row(&|i| r.get::<_, String>(i), &|i| r.get::<_, i64>(i))
            }),
            Store::Postgres { client, .. } => pg_select(client, SELECT_VERIFICATIONS, &p, |r| {
                verification_row(&|i| r.try_get::<_, String>(i), &|i| r.try_get::<_, i64>(i))
            }),
        };
        result.map_err(|e| self.wrap(e))
    }
}

/// SQLite's "database is locked": another writer held the lock past the wait.
fn is_busy(e: &rusqlite::Error) -> bool {
    e.sqlite_error_code() == Some(rusqlite::ErrorCode::DatabaseBusy)
}

/// The tables of another program in a SQLite file with no memscal schema (a few, by name), or
/// `None` when the file is memscal's or empty.
fn foreign_tables(conn: &rusqlite::Connection) -> Result<Option<String>, rusqlite::Error> {
    let mut st = conn.prepare(
        "SELECT name FROM sqlite_master WHERE type = 'table' AND name NOT LIKE 'sqlite_%' ORDER BY name",
    )?;
    let names = st
        .query_map([], |r| r.get::<_, String>(0))?
        .collect::<Result<Vec<_>, _>>()?;
    if names.is_empty() || names.iter().any(|n| n == "memscal_schema") {
        return Ok(None);
    }
    let shown: Vec<String> = names
        .iter()
        .take(5)
        .map(|n| format!("'{}'", n.escape_debug()))
        .collect();
    let more = names.len().saturating_sub(5);
    let tail = if more > 0 {
        format!(" and {more} more")
    } else {
        String::new()
    };
    Ok(Some(format!("{}{tail}", shown.join(", "))))
}

/// Connect with bounds: the TCP connect, the handshake (a server that takes the connection and
/// says nothing) and each statement (the server's `statement_timeout`); the cause in words.
fn connect_pg(url: &str, name: &str) -> Result<postgres::Client, HistoryError> {
    let pg_err = |source| HistoryError::Postgres {
        target: name.to_string(),
        source,
    };
    let mut config: postgres::Config = url.parse().map_err(pg_err)?;
    if config.get_connect_timeout().is_none() {
        config.connect_timeout(PG_WAIT);
    }
    config.tcp_user_timeout(PG_WAIT);
    if config.get_options().is_none() {
        config.options(&format!("-c statement_timeout={PG_STATEMENT_MS}"));
    }
    let (tx, rx) = crossbeam_channel::bounded(1);
    // The handshake has no timeout of its own: it runs aside, and is abandoned past the bound.
    let spawned = std::thread::Builder::new()
        .name("postgres connect".into())
        .spawn(move || {
            let _ = tx.send(config.connect(postgres::NoTls));
        });
    if spawned.is_err() {
        return Err(HistoryError::Timeout {
            target: name.to_string(),
            secs: 0,
        });
    }
    match rx.recv_timeout(PG_WAIT + Duration::from_secs(1)) {
        Ok(got) => got.map_err(pg_err),
        Err(_) => Err(HistoryError::Timeout {
            target: name.to_string(),
            secs: PG_WAIT.as_secs(),
        }),
    }
}

/// A parameter both backends can bind.
trait ToBoth {
    fn sqlite(&self) -> &dyn rusqlite::ToSql;
    fn pg(&self) -> &(dyn postgres::types::ToSql + Sync);
}

impl<T: rusqlite::ToSql + postgres::types::ToSql + Sync> ToBoth for T {
    fn sqlite(&self) -> &dyn rusqlite::ToSql {
        self
    }
    fn pg(&self) -> &(dyn postgres::types::ToSql + Sync) {
        self
    }
}

/// An `INSERT … RETURNING id` in its own transaction.
fn sqlite_insert(
    conn: &mut rusqlite::Connection,
    sql: &str,
    p: &[&dyn ToBoth],
) -> Result<i64, Raw> {
    let tx = conn.transaction()?;
    let params: Vec<&dyn rusqlite::ToSql> = p.iter().map(|v| v.sqlite()).collect();
    let id = tx.query_row(sql, params.as_slice(), |r| r.get::<_, i64>(0))?;
    tx.commit()?;
    Ok(id)
}

fn pg_insert(client: &mut postgres::Client, sql: &str, p: &[&dyn ToBoth]) -> Result<i64, Raw> {
    let mut tx = client.transaction()?;
    let params: Vec<&(dyn postgres::types::ToSql + Sync)> = p.iter().map(|v| v.pg()).collect();
    let id = tx.query_one(&pg(sql), &params)?.try_get::<_, i64>(0)?;
    tx.commit()?;
    Ok(id)
}

fn sqlite_select<T>(
    conn: &mut rusqlite::Connection,
    sql: &str,
    p: &[&dyn ToBoth],
    row: impl Fn(&rusqlite::Row) -> rusqlite::Result<T>,
) -> Result<Vec<T>, Raw> {
    let params: Vec<&dyn rusqlite::ToSql> = p.iter().map(|v| v.sqlite()).collect();
    let mut st = conn.prepare(sql)?;
    let rows = st.query_map(params.as_slice(), row)?;
    Ok(rows.collect::<Result<Vec<_>, _>>()?)
}

fn pg_select<T>(
    client: &mut postgres::Client,
    sql: &str,
    p: &[&dyn ToBoth],
    row: impl Fn(&postgres::Row) -> Result<T, postgres::Error>,
) -> Result<Vec<T>, Raw> {
    let params: Vec<&(dyn postgres::types::ToSql + Sync)> = p.iter().map(|v| v.pg()).collect();
    let rows = client.query(&pg(sql), &params)?;
    Ok(rows.iter().map(row).collect::<Result<Vec<_>, _>>()?)
}

/// SQLite: the version found before migrating.
fn migrate_sqlite(conn: &mut rusqlite::Connection) -> Result<i64, rusqlite::Error> {
    let tx = conn.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?;
    tx.execute_batch(SCHEMA_TABLE)?;
    let found: i64 = tx.query_row(
        "SELECT COALESCE(MAX(version), 0) FROM memscal_schema",
        [],
        |r| r.get(0),
    )?;
    for (k, sql) in migrations::SQLITE.iter().enumerate() {
        let version = k as i64 + 1;
        if version > found {
            tx.execute_batch(sql)?;
            tx.execute(
                "INSERT INTO memscal_schema (version, applied_utc) VALUES (?1, ?2)",
                rusqlite::params![version, super::now_utc()],
            )?;
        }
    }
    tx.commit()?;
    Ok(found)
}

/// PostgreSQL: the version found before migrating, under an advisory lock.
fn migrate_pg(client: &mut postgres::Client) -> Result<i64, postgres::Error> {
    let mut tx = client.transaction()?;
    tx.execute("SELECT pg_advisory_xact_lock($1)", &[&PG_LOCK])?;
    tx.batch_execute(SCHEMA_TABLE)?;
    let found: i64 = tx
        .query_one("SELECT COALESCE(MAX(version), 0) FROM memscal_schema", &[])?
        .try_get(0)?;
    for (k, sql) in migrations::POSTGRES.iter().enumerate() {
        let version = k as i64 + 1;
        if version > found {
            tx.batch_execute(sql)?;
            tx.execute(
                "INSERT INTO memscal_schema (version, applied_utc) VALUES ($1, $2)",
                &[&version, &super::now_utc()],
            )?;
        }
    }
    tx.commit()?;
    Ok(found)
}

type Get<'a, T, E> = &'a dyn Fn(usize) -> Result<T, E>;

fn calibration_row<E>(s: Get<String, E>, n: Get<i64, E>) -> Result<CalibrationRecord, E> {
    Ok(CalibrationRecord {
        id: n(0)?,
        recorded_utc: s(1)?,
        entry: CalibrationEntry {
            serial: s(2)?,
            created_utc: s(3)?,
            operator: s(4)?,
            bench: s(5)?,
            site: s(6)?,
            plan: s(7)?,
            method: s(8)?,
            software: s(9)?,
            simulated: n(10)? != 0,
            calibration_json: s(11)?,
            calibration_sha256: s(12)?,
            recording_sha256: s(13)?,
            path: s(14)?,
        },
    })
}

fn verification_row<E>(s: Get<String, E>, n: Get<i64, E>) -> Result<VerificationRecord, E> {
    Ok(VerificationRecord {
        id: n(0)?,
        recorded_utc: s(1)?,
        entry: VerificationEntry {
            serial: s(2)?,
            created_utc: s(3)?,
            operator: s(4)?,
            bench: s(5)?,
            calibration_sha256: s(6)?,
            passed: n(7)? != 0,
            checks: n(8)?,
            failures: n(9)?,
            result_json: s(10)?,
            calibration_path: s(11)?,
            verification_sha256: s(12)?,
        },
    })
}
