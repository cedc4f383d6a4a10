//! The wizard's state: persisted settings, the step, the source, the capture and the fit.

use super::plots::PlotSettings;
use super::source::Source;
use crate::calib::fit::{FitReport, FitSettings};
use crate::calib::plan::Plan;
use crate::calib::progress::{ProgressEvent, Tracker};
use crate::calib::samples::{rate_from_time, Sample};
use crate::calib::spectra::Welch;
use crossbeam_channel::Receiver;
use serde::{Deserialize, Serialize};
use std::time::Duration;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Step {
    Connect,
    Plan,
    Poses,
    Rates,
    Results,
    Export,
    Verify,
}

impl Step {
    pub const ALL: [Step; 7] = [
        Step::Connect,
        Step::Plan,
        Step::Poses,
        Step::Rates,
        Step::Results,
        Step::Export,
        Step::Verify,
    ];
    pub fn title(self) -> &'static str {
        match self {
            Step::Connect => "1 Connect",
            Step::Plan => "2 Plan",
            Step::Poses => "3 Accelerometer poses",
            Step::Rates => "4 Gyroscope rate steps",
            Step::Results => "5 Results",
            Step::Export => "6 Export",
            Step::Verify => "7 Verify",
        }
    }
}

/// What is kept between runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    pub use_sim: bool,
    pub port: String,
    pub baud: u32,
    pub protocol: String,
    pub columns: String,
    pub accel_unit: String,
    pub gyro_unit: String,
    pub unit_serial: String,
    pub operator: String,
    pub notes: String,
    pub preset: String,
    pub pose_hold_s: f64,
    pub rate_hold_s: f64,
    pub rates_dps: String,
    pub gravity: f64,
    pub latitude_deg: f64,
    pub height_m: f64,
    pub earth_rate: bool,
    pub plan_path: String,
    pub export_dir: String,
    pub method: String,
    pub plots: PlotSettings,
}

impl Default for Settings {
    fn default() -> Self {
        let q = Plan::quick();
        Settings {
            use_sim: true,
            port: String::new(),
            baud: 115_200,
            protocol: "text".into(),
            columns: String::new(),
            accel_unit: "mps2".into(),
            gyro_unit: "rads".into(),
            unit_serial: "SN-0001".into(),
            operator: String::new(),
            notes: String::new(),
            preset: "quick".into(),
            pose_hold_s: q.accelerometer.hold_s,
            rate_hold_s: q.gyroscope.as_ref().map_or(10.0, |g| g.hold_s),
            rates_dps: "-300 -200 -100 -50 50 100 200 300".into(),
            gravity: q.gravity(),
            latitude_deg: 45.0,
            height_m: 0.0,
            earth_rate: false,
            plan_path: "plan.toml".into(),
            export_dir: ".".into(),
            method: "ls".into(),
            plots: PlotSettings::default(),
        }
    }
}

pub enum FitState {
    Idle,
    Running(Receiver<Result<Box<FitReport>, String>>),
    Done(Box<FitReport>),
    Refused(String),
}

pub struct App {
    pub settings: Settings,
    pub step: Step,
    pub speed: f64,
    pub source: Option<Source>,
    pub samples: Vec<Sample>,
    pub plan: Plan,
    pub tracker: Tracker,
    pub log: Vec<String>,
    /// The latest progress per planned kind label: holding fraction, or the last rejection.
    pub holding: Option<(String, f64, f64)>,
    pub last_rejection: Option<String>,
    pub connection: String,
    pub fit: FitState,
    pub exported: Vec<String>,
    pub error: Option<String>,
    pub frozen_end: f64,
    pub welch: Welch,
    pub autopilot: Option<super::autopilot::Autopilot>,
    /// The serial reader's latest status (bytes, rate, malformed lines and the first few).
    pub status: Option<crate::io::reader::Status>,
    /// Serial ports as last listed: (path, what the OS says of it).
    pub ports: Option<Vec<(String, String)>>,
    /// A calibration under verification: the capture steps then lead to Verify, not a fit.
    pub verify: Option<super::verify::VerifyState>,
    pub verify_path: String,
    pub tolerance_path: String,
    /// The label of the hold a lost port broke, until the next connection or capture.
    pub interrupted: Option<String>,
    /// The live tracker's thread; `None` only if it could not start (then nothing is tracked
    /// and the log says so).
    pub tracking: Option<super::tracking::TrackerWorker>,
    tracking_active: bool,
    /// The folder dialog's answer, while it is open.
    pub folder_dialog: Option<crossbeam_channel::Receiver<Option<std::path::PathBuf>>>,
}

impl App {
    pub fn new(settings: Settings, speed: f64) -> App {
        let plan = Plan::quick();
        let tracking = super::tracking::TrackerWorker::spawn(&plan);
        let mut log = Vec::new();
        if let Err(e) = &tracking {
            log.push(format!(
                "the segment tracker could not start ({e}): nothing will be captured"
            ));
        }
        App {
            tracker: Tracker::new(&plan),
            plan,
            settings,
            step: Step::Connect,
            speed,
            source: None,
            samples: Vec::new(),
            log,
            holding: None,
            last_rejection: None,
            connection: String::new(),
            verify: None,
            verify_path: String::new(),
            tolerance_path: String::new(),
            interrupted: None,
            tracking: tracking.ok(),
            tracking_active: false,
            folder_dialog: None,
            fit: FitState::Idle,
            exported: Vec::new(),
            error: None,
            frozen_end: 0.0,
            welch: Welch::new(256),
            autopilot: None,
            ports: None,
            status: None,
        }
    }

    pub fn rate_hz(&self) -> f64 {
        let n = self.samples.len().min(4000);
        rate_from_time(&self.samples[self.samples.len() - n..]).unwrap_or(200.0)
    }

    pub fn say(&mut self, s: String) {
        self.log.push(super::plain(&s));
        if self.log.len() > 200 {
            self.log.remove(0);
        }
    }

    /// A reader event: connection changes go to the status line and the log once each.
    pub fn on_event(&mut self, e: crate::io::reader::Event) {
        let line = match e {
            crate::io::reader::Event::Connected { path } => format!("connected to {path}"),
            crate::io::reader::Event::Status(st) => {
                self.status = Some(st);
                return;
            }
            crate::io::reader::Event::Disconnected { error } => {
                let under_way = self.holding.take().map(|(label, _, _)| label);
                let broken = self
                    .tracker
                    .interrupt(self.samples.len())
                    .map(|h| format!(" {h} was interrupted and starts again;"))
                    .unwrap_or_default();
                if let Some(w) = &mut self.tracking {
                    w.interrupt(self.samples.len());
                }
                self.interrupted = under_way;
                format!("port lost ({error}): {} samples kept;{broken} plug the unit back in, it reconnects by itself", self.samples.len())
            }
            _ => return,
        };
        self.connection = line.clone();
        self.say(line);
    }

    /// Pull samples, follow the plan, collect a finished fit. Runs every frame; cheap.
    pub fn tick(&mut self) {
        if let Some(src) = &mut self.source {
            let before = self.samples.len();
            let drained = src.drain(&mut self.samples);
            if let Some(w) = &mut self.tracking {
                w.samples(&self.samples[before..]);
            }
            for e in drained.events {
                self.on_event(e);
            }
        }
        let active = matches!(self.step, Step::Poses | Step::Rates);
        if active != self.tracking_active {
            self.tracking_active = active;
            if let Some(w) = &mut self.tracking {
                w.active(active);
            }
        }
        let snapshots: Vec<super::tracking::Snapshot> = match &self.tracking {
            Some(w) => w.snapshots.try_iter().collect(),
            None => Vec::new(),
        };
        let current = self.tracking.as_ref().map_or(0, |w| w.edits());
        for snap in snapshots {
            // A snapshot taken before the latest redo or reset would undo it here.
            if snap.edits == current {
                self.tracker = snap.tracker;
            }
            for e in snap.events {
                match &e {
                    ProgressEvent::Holding {
                        kind,
                        fraction,
                        left_s,
                    } => {
                        if self.interrupted.as_deref() == Some(kind.label().as_str()) {
                            self.interrupted = None;
                        }
                        self.holding = Some((kind.label(), *fraction, *left_s));
                    }
                    ProgressEvent::Captured { .. } => {
                        self.holding = None;
                        self.interrupted = None;
                    }
                    ProgressEvent::Rejected { reason } | ProgressEvent::NotUsable { reason } => {
                        self.last_rejection = Some(super::plain(reason))
                    }
                }
                self.say(e.to_string());
            }
        }
        if let FitState::Running(rx) = &self.fit {
            if let Ok(r) = rx.try_recv() {
                self.fit = match r {
                    Ok(report) => FitState::Done(report),
                    Err(e) => FitState::Refused(e),
                };
            }
        }
    }

    /// Start the fit in the background: the window keeps drawing meanwhile.
    pub fn start_fit(&mut self) {
        let samples = self.samples.clone();
        let segments = self.tracker.captured.clone();
        let plan = self.plan.clone();
        let rate = rate_from_time(&samples).unwrap_or(200.0);
        let (tx, rx) = crossbeam_channel::bounded(1);
        let spawned = std::thread::Builder::new()
            .name("fit".into())
            .spawn(move || {
                let r = crate::calib::fit::fit(
                    &samples,
                    rate,
                    &segments,
                    &plan,
                    &FitSettings::default(),
                )
                .map(Box::new)
                .map_err(|e| e.to_string());
                let _ = tx.send(r);
            });
        self.fit = match spawned {
            Ok(_) => FitState::Running(rx),
            Err(e) => FitState::Refused(format!("could not start the fit: {e}")),
        };
    }

    /// The whole window's content (also what the UI tests drive).
    pub fn show(&mut self, ui: &mut egui::Ui) {
        self.tick();
        if let Some(mut pilot) = self.autopilot.take() {
            pilot.drive(self);
            self.autopilot = Some(pilot);
        }
        egui::Panel::top("steps").show(ui, |ui| {
            ui.horizontal(|ui| {
                for s in Step::ALL {
                    let current = s == self.step;
                    ui.add_enabled(current, egui::Button::new(s.title()).selected(current));
                }
            });
            if let Some(e) = &self.error {
                ui.colored_label(egui::Color32::from_rgb(220, 80, 60), e);
            }
        });
        egui::Panel::bottom("log").show(ui, |ui| {
            egui::ScrollArea::vertical()
                .max_height(90.0)
                .stick_to_bottom(true)
                .show(ui, |ui| {
                    for l in &self.log {
                        ui.label(l);
                    }
                });
        });
        egui::CentralPanel::default().show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| match self.step {
                Step::Connect => super::connect::show(self, ui),
                Step::Plan => super::plan_step::show(self, ui),
                Step::Poses => super::poses::show(self, ui),
                Step::Rates => super::rates::show(self, ui),
                Step::Results => super::results::show(self, ui),
                Step::Export => super::export::show(self, ui),
                Step::Verify => super::verify::show(self, ui),
            });
        });
        // New samples arrive continuously: redraw at 20 Hz, not once per packet.
        ui.ctx().request_repaint_after(Duration::from_millis(50));
    }
}

impl eframe::App for App {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, eframe::APP_KEY, &self.settings);
    }
}

impl App {
    /// Start a new capture on `plan`: no samples, nothing captured, here and in the tracker.
    pub fn restart_capture(&mut self, plan: Plan) {
        self.samples.clear();
        self.tracker = Tracker::new(&plan);
        if let Some(w) = &mut self.tracking {
            w.reset(&plan);
        }
        self.plan = plan;
        self.holding = None;
    }

    /// Append samples from elsewhere than the source (a loaded recording, a benchmark), and let
    /// the tracker see them too.
    pub fn push_samples(&mut self, new: &[Sample]) {
        self.samples.extend_from_slice(new);
        if let Some(w) = &mut self.tracking {
            w.samples(new);
        }
    }

    /// Forget the captures of `kind` so it is held again.
    pub fn redo(&mut self, kind: crate::calib::segments::SegmentKind) {
        self.tracker.captured.retain(|s| s.kind != kind);
        if let Some(w) = &mut self.tracking {
            w.redo(kind);
        }
    }
}
