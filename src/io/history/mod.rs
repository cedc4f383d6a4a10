//! The calibration history: every calibration and verification the wizard or the command line
//! writes, also kept in a database — a SQLite file (bundled, nothing to install) by default, or
//! a PostgreSQL server shared by a line of benches. Versioned migrations, every write in one
//! transaction; two benches writing at once both keep their records (SQLite waits for its
//! write lock, PostgreSQL's rows never collide).

pub mod compare;
pub mod devices;
pub mod magcompare;
mod migrations;
mod store;

pub use store::Store;

use crate::calib::verify::Verification;
use crate::io::calfile::CalibrationFile;
use std::path::{Path, PathBuf};

/// The environment variable that overrides the default database file (tests set it, so they
/// never touch the user's own history).
pub const DB_ENV: &str = "MEMSCAL_DB";

/// Where the history is kept.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Target {
    /// A SQLite file (created with its folder when missing).
    Sqlite(PathBuf),
    /// A PostgreSQL connection URL, `postgres://user@host:port/dbname`.
    Postgres(String),
}

impl Target {
    /// `--db`: a `postgres://` or `postgresql://` URL, else a SQLite file path (see
    /// [`Target::parse_checked`], which refuses other schemes).
    pub fn parse(spec: &str) -> Target {
        let s = spec.trim();
        if s.starts_with("postgres://") || s.starts_with("postgresql://") {
            Target::Postgres(s.to_string())
        } else {
            Target::Sqlite(PathBuf::from(s))
        }
    }

    /// [`Target::parse`], refusing a URL of any other scheme (`mysql://`, `POSTGRES://`):
    /// taken as a file name it would silently make a local SQLite file and its folders.
    pub fn parse_checked(spec: &str) -> Result<Target, HistoryError> {
        let s = spec.trim();
        match s.split_once("://") {
            Some((scheme, _)) if scheme != "postgres" && scheme != "postgresql" => {
                Err(HistoryError::Scheme {
                    spec: hide_password(s),
                    scheme: scheme.to_string(),
                })
            }
            _ => Ok(Target::parse(s)),
        }
    }

    /// `--db` when given, else `$MEMSCAL_DB`, else `history.sqlite` in the user's data folder
    /// (`$XDG_DATA_HOME/memscal`, `~/.local/share/memscal`).
    pub fn choose(spec: Option<&str>) -> Result<Target, HistoryError> {
        if let Some(s) = spec.filter(|s| !s.trim().is_empty()) {
            return Target::parse_checked(s);
        }
        if let Some(s) = std::env::var(DB_ENV).ok().filter(|s| !s.trim().is_empty()) {
            return Target::parse_checked(&s);
        }
        Ok(Target::Sqlite(default_file()?))
    }

    /// The target in words, without a password.
    pub fn describe(&self) -> String {
        match self {
            Target::Sqlite(p) => p.display().to_string(),
            Target::Postgres(url) => hide_password(url),
        }
    }
}

/// The user's own history file (a unit test never gets it: a file of its process instead).
fn default_file() -> Result<PathBuf, HistoryError> {
    if cfg!(test) {
        let name = format!("memscal-unit-test-history-{}.sqlite", std::process::id());
        return Ok(std::env::temp_dir().join(name));
    }
    let dir = dirs::data_dir().ok_or(HistoryError::NoDataDir)?;
    Ok(dir.join("memscal").join("history.sqlite"))
}

/// `postgres://user:secret@host/db` as `postgres://user:***@host/db`.
fn hide_password(url: &str) -> String {
    let Some((scheme, rest)) = url.split_once("://") else {
        return url.to_string();
    };
    match rest.split_once('@') {
        Some((user, host)) if user.contains(':') => {
            let name = user.split(':').next().unwrap_or_default();
            format!("{scheme}://{name}:***@{host}")
        }
        _ => url.to_string(),
    }
}

/// Why the history could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum HistoryError {
    /// No `--db`, no `$MEMSCAL_DB` and no data folder to put the default file in.
    #[error("no data folder for the history database: pass --db PATH or set {DB_ENV}")]
    NoDataDir,
    /// The folder of a SQLite file could not be made.
    #[error("history database {path}: cannot create its folder: {source}")]
    Folder {
        /// The folder, as the path of the file in it.
        path: String,
        /// The system's error.
        source: std::io::Error,
    },
    /// SQLite said no.
    #[error("history database {target}: {source}")]
    Sqlite {
        /// The database: the SQLite file's path, or the PostgreSQL URL with its password hidden.
        target: String,
        /// SQLite's error.
        source: rusqlite::Error,
    },
    /// PostgreSQL said no (or could not be reached): the cause in words.
    #[error("history database {target}: {}", pg_cause(.source))]
    Postgres {
        /// The database: the SQLite file's path, or the PostgreSQL URL with its password hidden.
        target: String,
        /// The client's error (a server's own, with its SQLSTATE code, when it answered).
        source: postgres::Error,
    },
    /// A PostgreSQL server that took the connection and did not answer in time.
    #[error("history database {target}: the server did not answer within {secs} s (is it a PostgreSQL server, and is it up?): nothing written")]
    Timeout {
        /// The database: the SQLite file's path, or the PostgreSQL URL with its password hidden.
        target: String,
        /// How long it waited, s (0: the connecting thread could not be started).
        secs: u64,
    },
    /// `--db` with a scheme memscal does not speak.
    #[error("history database {spec}: {}", scheme_advice(.scheme))]
    Scheme {
        /// `--db` as given, its password hidden.
        spec: String,
        /// What came before `://`.
        scheme: String,
    },
    /// A SQLite file that holds another program's tables and no memscal schema.
    #[error("history database {target}: holds tables of another program ({tables}) and no memscal history: not touched (give a new file or memscal's own history)")]
    Foreign {
        /// The database: the SQLite file's path, or the PostgreSQL URL with its password hidden.
        target: String,
        /// The tables found, listed.
        tables: String,
    },
    /// A database memscal may read but not write.
    #[error("history database {target}: {why}: nothing written")]
    ReadOnly {
        /// The database: the SQLite file's path, or the PostgreSQL URL with its password hidden.
        target: String,
        /// What refused the probe write: the file's permissions, or the backend's words.
        why: String,
    },
    /// Another writer held SQLite's lock past the bound.
    #[error("history database {target}: still locked by another program after {secs} s (another bench writing, or a program holding it open): nothing written")]
    Locked {
        /// The database: the SQLite file's path, or the PostgreSQL URL with its password hidden.
        target: String,
        /// How long it waited for the lock, s.
        secs: u64,
    },
    /// The database was made by a newer memscal.
    #[error("history database {target}: schema version {found} is newer than this memscal's {known}: upgrade memscal")]
    TooNew {
        /// The database: the SQLite file's path, or the PostgreSQL URL with its password hidden.
        target: String,
        /// The database's schema version.
        found: i64,
        /// The newest this memscal knows.
        known: i64,
    },
}

/// What to do about an unknown scheme.
fn scheme_advice(scheme: &str) -> String {
    let lower = scheme.to_ascii_lowercase();
    if lower == "postgres" || lower == "postgresql" {
        return format!("write the scheme in lower case ({lower}://…): nothing written");
    }
    format!(
        "'{scheme}://' is not a database memscal speaks: give a SQLite file path or postgres://user@host:port/dbname (nothing written)"
    )
}

/// A PostgreSQL error with its cause: refused, host not found, authentication, the server's
/// own message (postgres' own text says only "error connecting to server").
pub fn pg_cause(e: &postgres::Error) -> String {
    if let Some(db) = e.as_db_error() {
        let what = match db.code().code() {
            "28P01" | "28000" => "authentication failed: ",
            "3D000" => "no such database: ",
            "42501" => "permission denied: ",
            _ => "",
        };
        return format!("{what}{} ({})", db.message(), db.code().code());
    }
    let mut chain = e.to_string();
    let mut io_kind = None;
    let mut source = std::error::Error::source(e);
    while let Some(s) = source {
        chain.push_str(&format!(": {s}"));
        if let Some(io) = s.downcast_ref::<std::io::Error>() {
            io_kind = Some(io.kind());
        }
        source = s.source();
    }
    let lookup = chain.contains("lookup address") || chain.contains("Name or service");
    let cause = match io_kind {
        Some(std::io::ErrorKind::ConnectionRefused) => {
            "connection refused: no server listens there"
        }
        Some(std::io::ErrorKind::TimedOut) => "timed out",
        _ if lookup => "host name not found (DNS)",
        _ if chain.contains("password") => "authentication failed",
        _ => "",
    };
    if cause.is_empty() {
        chain
    } else {
        format!("{cause} ({chain})")
    }
}

/// A calibration as written to the history.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrationEntry {
    /// The unit's serial number (`metadata.unit_serial`): the key a unit's calibrations are listed by.
    pub serial: String,
    /// The calibration's own time, `YYYY-MM-DDTHH:MM:SSZ`.
    pub created_utc: String,
    /// Who calibrated it (`metadata.operator`).
    pub operator: String,
    /// The bench it was calibrated on (`metadata.bench`; empty when not given).
    pub bench: String,
    /// Where (`metadata.site`; empty when not given).
    pub site: String,
    /// The plan's name.
    pub plan: String,
    /// The method of the file's top-level blocks: `ls`, `rls` or `ft`.
    pub method: String,
    /// What wrote the file (`memscal 0.1.0`).
    pub software: String,
    /// The unit was memscal's simulator (`metadata.simulated`), not a real IMU.
    pub simulated: bool,
    /// The calibration file, as written.
    pub calibration_json: String,
    /// SHA-256 of `calibration_json`'s bytes, lower-case hex: what a verification names its calibration by.
    pub calibration_sha256: String,
    /// Empty when the calibration names no recording file.
    pub recording_sha256: String,
    /// Where the file was written.
    pub path: String,
}

impl CalibrationEntry {
    /// What the history keeps of a calibration file written to `path` as `json`.
    pub fn of(file: &CalibrationFile, json: &str, path: &Path) -> CalibrationEntry {
        let m = &file.metadata;
        CalibrationEntry {
            serial: m.unit_serial.clone(),
            created_utc: file.created_utc.clone(),
            operator: m.operator.clone(),
            bench: m.bench.clone(),
            site: m.site.clone(),
            plan: file.plan.name.clone(),
            method: file.method.clone(),
            software: file.software.clone(),
            simulated: m.simulated,
            calibration_json: json.to_string(),
            calibration_sha256: crate::io::sha::of_bytes(json.as_bytes()),
            recording_sha256: m.recording_sha256.clone().unwrap_or_default(),
            path: path.display().to_string(),
        }
    }
}

/// A calibration read back from the history.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrationRecord {
    /// The database's own number, in the order of writing.
    pub id: i64,
    /// When the history got it, `YYYY-MM-DDTHH:MM:SSZ`.
    pub recorded_utc: String,
    /// What was written.
    pub entry: CalibrationEntry,
}

/// A verification as written to the history.
#[derive(Clone, Debug, PartialEq)]
pub struct VerificationEntry {
    /// The unit's serial, from the calibration's metadata (empty for an imucal file).
    pub serial: String,
    /// When the verification was made, `YYYY-MM-DDTHH:MM:SSZ`.
    pub created_utc: String,
    /// The calibration's operator (empty for an imucal file).
    pub operator: String,
    /// The calibration's bench (empty when not given).
    pub bench: String,
    /// The calibration verified, by its file's hash.
    pub calibration_sha256: String,
    /// Every measured check within its tolerance.
    pub passed: bool,
    /// How many checks were measured (a planned segment not captured is not counted).
    pub checks: i64,
    /// How many of them failed their tolerance.
    pub failures: i64,
    /// The checks, as JSON (the `checks` of a `.verify.json`).
    pub result_json: String,
    /// The calibration file as given to `verify` (or opened in the wizard).
    pub calibration_path: String,
    /// SHA-256 of the verification file written (`verify --out`); empty when none was.
    pub verification_sha256: String,
}

impl VerificationEntry {
    /// What the history keeps of a verification of the calibration file `cal_path` (its
    /// serial, operator and bench when it is a memscal file).
    pub fn of(v: &Verification, cal_path: &Path) -> VerificationEntry {
        let bytes = std::fs::read(cal_path).unwrap_or_default();
        let meta = std::str::from_utf8(&bytes)
            .ok()
            .and_then(|t| CalibrationFile::from_json(t).ok())
            .map(|c| c.metadata)
            .unwrap_or_default();
        VerificationEntry {
            serial: meta.unit_serial,
            created_utc: now_utc(),
            operator: meta.operator,
            bench: meta.bench,
            calibration_sha256: crate::io::sha::of_bytes(&bytes),
            passed: v.passed(),
            // Checks made: a planned segment not captured is not measured, not a check passed.
            checks: v.tally().measured as i64,
            failures: v.failures().len() as i64,
            result_json: serde_json::to_string(v).unwrap_or_default(),
            calibration_path: cal_path.display().to_string(),
            verification_sha256: String::new(),
        }
    }
}

/// A verification read back.
#[derive(Clone, Debug, PartialEq)]
pub struct VerificationRecord {
    /// The database's own number, in the order of writing.
    pub id: i64,
    /// When the history got it, `YYYY-MM-DDTHH:MM:SSZ`.
    pub recorded_utc: String,
    /// What was written.
    pub entry: VerificationEntry,
}

/// Which calibrations to list.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Filter {
    /// One unit only.
    pub serial: Option<String>,
    /// Calibrated on or after this day or time (`2026-01-01`, `2026-01-01T08:00:00Z`).
    pub since: Option<String>,
}

/// Now, as the history writes times.
pub fn now_utc() -> String {
    chrono::Utc::now().format("%Y-%m-%dT%H:%M:%SZ").to_string()
}

/// The folder of a SQLite file, made when missing.
fn ensure_folder(path: &Path) -> Result<(), HistoryError> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() && !dir.exists() => std::fs::create_dir_all(dir)
            .map_err(|source| HistoryError::Folder {
                path: path.display().to_string(),
                source,
            }),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_url_is_postgres_and_anything_else_a_file() {
        assert_eq!(
            Target::parse("postgres://me@localhost:5432/cal"),
            Target::Postgres("postgres://me@localhost:5432/cal".into())
        );
        assert_eq!(
            Target::parse("bench.sqlite"),
            Target::Sqlite("bench.sqlite".into())
        );
        assert_eq!(
            Target::parse("postgresql://a:pw@h/db").describe(),
            "postgresql://a:***@h/db"
        );
        let e = Target::parse_checked("mysql://u:pw@h/db")
            .unwrap_err()
            .to_string();
        assert!(e.contains("'mysql://'") && !e.contains("pw"), "{e}");
        let e = Target::parse_checked("POSTGRES://h/db")
            .unwrap_err()
            .to_string();
        assert!(e.contains("lower case"), "{e}");
        assert!(Target::parse_checked("./a:b.sqlite").is_ok());
    }
}
