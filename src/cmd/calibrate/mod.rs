//! `memscal calibrate`: a whole calibration over a serial port, headless. It waits for each
//! planned pose and rate step in any order, prints a line per event, fits when the plan is
//! complete and writes the calibration file. With `--table` it drives the rate table through
//! the plan's rate steps and oscillations itself ([`bench`]). Exit codes: 0 written, 1 bad
//! arguments, 2 refused, 3 timed out, 4 port lost, 7 the table failed; the recording is kept in
//! every case.

mod batch;
mod bench;
mod on_table;
mod serials;
mod session;
mod summary;
mod window;
pub use batch::{run_batch, BatchArgs};
pub use bench::TableFlags;

use super::fit::{fit_and_write, FitJob};
use super::input::Units;
use super::{load_plan, Exit, Failure};
use crate::calib::core::samples::{rate_from_time, Samples};
use crate::calib::estimate::fit::Method;
use crate::calib::plan::progress::Tracker;
use crate::calib::plan::Plan;
use crate::io::calfile::Metadata;
use crate::io::protocol::Protocol;
use crate::io::reader::{Event, Reader, ReaderConfig};
use crate::io::recorder::Recorder;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// How to read a unit live and how long to wait for it: shared by `calibrate` and
/// `verify --port` (the binary flattens it into both, with [`Units`]). With several `--port`,
/// `--baud`, `--protocol`, `--columns` and `--imu` given once apply to every port, given once
/// per port apply in the order of the ports ([`Link::port`]).
#[derive(Clone, Debug, clap::Args)]
pub struct Link {
    /// Baud rate of the serial port (a pseudo-terminal ignores it). With several --port: once
    /// for all, or once per port in the order of the ports.
    #[arg(long, default_value = "115200")]
    pub baud: Vec<u32>,
    /// text, mavlink or witmotion. With several --port: once for all, or once per port in order.
    #[arg(long, default_value = "text")]
    pub protocol: Vec<String>,
    /// Text: the column map, e.g. gx,gy,gz,ax,ay,az,t (`_` skips a column). With several
    /// --port: once for all, or once per port in order.
    #[arg(long)]
    pub columns: Vec<String>,
    /// MAVLink: which IMU (0, 1, 2). With several --port: once for all, or once per port in order.
    #[arg(long, default_value = "0")]
    pub imu: Vec<u8>,
    /// Keep everything received in this recording (a new CSV, synced every second; an
    /// existing file is never replaced). With several --port: --record-dir instead.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Give up when the plan is not complete after this long, seconds.
    #[arg(long, default_value_t = 3600.0, value_parser = timeout_s)]
    pub timeout_s: f64,
    /// How long a lost port may stay away, seconds (with several --port, also how long a unit
    /// may be silent or stream nothing readable before it is given up).
    #[arg(long, default_value_t = 30.0, value_parser = timeout_s)]
    pub reconnect_s: f64,
}

/// How one port is read: its share of the [`Link`]'s options.
#[derive(Clone, Debug, PartialEq)]
pub struct PortLink {
    /// Its baud rate.
    pub baud: u32,
    /// What it speaks.
    pub protocol: String,
    /// The text protocol's column map.
    pub columns: Option<String>,
    /// MAVLink: which IMU.
    pub imu: u8,
}

impl Link {
    /// Port `k`'s (from 0) options: an option given once is every port's, one given once per
    /// port is port `k`'s.
    pub fn port(&self, k: usize) -> PortLink {
        fn pick<T: Clone>(v: &[T], k: usize) -> Option<T> {
            v.get(k).or_else(|| v.first()).cloned()
        }
        PortLink {
            baud: pick(&self.baud, k).unwrap_or(115_200),
            protocol: pick(&self.protocol, k).unwrap_or_else(|| "text".into()),
            columns: pick(&self.columns, k),
            imu: pick(&self.imu, k).unwrap_or(0),
        }
    }

    /// Each per-port option given once, or once per port (`ports` of them).
    pub fn check_ports(&self, ports: usize) -> Result<(), Failure> {
        let counts = [
            ("--baud", self.baud.len()),
            ("--protocol", self.protocol.len()),
            ("--columns", self.columns.len()),
            ("--imu", self.imu.len()),
        ];
        for (name, n) in counts {
            if n > 1 && n != ports {
                return Err(Failure::error(format!(
                    "{name} given {n} times for {ports} port(s): give it once (every port) or once per --port, in the same order"
                )));
            }
        }
        Ok(())
    }
}

/// `memscal calibrate`'s arguments.
#[derive(Clone, Debug)]
pub struct CalibrateArgs {
    /// The serial port the unit is on (`--port`).
    pub port: String,
    /// How to read it, where to record it, how long to wait.
    pub link: Link,
    /// The units of its readings.
    pub units: Units,
    /// The plan: a preset (`seed`, `quick`, `poses`, `free`) or a TOML file.
    pub plan: String,
    /// The calibration file to write (`--out`); an existing one is replaced only whole.
    pub out: PathBuf,
    /// The method of the file's top-level blocks (`--method`).
    pub method: Method,
    /// Fit even when the plan was not completed (`--allow-partial`).
    pub allow_partial: bool,
    /// Serial, operator, notes, site and bench for the file's `metadata`.
    pub metadata: Metadata,
    /// Whether and where the calibration is recorded in the history.
    pub history: super::history::Recording,
    /// The rate table to drive, if any (`--table …`).
    pub table: TableFlags,
}

fn protocol_of(link: &PortLink, units: &Units) -> Result<Protocol, Failure> {
    let mut p = Protocol::with_units(
        &link.protocol,
        link.columns.as_deref(),
        units.accel_unit.as_deref(),
        units.gyro_unit.as_deref(),
        link.imu,
    )
    .map_err(|e| Failure::error(e.to_string()))?;
    // The magnetometer's unit: the text protocol's mx,my,mz columns.
    if let (Protocol::Text(c), Some(u)) = (&mut p, units.mag_unit.as_deref()) {
        c.mag = u
            .parse()
            .map_err(|e: crate::io::decode::config::ConfigError| Failure::error(e.to_string()))?;
    }
    Ok(p)
}

/// Calibrate over the port: check every path first, capture until the plan is complete (or the
/// port is lost for `--reconnect-s`, or `--timeout-s` passes), fit and write as `fit` does. A
/// session that ends without a calibration keeps its recording and says how to fit it again.
pub fn run(args: &CalibrateArgs, out: &mut dyn Write) -> Result<(), Failure> {
    let plan = load_plan(&args.plan)?;
    // Every destination before the first sample: a session is never captured for nothing.
    let mut paths = super::paths::Paths::new();
    paths
        .input("--port", Path::new(&args.port))
        .plan(&args.plan)
        .output("--out", &args.out);
    if let Some(r) = &args.link.record {
        paths.new_file("--record", r);
    }
    if let Some(t) = &args.table.table {
        paths.input("--table", t);
    }
    let ready = paths.history(&args.history)?.check()?;
    if plan.is_free() {
        let kept = |f: Failure| match &args.link.record {
            Some(r) => kept_recording(f, args, r),
            None => f,
        };
        if args.table.table.is_some() {
            return Err(Failure::error(
                "--table with a free plan: a free plan is turned by hand, with no table",
            ));
        }
        return calibrate_free(args, &plan, out).map_err(kept);
    }
    let table = args
        .table
        .table
        .as_ref()
        .map(|t| (&args.table, t.as_path()));
    // The samples go to a recording, and the fit reads them back: `--record`, or a temporary
    // one beside the calibration, removed once it is written (kept when the session fails).
    let record = match &args.link.record {
        Some(r) => Recording::Given(r.clone()),
        None => Recording::Temporary(temporary_recording(&args.out)?),
    };
    let kept = |f: Failure| kept_recording(f, args, record.path());
    let how = Keeping {
        record: Some(record.path()),
        keep_all: false,
        table,
    };
    let captured =
        capture_on(&args.port, &args.link, &args.units, &plan, &how, out).map_err(kept)?;
    let rec = read_back(record.path(), &captured).map_err(kept)?;
    let rate = rate_from_time(&rec.samples)
        .ok_or_else(|| Failure::error("too few samples to tell the rate"))
        .map_err(kept)?;
    let mut metadata = with_recording(args);
    metadata.recording_sha256 = args.link.record.as_ref().and(rec.sha256.clone());
    let (samples, segments) = (&rec.samples, &captured.segments);
    // The oscillations, as `memscal fit` finds them in the same recording.
    let dynamic = super::dynamic::run(samples, rec.table_dps.as_deref(), rate, &plan, out);
    let job = FitJob {
        plan: &plan,
        method: args.method,
        allow_partial: args.allow_partial,
        out: &args.out,
        metadata,
        also: None,
        history: std::cell::RefCell::new(ready.history),
        dynamic,
        pending_sha: std::cell::RefCell::new(None),
        hand_turns: false,
    };
    fit_and_write(samples, rate, segments, &job, out).map_err(kept)?;
    if let Recording::Temporary(p) = &record {
        if std::fs::remove_file(p).is_ok() {
            let _ = writeln!(out, "the temporary recording {} is removed", p.display());
        }
    }
    Ok(())
}

/// Where a single unit's samples are recorded.
enum Recording {
    /// `--record`: kept.
    Given(PathBuf),
    /// None given: a new file beside the calibration, removed once the calibration is written.
    Temporary(PathBuf),
}

impl Recording {
    fn path(&self) -> &Path {
        match self {
            Recording::Given(p) | Recording::Temporary(p) => p,
        }
    }
}

/// A new file beside `out` for a session given no `--record`: `<name>.recording.csv`, else
/// `<name>.recording-2.csv`, … (never an existing file).
fn temporary_recording(out: &Path) -> Result<PathBuf, Failure> {
    let dir = out.parent().filter(|d| !d.as_os_str().is_empty());
    let dir = dir.unwrap_or(Path::new("."));
    let stem = out
        .file_stem()
        .map_or("calibration".into(), |s| s.to_string_lossy().into_owned());
    (1..1000)
        .map(|k| match k {
            1 => dir.join(format!("{stem}.recording.csv")),
            _ => dir.join(format!("{stem}.recording-{k}.csv")),
        })
        .find(|p| !p.exists())
        .ok_or_else(|| {
            Failure::error(format!(
                "no free name for the session's recording beside {}: give --record NEW.csv",
                out.display()
            ))
        })
}

/// The capture's recording read back whole: every sample received, in order (the segments
/// index it).
fn read_back(path: &Path, captured: &Captured) -> Result<crate::io::recording::Recording, Failure> {
    let rec = crate::io::recording::read_csv_file(path, None)
        .map_err(|e| Failure::error(format!("reading back {}: {e}", path.display())))?;
    if rec.samples.len() != captured.received {
        return Err(Failure::error(format!(
            "the recording {} holds {} of the {} samples received: its segments would not match it",
            path.display(),
            rec.samples.len(),
            captured.received
        )));
    }
    Ok(rec)
}

/// A session that ended without a calibration: the recording is kept, and how to fit it again.
fn kept_recording(mut f: Failure, args: &CalibrateArgs, rec: &Path) -> Failure {
    if f.tells_recording || !rec.exists() {
        return f;
    }
    f.message.push_str(&format!(
        "\nthe recording {r} is kept: `memscal fit {r} --plan {plan} --out {out}` fits it again",
        r = rec.display(),
        plan = args.plan,
        out = args.out.display()
    ));
    f
}

/// Before anything is opened: no output may be the port, the plan, another input, or the other
/// output (`--port X --record X` once emptied the port's name as a file).
pub fn check_paths(
    port: &str,
    plan: &str,
    link: &Link,
    inputs: &[(&str, &Path)],
    out: Option<&Path>,
) -> Result<(), Failure> {
    link.check_ports(1)?;
    let mut ins: Vec<(&str, &Path)> = vec![("--port", Path::new(port))];
    if crate::calib::plan::Plan::preset(plan).is_none() {
        ins.push(("--plan", Path::new(plan)));
    }
    ins.extend_from_slice(inputs);
    let mut outs: Vec<(&str, &Path)> = Vec::new();
    outs.extend(out.map(|o| ("--out", o)));
    outs.extend(link.record.as_deref().map(|r| ("--record", r)));
    crate::io::files::check_distinct(&ins, &outs)?;
    Ok(())
}

/// What a live capture of a whole plan gives.
pub struct Captured {
    /// Every sample received, in order (the host's time stamps, or the device's), when the
    /// capture kept them all ([`capture`]); else empty: they are in the recording.
    pub samples: Samples,
    /// The plan's segments as the live tracker captured them, indices into everything received
    /// (into the recording, and into `samples` when they are kept).
    pub segments: Vec<crate::calib::plan::segments::Segment>,
    /// How many samples were received.
    pub received: usize,
}

/// How a capture keeps what it receives, and the table it drives.
struct Keeping<'a> {
    /// The recording, if any.
    record: Option<&'a Path>,
    /// Keep every sample in memory (no recording may be there to read back).
    keep_all: bool,
    /// The rate table's flags and port, when one is driven.
    table: Option<(&'a TableFlags, &'a Path)>,
}

/// The port checked and its reader started, then the recording created (a new file only): a
/// port that cannot open is exit 1 at once, naming why, and leaves no file behind.
pub(super) fn open_link(
    port: &str,
    args: &Link,
    units: &Units,
) -> Result<(Reader, Option<Recorder>), Failure> {
    open_link_as(port, args, units, args.record.as_deref(), None)
}

/// [`open_link`], the recording at `record` and with the table's columns when `table`
/// (`Some(commanded)`).
fn open_link_as(
    port: &str,
    args: &Link,
    units: &Units,
    record: Option<&Path>,
    table: Option<bool>,
) -> Result<(Reader, Option<Recorder>), Failure> {
    open_port(port, &args.port(0), record, units, table)
}

/// Port `port` read as `link` says, recorded at `record` (a new file only).
fn open_port(
    port: &str,
    link: &PortLink,
    record: Option<&Path>,
    units: &Units,
    table: Option<bool>,
) -> Result<(Reader, Option<Recorder>), Failure> {
    let protocol = protocol_of(link, units)?;
    let opened =
        crate::io::reader::preflight(port, link.baud).map_err(|e| Failure::error(e.to_string()))?;
    let recorder = match record {
        Some(p) => Some(
            match table {
                Some(commanded) => Recorder::create_with_table(p, commanded),
                None => Recorder::create(p),
            }
            .map_err(|e| Failure::error(format!("--record {}: {e}", p.display())))?,
        ),
        None => None,
    };
    let mut cfg = ReaderConfig::new(port, link.baud, protocol);
    cfg.reconnect = true;
    let reader = Reader::spawn_open(cfg, opened)
        .map_err(|e| Failure::error(format!("starting the reader: {e}")))?;
    Ok((reader, recorder))
}

/// Read the port until every planned pose and rate step is held, every sample kept in memory
/// (`verify --port`, whose recording is optional).
pub fn capture(
    port: &str,
    args: &Link,
    units: &Units,
    plan: &Plan,
    out: &mut dyn Write,
) -> Result<Captured, Failure> {
    let how = Keeping {
        record: args.record.as_deref(),
        keep_all: true,
        table: None,
    };
    capture_on(port, args, units, plan, &how, out)
}

/// [`capture`], kept as `how` says: with a recording to read back, only what the tracker still
/// looks at is held ([`window::Window`]). The rate table (its flags and port) is driven through
/// the plan when given: it is opened and checked against the plan before the unit's port, and
/// stopped on every way out.
fn capture_on(
    port: &str,
    args: &Link,
    units: &Units,
    plan: &Plan,
    how: &Keeping,
    out: &mut dyn Write,
) -> Result<Captured, Failure> {
    // A stop signal ends the capture, not the process: the recording is finished whole and
    // the table stopped.
    let _signals = crate::io::files::Interruptible::new();
    let mut live = Live::new(plan, out, how.keep_all || how.record.is_none());
    let mut bench = match how.table {
        Some((flags, path)) => Some(bench::Bench::open(flags, path, plan, &[port], &mut |s| {
            live.say(s)
        })?),
        None => None,
    };
    let commanded = bench.as_ref().map(|b| b.commanded);
    let (reader, mut recorder) = open_link_as(port, args, units, how.record, commanded)?;
    if let (Some(r), false) = (how.record, how.keep_all) {
        live.say(format!(
            "recording to {}{}",
            r.display(),
            if args.record.is_none() {
                " (no --record given: removed once the calibration is written, kept if the session fails)"
            } else {
                ""
            }
        ));
    }
    live.say(format!(
        "waiting on {} for {} planned pose(s) and rate step(s), plan '{}'",
        port,
        live.tracker.planned().len(),
        plan.name
    ));
    let outcome = loop {
        if live.take_events(&reader) {
            if let Some(b) = &mut bench {
                b.pause(&mut live);
            }
        }
        while let Ok(mut batch) = reader.batches.try_recv() {
            if let Some(b) = &bench {
                b.stamp(&mut batch, live.rate_hz);
            }
            if let Some(r) = &mut recorder {
                r.record(&batch);
            }
            live.window.push(&batch.samples);
        }
        if let (Some(r), Some(path)) = (&recorder, how.record) {
            if let Some(why) = r.failure() {
                break Err(Failure::recording_failed(recording_failed(
                    path,
                    &r.written(),
                    &why,
                    &live,
                    plan,
                )));
            }
        }
        if crate::io::files::interrupted() {
            let why = "stopped by a signal during the capture";
            break Err(Failure::new(Exit::Interrupted, why));
        }
        if let Some(b) = &mut bench {
            if let Some(f) = b.turn(&mut live) {
                break Err(f);
            }
        }
        let table_done = bench.as_ref().is_none_or(|b| b.done());
        if let Some(end) = live.check(port, args, table_done) {
            break end;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    // The table first: it is stopped before anything else is done.
    if let Some(b) = bench.take() {
        b.finish(&mut |s| live.say(s));
    }
    reader.stop();
    if let (Some(r), Some(path)) = (recorder, how.record) {
        let held = r.written();
        match r.finish() {
            Ok(n) => live.say(format!("recording {}: {n} samples written", path.display())),
            Err(e) if outcome.is_ok() => {
                let why = e.to_string();
                return Err(Failure::recording_failed(recording_failed(
                    path, &held, &why, &live, plan,
                )));
            }
            Err(_) => {}
        }
    }
    outcome?;
    live.finish()
}

/// A recording write that failed: the file, why, what it holds (whole lines), how to go on.
fn recording_failed(
    path: &Path,
    held: &crate::io::recorder::Written,
    why: &str,
    live: &Live,
    plan: &Plan,
) -> String {
    // The segments whose every sample reached the file.
    let poses: Vec<String> = live
        .window
        .segments
        .iter()
        .filter(|s| s.end > 0 && s.end as u64 <= held.samples)
        .map(|s| s.kind.label())
        .collect();
    let holds = if poses.is_empty() {
        "no complete pose or rate step".to_string()
    } else {
        format!(
            "{} of {} planned: {}",
            poses.len(),
            live.tracker.planned().len(),
            poses.join(", ")
        )
    };
    format!(
        "recording {p}: a write failed ({why}): the capture is stopped.\n{p} holds {n} samples ({secs:.1} s, whole lines), {holds}.\nFree some space or record on another disk and run the session again (memscal calibrate … --record NEW.csv); `memscal fit {p} --plan {plan}{partial} --out CAL.json` fits what it holds",
        p = path.display(),
        n = held.samples,
        secs = held.seconds(),
        plan = plan.name,
        partial = if poses.len() < live.tracker.planned().len() { " --allow-partial" } else { "" },
    )
}

/// A live capture under way: what was received, the tracker, and the clocks of its limits.
struct Live<'a> {
    out: &'a mut dyn Write,
    tracker: Tracker,
    /// What is held of the samples received, and the captured segments.
    window: window::Window,
    start: Instant,
    lost_since: Option<Instant>,
    last_check: Instant,
    /// The sample rate of the capture so far, Hz (once there are samples to tell it).
    rate_hz: Option<f64>,
}

impl<'a> Live<'a> {
    /// A capture of `plan` that keeps every sample when `keep_all`.
    fn new(plan: &Plan, out: &'a mut dyn Write, keep_all: bool) -> Live<'a> {
        Live {
            out,
            tracker: Tracker::new(plan),
            window: if keep_all {
                window::Window::keeping_all()
            } else {
                window::Window::new()
            },
            start: Instant::now(),
            lost_since: None,
            last_check: Instant::now(),
            rate_hz: None,
        }
    }

    fn say(&mut self, s: String) {
        let _ = writeln!(
            self.out,
            "[{:7.1} s] {s}",
            self.start.elapsed().as_secs_f64()
        );
        let _ = self.out.flush();
    }

    /// Take the reader's events; `true` when the port was lost among them.
    fn take_events(&mut self, reader: &Reader) -> bool {
        let mut lost = false;
        while let Ok(ev) = reader.events.try_recv() {
            match ev {
                Event::Connected { path } => {
                    self.lost_since = None;
                    self.say(format!("connected to {path}"));
                }
                Event::Disconnected { error } => {
                    lost = true;
                    self.lost_since.get_or_insert_with(Instant::now);
                    let n = self.window.received();
                    self.say(format!(
                        "port lost ({error}); {n} samples kept, waiting for it to come back"
                    ));
                }
                Event::Status(st) if st.malformed > 0 && st.samples == 0 => {
                    let first = st.examples.first().cloned().unwrap_or_default();
                    self.say(format!(
                        "no sample decoded yet, {} malformed (first: {first})",
                        st.malformed
                    ));
                }
                _ => {}
            }
        }
        lost
    }

    /// `Some` when the capture ends: the plan complete (and the table's steps done, `table_done`),
    /// the port gone too long, or the time up.
    fn check(&mut self, port: &str, args: &Link, table_done: bool) -> Option<Result<(), Failure>> {
        if self.last_check.elapsed() >= Duration::from_millis(300) {
            self.last_check = Instant::now();
            self.rate_hz = rate_from_time(self.window.tail(20_000)).or(self.rate_hz);
            for e in self.window.update(&mut self.tracker) {
                self.say(e.to_string());
            }
            self.window.forget(&mut self.tracker, self.rate_hz);
            if self.tracker.complete() && table_done {
                return Some(Ok(()));
            }
        }
        if self
            .lost_since
            .is_some_and(|t| t.elapsed().as_secs_f64() > args.reconnect_s)
        {
            let why = format!("port {port} lost for over {} s", args.reconnect_s);
            return Some(Err(Failure::new(Exit::PortLost, why)));
        }
        if self.start.elapsed().as_secs_f64() > args.timeout_s {
            let missing: Vec<String> = self.tracker.missing().iter().map(|k| k.label()).collect();
            let why = format!(
                "timed out after {} s; still missing: {}",
                args.timeout_s,
                missing.join(", ")
            );
            return Some(Err(Failure::new(Exit::TimedOut, why)));
        }
        None
    }

    fn finish(mut self) -> Result<Captured, Failure> {
        let rate = self
            .rate_hz
            .or_else(|| rate_from_time(&self.window.samples))
            .ok_or_else(|| Failure::error("too few samples to tell the rate"))?;
        let received = self.window.received();
        self.say(format!(
            "plan complete: {} segments, {received} samples at {rate:.1} Hz",
            self.window.segments.len(),
        ));
        let window = std::mem::take(&mut self.window);
        Ok(Captured {
            segments: window.segments,
            samples: window.samples,
            received,
        })
    }
}

/// A wait in seconds: finite, at least a tenth of a second, at most a week (`nan` would never
/// time out).
fn timeout_s(s: &str) -> Result<f64, super::ValueError> {
    super::parse::number_in(s, 0.1, 7.0 * 86_400.0, "seconds")
}

/// A free capture (`calibrate --plan free`) under way: the samples so far and what was last said about them.
struct Capture {
    samples: Samples,
    said_windows: usize,
    lost_since: Option<std::time::Instant>,
}

impl Capture {
    /// Take what the reader sent: events (connection kept track of) and samples (recorded).
    fn take(
        &mut self,
        reader: &crate::io::reader::Reader,
        recorder: &mut Option<crate::io::recorder::Recorder>,
        out: &mut dyn Write,
    ) {
        use crate::io::reader::Event;
        while let Ok(ev) = reader.events.try_recv() {
            match ev {
                Event::Connected { path } => {
                    self.lost_since = None;
                    let _ = writeln!(out, "connected to {path}");
                }
                Event::Disconnected { error } => {
                    self.lost_since.get_or_insert_with(std::time::Instant::now);
                    let _ = writeln!(out, "port lost ({error}); waiting for it to come back");
                }
                _ => {}
            }
        }
        while let Ok(batch) = reader.batches.try_recv() {
            if let Some(r) = recorder {
                r.record(&batch);
            }
            self.samples.extend_from(&batch.samples);
        }
    }

    /// Say each new window; `true` once the plan's orientations are held and determine the fit.
    fn check(
        &mut self,
        plan: &Plan,
        free: &crate::calib::plan::FreePlan,
        out: &mut dyn Write,
    ) -> bool {
        let Some(rate) = crate::calib::core::samples::rate_from_time(&self.samples) else {
            return false;
        };
        let windows =
            crate::calib::free::still::still_windows(&self.samples, rate, free, &plan.detection);
        if windows.len() <= self.said_windows {
            return false;
        }
        self.said_windows = windows.len();
        let st = crate::calib::free::live::status(&windows, plan.gravity());
        let worst = st.worst.map_or("not yet determined".to_string(), |(p, s)| {
            format!("worst determined: {p} (1σ {s:.1e})")
        });
        let _ = writeln!(
            out,
            "still window {}: {} distinct orientation(s) of {} wanted, {worst}; turn it to a new face, then hold still",
            st.windows,
            st.orientations,
            free.poses + 1
        );
        st.orientations > free.poses && st.determined
    }
}

/// `memscal calibrate --plan free`: read the port until the plan's orientations are held, then
/// fit and write as `fit` does.
fn calibrate_free(args: &CalibrateArgs, plan: &Plan, out: &mut dyn Write) -> Result<(), Failure> {
    use std::time::{Duration, Instant};
    let free = super::free::free_of(plan)?;
    let (reader, mut recorder) = open_link(&args.port, &args.link, &args.units)?;
    // A stop signal ends the capture, not the process: the recording is finished whole.
    let _signals = crate::io::files::Interruptible::new();
    let _ = writeln!(
        out,
        "waiting on {}: hold the unit still for {:.0} s, then in {} orientations of at least {:.1} s each",
        args.port, free.init_s, free.poses, free.hold_s
    );
    let mut cap = Capture {
        samples: Samples::new(),
        said_windows: 0,
        lost_since: None,
    };
    let start = Instant::now();
    let mut last = Instant::now();
    let outcome = loop {
        cap.take(&reader, &mut recorder, out);
        if let (Some(r), Some(path)) = (&recorder, &args.link.record) {
            if let Some(why) = r.failure() {
                let held = r.written();
                break Err(Failure::recording_failed(format!(
                    "recording {p}: a write failed ({why}): the capture is stopped.\n{p} holds {n} samples ({s:.1} s, whole lines), {w} still window(s).\nFree some space or record on another disk and run the session again; `memscal fit {p} --plan {plan} --out CAL.json` fits what it holds",
                    p = path.display(),
                    n = held.samples,
                    s = held.seconds(),
                    w = cap.said_windows,
                    plan = plan.name
                )));
            }
        }
        if crate::io::files::interrupted() {
            let why = "stopped by a signal during the capture";
            break Err(Failure::new(super::Exit::Interrupted, why));
        }
        if last.elapsed() >= Duration::from_millis(500) {
            last = Instant::now();
            if cap.check(plan, free, out) {
                break Ok(());
            }
        }
        if cap
            .lost_since
            .is_some_and(|t| t.elapsed().as_secs_f64() > args.link.reconnect_s)
        {
            let why = format!(
                "port {} lost for over {} s",
                args.port, args.link.reconnect_s
            );
            break Err(Failure::new(super::Exit::PortLost, why));
        }
        if start.elapsed().as_secs_f64() > args.link.timeout_s {
            let why = format!(
                "timed out after {} s with {} still window(s)",
                args.link.timeout_s, cap.said_windows
            );
            break Err(Failure::new(super::Exit::TimedOut, why));
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    reader.stop();
    if let (Some(r), Some(path)) = (recorder, &args.link.record) {
        let finished = r.finish();
        if outcome.is_ok() {
            finished.map_err(|e| Failure::error(format!("recording {}: {e}", path.display())))?;
        }
    }
    outcome?;
    let rate = crate::calib::core::samples::rate_from_time(&cap.samples)
        .ok_or_else(|| Failure::error("too few samples to tell the rate"))?;
    let metadata = with_recording(args);
    let job = super::free::FreeJob {
        plan,
        out: &args.out,
        metadata,
        gyro_in_counts: false,
        field_ut: None,
    };
    super::free::fit_recording(&cap.samples, rate, &super::job::Segments::Auto, &job, out)
        .map(|_| ())
}

/// The session's metadata naming the recording `--record` wrote (empty without one).
fn with_recording(args: &CalibrateArgs) -> crate::io::calfile::Metadata {
    let mut metadata = args.metadata.clone();
    metadata.recording = args
        .link
        .record
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_default();
    metadata
}
