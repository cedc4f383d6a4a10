//! The calibration history on the command line: the hook `fit`, `calibrate` and `verify` call
//! to record what they wrote, and `memscal history` to read it back — a unit's calibrations
//! and what changed between them, or one CSV row per calibration.

use super::{Exit, Failure};
use crate::calib::verify::Verification;
use crate::io::calfile::CalibrationFile;
use crate::io::history::compare::{self, Change};
use crate::io::history::{
    CalibrationEntry, CalibrationRecord, Filter, HistoryError, Store, Target, VerificationEntry,
};
use std::io::Write;
use std::path::Path;

/// Whether a command records what it writes, and where.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum Recording {
    /// `--no-history`.
    Off,
    /// `--db` (or the default database when `None`).
    #[default]
    Default,
    /// `--db SPEC`.
    To(String),
}

impl Recording {
    /// The database to open, or `None` when recording is off.
    fn target(&self) -> Result<Option<Target>, Failure> {
        let spec = match self {
            Recording::Off => return Ok(None),
            Recording::Default => None,
            Recording::To(s) => Some(s.as_str()),
        };
        Target::choose(spec).map(Some).map_err(history_failure)
    }
}

/// A history error as the command's failure (exit 1).
pub fn history_failure(e: HistoryError) -> Failure {
    Failure::error(format!("{e} (--no-history writes without recording)"))
}

/// Open the history before anything is written, so an unreachable database stops the command
/// with nothing done rather than leave a calibration unrecorded.
pub fn open(rec: &Recording) -> Result<Option<Store>, Failure> {
    match rec.target()? {
        None => Ok(None),
        Some(t) => Store::open(&t).map(Some).map_err(history_failure),
    }
}

/// Record a calibration just written; a line for the operator.
pub fn record_calibration(
    store: Option<&mut Store>,
    file: &CalibrationFile,
    json: &str,
    path: &Path,
    out: &mut dyn Write,
) -> Result<(), Failure> {
    let Some(store) = store else { return Ok(()) };
    let id = store
        .add_calibration(&CalibrationEntry::of(file, json, path))
        .map_err(|e| {
            Failure::error(format!(
                "{} was written, but not recorded in the history: {e}",
                path.display()
            ))
        })?;
    let _ = writeln!(out, "recorded in the history {} (#{id})", store.target());
    Ok(())
}

/// Record a verification; a line for the operator.
pub fn record_verification(
    store: Option<&mut Store>,
    v: &Verification,
    cal_path: &Path,
    out: &mut dyn Write,
) -> Result<(), Failure> {
    let Some(store) = store else { return Ok(()) };
    let id = store
        .add_verification(&VerificationEntry::of(v, cal_path))
        .map_err(|e| Failure::error(format!("verification not recorded in the history: {e}")))?;
    let _ = writeln!(out, "recorded in the history {} (#{id})", store.target());
    Ok(())
}

/// `memscal history`.
pub struct HistoryArgs {
    /// One unit, or every unit with `--since`.
    pub serial: Option<String>,
    /// `YYYY-MM-DD` or an RFC 3339 time.
    pub since: Option<String>,
    /// `--csv`: every calibration as a CSV row (each parameter and its 1σ) instead of the table of
    /// changes.
    pub csv: bool,
    /// `--db`: a SQLite file or a `postgres://` URL; `None` takes `$MEMSCAL_DB`, else the user's
    /// own history file.
    pub db: Option<String>,
}

/// `2026-01-01` or `2026-01-01T08:00:00Z` (any offset) as the history's UTC text.
pub fn parse_since(s: &str) -> Result<String, super::ValueError> {
    let t = s.trim();
    if let Ok(d) = chrono::NaiveDate::parse_from_str(t, "%Y-%m-%d") {
        return Ok(format!("{}T00:00:00Z", d.format("%Y-%m-%d")));
    }
    chrono::DateTime::parse_from_rfc3339(t)
        .map(|d| {
            d.with_timezone(&chrono::Utc)
                .format("%Y-%m-%dT%H:%M:%SZ")
                .to_string()
        })
        .map_err(|_| super::ValueError::NotADate(s.to_string()))
}

/// A history error of `memscal history` (exit 1): it only reads, so no `--no-history` advice.
fn reading_failure(e: HistoryError) -> Failure {
    Failure::error(e.to_string())
}

/// List the calibrations: a table of changes, or CSV.
pub fn run(args: &HistoryArgs, out: &mut dyn Write) -> Result<(), Failure> {
    if args.serial.is_none() && args.since.is_none() {
        return Err(Failure::error(
            "history: name a unit's serial number, or --since DATE for every unit",
        ));
    }
    let target = Target::choose(args.db.as_deref()).map_err(reading_failure)?;
    if let Target::Sqlite(p) = &target {
        // Reading must not create an empty database where the user mistyped a path.
        if !p.exists() {
            return Err(Failure::error(format!(
                "history database {}: no such file (nothing recorded yet?)",
                p.display()
            )));
        }
    }
    let mut store = Store::open(&target).map_err(reading_failure)?;
    let filter = Filter {
        serial: args.serial.clone(),
        since: args.since.clone(),
    };
    let records = store.calibrations(&filter).map_err(reading_failure)?;
    let written = if args.csv {
        write_csv(&records, out)
    } else {
        let earlier = earlier_of_each(&mut store, &records)?;
        write_table(&records, &earlier, out)
    };
    written.map_err(|e| Failure::new(Exit::Error, format!("writing the history: {e}")))
}

/// For each record, the same unit's calibration recorded just before it (before `--since` too),
/// by id: a unit is compared only with its own earlier calibrations.
fn earlier_of_each(
    store: &mut Store,
    records: &[CalibrationRecord],
) -> Result<std::collections::HashMap<i64, CalibrationRecord>, Failure> {
    let mut serials: Vec<&str> = records.iter().map(|r| r.entry.serial.as_str()).collect();
    serials.sort_unstable();
    serials.dedup();
    let mut earlier = std::collections::HashMap::new();
    for serial in serials {
        let filter = Filter {
            serial: Some(serial.to_string()),
            since: None,
        };
        let all = store.calibrations(&filter).map_err(history_failure)?;
        for pair in all.windows(2) {
            earlier.insert(pair[1].id, pair[0].clone());
        }
    }
    Ok(earlier)
}

/// A record's calibration file, parsed.
fn parsed(r: &CalibrationRecord) -> Option<CalibrationFile> {
    serde_json::from_str(&r.entry.calibration_json).ok()
}

/// The CSV columns: who, when, where, and every parameter with its 1σ in people's units.
fn csv_header() -> String {
    let mut cols: Vec<String> = [
        "id",
        "serial",
        "created_utc",
        "recorded_utc",
        "operator",
        "site",
        "bench",
        "plan",
        "method",
        "software",
        "simulated",
        "calibration_sha256",
        "recording_sha256",
        "path",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for (triad, short) in [("accelerometer", "acc"), ("gyroscope", "gyr")] {
        let t = if triad == "accelerometer" {
            crate::calib::core::model::Triad::Accelerometer
        } else {
            crate::calib::core::model::Triad::Gyroscope
        };
        for (k, name) in crate::calib::core::model::PARAM_NAMES.iter().enumerate() {
            let unit = csv_unit(compare::people_unit(t, k).name);
            cols.push(format!("{short}_{name}_{unit}"));
            cols.push(format!("{short}_{name}_sigma_{unit}"));
        }
    }
    cols.join(",")
}

/// Units in a column name: ASCII only.
fn csv_unit(u: &str) -> &str {
    match u {
        "°/s" => "dps",
        other => other,
    }
}

/// A CSV text cell: control characters and bidirectional overrides escaped (`\u{1b}`), a cell
/// that a spreadsheet would run as a formula (beginning with `=`, `+`, `-`, `@`, a tab or a CR)
/// prefixed with `'`, and quoted when it holds a separator or a quote. Only text goes through
/// here: the parameter columns are numbers written by memscal, and stay numbers.
fn field(s: &str) -> String {
    let mut s = crate::calib::core::text::visible(s);
    if s.starts_with(['=', '+', '-', '@', '\t', '\r']) {
        s.insert(0, '\'');
    }
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s
    }
}

fn write_csv(records: &[CalibrationRecord], out: &mut dyn Write) -> std::io::Result<()> {
    writeln!(out, "{}", csv_header())?;
    for r in records {
        let e = &r.entry;
        let mut row: Vec<String> = vec![
            r.id.to_string(),
            field(&e.serial),
            field(&e.created_utc),
            field(&r.recorded_utc),
            field(&e.operator),
            field(&e.site),
            field(&e.bench),
            field(&e.plan),
            field(&e.method),
            field(&e.software),
            e.simulated.to_string(),
            field(&e.calibration_sha256),
            field(&e.recording_sha256),
            field(&e.path),
        ];
        match parsed(r) {
            Some(f) => {
                for p in compare::all_params(&f) {
                    row.push(format!("{}", p.value));
                    row.push(format!("{}", p.sigma));
                }
            }
            None => row.extend(std::iter::repeat_n(String::new(), 48)),
        }
        writeln!(out, "{}", row.join(","))?;
    }
    Ok(())
}

/// Each calibration, and its change since the same unit's calibration before it (`earlier`, by
/// id). Every text from the database is shown escaped ([`crate::calib::core::text::visible`]).
fn write_table(
    records: &[CalibrationRecord],
    earlier: &std::collections::HashMap<i64, CalibrationRecord>,
    out: &mut dyn Write,
) -> std::io::Result<()> {
    use crate::calib::core::text::visible;
    if records.is_empty() {
        return writeln!(out, "no calibrations recorded");
    }
    for r in records {
        let e = &r.entry;
        let sim = if e.simulated { " SIMULATED" } else { "" };
        let named = |what: &str, v: &str| match v.trim() {
            "" => format!("no {what}"),
            v => format!("{what} '{}'", visible(v)),
        };
        let serial = match e.serial.trim() {
            "" => "(no serial)".to_string(),
            s => visible(s),
        };
        writeln!(
            out,
            "#{} {serial} {} {}, {}, plan '{}' ({}){sim}",
            r.id,
            visible(&e.created_utc),
            named("operator", &e.operator),
            named("bench", &e.bench),
            visible(&e.plan),
            visible(&e.method)
        )?;
        let Some(file) = parsed(r) else {
            writeln!(out, "  (its calibration file does not read back)")?;
            continue;
        };
        let Some(before) = earlier.get(&r.id) else {
            let of = match e.serial.trim() {
                "" => "of this unit (no serial: units without one are not told apart)".to_string(),
                s => format!("of {}", visible(s)),
            };
            writeln!(out, "  first calibration {of} recorded")?;
            continue;
        };
        let Some(before_file) = parsed(before) else {
            writeln!(
                out,
                "  the unit's calibration before it (#{}) does not read back: not compared",
                before.id
            )?;
            continue;
        };
        match compare::changes(&before_file, &file) {
            Ok(changes) => {
                write_changes(before.id, &changes, out)?;
                write_not_compared(&compare::not_compared(&before_file, &file), out)?;
            }
            Err(other) => writeln!(out, "  {other}")?,
        }
        if let Some(m) = crate::io::history::magcompare::changes(&before_file, &file) {
            write_mag_changes(&m, out)?;
        }
    }
    Ok(())
}

/// The magnetometer's changes, the moved ones marked.
fn write_mag_changes(
    changes: &[crate::io::history::magcompare::MagChange],
    out: &mut dyn Write,
) -> std::io::Result<()> {
    for c in changes {
        let mark = if c.moved() { "MOVED" } else { "     " };
        writeln!(
            out,
            "  {mark} magnetometer  {:<5} {:>+12.4} → {:>+12.4} {:<4}  Δ {:>+10.4} ± {:<8.4} ({:.1} σ)",
            c.name,
            c.before,
            c.after,
            c.unit,
            c.after - c.before,
            c.sigma,
            c.ratio()
        )?;
    }
    Ok(())
}

/// The parameters one of the two calibrations did not estimate, named on one line.
fn write_not_compared(params: &[compare::Param], out: &mut dyn Write) -> std::io::Result<()> {
    if params.is_empty() {
        return Ok(());
    }
    let names: Vec<String> = params
        .iter()
        .map(|p| format!("{} {}", p.triad.name(), p.name))
        .collect();
    writeln!(
        out,
        "  not compared (held fixed, not estimated, in one of the two): {}",
        names.join(", ")
    )
}

/// Every parameter's change, the moved ones marked.
fn write_changes(before: i64, changes: &[Change], out: &mut dyn Write) -> std::io::Result<()> {
    let moved = changes.iter().filter(|c| c.moved()).count();
    writeln!(
        out,
        "  change since the unit's previous calibration #{before} ({moved} moved by more than {} σ):",
        compare::MOVED_SIGMA
    )?;
    for c in changes {
        let mark = if c.moved() { "MOVED" } else { "     " };
        writeln!(
            out,
            "  {mark} {:<13} {:<5} {:>+12.4} → {:>+12.4} {:<4}  Δ {:>+10.4} ± {:<8.4} ({:.1} σ)",
            c.after.triad.name(),
            c.after.name,
            c.before.value,
            c.after.value,
            c.after.unit,
            c.delta,
            c.sigma,
            c.ratio
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn since_takes_a_day_or_a_time() {
        assert_eq!(parse_since("2026-01-01").unwrap(), "2026-01-01T00:00:00Z");
        assert_eq!(
            parse_since("2026-01-01T09:00:00+01:00").unwrap(),
            "2026-01-01T08:00:00Z"
        );
        assert_eq!(
            parse_since(" yesterday").unwrap_err(),
            crate::cmd::ValueError::NotADate(" yesterday".into())
        );
    }

    #[test]
    fn a_csv_header_has_every_parameter_and_its_sigma() {
        let h = csv_header();
        let cols: Vec<&str> = h.split(',').collect();
        assert_eq!(cols.len(), 14 + 48);
        assert!(cols.contains(&"acc_k_x_ppm"));
        assert!(cols.contains(&"gyr_c_z_sigma_dps"));
        assert_eq!(field("a,b"), "\"a,b\"");
    }

    #[test]
    fn a_text_cell_cannot_be_a_formula_or_a_terminal_command() {
        assert_eq!(field("=HYPERLINK(\"x\")"), "\"'=HYPERLINK(\"\"x\"\")\"");
        for lead in ["+1", "-2+3", "@SUM(A1)"] {
            assert_eq!(field(lead), format!("'{lead}"));
        }
        assert_eq!(field("\tx"), "\\u{9}x");
        assert_eq!(field("SN\x1b[2J"), "SN\\u{1b}[2J");
        assert_eq!(field("SN-1"), "SN-1");
    }
}
