//! `memscal fit`: a recording in, a calibration file out, with the reasons when it is refused.

use super::input::{self, RecordingFormat};
use super::{load_plan, table, Failure};
use crate::calib::core::model::Triad;
use crate::calib::core::samples::duration_s;
use crate::calib::core::samples::{Sample, Samples};
use crate::calib::estimate::fit::{fit_with, FitError, FitSettings, Join};
use crate::calib::estimate::uncertainty::HoldCurves;
use crate::calib::noise::{characterise, ChannelNoise};
use crate::calib::plan::coverage::Coverage;
use crate::calib::plan::detect::detect;
use crate::calib::plan::segments::Segment;
use crate::calib::plan::Plan;
use crate::io::calfile::{CalibrationFile, Metadata, NoiseBlock};
use crate::io::formats::imucal;
use crate::io::noisefile::{NoiseFile, TriadNoise};
use crate::io::segfile;
use std::io::Write;
use std::path::Path;

pub use super::job::{FitArgs, FitJob, Segments};

/// Every path the fit reads and writes, the history database included, checked before
/// anything is read or written; the history, opened.
fn check_paths(args: &FitArgs) -> Result<super::paths::Ready, Failure> {
    let mut paths = super::paths::Paths::new();
    for (role, p) in super::input_paths(&args.input) {
        paths.input(role, p);
    }
    paths.plan(args.plan.as_deref().unwrap_or("seed"));
    if let Some(n) = &args.noise {
        paths.input("--noise", n);
    }
    if let Some(f) = args.segments.file() {
        paths.input("--segments", f);
    }
    paths.output("--out", &args.out);
    if let Some(s) = &args.save_segments {
        paths.output("--save-segments", s);
    }
    paths.history(&args.history)?.check()
}

/// Fit a recording, print the report, and write the calibration (and the segments if asked).
pub fn run(args: &FitArgs, out: &mut dyn Write) -> Result<CalibrationFile, Failure> {
    let ready = check_paths(args)?;
    let turns = args.input.format == RecordingFormat::Imucal && args.segments != Segments::Auto;
    let plan = plan_for(args, turns)?;
    let noise = args.noise.as_deref().map(read_noise).transpose()?;
    let mut input = args.input.clone();
    input.gravity = plan.gravity();
    input.gyro_scale_from_moves = plan.is_free();
    let loaded = input::load(&input)?;
    let rec = &loaded.recording;
    let name = &loaded.name;
    let rate = announce(&loaded, &input, &plan, out)?;
    let samples = &rec.samples;
    if plan.is_mag_only() {
        let metadata = Metadata {
            recording: name.clone(),
            recording_sha256: rec.sha256.clone(),
            ..args.metadata.clone()
        };
        let to = (args.out.as_path(), metadata);
        return super::mag::fit_recording(samples, rate, &plan, args.field_ut, to, out);
    }
    if rec.mag_only {
        return Err(Failure::error(format!(
            "{name}: a mag-only recording (t_s,mx,my,mz) has no accelerometer or gyroscope: fit it with --plan mag"
        )));
    }
    if plan.is_free() {
        let job = super::free::FreeJob {
            plan: &plan,
            out: &args.out,
            metadata: Metadata {
                recording: name.clone(),
                ..args.metadata.clone()
            },
            gyro_in_counts: input.format == RecordingFormat::ImuTk && input.gyro_scale.is_none(),
            field_ut: args.field_ut,
        };
        return super::free::fit_recording(samples, rate, &args.segments, &job, out);
    }
    if super::mag::has_mag(samples) {
        let _ = writeln!(out, "note: {}", super::mag::SIX_POSE_NOTE);
    }
    if plan.is_dynamic_only() {
        return super::dynamic::fit_recording(args, &loaded, &input, &plan, noise.as_ref(), out);
    }
    let segments = segments_for(args, &loaded, rate, &plan, out)?;
    list_segments(&segments, samples, out);
    if let (Some(n), Some(path)) = (&noise, &args.noise) {
        check_noise(n, path, samples, rate, &segments)?;
    }
    let dynamic = super::dynamic::run(samples, rec.table_dps.as_deref(), rate, &plan, out);
    let mut metadata = args.metadata.clone();
    metadata.recording = name.clone();
    // A memscal CSV was hashed as it was read (in one pass or in parallel blocks); the other
    // formats are hashed again, on a thread of its own while the fit runs on the other core
    // (the fit itself is one thread): the hash waits for the file to be written.
    metadata.recording_sha256 = rec.sha256.clone();
    let pending_sha = match (&metadata.recording_sha256, input.recording.clone()) {
        (None, Some(path)) => hash_meanwhile(path),
        _ => None,
    };
    // One hand turn per axis sees each gyro axis at two rates only (the turn and rest): the
    // fit is determined but has no residual to check it, which the report says.
    let job = FitJob {
        plan: &plan,
        method: args.method,
        allow_partial: args.allow_partial || (turns && args.plan.is_none()),
        out: &args.out,
        metadata,
        // Written with the calibration, all or none: a refused fit leaves an old file as it was.
        also: args
            .save_segments
            .as_deref()
            .map(|p| (p, segfile::to_json(&segments, samples))),
        history: std::cell::RefCell::new(ready.history),
        dynamic,
        pending_sha: std::cell::RefCell::new(pending_sha),
        hand_turns: turns,
    };
    fit_and_write_with(samples, rate, &segments, &job, noise.as_ref(), out)
}

/// The plan asked for, or the one a format implies: imucal's sessions are its six poses (and
/// one hand turn about each axis when their sections are named), memscal's the seed plan.
fn plan_for(args: &FitArgs, turns: bool) -> Result<Plan, Failure> {
    let mut plan = match (&args.plan, args.input.format) {
        (Some(p), _) => load_plan(p)?,
        (None, RecordingFormat::Imucal) if turns => imucal_plan(),
        (None, RecordingFormat::Imucal) => Plan::poses(),
        (None, _) => Plan::seed(),
    };
    // The command line has checked its range (9.7–9.9 m/s²).
    if let Some(g) = args.gravity {
        plan.gravity_mps2 = Some(g);
    }
    Ok(plan)
}

/// What was read, said to the operator (notes, skipped lines, a `--rate-hz` the time column
/// overrules), and the rate.
fn announce(
    loaded: &input::Loaded,
    input: &input::Input,
    plan: &Plan,
    out: &mut dyn Write,
) -> Result<f64, Failure> {
    // The printout is for the operator; a closed stdout must not stop the fit.
    let (rec, name) = (&loaded.recording, &loaded.name);
    for n in &loaded.notes {
        let _ = writeln!(out, "{name}: {n}");
    }
    if let Some(s) = rec.skipped_summary() {
        let _ = writeln!(out, "warning: {name}: {s}");
    }
    let rate = loaded.rate_or_error(input)?;
    if let (true, Some(given), RecordingFormat::Memscal) =
        (rec.has_time, input.rate_hz, input.format)
    {
        if (given - rate).abs() > 0.01 * rate {
            let _ = writeln!(
                out,
                "warning: --rate-hz {given} ignored: the time column says {rate:.3} Hz"
            );
        }
    }
    let samples = &rec.samples;
    let _ = writeln!(
        out,
        "{name}: {} samples at {rate:.2} Hz ({:.1} s), plan '{}', g = {} m/s²",
        samples.len(),
        duration_s(samples, 0, samples.len(), rate),
        plan.name,
        plan.gravity()
    );
    Ok(rate)
}

/// The segments `--segments` asks for: detected (saying what was ignored), the file's own
/// sections, or a segments file.
fn segments_for(
    args: &FitArgs,
    loaded: &input::Loaded,
    rate: f64,
    plan: &Plan,
    out: &mut dyn Write,
) -> Result<Vec<Segment>, Failure> {
    let samples = &loaded.recording.samples;
    let name = &loaded.name;
    Ok(match &args.segments {
        Segments::Auto => {
            let det = detect(samples, rate, plan);
            for r in &det.rejected {
                let _ = writeln!(
                    out,
                    "  ignored {:.1}–{:.1} s: {}",
                    samples[r.start].t_s,
                    samples[r.end - 1].t_s,
                    r.reason
                );
            }
            det.segments
        }
        Segments::Parts => {
            if loaded.sections.is_empty() {
                return Err(Failure::error(format!(
                "--segments parts: {name} names no sections (only imucal's pre-cut files, with a 'part' column, do)"
            )));
            }
            loaded.sections.clone()
        }
        Segments::File(path) => read_segments(path, samples, rate, args.input.turn_deg)?,
    })
}

/// Each segment on a line: its label, times and length.
fn list_segments(segments: &[Segment], samples: &[Sample], out: &mut dyn Write) {
    for (k, s) in segments.iter().enumerate() {
        let _ = writeln!(
            out,
            "  segment {:>2}: {:<22} {:>9.1}–{:<9.1} s ({} samples)",
            k + 1,
            s.kind.label(),
            samples[s.start].t_s,
            samples[s.end - 1].t_s,
            s.len()
        );
    }
}

/// The recording's SHA-256 on a thread of its own while the fit runs on the other core.
fn hash_meanwhile(path: std::path::PathBuf) -> Option<std::thread::JoinHandle<Option<String>>> {
    std::thread::Builder::new()
        .name("recording-sha256".into())
        .spawn(move || crate::io::sha::of_file(&path).ok())
        .ok()
}

/// A noise record the session's own still segments contradict is refused: it would set every
/// segment mean's 1σ from another unit's (or a moving unit's) noise.
fn check_noise(
    noise: &NoiseFile,
    path: &Path,
    samples: &[Sample],
    rate: f64,
    segments: &[Segment],
) -> Result<(), Failure> {
    let found = crate::calib::noise::contradictions(samples, rate, segments, &noise.record());
    if found.is_empty() {
        return Ok(());
    }
    let lines: Vec<String> = found
        .iter()
        .map(|c| {
            let ratio = c.record / c.session;
            format!(
                "{} {}: Allan deviation {:.3e} in the record, {:.3e} in this session's still segments at τ = {:.3} s ({:.1}× {})",
                match c.sensor {
                    crate::calib::noise::Sensor::Accelerometer => "accelerometer",
                    crate::calib::noise::Sensor::Gyroscope => "gyroscope",
                },
                ["x", "y", "z"][c.axis],
                c.record,
                c.session,
                c.tau_s,
                ratio.max(1.0 / ratio),
                if ratio > 1.0 { "larger" } else { "smaller" },
            )
        })
        .collect();
    Err(Failure::error(format!(
        "--noise {}: the session contradicts the record (one unit held still agrees within {}×):
  {}
the record is not of this unit at rest at this rate (a moving recording, another unit?): record the unit still with `memscal noise` again, or fit without --noise",
        path.display(),
        crate::calib::noise::AGREE_FACTOR,
        lines.join("\n  ")
    )))
}

/// A `noise.json`, read and checked.
fn read_noise(path: &Path) -> Result<NoiseFile, Failure> {
    let text = crate::io::limits::read_document(path, "noise file")
        .map_err(|e| Failure::error(format!("--noise {}: {e}", path.display())))?;
    NoiseFile::from_json(&text)
        .map_err(|e| Failure::error(format!("--noise {}: {e}", path.display())))
}

/// The session hold the calibration file's noise block is read from: its longest still
/// hold, when it is at least ten times the median segment (the fit reads the segment means'
/// noise from the same hold when it is the longest of a triad's).
fn noise_hold(segments: &[Segment]) -> Option<(usize, &Segment)> {
    let mut lens: Vec<usize> = segments.iter().map(|s| s.len()).collect();
    lens.sort_unstable();
    let median = *lens.get(lens.len() / 2)?;
    let (k, hold) = segments
        .iter()
        .enumerate()
        .filter(|(_, s)| s.kind.is_pose())
        .max_by_key(|(_, s)| s.len())?;
    (hold.len() >= 10 * median.max(1)).then_some((k, hold))
}

/// The noise block of the calibration file: the noise file's, or else that of the
/// [`noise_hold`], from its curves in `holds` (computed there if the fit did not read them).
fn noise_block(
    samples: &[Sample],
    rate: f64,
    segments: &[Segment],
    noise: Option<&NoiseFile>,
    holds: &HoldCurves,
) -> Option<NoiseBlock> {
    if let Some(n) = noise {
        return Some(NoiseBlock::of_file(n));
    }
    let (k, hold) = noise_hold(segments)?;
    let triad = |t: Triad| -> Option<TriadNoise> {
        let curves = holds.get(samples, rate, t, (hold.start, hold.end))?;
        let figures: Vec<ChannelNoise> = curves
            .iter()
            .map(|c| characterise(c).ok())
            .collect::<Option<_>>()?;
        let figures: [ChannelNoise; 3] = figures.try_into().ok()?;
        Some(TriadNoise::new(&curves, &figures))
    };
    let (accelerometer, gyroscope) = (triad(Triad::Accelerometer), triad(Triad::Gyroscope));
    Some(NoiseBlock {
        source: format!(
            "session hold: segment {} ({}, {:.0} s)",
            k + 1,
            hold.kind.label(),
            hold.len() as f64 / rate
        ),
        accelerometer: accelerometer?,
        gyroscope: gyroscope?,
    })
}

/// Fit, print the tables, and write the calibration file unless the result is refused.
pub fn fit_and_write(
    samples: &Samples,
    rate: f64,
    segments: &[Segment],
    job: &FitJob,
    out: &mut dyn Write,
) -> Result<CalibrationFile, Failure> {
    fit_and_write_with(samples, rate, segments, job, None, out)
}

/// [`fit_and_write`] with a noise record: the segment means' 1σ from its Allan curves, its
/// blocks in the file.
pub fn fit_and_write_with(
    samples: &Samples,
    rate: f64,
    segments: &[Segment],
    job: &FitJob,
    noise: Option<&NoiseFile>,
    out: &mut dyn Write,
) -> Result<CalibrationFile, Failure> {
    let plan = job.plan;
    if let Some(tp) = &plan.thermal {
        return super::thermal::fit_and_write(samples, rate, segments, job, tp, out);
    }
    let settings = FitSettings {
        coverage: if job.allow_partial {
            Coverage::Partial
        } else {
            Coverage::Strict
        },
        noise: noise.map(NoiseFile::record),
        nominal_axes: job.hand_turns,
        ..Default::default()
    };
    let holds = HoldCurves::default();
    let report = std::thread::scope(|scope| {
        if noise.is_none() {
            curves_meanwhile(scope, samples, rate, segments, &holds);
        }
        fit_with(samples, rate, segments, plan, &settings, &holds, &Threads)
    })
    .map_err(|e| match e {
        FitError::Refused(_) => Failure::refused(format!(
            "{e}\n(plan '{}': {} segment(s) found{})",
            plan.name,
            segments.len(),
            if job.allow_partial {
                ""
            } else {
                "; --allow-partial accepts poses on one side of an axis"
            }
        )),
    })?;
    let _ = writeln!(out);
    let _ = writeln!(out, "{}", table::report(&report));
    let rejections = report.rejections();
    if !rejections.is_empty() {
        return Err(Failure::refused(format!(
            "calibration rejected:\n  {}",
            rejections
                .iter()
                .map(|r| r.to_string())
                .collect::<Vec<_>>()
                .join("\n  ")
        )));
    }
    let mut metadata = job.metadata.clone();
    if let Some(pending) = job.pending_sha.borrow_mut().take() {
        metadata.recording_sha256 = pending.join().ok().flatten();
    }
    let mut file = CalibrationFile::new(&report, plan, job.method, rate, samples, metadata);
    file.noise = noise_block(samples, rate, segments, noise, &holds);
    if let Some(d) = &job.dynamic {
        file.attach_dynamic(d);
    }
    let text = file.to_json().map_err(|e| Failure::error(e.to_string()))?;
    let mut files: Vec<(&Path, &[u8])> = vec![(job.out, text.as_bytes())];
    files.extend(job.also.as_ref().map(|(p, t)| (*p, t.as_bytes())));
    crate::io::files::write_all_or_none(&files).map_err(|e| Failure::writing(job.out, e))?;
    let _ = writeln!(
        out,
        "accepted: {} written ({} result in the top-level blocks)",
        job.out.display(),
        job.method.name()
    );
    let mut history = job.history.borrow_mut();
    super::history::record_calibration(history.as_mut(), &file, &text, job.out, out)?;
    Ok(file)
}

/// A segments file: memscal's (`{"segments": [...]}` or a bare array) or imucal's section list
/// (an object keyed `x_p`, `x_a`, …).
pub fn read_segments(
    path: &Path,
    samples: &[Sample],
    rate: f64,
    turn_deg: f64,
) -> Result<Vec<Segment>, Failure> {
    let text = crate::io::limits::read_document(path, "segments file")
        .map_err(|e| Failure::error(format!("{}: {e}", path.display())))?;
    let is_imucal = serde_json::from_str::<serde_json::Value>(&text)
        .ok()
        .and_then(|v| v.as_object().map(|o| !o.contains_key("segments")))
        .unwrap_or(false);
    if is_imucal {
        imucal::read_sections(&text, samples.len(), rate, turn_deg)
            .map_err(|e| Failure::error(format!("{}: {e}", path.display())))
    } else {
        segfile::parse(&text, samples)
            .map_err(|e| Failure::error(format!("{}: {e}", path.display())))
    }
}

/// imucal's Ferraris procedure: six poses by hand and one turn about each axis, whose rates are
/// whatever the turns took (so none is planned).
fn imucal_plan() -> Plan {
    let mut plan = Plan::poses();
    plan.name = "imucal-ferraris".into();
    plan.gyroscope = Some(crate::calib::plan::GyroPlan {
        mountings: Vec::new(),
        rates_dps: Vec::new(),
        hold_s: 3.0,
    });
    plan
}

/// The noise hold's Allan curves, both triads, on a thread of their own while the fit runs:
/// the fit reads one or both of them (and waits for a curve under way rather than computing
/// it twice), the noise block the rest. Each is a pass over the hold per cluster time. The
/// accelerometer's first: the mountings' errors wait for it before the gyroscope's filter can
/// start. If no thread can be started, the fit and the noise block compute them as they need
/// them.
fn curves_meanwhile<'s>(
    scope: &'s std::thread::Scope<'s, '_>,
    samples: &'s [Sample],
    rate: f64,
    segments: &'s [Segment],
    holds: &'s HoldCurves,
) {
    let Some((_, hold)) = noise_hold(segments) else {
        return;
    };
    let span = (hold.start, hold.end);
    let _ = std::thread::Builder::new()
        .name("memscal-allan".into())
        .spawn_scoped(scope, move || {
            for t in [Triad::Accelerometer, Triad::Gyroscope] {
                holds.get(samples, rate, t, span);
            }
        });
}

/// The fit's RLS on a thread of its own beside LS and FT, so that both cores work on a large
/// session (the rest of `fit` is one thread). A thread that cannot be started leaves the work
/// to this one.
struct Threads;

impl Join for Threads {
    fn join<A: Send, B>(
        &self,
        side: impl FnOnce() -> A + Send,
        main: impl FnOnce() -> B,
    ) -> (A, B) {
        // Kept here, not moved into the thread: if the thread is refused it is run in turn.
        let slot = std::sync::Mutex::new(Some(side));
        let run = || slot.lock().ok().and_then(|mut s| s.take()).map(|f| f());
        std::thread::scope(|scope| {
            let spawned = std::thread::Builder::new()
                .name("memscal-rls".into())
                .spawn_scoped(scope, run);
            let b = main();
            let a = match spawned {
                Ok(h) => h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)),
                Err(_) => None,
            };
            // The slot gives `side` out once: to the thread, or here if the thread was never
            // started (or ran nothing), so one of the two has its result; nothing a user or a
            // device does reaches the `expect`.
            let a = a
                .or_else(run)
                .expect("the side half ran on one thread or the other");
            (a, b)
        })
    }

    fn side_by_side(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::estimate::fit::fit;
    use crate::calib::sim::{simulate_plan, SimConfig, Truth};

    #[test]
    fn the_fit_on_its_threads_is_the_fit_in_turn_bit_for_bit() {
        let plan = Plan::seed();
        let rate = 50.0;
        let config = SimConfig {
            rate_hz: rate,
            ..SimConfig::default()
        };
        let samples = simulate_plan(&plan, &config, Truth::random(7), 7, None);
        let segments = detect(&samples, rate, &plan).segments;
        assert!(segments.len() >= 20, "{} segments", segments.len());
        let settings = FitSettings::default();
        let alone = fit(&samples, rate, &segments, &plan, &settings).unwrap();
        let holds = HoldCurves::default();
        let threaded = std::thread::scope(|scope| {
            curves_meanwhile(scope, &samples, rate, &segments, &holds);
            fit_with(
                &samples, rate, &segments, &plan, &settings, &holds, &Threads,
            )
        })
        .unwrap();
        // Every number of both triads' results, to the last bit (Debug prints f64 exactly).
        assert_eq!(
            format!("{:?}", alone.accel),
            format!("{:?}", threaded.accel)
        );
        assert_eq!(format!("{:?}", alone.gyro), format!("{:?}", threaded.gyro));
        assert_eq!(alone.handedness, threaded.handedness);
        assert_eq!(alone.warnings, threaded.warnings);
        // The noise block from the curves computed beside the fit is the one computed after.
        let after = noise_block(&samples, rate, &segments, None, &HoldCurves::default());
        let beside = noise_block(&samples, rate, &segments, None, &holds);
        assert!(
            after.is_some(),
            "the seed plan's 600 s hold gives a noise block"
        );
        assert_eq!(after, beside);
    }
}
