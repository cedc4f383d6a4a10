//! `memscal calibrate` with several `--port` (or `--out-dir`): a batch of units on one fixture.
//! Each unit is a [`UnitSession`] on a thread of its own (its reader, decoder, clock,
//! recorder and tracker), waited for by its own stillness and gravity; each one fitted as soon
//! as its plan is complete (read back from its recording) and written as `DIR/<serial>.json`.
//! One unit's trouble is that unit's: the others go on, and the end names it (exit 8).

use super::bench::Bench;
use super::on_table::{Fixture, OnTable};
use super::serials::{file_name, serials};
use super::session::{Ended, Limits, Said, TableSeat, Trouble, UnitSession, UnitSpec};
use super::summary::{self, Row};
use super::Link;
use crate::calib::estimate::fit::Method;
use crate::calib::plan::Plan;
use crate::cmd::fit::{fit_and_write, FitJob};
use crate::cmd::input::Units;
use crate::cmd::{load_plan, Exit, Failure};
use crate::io::calfile::Metadata;
use crossbeam_channel::{unbounded, Receiver};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// `memscal calibrate --port P1 --port P2 … --out-dir DIR`'s arguments.
#[derive(Clone, Debug)]
pub struct BatchArgs {
    /// The ports, one unit each.
    pub ports: Vec<String>,
    /// `--serial`, in the order of the ports (fewer: the others asked of the unit).
    pub serials: Vec<String>,
    /// How to read them (per-port options given once or once per port).
    pub link: Link,
    /// The units of their readings (the same for every port).
    pub units: Units,
    /// The plan.
    pub plan: String,
    /// Where each unit's calibration goes, `<serial>.json`.
    pub out_dir: PathBuf,
    /// Where each unit's recording goes, `<serial>.csv` (default: `out_dir`).
    pub record_dir: Option<PathBuf>,
    /// The method of the files' top-level blocks.
    pub method: Method,
    /// Fit even when the plan was not completed.
    pub allow_partial: bool,
    /// Operator, site, bench (the serial is each unit's).
    pub metadata: Metadata,
    /// Whether and where each calibration is recorded in the history.
    pub history: crate::cmd::history::Recording,
    /// A unit still missing part of the plan this long after every other unit is done is
    /// given up, s.
    pub straggler_s: f64,
    /// The rate table every unit is bolted to, driven for all of them (`--table …`).
    pub table: super::TableFlags,
}

/// What the batch's capture and fits come to: the units not calibrated, the rows of those
/// that were, and the table's failure, if it failed.
type Outcome = (Vec<Failed>, Vec<Row>, Option<Failure>);

/// A unit given up or refused, with what happened.
struct Failed {
    serial: String,
    port: String,
    trouble: Trouble,
    record: PathBuf,
    recorded: u64,
}

/// Calibrate every unit of the batch: check every path first, capture all at once, fit each as
/// it completes, and name at the end each unit that was not calibrated (exit 8).
pub fn run_batch(args: &BatchArgs, out: &mut dyn Write) -> Result<(), Failure> {
    let plan = load_plan(&args.plan)?;
    if plan.is_free() {
        return Err(Failure::error(
            "several --port with a free plan: a free plan turns one unit by hand; calibrate one unit at a time",
        ));
    }
    let n = args.ports.len();
    args.link.check_ports(n)?;
    let links: Vec<_> = (0..n).map(|k| args.link.port(k)).collect();
    let record_dir = args.record_dir.as_deref().unwrap_or(&args.out_dir);
    for (role, d) in [("--out-dir", &*args.out_dir), ("--record-dir", record_dir)] {
        std::fs::create_dir_all(d)
            .map_err(|e| Failure::error(format!("{role} {}: {e}", d.display())))?;
    }
    let found = serials(&args.ports, &args.serials, &links)?;
    let specs: Vec<UnitSpec> = found
        .iter()
        .zip(&args.ports)
        .zip(links)
        .map(|(((serial, _), port), link)| {
            let name = file_name(serial);
            UnitSpec {
                serial: serial.clone(),
                out: args.out_dir.join(format!("{name}.json")),
                record: record_dir.join(format!("{name}.csv")),
                port: port.clone(),
                link,
            }
        })
        .collect();
    let ready = check_paths(args, &specs)?;
    let start = Instant::now();
    // The table before any unit's port: it is checked against the plan before any motion.
    let fixture = match &args.table.table {
        Some(t) => {
            let ports: Vec<&str> = specs.iter().map(|s| s.port.as_str()).collect();
            let bench = Bench::open(&args.table, t, &plan, &ports, &mut |s| {
                say_at(out, start, "table", &s)
            })?;
            let units = specs
                .iter()
                .map(|s| (s.serial.clone(), OnTable::default()))
                .collect();
            Some(Fixture::new(bench, units))
        }
        None => None,
    };
    for (spec, (_, source)) in specs.iter().zip(&found) {
        say_at(
            out,
            start,
            &spec.serial,
            &format!(
                "on {} (serial from {}): {} and {}",
                spec.port,
                source.words(),
                spec.out.display(),
                spec.record.display()
            ),
        );
    }
    let _signals = crate::io::files::Interruptible::new();
    let mut history = ready.history;
    let (failed, passed, table) =
        capture_and_fit(args, &plan, specs, fixture, start, &mut history, out)?;
    // The bench's record of the batch, whatever its end.
    let rows: Vec<Row> = passed
        .into_iter()
        .chain(failed.iter().map(Failed::row))
        .collect();
    match summary::write(&args.out_dir, &rows) {
        Ok(p) => say_at(out, start, "batch", &format!("summary: {}", p.display())),
        Err(e) => say_at(
            out,
            start,
            "batch",
            &format!(
                "the summary batch.csv in {} was not written: {e}",
                args.out_dir.display()
            ),
        ),
    }
    finish(&failed, n, table, out)
}

impl Failed {
    /// Its row in the batch's summary: `FAIL` when the fit broke a sanity limit, `refused` when
    /// it could not be made, `failed` when the capture did not end whole.
    fn row(&self) -> Row {
        let status = match &self.trouble {
            Trouble::Fit(m) if m.contains("calibration rejected") => "FAIL",
            Trouble::Fit(_) => "refused",
            _ => "failed",
        };
        Row {
            serial: self.serial.clone(),
            port: self.port.clone(),
            status,
            why: self.trouble.to_string(),
            files: (None, self.record.clone()),
            ..Row::default()
        }
    }
}

/// Every unit's files before the first sample: none may exist (a calibration in the batch's
/// folder is never replaced, a recording never), none may be a port or the plan.
fn check_paths(args: &BatchArgs, specs: &[UnitSpec]) -> Result<crate::cmd::paths::Ready, Failure> {
    let mut paths = crate::cmd::paths::Paths::new();
    paths.plan(&args.plan);
    for s in specs {
        paths.input("--port", Path::new(&s.port));
        if s.out.exists() {
            return Err(Failure::error(format!(
                "{} (unit {}): already exists, and a calibration in --out-dir is never replaced: move it away or choose another --out-dir (nothing done)",
                s.out.display(),
                s.serial
            )));
        }
        paths.output("--out-dir", &s.out);
        paths.new_file("--record-dir", &s.record);
    }
    paths.history(&args.history)?.check()
}

/// Each unit on its own thread until it ends; each that completed fitted at once, here.
fn capture_and_fit(
    args: &BatchArgs,
    plan: &Plan,
    specs: Vec<UnitSpec>,
    mut fixture: Option<Fixture>,
    start: Instant,
    history: &mut Option<crate::io::history::Store>,
    out: &mut dyn Write,
) -> Result<Outcome, Failure> {
    let mut table_failure = None;
    let mut passed = Vec::new();
    let limits = Limits {
        timeout_s: args.link.timeout_s,
        reconnect_s: args.link.reconnect_s,
    };
    let (say_tx, say_rx) = unbounded::<Said>();
    let (end_tx, end_rx) = unbounded::<Ended>();
    let n = specs.len();
    let stops: Vec<Arc<AtomicBool>> = (0..n).map(|_| Arc::new(AtomicBool::new(false))).collect();
    let mut failed = Vec::new();
    say_at(
        out,
        start,
        "batch",
        &format!(
            "waiting on {n} units for {} planned pose(s) and rate step(s), plan '{}'",
            crate::calib::plan::segments::planned(plan).len(),
            plan.name
        ),
    );
    let seats: Vec<Option<TableSeat>> = (0..n)
        .map(|k| {
            fixture.as_ref().map(|f| TableSeat {
                stamper: f.bench.stamper(),
                on: f.units[k].1.clone(),
                commanded: f.bench.commanded,
            })
        })
        .collect();
    std::thread::scope(|scope| {
        for ((spec, stop), seat) in specs.into_iter().zip(&stops).zip(seats) {
            let (say, end, units) = (say_tx.clone(), end_tx.clone(), &args.units);
            let stop = stop.clone();
            let name = format!("unit {}", spec.serial);
            let run = move || {
                let ended = match UnitSession::open(spec.clone(), units, plan, start, say, seat) {
                    Ok(s) => s.run(limits, &stop),
                    Err(trouble) => Ended {
                        spec,
                        outcome: Err(trouble),
                        recorded: 0,
                    },
                };
                let _ = end.send(ended);
            };
            if let Err(e) = std::thread::Builder::new()
                .name(name)
                .spawn_scoped(scope, run)
            {
                let _ = say_tx.send(Said {
                    serial: "batch".into(),
                    at_s: 0.0,
                    text: format!("a unit's thread did not start: {e}"),
                });
            }
        }
        drop(end_tx);
        drop(say_tx);
        let mut waiting = Waiting::new(n);
        loop {
            print_said(&say_rx, out);
            if let Some(f) = turn_table(&mut fixture, args.straggler_s, waiting.left, start, out) {
                table_failure = table_failure.take().or(Some(f));
            }
            match end_rx.recv_timeout(Duration::from_millis(50)) {
                Ok(ended) => {
                    print_said(&say_rx, out);
                    waiting.ended(ended.outcome.is_ok());
                    if let Some(f) = fit_one(args, plan, ended, start, history, &mut passed, out) {
                        failed.push(f);
                    }
                }
                Err(crossbeam_channel::RecvTimeoutError::Disconnected) => break,
                Err(crossbeam_channel::RecvTimeoutError::Timeout) => {}
            }
            if waiting.give_up(args.straggler_s) {
                stops.iter().for_each(|s| s.store(true, Ordering::Relaxed));
            }
        }
        print_said(&say_rx, out);
    });
    if let Some(f) = fixture.take() {
        f.bench.finish(&mut |t| say_at(out, start, "table", &t));
    }
    Ok((failed, passed, table_failure))
}

/// One turn of the batch's table, if it has one; the table stopped (and let go) when its
/// steps are done, every unit has ended (`left` is none), on a signal, or when it failed (the
/// failure returned).
fn turn_table(
    fixture: &mut Option<Fixture>,
    straggler_s: f64,
    left: usize,
    start: Instant,
    out: &mut dyn Write,
) -> Option<Failure> {
    let f = fixture.as_mut()?;
    let failure = f.turn(straggler_s, &mut |who, t| say_at(out, start, who, &t));
    let end = failure.is_some() || left == 0 || f.bench.done() || crate::io::files::interrupted();
    if end {
        // The table first: stopped before anything else is done.
        if let Some(f) = fixture.take() {
            f.bench.finish(&mut |t| say_at(out, start, "table", &t));
        }
    }
    failure
}

/// When the units still capturing are given up: every other is done, the last for
/// `--straggler-s`.
struct Waiting {
    left: usize,
    completed: usize,
    last_end: Option<Instant>,
}

impl Waiting {
    fn new(n: usize) -> Waiting {
        Waiting {
            left: n,
            completed: 0,
            last_end: None,
        }
    }

    fn ended(&mut self, completed: bool) {
        self.left = self.left.saturating_sub(1);
        self.completed += completed as usize;
        self.last_end = Some(Instant::now());
    }

    fn give_up(&self, straggler_s: f64) -> bool {
        self.completed > 0
            && self.left > 0
            && self
                .last_end
                .is_some_and(|t| t.elapsed().as_secs_f64() > straggler_s)
    }
}

fn say_at(out: &mut dyn Write, start: Instant, who: &str, text: &str) {
    let _ = writeln!(
        out,
        "[{:7.1} s] {who}: {text}",
        start.elapsed().as_secs_f64()
    );
    let _ = out.flush();
}

fn print_said(rx: &Receiver<Said>, out: &mut dyn Write) {
    while let Ok(s) = rx.try_recv() {
        let _ = writeln!(out, "[{:7.1} s] {}: {}", s.at_s, s.serial, s.text);
    }
    let _ = out.flush();
}

/// A unit whose capture ended: fitted from its recording and written, or why not.
fn fit_one(
    args: &BatchArgs,
    plan: &Plan,
    ended: Ended,
    start: Instant,
    history: &mut Option<crate::io::history::Store>,
    passed: &mut Vec<Row>,
    out: &mut dyn Write,
) -> Option<Failed> {
    let Ended {
        spec,
        outcome,
        recorded,
    } = ended;
    let failed = |trouble: Trouble| Failed {
        serial: spec.serial.clone(),
        port: spec.port.clone(),
        trouble,
        record: spec.record.clone(),
        recorded,
    };
    let segments = match outcome {
        Ok(c) => c,
        Err(t) => {
            say_at(out, start, &spec.serial, &format!("given up: {t}"));
            return Some(failed(t));
        }
    };
    // The samples come back from the recording: a unit's capture holds only what its tracker
    // still looks at.
    let rec = match crate::io::recording::read_csv_file(&spec.record, None) {
        Ok(r) => r,
        Err(e) => {
            let why = format!("reading back {}: {e}", spec.record.display());
            return Some(failed(Trouble::Fit(why)));
        }
    };
    let Some(rate) = crate::calib::core::samples::rate_from_time(&rec.samples) else {
        return Some(failed(Trouble::Fit(
            "too few samples to tell the rate".into(),
        )));
    };
    let text = format!(
        "plan complete: {} segments, {recorded} samples at {rate:.1} Hz; fitting from {}",
        segments.len(),
        spec.record.display()
    );
    say_at(out, start, &spec.serial, &text);
    let mut metadata = args.metadata.clone();
    metadata.unit_serial = spec.serial.clone();
    metadata.recording = spec.record.display().to_string();
    metadata.recording_sha256 = rec.sha256.clone();
    let dynamic = crate::cmd::dynamic::run(&rec.samples, rec.table_dps.as_deref(), rate, plan, out);
    let job = FitJob {
        plan,
        method: args.method,
        allow_partial: args.allow_partial,
        out: &spec.out,
        metadata,
        also: None,
        history: std::cell::RefCell::new(history.take()),
        dynamic,
        pending_sha: std::cell::RefCell::new(None),
        hand_turns: false,
    };
    let result = fit_and_write(&rec.samples, rate, &segments, &job, out);
    *history = job.history.into_inner();
    match result {
        Ok(file) => {
            let row = Row::passed(&spec.serial, &spec.port, &file, &spec.out, &spec.record);
            passed.push(row);
            None
        }
        Err(f) => {
            say_at(
                out,
                start,
                &spec.serial,
                &format!("not calibrated: {}", f.message),
            );
            Some(failed(Trouble::Fit(f.message)))
        }
    }
}

/// The batch's last lines: every unit calibrated, or each one that was not named with what
/// happened and its recording (exit 8).
fn finish(
    failed: &[Failed],
    n: usize,
    table: Option<Failure>,
    out: &mut dyn Write,
) -> Result<(), Failure> {
    if failed.is_empty() && table.is_none() {
        let _ = writeln!(out, "batch whole: {n} of {n} units calibrated");
        return Ok(());
    }
    if failed.iter().all(|f| f.trouble == Trouble::Interrupted) {
        return Err(Failure::new(
            Exit::Interrupted,
            "stopped by a signal during the capture; every unit's recording is kept whole",
        ));
    }
    let lines: Vec<String> = failed
        .iter()
        .map(|f| {
            let kept = if f.record.exists() {
                format!(
                    "its recording {} is kept ({} samples)",
                    f.record.display(),
                    f.recorded
                )
            } else {
                "no recording was made".to_string()
            };
            format!(
                "unit {} on {}: {}; {kept}, no calibration written",
                f.serial, f.port, f.trouble
            )
        })
        .collect();
    let whole = format!(
        "batch not whole: {} of {n} units calibrated\n  {}",
        n - failed.len(),
        lines.join("\n  ")
    );
    match table {
        // The table failed: its own exit, the units' lines after it.
        Some(t) => Err(Failure::new(
            Exit::TableFailed,
            format!("{}\n{whole}", t.message),
        )),
        None => Err(Failure::new(Exit::BatchNotWhole, whole)),
    }
}
