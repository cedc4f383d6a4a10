//! One unit's capture in a batch (`calibrate` with several `--port`): its reader thread (its own
//! decoder and clock), its recorder, its own tracker deciding from its own stillness and gravity
//! when it holds a pose, its limits, and what went wrong with it. A batch is a `Vec` of these,
//! each run on a thread of its own ([`UnitSession::run`]); nothing in one looks at another.

use super::bench::Stamper;
use super::on_table::{OnTable, UnitView};
use super::window::Window;
use super::{open_port, PortLink};
use crate::calib::plan::progress::Tracker;
use crate::calib::plan::segments::Segment;
use crate::calib::plan::Plan;
use crate::cmd::input::Units;
use crate::cmd::Failure;
use crate::io::reader::{Event, Reader};
use crate::io::recorder::Recorder;
use crossbeam_channel::Sender;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// A line one unit has to say, for the batch's output (printed by the batch's thread).
pub struct Said {
    /// The unit's serial.
    pub serial: String,
    /// Seconds since the batch started.
    pub at_s: f64,
    /// What it says.
    pub text: String,
}

/// What went wrong with one unit: it is named with this at the end, and nothing is written
/// for it but its recording.
#[derive(Clone, Debug, PartialEq)]
pub enum Trouble {
    /// Its port could not be opened at the start.
    Open(String),
    /// Its port was lost (unplugged) and did not come back.
    Lost {
        /// How long it was waited for, s.
        waited_s: f64,
        /// Seconds into the batch when it went.
        at_s: f64,
        /// The reader's words.
        error: String,
    },
    /// Connected, and nothing came for too long.
    Silent {
        /// How long, s.
        for_s: f64,
        /// Seconds into the batch when the last sample came.
        at_s: f64,
    },
    /// Bytes came, but none decoded to a sample for too long.
    Garbage {
        /// How long, s.
        for_s: f64,
        /// Lines or frames the decoder could not read.
        malformed: u64,
        /// The first of them.
        example: String,
    },
    /// The plan was not complete: the time was up, or the other units were done long before.
    Incomplete {
        /// Why the wait ended.
        why: String,
        /// The planned poses and steps it never held.
        missing: Vec<String>,
        /// The last thing its tracker said (what it held instead, a tilt).
        last: String,
    },
    /// Its recording failed (a full disk): the capture of this unit stopped.
    Recording(String),
    /// The fit refused it, or it could not be fitted or written.
    Fit(String),
    /// Stopped by a signal with the batch.
    Interrupted,
}

impl std::fmt::Display for Trouble {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Trouble::Open(e) => write!(f, "its port did not open: {e}"),
            Trouble::Lost {
                waited_s,
                at_s,
                error,
            } => write!(
                f,
                "unplugged at {at_s:.1} s ({error}) and not back within {waited_s} s"
            ),
            Trouble::Silent { for_s, at_s } => write!(
                f,
                "silent: nothing received for {for_s:.0} s since {at_s:.1} s (is it streaming?)"
            ),
            Trouble::Garbage {
                for_s,
                malformed,
                example,
            } => write!(
                f,
                "streams garbage: no sample decoded for {for_s:.0} s, {malformed} malformed (first: {example}); check --protocol, --baud and --columns for this port"
            ),
            Trouble::Incomplete { why, missing, last } => {
                write!(f, "{why}; never held: {}", missing.join(", "))?;
                if !last.is_empty() {
                    write!(f, " (last seen: {last})")?;
                }
                Ok(())
            }
            Trouble::Recording(e) => write!(f, "its recording failed: {e}"),
            Trouble::Fit(e) => write!(f, "{e}"),
            Trouble::Interrupted => write!(f, "stopped by a signal"),
        }
    }
}

/// One unit of a batch: where it is, what it is called, where its files go.
#[derive(Clone, Debug)]
pub struct UnitSpec {
    /// Its serial: `--serial`, else the unit's own, else the port's name.
    pub serial: String,
    /// The port.
    pub port: String,
    /// How to read the port.
    pub link: PortLink,
    /// Its calibration file.
    pub out: PathBuf,
    /// Its recording.
    pub record: PathBuf,
}

/// How long a unit may go on, shared by every unit of the batch.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// The plan not complete after this: the unit is ended, s.
    pub timeout_s: f64,
    /// A lost port may stay away this long; a connected one may be silent this long, s.
    pub reconnect_s: f64,
}

/// A unit's capture, ended: its segments (indices into its recording), or what went wrong.
pub struct Ended {
    /// The unit.
    pub spec: UnitSpec,
    /// The capture's segments, or its trouble.
    pub outcome: Result<Vec<Segment>, Trouble>,
    /// Samples in its recording.
    pub recorded: u64,
}

/// What the reader has counted, from its status events.
#[derive(Default)]
struct Counts {
    bytes: u64,
    samples: u64,
    bytes_at_sample: u64,
    malformed: u64,
    example: String,
}

/// One unit's capture under way (a thread each).
pub struct UnitSession {
    spec: UnitSpec,
    reader: Reader,
    recorder: Recorder,
    tracker: Tracker,
    /// The samples the tracker still looks at (the rest are in the recording only, so a
    /// unit's memory does not grow with the session's length) and the captured segments.
    window: Window,
    start: Instant,
    lost: Option<(Instant, f64, String)>,
    last_sample: Instant,
    /// The reader's counts: bytes, samples, bytes when the samples last grew, malformed, and
    /// the last malformed line it quotes.
    counts: Counts,
    last_check: Instant,
    last_said: String,
    say: Sender<Said>,
    /// On a rate table driven for the batch: what stamps its samples with the table's rate,
    /// and its share of the table (what it shows, whether it is given up).
    table: Option<(Stamper, OnTable)>,
    /// Its sample rate so far, Hz.
    rate_hz: Option<f64>,
    pose_tolerance_deg: f64,
}

/// A unit's place on the batch's rate table.
pub struct TableSeat {
    /// Stamps its samples with the table's rate.
    pub stamper: Stamper,
    /// Its share of the table.
    pub on: OnTable,
    /// The table reports only its commanded rate (the recording says so).
    pub commanded: bool,
}

impl UnitSession {
    /// Open the unit's port and start its recording (a new file only).
    pub fn open(
        spec: UnitSpec,
        units: &Units,
        plan: &Plan,
        start: Instant,
        say: Sender<Said>,
        seat: Option<TableSeat>,
    ) -> Result<UnitSession, Trouble> {
        let commanded = seat.as_ref().map(|s| s.commanded);
        let (reader, recorder) =
            open_port(&spec.port, &spec.link, Some(&spec.record), units, commanded)
                .map_err(|f: Failure| Trouble::Open(f.message))?;
        let recorder = recorder.ok_or_else(|| Trouble::Open("no recording".into()))?;
        Ok(UnitSession {
            spec,
            reader,
            recorder,
            tracker: Tracker::new(plan),
            window: Window::new(),
            start,
            lost: None,
            last_sample: Instant::now(),
            counts: Counts::default(),
            last_check: Instant::now(),
            last_said: String::new(),
            say,
            table: seat.map(|s| (s.stamper, s.on)),
            rate_hz: None,
            pose_tolerance_deg: plan.detection.pose_tolerance_deg,
        })
    }

    fn say(&mut self, text: String) {
        let _ = self.say.send(Said {
            serial: self.spec.serial.clone(),
            at_s: self.start.elapsed().as_secs_f64(),
            text,
        });
    }

    /// Capture until the plan is complete, trouble, `stop` (the others done long ago) or a
    /// signal; then the reader stopped and the recording finished whole.
    pub fn run(mut self, limits: Limits, stop: &AtomicBool) -> Ended {
        let outcome = loop {
            if let Some(t) = self.step(limits) {
                break Err(t);
            }
            if self.tracker.complete() {
                break Ok(());
            }
            if crate::io::files::interrupted() {
                break Err(Trouble::Interrupted);
            }
            if stop.load(Ordering::Relaxed) {
                break Err(self.incomplete("the other units were done long before".into()));
            }
            if let Some(why) = self.table.as_ref().and_then(|(_, on)| on.given_up()) {
                break Err(self.incomplete(why));
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        if let Some((_, on)) = &self.table {
            on.show(UnitView {
                ended: true,
                ..UnitView::default()
            });
        }
        let received = self.window.received();
        let UnitSession {
            spec,
            reader,
            recorder,
            window,
            ..
        } = self;
        let segments = window.segments;
        reader.stop();
        let dropped = recorder.dropped();
        let finished = recorder.finish();
        let recorded = *finished.as_ref().unwrap_or(&0);
        let outcome = outcome.and_then(|()| {
            let n = finished.map_err(|e| Trouble::Recording(e.to_string()))?;
            if dropped > 0 || n != received as u64 {
                return Err(Trouble::Recording(format!(
                    "it holds {n} of the {received} samples received ({dropped} batches not written in time)"
                )));
            }
            Ok(segments)
        });
        Ended {
            spec,
            outcome,
            recorded,
        }
    }

    /// Take what the reader sent, record it, follow the plan: `Some` when the unit is in trouble.
    fn step(&mut self, limits: Limits) -> Option<Trouble> {
        self.events();
        while let Ok(mut batch) = self.reader.batches.try_recv() {
            if let Some((stamper, _)) = &self.table {
                stamper.stamp(&mut batch, self.rate_hz);
            }
            self.recorder.record(&batch);
            if !batch.samples.is_empty() {
                self.last_sample = Instant::now();
            }
            self.window.push(&batch.samples);
        }
        if let Some(why) = self.recorder.failure() {
            return Some(Trouble::Recording(why));
        }
        if self.last_check.elapsed() >= Duration::from_millis(300) {
            self.last_check = Instant::now();
            for e in self.window.update(&mut self.tracker) {
                let text = e.to_string();
                self.last_said = text.clone();
                self.say(text);
            }
            self.show();
            self.window.forget(&mut self.tracker, self.rate_hz);
        }
        self.trouble(limits)
    }

    /// On a table: publish what the unit shows now (its gravity, its gyro, what it captured).
    fn show(&mut self) {
        let tail = self.window.tail(4000);
        self.rate_hz = crate::calib::core::samples::rate_from_time(tail).or(self.rate_hz);
        let Some((_, on)) = &self.table else {
            return;
        };
        let (up, gyro_dps) = self.rate_hz.map_or((None, None), |r| {
            crate::io::table::steps::observe(&self.window.samples, r, self.pose_tolerance_deg)
        });
        let captured: Vec<_> = self.window.segments.iter().map(|s| s.kind).collect();
        let poses_done = self
            .tracker
            .planned()
            .iter()
            .filter(|k| k.is_pose())
            .all(|k| captured.contains(k));
        on.show(UnitView {
            up,
            gyro_dps,
            poses_done,
            captured,
            lost: self.lost.is_some(),
            ended: false,
        });
    }

    fn events(&mut self) {
        while let Ok(ev) = self.reader.events.try_recv() {
            match ev {
                Event::Connected { path } => {
                    if self.lost.take().is_some() {
                        self.say(format!("{path} is back"));
                        self.window.interrupt(&mut self.tracker, self.rate_hz);
                    }
                    self.last_sample = Instant::now();
                }
                Event::Disconnected { error } if self.lost.is_none() => {
                    let at = self.start.elapsed().as_secs_f64();
                    let n = self.window.received();
                    self.say(format!(
                        "port lost ({error}); {n} samples kept, waiting for it"
                    ));
                    self.lost = Some((Instant::now(), at, error));
                }
                Event::Status(st) => {
                    let c = &mut self.counts;
                    if st.samples > c.samples {
                        c.bytes_at_sample = st.bytes;
                    }
                    c.bytes = st.bytes;
                    c.samples = st.samples;
                    c.malformed = st.malformed;
                    c.example = st.examples.last().cloned().unwrap_or_default();
                }
                _ => {}
            }
        }
    }

    /// Lost too long, silent too long, garbage too long, or out of time.
    fn trouble(&mut self, limits: Limits) -> Option<Trouble> {
        if let Some((since, at_s, error)) = &self.lost {
            if since.elapsed().as_secs_f64() > limits.reconnect_s {
                return Some(Trouble::Lost {
                    waited_s: limits.reconnect_s,
                    at_s: *at_s,
                    error: error.clone(),
                });
            }
            return None;
        }
        let quiet = self.last_sample.elapsed().as_secs_f64();
        if quiet > limits.reconnect_s {
            let at_s = self.start.elapsed().as_secs_f64() - quiet;
            let c = &self.counts;
            // More than a stray line since the last sample: something streams, nothing decodes.
            return Some(if c.bytes > c.bytes_at_sample + 256 {
                Trouble::Garbage {
                    for_s: quiet,
                    malformed: c.malformed,
                    example: c.example.clone(),
                }
            } else {
                Trouble::Silent {
                    for_s: quiet,
                    at_s: at_s.max(0.0),
                }
            });
        }
        if self.start.elapsed().as_secs_f64() > limits.timeout_s {
            let why = format!("timed out after {} s", limits.timeout_s);
            return Some(self.incomplete(why));
        }
        None
    }

    fn incomplete(&self, why: String) -> Trouble {
        Trouble::Incomplete {
            why,
            missing: self.tracker.missing().iter().map(|k| k.label()).collect(),
            last: self.last_said.clone(),
        }
    }
}
