//! `memscal calibrate`: a whole calibration over a serial port, headless. It waits for each
//! planned pose and rate step in any order, prints a line per event, fits when the plan is
//! complete and writes the calibration file. Exit codes: 0 written, 1 bad arguments, 2 refused,
//! 3 timed out, 4 port lost; the recording is kept in every case.

use super::fit::{fit_and_write, FitJob};
use super::input::Units;
use super::{load_plan, Failure};
use crate::calib::fit::Method;
use crate::calib::plan::Plan;
use crate::calib::progress::Tracker;
use crate::calib::samples::{rate_from_time, Sample};
use crate::io::calfile::Metadata;
use crate::io::protocol::Protocol;
use crate::io::reader::{Event, Reader, ReaderConfig};
use crate::io::recorder::Recorder;
use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

pub const TIMED_OUT: i32 = 3;
pub const PORT_LOST: i32 = 4;

/// How to read a unit live and how long to wait for it: shared by `calibrate` and
/// `verify --port` (the binary flattens it into both, with [`Units`]).
#[derive(Clone, Debug, clap::Args)]
pub struct Link {
    #[arg(long, default_value_t = 115_200)]
    pub baud: u32,
    /// text, mavlink or witmotion.
    #[arg(long, default_value = "text")]
    pub protocol: String,
    /// Text: the column map, e.g. gx,gy,gz,ax,ay,az,t (`_` skips a column).
    #[arg(long)]
    pub columns: Option<String>,
    /// MAVLink: which IMU (0, 1, 2).
    #[arg(long, default_value_t = 0)]
    pub imu: u8,
    /// Keep everything received in this recording (CSV, synced every second).
    #[arg(long)]
    pub record: Option<PathBuf>,
    #[arg(long, default_value_t = 3600.0)]
    pub timeout_s: f64,
    /// How long a lost port may stay away, seconds.
    #[arg(long, default_value_t = 30.0)]
    pub reconnect_s: f64,
}

#[derive(Clone, Debug)]
pub struct CalibrateArgs {
    pub port: String,
    pub link: Link,
    pub units: Units,
    pub plan: String,
    pub out: PathBuf,
    pub method: Method,
    pub allow_partial: bool,
    pub metadata: Metadata,
}

fn protocol_of(link: &Link, units: &Units) -> Result<Protocol, Failure> {
    Protocol::with_units(
        &link.protocol,
        link.columns.as_deref(),
        units.accel_unit.as_deref(),
        units.gyro_unit.as_deref(),
        link.imu,
    )
    .map_err(Failure::error)
}

pub fn run(args: &CalibrateArgs, out: &mut dyn Write) -> Result<(), Failure> {
    let plan = load_plan(&args.plan)?;
    let captured = capture(&args.port, &args.link, &args.units, &plan, out)?;
    let mut metadata = args.metadata.clone();
    metadata.recording = args
        .link
        .record
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_default();
    let job = FitJob {
        plan: &plan,
        method: args.method,
        allow_partial: args.allow_partial,
        out: &args.out,
        metadata,
    };
    let (samples, segments, rate) = (&captured.samples, &captured.segments, captured.rate_hz);
    fit_and_write(samples, rate, segments, &job, out).map(|_| ())?;
    Ok(())
}

/// What a live capture of a whole plan gives.
pub struct Captured {
    pub samples: Vec<Sample>,
    pub segments: Vec<crate::calib::segments::Segment>,
    pub rate_hz: f64,
}

/// Read the port until every planned pose and rate step is held (shared with `verify --port`).
pub fn capture(
    port: &str,
    args: &Link,
    units: &Units,
    plan: &Plan,
    out: &mut dyn Write,
) -> Result<Captured, Failure> {
    let plan = plan.clone();
    let protocol = protocol_of(args, units)?;
    let mut recorder = match &args.record {
        Some(p) => {
            Some(Recorder::create(p).map_err(|e| Failure::error(format!("{}: {e}", p.display())))?)
        }
        None => None,
    };
    let mut cfg = ReaderConfig::new(port, args.baud, protocol);
    cfg.reconnect = true;
    let reader =
        Reader::spawn(cfg).map_err(|e| Failure::error(format!("starting the reader: {e}")))?;
    let mut tracker = Tracker::new(&plan);
    let mut samples: Vec<Sample> = Vec::new();
    let start = Instant::now();
    let mut lost_since: Option<Instant> = None;
    let mut last_check = Instant::now();
    let say = |out: &mut dyn Write, s: String| {
        let _ = writeln!(out, "[{:7.1} s] {s}", start.elapsed().as_secs_f64());
        let _ = out.flush();
    };
    say(
        out,
        format!(
            "waiting on {} for {} planned pose(s) and rate step(s), plan '{}'",
            port,
            tracker.planned().len(),
            plan.name
        ),
    );
    let outcome = loop {
        while let Ok(ev) = reader.events.try_recv() {
            match ev {
                Event::Connected { path } => {
                    lost_since = None;
                    say(out, format!("connected to {path}"));
                }
                Event::Disconnected { error } => {
                    lost_since.get_or_insert_with(Instant::now);
                    say(
                        out,
                        format!(
                            "port lost ({error}); {} samples kept, waiting for it to come back",
                            samples.len()
                        ),
                    );
                }
                Event::Status(st) if st.malformed > 0 && st.samples == 0 => {
                    say(
                        out,
                        format!(
                            "no sample decoded yet, {} malformed (first: {})",
                            st.malformed,
                            st.examples.first().cloned().unwrap_or_default()
                        ),
                    );
                }
                _ => {}
            }
        }
        while let Ok(batch) = reader.batches.try_recv() {
            if let Some(r) = &mut recorder {
                r.record(&batch);
            }
            samples.extend_from_slice(&batch.samples);
        }
        if last_check.elapsed() >= Duration::from_millis(300) {
            last_check = Instant::now();
            for e in tracker.update(&samples) {
                say(out, e.to_string());
            }
            if tracker.complete() {
                break Ok(());
            }
        }
        if lost_since.is_some_and(|t| t.elapsed().as_secs_f64() > args.reconnect_s) {
            break Err(Failure {
                code: PORT_LOST,
                message: format!("port {port} lost for over {} s", args.reconnect_s),
            });
        }
        if start.elapsed().as_secs_f64() > args.timeout_s {
            let missing: Vec<String> = tracker.missing().iter().map(|k| k.label()).collect();
            break Err(Failure {
                code: TIMED_OUT,
                message: format!(
                    "timed out after {} s; still missing: {}",
                    args.timeout_s,
                    missing.join(", ")
                ),
            });
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    reader.stop();
    if let Some(r) = recorder {
        let n = r
            .finish()
            .map_err(|e| Failure::error(format!("recording: {e}")))?;
        say(out, format!("recording: {n} samples written"));
    }
    outcome?;
    let rate = rate_from_time(&samples)
        .ok_or_else(|| Failure::error("too few samples to tell the rate"))?;
    say(
        out,
        format!(
            "plan complete: {} segments, {} samples at {rate:.1} Hz",
            tracker.captured.len(),
            samples.len()
        ),
    );
    Ok(Captured {
        segments: tracker.captured.clone(),
        samples,
        rate_hz: rate,
    })
}
