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
}

/// Render and write the certificate (never over an input).
pub fn run(args: &ReportArgs) -> Result<(), Failure> {
    let mut ins = vec![("the calibration", args.calibration.as_path())];
    ins.extend(args.verify.as_deref().map(|p| ("--verify", p)));
    ins.extend(args.tolerance.as_deref().map(|p| ("--tolerance", p)));
    crate::io::files::check_distinct(&ins, &[("--out", args.out.as_path())])?;
    let page = crate::io::report::load::page(
        &args.calibration,
        args.verify.as_deref(),
        args.tolerance.as_deref(),
    )
    .map_err(|e| Failure::error(e.to_string()))?;
    super::write_file(&args.out, &page)
}
