//! A calibration capture kept safe from its first sample: every sample appended to a recording
//! on disk (`io::recorder`, synced at least once a second, as `calibrate --record` does) beside a
//! note of the plan, the unit and what is captured. Closing the window, a crash or a power cut
//! then loses at most a second; at the next start the capture is offered again, to resume (the
//! plan and the captures, found again in the recording) or to keep its recording. No egui here.

use crate::calib::core::samples::{rate_from_time, Sample};
use crate::calib::plan::segments::Segment;
use crate::calib::plan::Plan;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The recording's name in a capture's folder.
pub const RECORDING: &str = "recording.csv";
/// The note's name in a capture's folder.
pub const NOTE: &str = "session.json";

/// What the folder says of its capture besides the samples.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Note {
    /// When the capture started, UTC (`2026-12-23 19:45`).
    pub started_utc: String,
    /// The unit's serial number as typed then.
    pub serial: String,
    /// The plan captured.
    pub plan: Plan,
    /// What is captured so far, in words (`pose +x`, `rate step +300 °/s about +z`).
    pub captured: Vec<String>,
    /// Whether the unit was the built-in simulator.
    pub simulated: bool,
    /// Whether the capture checked an exported calibration (a verification): its recording
    /// is offered to keep, not to resume.
    #[serde(default)]
    pub verification: bool,
    /// The capture's files are exported: the recording goes on only to keep memory bounded
    /// while the unit streams, and is neither offered nor kept at the next start.
    #[serde(default)]
    pub exported: bool,
}

/// Why a capture's recording could not be kept, read or copied.
#[derive(Debug, thiserror::Error)]
pub enum RecoveryError {
    /// The folder, the recording or the note could not be made or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The recording does not read back.
    #[error("{}: {reason}", path.display())]
    Unreadable {
        /// The recording.
        path: PathBuf,
        /// What the reader said.
        reason: String,
    },
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> RecoveryError + '_ {
    move |source| RecoveryError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The capture under way's folder and note; its samples go to the recording in it through
/// the session's [`crate::gui::state::samples::Samples::record_to`].
pub struct Recovery {
    /// Its folder.
    pub dir: PathBuf,
    /// The session's capture it records (`Session::capture_id`).
    pub capture: u64,
    note: Note,
}

impl Recovery {
    /// A new folder under `root` for a capture of `note.plan`, with its note written (the
    /// recording, [`Recovery::recording`], is the session's to open).
    pub fn start(root: &Path, capture: u64, note: Note) -> Result<Recovery, RecoveryError> {
        std::fs::create_dir_all(root).map_err(io_error(root))?;
        let stamp = chrono::Utc::now().format("%Y%m%dT%H%M%SZ").to_string();
        let serial: String = note
            .serial
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect();
        let mut dir = root.join(format!("{stamp}-{serial}"));
        let mut k = 1;
        // A new folder of its own, never an earlier capture's.
        while let Err(e) = std::fs::create_dir(&dir) {
            if e.kind() != std::io::ErrorKind::AlreadyExists || k > 100 {
                return Err(io_error(&dir)(e));
            }
            k += 1;
            dir = root.join(format!("{stamp}-{serial}-{k}"));
        }
        let r = Recovery { dir, capture, note };
        r.write_note()?;
        Ok(r)
    }

    /// Where its recording goes.
    pub fn recording(&self) -> PathBuf {
        self.dir.join(RECORDING)
    }

    fn write_note(&self) -> Result<(), RecoveryError> {
        let path = self.dir.join(NOTE);
        let json = serde_json::to_string_pretty(&self.note)
            .map_err(|e| io_error(&path)(std::io::Error::other(e)))?;
        crate::io::files::write_bytes(&path, json.as_bytes()).map_err(io_error(&path))
    }

    /// What is captured changed: the note says so (written only when it changed).
    pub fn captured(&mut self, captured: Vec<String>) -> Result<(), RecoveryError> {
        if captured == self.note.captured {
            return Ok(());
        }
        self.note.captured = captured;
        self.write_note()
    }

    /// The capture's files are exported: the note says so, and the next start removes the
    /// folder instead of offering it (the recording goes on until the capture closes).
    pub fn exported(&mut self) -> Result<(), RecoveryError> {
        if self.note.exported {
            return Ok(());
        }
        self.note.exported = true;
        self.write_note()
    }

    /// Whether the capture's files are exported.
    pub fn is_exported(&self) -> bool {
        self.note.exported
    }

    /// How many captures the note lists.
    pub fn captures(&self) -> usize {
        self.note.captured.len()
    }

    /// Leave the folder for the next start (the session has closed its recording).
    pub fn keep(self) -> PathBuf {
        self.dir
    }

    /// Remove the folder (the captures were exported, or discarded by the technician's word;
    /// the session has closed its recording).
    pub fn remove(self) {
        let _ = std::fs::remove_dir_all(self.dir);
    }
}

/// One unit's capture recording as the wizard follows it: each unit on the fixture has its own
/// (the app's `keep.rs` opens, keeps and removes it).
#[derive(Default)]
pub struct Kept {
    /// The recording of the capture under way.
    pub recovery: Option<Recovery>,
    /// The capture the technician discarded (its recording goes with it).
    pub discard: Option<u64>,
    /// The capture whose files are exported (nothing more to keep of it).
    pub saved: Option<u64>,
    /// A capture whose recording could not start (said once).
    pub failed: Option<u64>,
    /// The folder a resumed capture came from, and its samples: removed once the new recording
    /// holds them all.
    pub resumed_from: Option<(PathBuf, u64)>,
}

/// A capture left unfinished by an earlier run, found at the start.
#[derive(Clone, Debug, PartialEq)]
pub struct Unfinished {
    /// Its folder.
    pub dir: PathBuf,
    /// Its note.
    pub note: Note,
}

impl Unfinished {
    /// Its recording.
    pub fn recording(&self) -> PathBuf {
        self.dir.join(RECORDING)
    }

    /// The offer's words: which unit, when, what was captured.
    pub fn words(&self) -> String {
        let serial = match self.note.serial.trim() {
            "" => "an unnamed unit",
            s => s,
        };
        let n = self.note.captured.len();
        let what = match n {
            0 => "nothing captured yet".to_string(),
            1 => format!("1 capture ({})", self.note.captured[0]),
            _ => format!(
                "{n} captures ({} … {})",
                self.note.captured[0],
                self.note.captured[n - 1]
            ),
        };
        let what_kind = if self.note.verification {
            "verification"
        } else {
            "calibration"
        };
        format!(
            "An unfinished {what_kind} of {serial}, started {} UTC on the plan \"{}\": {what}. \
             Its recording is kept in {}.",
            self.note.started_utc,
            self.note.plan.name,
            self.dir.display()
        )
    }

    /// Read its recording back, and find its captures again in it (the same detection as
    /// `memscal fit --segments auto`, on the capture's own plan).
    pub fn load(
        &self,
    ) -> Result<(crate::calib::core::samples::Samples, Vec<Segment>), RecoveryError> {
        let path = self.recording();
        let rec = crate::io::recording::read_csv_file(&path, None).map_err(|e| {
            RecoveryError::Unreadable {
                path: path.clone(),
                reason: e.to_string(),
            }
        })?;
        let segments = resegment(&rec.samples, &self.note.plan);
        Ok((rec.samples, segments))
    }

    /// Copy its recording into `folder` under a name of its own (never over a file), then
    /// remove the folder; the copy's path.
    pub fn keep_in(&self, folder: &Path) -> Result<PathBuf, RecoveryError> {
        std::fs::create_dir_all(folder).map_err(io_error(folder))?;
        let stem = self
            .dir
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "capture".into());
        let from = self.recording();
        let mut to = folder.join(format!("{stem}_unfinished_raw.csv"));
        for k in 2..100 {
            if std::fs::symlink_metadata(&to).is_err() {
                break;
            }
            to = folder.join(format!("{stem}_unfinished_{k}_raw.csv"));
        }
        let mut src = std::fs::File::open(&from).map_err(io_error(&from))?;
        crate::io::files::write_new_with(&to, |w| std::io::copy(&mut src, w).map(drop))
            .map_err(io_error(&to))?;
        let _ = std::fs::remove_dir_all(&self.dir);
        Ok(to)
    }
}

/// The captures of `plan` found in `samples`: every steady interval the plan names.
pub fn resegment(samples: &[Sample], plan: &Plan) -> Vec<Segment> {
    let rate = rate_from_time(samples).unwrap_or(200.0);
    crate::calib::plan::detect::detect(samples, rate, plan).segments
}

/// The unfinished captures under `root`, newest first (a folder whose note does not read is
/// left alone; one whose capture was exported, left by a crash after its export, is removed).
pub fn unfinished(root: &Path) -> Vec<Unfinished> {
    let Ok(entries) = std::fs::read_dir(root) else {
        return Vec::new();
    };
    let mut out: Vec<Unfinished> = entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|dir| dir.join(RECORDING).is_file())
        .filter_map(|dir| {
            let text = std::fs::read_to_string(dir.join(NOTE)).ok()?;
            let note: Note = serde_json::from_str(&text).ok()?;
            if note.exported {
                let _ = std::fs::remove_dir_all(&dir);
                return None;
            }
            Some(Unfinished { dir, note })
        })
        .collect();
    out.sort_by(|a, b| b.dir.cmp(&a.dir));
    out
}

/// Where the wizard keeps its captures under way: the user's data folder.
pub fn default_root() -> Option<PathBuf> {
    dirs::data_local_dir().map(|d| d.join("memscal").join("captures"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::sim::{simulate_plan, SimConfig, Truth};

    #[test]
    fn a_capture_recorded_is_found_again_with_its_poses() {
        let root = tempfile::tempdir().unwrap();
        let plan = Plan::poses();
        let samples = simulate_plan(&plan, &SimConfig::default(), Truth::random(3), 3, None);
        let note = Note {
            started_utc: "2026-12-23 19:45".into(),
            serial: "SN 1".into(),
            plan: plan.clone(),
            captured: vec!["pose +x".into()],
            simulated: true,
            exported: false,
            verification: false,
        };
        let r = Recovery::start(root.path(), 1, note.clone()).unwrap();
        let mut held = crate::gui::state::samples::Samples::new();
        held.extend_from_slice(&samples.range(0..samples.len() / 2));
        held.record_to(&r.recording()).unwrap();
        held.extend_from_slice(&samples.range(samples.len() / 2..samples.len()));
        held.finish_recording();
        let dir = r.keep();
        let found = unfinished(root.path());
        assert_eq!(found.len(), 1);
        assert_eq!(found[0].dir, dir);
        assert_eq!(found[0].note, note);
        let (back, segments) = found[0].load().unwrap();
        assert_eq!(back.len(), samples.len());
        assert!((back[100].accel - samples[100].accel).norm() < 1e-4);
        // Every pose of the plan found again, as the detection finds it in the samples.
        let want = resegment(&samples, &plan);
        assert_eq!(segments.len(), want.len());
        assert!(segments.len() >= plan.accelerometer.poses.len());
    }
}
