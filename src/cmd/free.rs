//! `fit`, `simulate` and `calibrate` with a free plan (no fixture, no rate table): the still
//! windows found in the recording, the 9 + 12 parameter fit, the judging figures, the file.

use super::Failure;
use crate::calib::core::model::{Triad, PARAM_NAMES};
use crate::calib::core::samples::Sample;
use crate::calib::estimate::ls::Estimate;
use crate::calib::estimate::quality::Limits;
use crate::calib::free::still::{still_windows, StillWindow};
use crate::calib::free::{self, FreeRefusal, FreeReport};
use crate::calib::plan::{FreePlan, Plan};
use crate::io::calfile::{CalibrationFile, Metadata};
use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;

/// What to fit and where to write it.
pub struct FreeJob<'a> {
    /// A plan with a `[free]` section.
    pub plan: &'a Plan,
    /// The calibration file.
    pub out: &'a Path,
    /// Written into the file.
    pub metadata: Metadata,
    /// The gyroscope was read in raw counts without a scale (imu_tk without `--gyro-scale`):
    /// its scale is found from the moves and the readings rescaled before the final fit.
    pub gyro_in_counts: bool,
}

fn free_of(plan: &Plan) -> Result<&FreePlan, Failure> {
    plan.free
        .as_deref()
        .ok_or_else(|| Failure::error(format!("plan '{}' has no [free] section", plan.name)))
}

fn refused(r: Vec<FreeRefusal>, windows: usize) -> Failure {
    let lines: Vec<String> = r.iter().map(|x| x.to_string()).collect();
    Failure::refused(format!(
        "calibration refused:\n  {}\n(plan kind free: {windows} still window(s) found)",
        lines.join("\n  ")
    ))
}

/// Fit a free session and write the file; `segments` must be `auto` (the windows are found in
/// the data: there are no poses to label).
pub fn fit_recording(
    samples: &[Sample],
    rate: f64,
    segments: &str,
    job: &FreeJob,
    out: &mut dyn Write,
) -> Result<CalibrationFile, Failure> {
    if segments != "auto" {
        return Err(Failure::error(format!(
            "--segments {segments}: a free plan finds its still windows in the data: use --segments auto"
        )));
    }
    let free = free_of(job.plan)?;
    let g = job.plan.gravity();
    let mut samples = samples.to_vec();
    let mut windows = still_windows(&samples, rate, free, &job.plan.detection);
    let limits = Limits::default();
    let mut report = free::fit(&samples, rate, &windows, free, g, &limits)
        .map_err(|r| refused(r, windows.len()))?;
    if job.gyro_in_counts {
        // The first fit ran on counts; its start scale is counts → rad/s from the moves.
        let s = report.gyro.start_scale;
        let _ = writeln!(
            out,
            "gyroscope counts per rad/s found from the moves: {:.1} (pass --gyro-scale {0:.1},{0:.1},{0:.1} to apply this calibration to the count files)",
            1.0 / s
        );
        samples.iter_mut().for_each(|x| x.gyro *= s);
        windows = still_windows(&samples, rate, free, &job.plan.detection);
        report = free::fit(&samples, rate, &windows, free, g, &limits)
            .map_err(|r| refused(r, windows.len()))?;
    }
    let _ = writeln!(out, "{}", windows_table(&samples, &windows, &report));
    let _ = writeln!(out, "{}", report_text(&report));
    if !report.rejections.is_empty() {
        let lines: Vec<String> = report.rejections.iter().map(|r| r.to_string()).collect();
        return Err(Failure::refused(format!(
            "calibration rejected:\n  {}",
            lines.join("\n  ")
        )));
    }
    let file = CalibrationFile::new_free(&report, job.plan, rate, &samples, job.metadata.clone());
    let text = file.to_json().map_err(|e| Failure::error(e.to_string()))?;
    crate::io::files::write_all_or_none(&[(job.out, text.as_bytes())])
        .map_err(|e| Failure::writing(job.out, e))?;
    let _ = writeln!(
        out,
        "accepted: {} written (frame: accelerometer)",
        job.out.display()
    );
    Ok(file)
}

fn windows_table(samples: &[Sample], windows: &[StillWindow], r: &FreeReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} still window(s), {} distinct orientation(s):",
        windows.len(),
        r.orientations
    );
    for (k, (w, e)) in windows.iter().zip(&r.accel.norm_errors).enumerate() {
        let d = r.accel.cal.apply(&w.accel.mean).normalize();
        let _ = writeln!(
            s,
            "  window {:>3}: {:>8.1}–{:<8.1} s  gravity ({:+.3} {:+.3} {:+.3})  |a| − g {:+.5} m/s²",
            k + 1,
            samples[w.start].t_s,
            samples[w.end - 1].t_s,
            d.x,
            d.y,
            d.z,
            e
        );
    }
    s
}

fn params(s: &mut String, triad: Triad, est: &Estimate) {
    let p = est.cal.params();
    let _ = writeln!(s, "{} (frame: accelerometer)", triad.name());
    for k in 0..12 {
        let (f, unit) = match (k, triad) {
            (0..=8, _) => (1.0, ""),
            (_, Triad::Accelerometer) => (1.0, " m/s²"),
            (_, Triad::Gyroscope) => (180.0 / std::f64::consts::PI, " °/s"),
        };
        let fixed = if est.std[k] == 0.0 { " (fixed)" } else { "" };
        let _ = writeln!(
            s,
            "  {:<5} {:>+13.7}{unit} ±{:.2e}{fixed}",
            PARAM_NAMES[k],
            p[k] * f,
            est.std[k] * f
        );
    }
}

/// The fit's parameters, moves, handedness and the two judging figures, for the operator.
pub fn report_text(r: &FreeReport) -> String {
    let mut s = String::new();
    params(&mut s, Triad::Accelerometer, &r.accel_estimate);
    params(&mut s, Triad::Gyroscope, &r.gyro_estimate);
    let _ = writeln!(
        s,
        "moves: {} used, {} dropped; gravity direction after each move predicted to (°): {}",
        r.gyro.moves.len(),
        r.dropped.len(),
        r.gyro
            .move_errors_deg
            .iter()
            .map(|e| format!("{e:.2}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    let votes: Vec<String> = (0..3)
        .map(|k| {
            let v = r.handedness.votes[k];
            let how = if v.reversed == 0 {
                "as wired"
            } else {
                "reversed"
            };
            format!(
                "{} {how} ({} of {})",
                ['x', 'y', 'z'][k],
                v.of - v.reversed,
                v.of
            )
        })
        .collect();
    let _ = writeln!(
        s,
        "handedness: {} move(s) checked: {}",
        r.handedness.moves.len(),
        votes.join(", ")
    );
    for w in &r.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    let f = &r.figures;
    let _ = write!(
        s,
        "figures: rms |corrected mean accel| − g over {} still windows: {:.5} m/s²; rms angle between gravity after each move and the gyro's prediction over {} moves: {:.3}°",
        f.windows, f.norm_rms_mps2, f.moves, f.move_rms_deg
    );
    s
}

/// `memscal simulate --plan free`: a free session of the simulated unit `truth`, written as a
/// memscal recording; returns the number of samples.
pub fn simulate(
    path: &Path,
    free: &FreePlan,
    config: crate::calib::sim::SimConfig,
    truth: crate::calib::sim::Truth,
    args: &super::simulate::SimulateArgs,
) -> Result<usize, Failure> {
    use crate::calib::free::sim::{simulate_free, FreeSim};
    let sim = FreeSim::for_plan(free, config);
    // Holds are at most 2× hold_s, moves at most 1.3× move_s: bounded before anything is made.
    let seconds = free.init_s + free.poses as f64 * (2.0 * free.hold_s + 1.3 * sim.move_s + 1.0);
    let n = seconds * args.rate_hz;
    if n > super::simulate::MAX_SAMPLES {
        return Err(Failure::error(format!(
            "--rate-hz {}: the free plan would be {n:.2e} samples, over the {:.0e} a recording may hold",
            args.rate_hz,
            super::simulate::MAX_SAMPLES
        )));
    }
    let session = simulate_free(&sim, truth, args.seed);
    crate::io::files::write_with(path, |f| {
        let mut w = crate::io::recording::CsvWriter::new(f, args.temperature)?;
        for s in &session.samples {
            w.write(s)?;
        }
        w.flush()
    })
    .map_err(|e| Failure::writing(path, e))?;
    Ok(session.samples.len())
}

/// A free capture under way: the samples so far and what was last said about them.
struct Capture {
    samples: Vec<Sample>,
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
            self.samples.extend_from_slice(&batch.samples);
        }
    }

    /// Say each new window; `true` once the plan's orientations are held and determine the fit.
    fn check(&mut self, plan: &Plan, free: &FreePlan, out: &mut dyn Write) -> bool {
        let Some(rate) = crate::calib::core::samples::rate_from_time(&self.samples) else {
            return false;
        };
        let windows = still_windows(&self.samples, rate, free, &plan.detection);
        if windows.len() <= self.said_windows {
            return false;
        }
        self.said_windows = windows.len();
        let st = free::live::status(&windows, plan.gravity());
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
pub fn calibrate(
    args: &super::calibrate::CalibrateArgs,
    plan: &Plan,
    out: &mut dyn Write,
) -> Result<(), Failure> {
    use std::time::{Duration, Instant};
    let free = free_of(plan)?;
    let (reader, mut recorder) = super::calibrate::open_link(&args.port, &args.link, &args.units)?;
    // A stop signal ends the capture, not the process: the recording is finished whole.
    let _signals = crate::io::files::Interruptible::new();
    let _ = writeln!(
        out,
        "waiting on {}: hold the unit still for {:.0} s, then in {} orientations of at least {:.1} s each",
        args.port, free.init_s, free.poses, free.hold_s
    );
    let mut cap = Capture {
        samples: Vec::new(),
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
                break Err(Failure::error(format!(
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
    let mut metadata = args.metadata.clone();
    metadata.recording = args
        .link
        .record
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_default();
    let job = FreeJob {
        plan,
        out: &args.out,
        metadata,
        gyro_in_counts: false,
    };
    fit_recording(&cap.samples, rate, "auto", &job, out).map(|_| ())
}
