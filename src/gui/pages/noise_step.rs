//! The Noise step (optional): a long still hold, or a recording, and each axis's overlapping
//! Allan deviation as it settles, with the fitted noise lines and the figures Kalibr and
//! datasheets use (N, B, K with their 95 % intervals); written as `noise.json` and Kalibr's
//! `imu.yaml`.
//!
//! The curves are recomputed on a worker thread every few seconds over the whole hold so far:
//! O(n) per cluster time, a second or so for an hour at 200 Hz, and the page never waits.

use crate::calib::core::samples::{rate_from_time, Sample};
use crate::calib::noise::allan::AllanPoint;
use crate::calib::noise::{
    channel, fit_model, model_adev, ChannelError, ChannelNoise, Figure, NoFigure, Quantity, Sensor,
};
use crate::gui::state::session::Session;
use crate::gui::state::settings::Settings;
use crate::gui::state::wizard::Action;
use crate::gui::widgets::form::labelled;
use crate::gui::widgets::open_log;
use crate::gui::widgets::palette::{DONE, REJECTED};
use crate::gui::widgets::plots::{colour, CHANNELS};
use crate::io::noisefile::{kalibr_yaml, NoiseFile, TriadNoise};
use crossbeam_channel::Receiver;
use egui_plot::{Line, LineStyle, PlotPoints, Points};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// How often the curves are recomputed while a hold goes on (wall time).
const EVERY: Duration = Duration::from_secs(3);

/// One channel's curve and figures, or why there are none yet.
type Channel = Result<(Vec<AllanPoint>, ChannelNoise), ChannelError>;

/// The curves of one computation.
pub struct Computed {
    /// What they were computed from (the hold, or the recording's name).
    pub name: String,
    /// Samples used.
    pub samples: usize,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// The six channels, accelerometer x y z then gyroscope x y z.
    pub channels: Vec<Channel>,
}

/// Where the samples come from.
enum Run {
    /// The connected unit, from this sample index on, of the session's capture `capture`
    /// (another capture starting clears the samples: the hold then stops where it was).
    Live {
        start: usize,
        stopped: Option<usize>,
        capture: u64,
        /// The hold's length so far, seconds (kept when its samples are gone).
        span_s: f64,
        /// The time of its first sample, s (NaN until seen: memory may let it go after).
        t0_s: f64,
    },
    /// A recording loaded from a file.
    Recording { name: String, samples: Vec<Sample> },
}

/// The Noise page's own state.
pub struct Form {
    /// How long the hold should last, minutes.
    pub target_min: f64,
    /// The recording to characterise instead of a live hold: memscal's CSV, or a flight log or
    /// a bag.
    pub recording_path: String,
    /// The log's topics and the one chosen.
    pub opener: crate::gui::widgets::open_log::Opener,
    /// What was read from a log and what its reader noted, as the command line says it.
    pub told: Vec<String>,
    run: Option<Run>,
    worker: Option<Receiver<Computed>>,
    last: Option<Instant>,
    computed_at: usize,
    /// The latest curves.
    pub result: Option<Computed>,
    /// The latest problem, in words.
    pub error: Option<String>,
    /// The files the last write made.
    pub written: Option<Written>,
}

impl Default for Form {
    fn default() -> Self {
        Form {
            target_min: 60.0,
            recording_path: String::new(),
            opener: Default::default(),
            told: Vec::new(),
            run: None,
            worker: None,
            last: None,
            computed_at: 0,
            result: None,
            error: None,
            written: None,
        }
    }
}

impl Form {
    /// Whether a hold is under way or curves are being computed (the page wants repaints).
    pub fn busy(&self) -> bool {
        self.worker.is_some() || matches!(self.run, Some(Run::Live { stopped: None, .. }))
    }
}

/// The Noise page.
pub fn ui(ui: &mut egui::Ui, s: &Session, st: &mut Settings, form: &mut Form) -> Option<Action> {
    ui.heading("Noise: a long still hold and its Allan deviation (optional)");
    ui.label("Leave the unit still and untouched, on a steady surface, away from fans and footsteps, for the whole hold. The longer the hold, the further the curves reach: the white noise N shows within minutes, bias instability B needs about 30 min, the random walk K an hour or more.");
    stop_at_length(s, form);
    let mut out = controls(ui, s, form);
    if poll(form) && out.is_none() {
        out = form
            .result
            .as_ref()
            .and_then(|c| noise_file(c).ok())
            .map(|n| Action::UseNoise(Box::new(n)));
    }
    schedule(s, form);
    if form.busy() {
        ui.ctx().request_repaint_after(Duration::from_millis(250));
    }
    progress(ui, s, form);
    if let Some(e) = &form.error {
        ui.colored_label(REJECTED, crate::gui::plain(e));
    }
    // The figures and the way on first, the curves below them: at 1280×800 the write button
    // stays on the first screen.
    if let Some(c) = &form.result {
        figures(ui, c);
    }
    if form.result.is_some() {
        write_row(ui, s, st, form);
    }
    if let Some(c) = &form.result {
        plots(ui, c);
    }
    if let Some(n) = &s.noise {
        ui.label(format!(
            "This unit's calibration takes each segment mean's 1σ from the curves of {} ({} \
             long: white noise, and the drift between segments), and its file carries them.",
            n.recording,
            minutes(n.duration_s)
        ));
    }
    out
}

impl Form {
    /// Whether a live hold is running (it ends by itself at its set length, or by Stop).
    pub(crate) fn is_holding(&self) -> bool {
        matches!(self.run, Some(Run::Live { stopped: None, .. }))
    }

    /// The length, seconds, of a live hold whose files are not written (what a Disconnect
    /// would lose).
    pub fn unsaved_hold_s(&self) -> Option<f64> {
        match &self.run {
            Some(Run::Live { span_s, .. }) if *span_s > 0.0 && self.written.is_none() => {
                Some(*span_s)
            }
            _ => None,
        }
    }

    /// The unit is disconnected: a hold kept stops where it is (the next unit's samples are
    /// not glued onto it); a hold discarded goes with its curves.
    pub fn disconnected(&mut self, keep: bool, samples: usize) {
        if keep {
            if let Some(Run::Live { stopped, .. }) = &mut self.run {
                stopped.get_or_insert(samples);
            }
        } else if matches!(self.run, Some(Run::Live { .. })) {
            self.run = None;
            self.worker = None;
            self.result = None;
            self.written = None;
            self.computed_at = 0;
        }
    }
}

/// A live hold ends by itself at its set length: its curves and files are of that hold, not
/// of however long the page was left open. It also ends where it was when its samples went
/// (another capture started, or the unit was disconnected and its captures discarded).
fn stop_at_length(s: &Session, form: &mut Form) {
    let target_s = form.target_min * 60.0;
    let Some(Run::Live {
        start,
        stopped,
        capture,
        span_s,
        t0_s,
    }) = &mut form.run
    else {
        return;
    };
    if *capture != s.capture_id {
        if stopped.is_none() {
            *stopped = Some(*start);
            form.last = None;
        }
        return;
    }
    if t0_s.is_nan() {
        *t0_s = s.samples.get(*start).map_or(f64::NAN, |x| x.t_s);
    }
    let (false, Some(last)) = (t0_s.is_nan(), s.samples.last()) else {
        return;
    };
    let end_t = *t0_s + target_s;
    let end = stopped.unwrap_or(s.samples.len()).min(s.samples.len());
    if let Some(l) = end.checked_sub(1).and_then(|i| s.samples.get(i)) {
        *span_s = (l.t_s - *t0_s).min(target_s).max(0.0);
    }
    if stopped.is_none() && last.t_s >= end_t {
        // Only the latest samples are in memory: the end is among them.
        let base = (*start).max(s.samples.held_from());
        let after = s.samples.since(base).partition_point(|x| x.t_s <= end_t);
        *stopped = Some(base + after);
        form.last = None;
    }
}

/// Start or stop the hold, or load a recording.
fn controls(ui: &mut egui::Ui, s: &Session, form: &mut Form) -> Option<Action> {
    let mut out = None;
    ui.horizontal(|ui| {
        labelled(ui, "Hold for", |ui| {
            ui.add(
                egui::DragValue::new(&mut form.target_min)
                    .range(1.0..=24.0 * 60.0)
                    .suffix(" min"),
            )
            .on_hover_text("the length of the still hold; the curves reach a tenth of it")
        });
        let holding = form.is_holding();
        if holding {
            if ui.button("Stop the hold").clicked() {
                if let Some(Run::Live { stopped, .. }) = &mut form.run {
                    *stopped = Some(s.samples.len());
                }
                form.last = None;
            }
        } else {
            let can = s.source.is_some() && !s.table_turning();
            let start = ui
                .add_enabled(can, egui::Button::new("Start the hold"))
                .on_hover_text(
                    "from now on, every sample of the connected unit goes into the curves",
                )
                .on_disabled_hover_text(
                    "connect a unit first, and stop the table: the unit must lie still",
                );
            if s.source.is_none() {
                ui.label("(connect a unit first: the Connect page; a recording needs none)");
            } else if !can {
                ui.label("(stop the table first: the unit must lie still)");
            }
            if start.clicked() {
                form.run = Some(Run::Live {
                    start: s.samples.len(),
                    stopped: None,
                    capture: s.capture_id,
                    span_s: 0.0,
                    t0_s: f64::NAN,
                });
                form.result = None;
                form.error = None;
                form.written = None;
                form.computed_at = 0;
                form.last = None;
                if s.is_sim() {
                    // The simulated unit lies flat and still for it.
                    out = Some(Action::StopTable);
                }
            }
        }
    });
    let what = "a recording of the unit lying still";
    if open_log::field(
        ui,
        "or a recording",
        &mut form.recording_path,
        "Characterise it",
        what,
    ) {
        load_recording(form);
    }
    let typed = form.recording_path.clone();
    form.opener.chooser(ui, &typed);
    for l in &form.told {
        ui.label(crate::gui::plain(l));
    }
    out
}

/// Read the recording named on the page and start its curves.
fn load_recording(form: &mut Form) {
    use crate::gui::widgets::open_log::Outcome;
    form.told.clear();
    match form.opener.open(&form.recording_path) {
        Ok(Outcome::Opened(o)) => {
            form.told = o.lines;
            form.run = Some(Run::Recording {
                name: o.name,
                samples: o.recording.samples.rows,
            });
            form.result = None;
            form.error = None;
            form.written = None;
            form.computed_at = 0;
            form.last = None;
        }
        Ok(Outcome::Choose) => {
            form.error = None;
            form.told = vec![open_log::choose_line("Characterise it")];
        }
        Err(e) => form.error = Some(e.to_string()),
    }
}

/// The hold's samples so far (or the recording's), and what to call them.
fn samples_of<'a>(s: &'a Session, run: &'a Run) -> (&'a [Sample], String) {
    match run {
        Run::Live { capture, .. } if *capture != s.capture_id => (&[], String::new()),
        Run::Live { start, stopped, .. } => {
            // A hold longer than memory: its latest part live, the whole read back at its end
            // ([`whole_hold`]).
            let end = stopped.unwrap_or(s.samples.len()).min(s.samples.len());
            let start = (*start).max(s.samples.held_from()).min(end);
            let part = s.samples.held_range(start, end).unwrap_or_default();
            (part, "the still hold".to_string())
        }
        Run::Recording { name, samples } => (samples, name.clone()),
    }
}

/// A stopped live hold that memory no longer holds whole: its samples, to read back.
fn whole_hold(s: &Session, run: &Run) -> Option<std::ops::Range<usize>> {
    match run {
        Run::Live {
            start,
            stopped: Some(end),
            capture,
            ..
        } if *capture == s.capture_id && *start < s.samples.held_from() => Some(*start..*end),
        _ => None,
    }
}

/// Start a computation when new samples came and the last one is done and old enough.
fn schedule(s: &Session, form: &mut Form) {
    let Some(run) = &form.run else { return };
    if form.worker.is_some() || form.last.is_some_and(|t| t.elapsed() < EVERY) {
        return;
    }
    let (samples, name) = samples_of(s, run);
    let whole = whole_hold(s, run);
    // A whole hold read back once is not read again.
    if samples.len() == form.computed_at
        || samples.len() < 100
        || (whole.is_some() && form.computed_at == usize::MAX)
    {
        return;
    }
    let Some(rate) = rate_from_time(samples) else {
        form.error = Some("cannot tell the sample rate from the timestamps".into());
        return;
    };
    let copy = crate::gui::state::samples::HoldCopy::of(&s.samples, whole.clone(), samples);
    let (tx, rx) = crossbeam_channel::bounded(1);
    let spawned = std::thread::Builder::new()
        .name("allan deviation".into())
        .spawn(move || {
            let copy = copy.load();
            let rate = rate_from_time(&copy).unwrap_or(rate);
            let channels = (0..6).map(|ch| channel(&copy, rate, ch)).collect();
            let _ = tx.send(Computed {
                name,
                samples: copy.len(),
                rate_hz: rate,
                channels,
            });
        });
    match spawned {
        Ok(_) => {
            form.worker = Some(rx);
            form.computed_at = if whole.is_some() {
                usize::MAX
            } else {
                samples.len()
            };
            form.last = Some(Instant::now());
        }
        Err(e) => form.error = Some(format!("the Allan deviation could not start: {e}")),
    }
}

/// Wait until a computation under way has answered (the UI tests' pace).
#[cfg(test)]
pub(crate) fn settle(form: &Form) {
    let limit = crate::gui::state::session::HANG;
    let end = std::time::Instant::now() + limit;
    while form.worker.as_ref().is_some_and(|rx| rx.is_empty()) {
        assert!(
            std::time::Instant::now() < end,
            "the Allan deviation did not answer in {limit:?}"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Take the worker's curves when they are ready; true when new ones arrived.
fn poll(form: &mut Form) -> bool {
    let Some(rx) = &form.worker else { return false };
    match rx.try_recv() {
        Ok(c) => {
            form.result = Some(c);
            form.worker = None;
            true
        }
        Err(crossbeam_channel::TryRecvError::Empty) => false,
        Err(crossbeam_channel::TryRecvError::Disconnected) => {
            form.worker = None;
            form.error = Some("the Allan deviation stopped without a result".into());
            false
        }
    }
}

/// How long the hold has lasted and how long is left.
fn progress(ui: &mut egui::Ui, s: &Session, form: &Form) {
    let Some(run) = &form.run else {
        ui.label("No hold yet: start one, or characterise a recording.");
        return;
    };
    let (samples, name) = samples_of(s, run);
    let span = match (run, samples.first(), samples.last()) {
        (Run::Live { span_s, .. }, _, _) => *span_s,
        (_, Some(a), Some(b)) => b.t_s - a.t_s,
        _ => 0.0,
    };
    let target = form.target_min * 60.0;
    let text = match run {
        Run::Live { stopped: None, .. } => format!(
            "holding: {} of {} ({} left)",
            minutes(span),
            minutes(target),
            minutes((target - span).max(0.0))
        ),
        Run::Live { .. } if span >= target - 1.0 => format!(
            "hold complete: {}, its set length; the figures below are of this hold",
            minutes(span)
        ),
        Run::Live { .. } => format!("hold stopped after {}", minutes(span)),
        Run::Recording { .. } => format!("{name}: {} samples, {}", samples.len(), minutes(span)),
    };
    let fraction = match run {
        Run::Live { .. } => (span / target).clamp(0.0, 1.0) as f32,
        Run::Recording { .. } => 1.0,
    };
    ui.add(egui::ProgressBar::new(fraction).text(text));
    if let Some(words) = coverage(s, run, form.result.as_ref(), span) {
        ui.label(words);
    }
    if matches!(
        run,
        Run::Live {
            stopped: Some(_),
            ..
        }
    ) && span >= target - 1.0
    {
        ui.colored_label(
            DONE,
            "The hold reached its set length and stopped: write the files.",
        );
    }
}

/// What the curves shown cover, when it is not the whole live hold: a hold longer than memory
/// is drawn live from its latest part (memory holds a bounded tail; the whole is in the
/// capture's recording) and computed over the whole hold once it ends.
fn coverage(s: &Session, run: &Run, c: Option<&Computed>, span_s: f64) -> Option<String> {
    let Run::Live {
        start,
        stopped,
        capture,
        ..
    } = run
    else {
        return None;
    };
    let c = c?;
    let shown_s = c.samples as f64 / c.rate_hz.max(1e-9);
    if *capture != s.capture_id || shown_s >= span_s - 1.0 || *start >= s.samples.held_from() {
        return None;
    }
    Some(match stopped {
        None => format!(
            "The curves and figures cover the latest {} of the {} hold (what memory keeps; every sample is in the recording): when the hold ends they are computed over the whole hold, read back from it.",
            minutes(shown_s),
            minutes(span_s)
        ),
        Some(_) => format!(
            "The curves cover {} of the {} hold: the whole hold is being read back from its recording.",
            minutes(shown_s),
            minutes(span_s)
        ),
    })
}

/// A duration as "1 h 05 min", "12 min 30 s" or "40 s".
pub(crate) fn minutes(secs: f64) -> String {
    let s = secs.max(0.0).round() as u64;
    match (s / 3600, s % 3600 / 60, s % 60) {
        (0, 0, sec) => format!("{sec} s"),
        (0, m, sec) => format!("{m} min {sec:02} s"),
        (h, m, _) => format!("{h} h {m:02} min"),
    }
}

/// Display scale of a triad's Allan deviation: µg for the accelerometer, °/h for the gyro.
fn display(sensor: Sensor) -> (f64, &'static str) {
    match sensor {
        Sensor::Accelerometer => (1e6 / crate::calib::plan::STANDARD_GRAVITY, "µg"),
        Sensor::Gyroscope => (3600.0 * 180.0 / std::f64::consts::PI, "°/h"),
    }
}

/// One log-log plot per triad: each axis's points and its fitted model, dashed.
fn plots(ui: &mut egui::Ui, c: &Computed) {
    ui.columns(2, |cols| {
        for (col, (k, sensor)) in cols
            .iter_mut()
            .zip([(0usize, Sensor::Accelerometer), (1, Sensor::Gyroscope)])
        {
            let (scale, unit) = display(sensor);
            let title = match sensor {
                Sensor::Accelerometer => "accelerometer",
                Sensor::Gyroscope => "gyroscope",
            };
            let reset = crate::gui::widgets::plots::reset_row(
                col,
                format!("{title}: Allan deviation, {unit}"),
            );
            let p = crate::gui::widgets::plots::plot(format!("allan {title}"), 240.0, reset);
            crate::gui::widgets::plots::log_axis(p, true)
                .x_axis_label("cluster time τ, s")
                .y_axis_label(format!("σ(τ), {unit}"))
                .show(col, |p| {
                    for ch in 3 * k..3 * k + 3 {
                        let Ok((curve, _)) = &c.channels[ch] else {
                            continue;
                        };
                        let pts: Vec<[f64; 2]> = curve
                            .iter()
                            .filter(|q| q.adev > 0.0)
                            .map(|q| [q.tau_s.log10(), (q.adev * scale).log10()])
                            .collect();
                        p.points(
                            Points::new(CHANNELS[ch], PlotPoints::new(pts))
                                .color(colour(ch))
                                .radius(2.5),
                        );
                        let model = fit_model(curve);
                        let fit: Vec<[f64; 2]> = curve
                            .iter()
                            .map(|q| (q.tau_s, model_adev(&model, q.tau_s) * scale))
                            .filter(|(_, a)| *a > 0.0)
                            .map(|(t, a)| [t.log10(), a.log10()])
                            .collect();
                        p.line(
                            Line::new(format!("{} fit", CHANNELS[ch]), PlotPoints::new(fit))
                                .color(colour(ch))
                                .style(LineStyle::dashed_loose()),
                        );
                    }
                });
        }
    });
}

/// The figures of each axis in datasheet units, with their 95 % intervals.
fn figures(ui: &mut egui::Ui, c: &Computed) {
    ui.label(format!(
        "{} samples at {:.1} Hz ({}). N: white noise; B: bias instability (the curve's flat floor); K: random walk (the rise at long times). 95 % intervals in brackets.",
        c.samples,
        c.rate_hz,
        minutes(c.samples as f64 / c.rate_hz)
    ))
    .on_hover_text("N is the −½ line's value at τ = 1 s; B the flat minimum of the curve / 0.664; K the +½ line's value at τ = 3 s (IEEE Std 952)");
    egui::Grid::new("noise figures").striped(true).show(ui, |ui| {
        ui.strong("axis");
        ui.strong("N");
        ui.strong("B");
        ui.strong("K");
        ui.end_row();
        for (ch, result) in c.channels.iter().enumerate() {
            let sensor = if ch < 3 {
                Sensor::Accelerometer
            } else {
                Sensor::Gyroscope
            };
            ui.colored_label(colour(ch), CHANNELS[ch]);
            match result {
                Ok((_, f)) => {
                    ui.monospace(figure(sensor, Quantity::NoiseDensity, &f.white));
                    let b = figure(sensor, Quantity::BiasInstability, &Ok(f.bias_instability));
                    if f.bias_at_longest {
                        ui.monospace(format!("≤ {b} (still falling)"))
                    } else {
                        ui.monospace(b)
                    }
                    .on_hover_text("a curve still falling at its longest τ gives only an upper bound: hold longer");
                    ui.monospace(figure(sensor, Quantity::RandomWalk, &f.random_walk));
                }
                Err(e) => {
                    ui.colored_label(REJECTED, crate::gui::plain(&e.to_string()));
                }
            }
            ui.end_row();
        }
    });
}

/// A figure in datasheet units, or why there is none yet.
fn figure(sensor: Sensor, q: Quantity, f: &Result<Figure, NoFigure>) -> String {
    match f {
        Ok(f) => {
            let (v, unit) = sensor.datasheet(q, f.value);
            let (lo, _) = sensor.datasheet(q, f.ci95[0]);
            let (hi, _) = sensor.datasheet(q, f.ci95[1]);
            // As many decimals as the interval's half-width supports (its first digit), as the
            // capture pages' live N: 107 [64, 150], 108.0 [107.0, 109.0].
            let d = crate::gui::widgets::numbers::interval_digits(lo, hi);
            format!("{v:.d$} {unit} [{lo:.d$}, {hi:.d$}]")
        }
        Err(NoFigure::TooShortForRandomWalk { .. }) => "not yet: hold longer".into(),
        Err(NoFigure::NoWhiteRegion { .. }) => "no white-noise region".into(),
    }
}

/// The noise file of a computation whose six channels all have figures.
pub fn noise_file(c: &Computed) -> Result<NoiseFile, NoiseWriteError> {
    let mut ok = Vec::new();
    for (ch, r) in c.channels.iter().enumerate() {
        match r {
            Ok(x) => ok.push(x.clone()),
            Err(e) => {
                return Err(NoiseWriteError::Channel {
                    channel: CHANNELS[ch],
                    reason: e.to_string(),
                })
            }
        }
    }
    let triad = |k: usize| -> TriadNoise {
        let curves = std::array::from_fn(|i| ok[3 * k + i].0.clone());
        let figures = std::array::from_fn(|i| ok[3 * k + i].1.clone());
        TriadNoise::new(&curves, &figures)
    };
    Ok(NoiseFile {
        format: "memscal-noise".into(),
        version: 1,
        recording: c.name.clone(),
        rate_hz: c.rate_hz,
        duration_s: c.samples as f64 / c.rate_hz,
        accelerometer: triad(0),
        gyroscope: triad(1),
    })
}

/// Write `noise.json` and Kalibr's `imu.yaml` into the export folder.
fn write_row(ui: &mut egui::Ui, s: &Session, st: &mut Settings, form: &mut Form) {
    // The Export page's folder: a unit's noise files go beside its calibration.
    labelled(ui, "Export folder (the Export page's)", |ui| {
        ui.add(egui::TextEdit::singleline(&mut st.export_dir).desired_width(380.0))
            .on_hover_text(
                "where the noise files go, beside the unit's calibration files; created if missing",
            )
    });
    ui.horizontal(|ui| {
        let click = ui
            .button("Write noise.json and Kalibr's imu.yaml")
            .on_hover_text(format!(
                "into the export folder {} (created if missing), named by the serial number",
                st.export_dir
            ));
        if click.clicked() {
            if let Some(c) = &form.result {
                match write_files(c, s, st) {
                    Ok(files) => {
                        form.written = Some(files);
                        form.error = None;
                    }
                    Err(e) => form.error = Some(e.to_string()),
                }
            }
        }
    });
    if let Some(w) = &form.written {
        ui.colored_label(DONE, format!("written: {}", w.noise_json.display()));
        match &w.kalibr {
            Ok(p) => ui.colored_label(DONE, format!("written: {}", p.display())),
            Err(e) => {
                ui.colored_label(REJECTED, crate::gui::plain(&format!("no Kalibr file: {e}")))
            }
        };
    }
}

/// What the last write put on disk: `noise.json` always, Kalibr's file or why not.
#[derive(Clone, Debug)]
pub struct Written {
    /// The noise file.
    pub noise_json: PathBuf,
    /// Kalibr's `imu.yaml`, or why it could not be written (hold longer, usually).
    pub kalibr: Result<PathBuf, crate::io::noisefile::KalibrError>,
}

/// `noise.json`, and Kalibr's `imu.yaml` when every figure Kalibr needs is there (else the
/// reason, so the technician knows to hold longer).
/// Why the noise files were not written.
#[derive(Debug, thiserror::Error)]
pub enum NoiseWriteError {
    /// A channel has no curve to write.
    #[error("{channel}: {reason}")]
    Channel {
        /// Which: ax … gz.
        channel: &'static str,
        /// Why it has none.
        reason: String,
    },
    /// The noise file's JSON could not be made.
    #[error("{0}")]
    Json(String),
    /// The export folder could not be made.
    #[error("{dir}: {source}")]
    Folder {
        /// The folder, as typed.
        dir: String,
        /// Why.
        source: std::io::Error,
    },
    /// The files could not be written (neither was: both or none).
    #[error("{}: {reason}", path.display())]
    Write {
        /// The noise file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

fn write_files(c: &Computed, s: &Session, st: &Settings) -> Result<Written, NoiseWriteError> {
    let mut file = noise_file(c)?;
    if s.is_sim() && matches!(file.recording.as_str(), "the still hold") {
        file.recording = "the still hold of a simulated unit".into();
    }
    let json = file
        .to_json()
        .map_err(|e| NoiseWriteError::Json(e.to_string()))?;
    let yaml = kalibr_yaml(&file, "/imu0");
    let stem = crate::gui::pages::export::paths(st)
        .cal
        .with_extension("")
        .display()
        .to_string();
    let (jp, yp) = (
        PathBuf::from(format!("{stem}_noise.json")),
        PathBuf::from(format!("{stem}_imu.yaml")),
    );
    std::fs::create_dir_all(&st.export_dir).map_err(|source| NoiseWriteError::Folder {
        dir: st.export_dir.clone(),
        source,
    })?;
    let mut files: Vec<(&std::path::Path, &[u8])> = vec![(&jp, json.as_bytes())];
    if let Ok(y) = &yaml {
        files.push((&yp, y.as_bytes()));
    }
    crate::io::files::write_all_or_none(&files).map_err(|e| NoiseWriteError::Write {
        path: jp.clone(),
        reason: e.to_string(),
    })?;
    Ok(Written {
        noise_json: jp,
        kalibr: yaml.map(|_| yp),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_read_as_people_say_them() {
        assert_eq!(minutes(40.4), "40 s");
        assert_eq!(minutes(750.0), "12 min 30 s");
        assert_eq!(minutes(3900.0), "1 h 05 min");
    }

    #[test]
    fn a_figure_has_the_decimals_its_interval_supports() {
        let g = 9.80665e-6; // 1 µg in m/s²
        let at = |v: f64, lo: f64, hi: f64| {
            let f = Figure {
                value: v * g,
                ci95: [lo * g, hi * g],
                tau_s: [1.0, 10.0],
                points: 5,
            };
            figure(Sensor::Accelerometer, Quantity::NoiseDensity, &Ok(f))
        };
        // ±40 %: whole µg/√Hz (the half-width's first digit is in the tens).
        assert_eq!(at(106.998, 63.8, 150.3), "107 µg/√Hz [64, 150]");
        // ±1 %: still whole µg/√Hz (a half-width of 1.1).
        assert_eq!(at(106.998, 105.9, 108.1), "107 µg/√Hz [106, 108]");
        // A half-width of 0.97: one decimal, not two.
        assert_eq!(at(108.0, 107.04, 108.98), "108.0 µg/√Hz [107.0, 109.0]");
    }
}
