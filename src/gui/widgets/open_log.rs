//! "Open a recording" as the wizard takes one: memscal's CSV, or a flight log or a bag (PX4
//! ULog, ArduPilot DataFlash `.bin`, ROS 2 bags in MCAP or SQLite, ROS 1 bags), told apart by
//! the file's first bytes (`io::logs::detect`). A log with more than one IMU topic or instance,
//! or more than one magnetometer, lists them as `memscal import --list` does (name, type, rate,
//! count, span) for the technician to choose; what the reader noted (a DataFlash log's board
//! corrections, PX4's `sensor_combined` being the board's calibrated output) is said as the
//! command line says it.

use crate::io::logs::{self, Carries, Choice, LogError, LogFormat, Topic};
use crate::io::recording::{Recording, RecordingError};
use std::path::{Path, PathBuf};

/// What a page keeps of the recording being opened (its path is the page's field): the log's
/// topics once listed, and the topics chosen.
#[derive(Default)]
pub struct Opener {
    /// The topics of the log at `path`, once listed.
    pub listed: Option<Listed>,
    /// The IMU topic chosen (`Topic::id`): at first the command line's default, the busiest
    /// (`io::logs::busiest`); `None` for the reader's own choice.
    pub topic: Option<String>,
    /// The magnetometer's topic chosen, `None` for the reader's own choice.
    pub mag_topic: Option<String>,
}

/// A log's topics, as listed for one path.
pub struct Listed {
    /// The path they are of.
    pub path: PathBuf,
    /// The log's format.
    pub format: LogFormat,
    /// Its topics with IMU or magnetometer data.
    pub topics: Vec<Topic>,
}

impl Listed {
    /// The topics an IMU can be read from (the accelerometer with the gyroscope, or one
    /// message with both).
    pub fn imu(&self) -> Vec<&Topic> {
        self.topics
            .iter()
            .filter(|t| matches!(t.carries, Carries::Imu | Carries::Accel))
            .collect()
    }

    /// The magnetometer's topics.
    pub fn mag(&self) -> Vec<&Topic> {
        self.topics
            .iter()
            .filter(|t| t.carries == Carries::Mag)
            .collect()
    }

    /// Whether the technician must choose: more than one IMU topic, or more than one
    /// magnetometer.
    pub fn asks(&self) -> bool {
        self.imu().len() > 1 || self.mag().len() > 1
    }
}

/// A recording opened, with what to tell of it.
pub struct Opened {
    /// The file's name as typed.
    pub name: String,
    /// Its samples.
    pub recording: Recording,
    /// What was read and what the reader noted, as the command line says it (none for a CSV).
    pub lines: Vec<String>,
}

/// Why a recording could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// A memscal CSV that could not be read.
    #[error("{path}: {source}")]
    Csv {
        /// The file.
        path: String,
        /// What is wrong with it.
        source: RecordingError,
    },
    /// A log that could not be listed or read.
    #[error("{path}: {source}")]
    Log {
        /// The file.
        path: String,
        /// What is wrong with it.
        source: LogError,
    },
}

/// What pressing "open" gives: the recording, a log whose topics are to be chosen first, or why
/// not.
pub enum Outcome {
    /// Opened.
    Opened(Box<Opened>),
    /// A log with several IMU topics (or magnetometers): listed, the choice is on the page.
    Choose,
}

impl Opener {
    /// Open what `path` names: a log is listed first (once per path), and read at once when it
    /// has one IMU topic and at most one magnetometer, or once the technician has chosen.
    pub fn open(&mut self, typed: &str) -> Result<Outcome, OpenError> {
        let path = PathBuf::from(typed.trim());
        let name = path.display().to_string();
        if logs::detect(&path).is_none() {
            self.listed = None;
            return crate::io::recording::read_csv_file(&path, None)
                .map(|recording| {
                    Outcome::Opened(Box::new(Opened {
                        name: name.clone(),
                        recording,
                        lines: Vec::new(),
                    }))
                })
                .map_err(|source| OpenError::Csv { path: name, source });
        }
        let log_error = |source| OpenError::Log {
            path: name.clone(),
            source,
        };
        let fresh = self.listed.as_ref().is_none_or(|l| l.path != path);
        if fresh {
            let (format, topics) = logs::list(&path, &Choice::default()).map_err(log_error)?;
            let listed = Listed {
                path: path.clone(),
                format,
                topics,
            };
            let asks = listed.asks();
            // The command line's own default: the busiest IMU source, the magnetometer of its
            // instance (else the first).
            let imu = logs::busiest(&listed.topics, |_| true).or(listed.imu().first().copied());
            self.topic = imu.map(|t| t.id());
            let mags = listed.mag();
            let mag = mags
                .iter()
                .find(|m| imu.is_some_and(|t| t.instance.is_some() && t.instance == m.instance))
                .or(mags.first());
            self.mag_topic = mag.map(|t| t.id());
            self.listed = Some(listed);
            if asks {
                return Ok(Outcome::Choose);
            }
        }
        let choice = Choice {
            topic: self.topic.clone(),
            mag_topic: self.mag_topic.clone(),
            ..Choice::default()
        };
        let log = logs::read(&path, &choice).map_err(log_error)?;
        let lines = log.told();
        Ok(Outcome::Opened(Box::new(Opened {
            name,
            recording: log.recording,
            lines,
        })))
    }

    /// The listed log's topics and the choice of the IMU's and the magnetometer's, when the
    /// path typed is that log's.
    pub fn chooser(&mut self, ui: &mut egui::Ui, typed: &str) {
        let Some(l) = &self.listed else { return };
        if l.path != Path::new(typed.trim()) {
            return;
        }
        ui.label(format!(
            "{}: {} log, {} topic(s) with IMU or magnetometer data",
            l.path.display(),
            l.format.name(),
            l.topics.len()
        ));
        for t in &l.topics {
            ui.monospace(format!("  {}", crate::gui::plain(&t.describe())));
        }
        let imu: Vec<String> = l.imu().iter().map(|t| t.id()).collect();
        let mag: Vec<String> = l.mag().iter().map(|t| t.id()).collect();
        ui.horizontal(|ui| {
            pick(ui, "IMU topic", &imu, &mut self.topic);
            if !mag.is_empty() {
                pick(ui, "Magnetometer topic", &mag, &mut self.mag_topic);
            }
        });
    }
}

/// What the recording field takes, before anything is typed.
pub const HINT: &str = "a memscal CSV, a PX4 .ulg, an ArduPilot .bin or a ROS bag";

/// The same, whole, on hover.
pub const TAKES: &str = "memscal's CSV (t_s, ax…gz), a PX4 ULog, an ArduPilot DataFlash .bin, a ROS 2 bag (its folder, .mcap or .db3) or a ROS 1 .bag";

/// The recording's field, labelled `label`, with its button `button` beside it: whether the
/// button was pressed.
pub fn field(ui: &mut egui::Ui, label: &str, path: &mut String, button: &str, what: &str) -> bool {
    let mut pressed = false;
    ui.horizontal(|ui| {
        crate::gui::widgets::form::labelled(ui, label, |ui| {
            ui.add(
                egui::TextEdit::singleline(path)
                    .hint_text(HINT)
                    .desired_width(380.0),
            )
            .on_hover_text(format!("{what}: {TAKES}"))
        });
        pressed = ui.button(button).clicked();
    });
    pressed
}

/// What to do when a log asks for its topics first, `button` the page's.
pub fn choose_line(button: &str) -> String {
    format!(
        "This log has more than one IMU topic (or magnetometer): choose the IMU topic (and the \
         magnetometer's) above, then \"{button}\" again."
    )
}

/// One combo box of topic ids.
fn pick(ui: &mut egui::Ui, label: &str, ids: &[String], chosen: &mut Option<String>) {
    crate::gui::widgets::form::labelled(ui, label, |ui| {
        egui::ComboBox::from_id_salt(label)
            .selected_text(
                chosen
                    .clone()
                    .unwrap_or_else(|| "the reader's choice".into()),
            )
            .show_ui(ui, |ui| {
                for id in ids {
                    ui.selectable_value(chosen, Some(id.clone()), id);
                }
            })
            .response
    });
}
