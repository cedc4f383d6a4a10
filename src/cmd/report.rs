//! `memscal report`: a unit's calibration certificate, one self-contained HTML file (print it
//! to PDF on A4 from any browser). The page is `io::report`'s; this checks the paths and writes.

use super::Failure;
use std::path::PathBuf;

/// What `memscal report` reads and writes.
pub struct ReportArgs {
    /// The memscal calibration file the certificate is of.
    pub calibration: PathBuf,
    /// A verification result (`memscal verify --out`, or the wizard's `.verify.json`).
    pub verify: Option<PathBuf>,
    /// Tolerances for the in-sample checks (TOML); the defaults when absent.
    pub tolerance: Option<PathBuf>,
    /// The certificate to write (HTML).
    pub out: PathBuf,
    /// `--db`: the history whose writes of this calibration into a unit are shown.
    pub db: Option<String>,
}

/// Every write into a unit the history `db` holds for the calibration's serial (the page keeps
/// those of this very file).
fn device_writes(
    db: &str,
    cal: &std::path::Path,
) -> Result<Vec<crate::io::history::devices::DeviceWriteRecord>, Failure> {
    use crate::io::history::{Store, Target};
    let file = crate::io::calfile::CalibrationFile::from_json(
        &std::fs::read_to_string(cal)
            .map_err(|e| Failure::error(format!("{}: {e}", cal.display())))?,
    )
    .map_err(|e| Failure::error(format!("{}: {e}", cal.display())))?;
    let failure = |e: crate::io::history::HistoryError| Failure::error(format!("--db: {e}"));
    let target = Target::choose(Some(db)).map_err(failure)?;
    if let Target::Sqlite(p) = &target {
        // Reading must not create an empty database where the user mistyped a path.
        if !p.exists() {
            return Err(Failure::error(format!(
                "--db {}: no such file (nothing recorded yet?)",
                p.display()
            )));
        }
    }
    let mut store = Store::open(&target).map_err(failure)?;
    store
        .device_writes(&file.metadata.unit_serial)
        .map_err(failure)
}

/// Render and write the certificate (never over an input).
pub fn run(args: &ReportArgs) -> Result<(), Failure> {
    let mut ins = vec![("the calibration", args.calibration.as_path())];
    ins.extend(args.verify.as_deref().map(|p| ("--verify", p)));
    ins.extend(args.tolerance.as_deref().map(|p| ("--tolerance", p)));
    // The database is an input too: the certificate must never be written over it.
    let db = args
        .db
        .as_deref()
        .and_then(|d| match crate::io::history::Target::choose(Some(d)) {
            Ok(crate::io::history::Target::Sqlite(p)) => Some(p),
            _ => None,
        });
    ins.extend(db.as_deref().map(|p| ("--db", p)));
    crate::io::files::check_distinct(&ins, &[("--out", args.out.as_path())])?;
    let writes = match &args.db {
        Some(db) => device_writes(db, &args.calibration)?,
        None => Vec::new(),
    };
    let page = crate::io::report::load::page_with(
        &args.calibration,
        args.verify.as_deref(),
        args.tolerance.as_deref(),
        writes,
    )
    .map_err(|e| Failure::error(e.to_string()))?;
    super::write_file(&args.out, &page)
}
