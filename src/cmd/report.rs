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

/// What the history `db` holds of the calibration's serial: its writes into a unit (the page
/// keeps those of this very file) and its verifications (a verification file must be one).
fn recorded(db: &str, cal: &std::path::Path) -> Result<crate::io::report::load::Recorded, Failure> {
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
    let serial = &file.metadata.unit_serial;
    Ok(crate::io::report::load::Recorded {
        target: store.target().to_string(),
        writes: store.device_writes(serial).map_err(failure)?,
        verifications: store.verifications(serial).map_err(failure)?,
    })
}

/// Render and write the certificate (never over an input), and say what was written.
pub fn run(args: &ReportArgs, out: &mut dyn std::io::Write) -> Result<(), Failure> {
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
    let history = match &args.db {
        Some(db) => Some(recorded(db, &args.calibration)?),
        None => None,
    };
    let page = crate::io::report::load::page_with(
        &args.calibration,
        args.verify.as_deref(),
        args.tolerance.as_deref(),
        history,
    )
    .map_err(|e| Failure::error(e.to_string()))?;
    super::write_file(&args.out, &page)?;
    let span = |class: &str| {
        let start = format!("<span class=\"{class}\">");
        let rest = page.split_once(&start)?.1;
        Some(strip_tags(rest.split("</span>").next().unwrap_or("")))
    };
    let verdict = match (span("word"), span("basis")) {
        (Some(w), Some(b)) => format!(": {w} — {b}"),
        _ => String::new(),
    };
    let _ = writeln!(
        out,
        "{}: the certificate of {} written{verdict}",
        args.out.display(),
        args.calibration.display()
    );
    Ok(())
}

/// Text without its HTML tags and the usual entities, for a line of output.
fn strip_tags(h: &str) -> String {
    let mut out = String::new();
    let mut inside = false;
    for c in h.chars() {
        match c {
            '<' => inside = true,
            '>' => inside = false,
            c if !inside => out.push(c),
            _ => {}
        }
    }
    out.replace("&amp;", "&")
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&#39;", "'")
}
