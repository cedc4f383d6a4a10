//! What a fit is asked to do, shared by `fit`, `calibrate` and the plan features' parts of
//! `fit` (`dynamic`, `thermal`): the command's arguments and the job it becomes. A leaf: it
//! imports no subcommand, so the feature parts need not import `fit`.

use super::input::Input;
use crate::calib::estimate::fit::Method;
use crate::calib::plan::Plan;
use crate::io::calfile::Metadata;
use std::path::{Path, PathBuf};

/// `memscal fit`'s arguments, checked.
#[derive(Clone, Debug)]
pub struct FitArgs {
    /// The recording and how to read it.
    pub input: Input,
    /// A preset or a TOML file; `None` picks by format: `seed`, or for imucal `poses` with the
    /// six poses and, with a section list, one hand turn about each axis.
    pub plan: Option<String>,
    /// Where the segments come from.
    pub segments: Segments,
    /// The method of the file's top-level blocks (`--method`, least squares by default).
    pub method: Method,
    /// Local gravity, m/s² (`--gravity`), overriding the plan's; `None` keeps the plan's.
    pub gravity: Option<f64>,
    /// Fit even when a planned pose or rate step is missing (`--allow-partial`).
    pub allow_partial: bool,
    /// The calibration file to write (`--out`).
    pub out: PathBuf,
    /// Also write the segments used, as a segments file (`--save-segments`), with the calibration.
    pub save_segments: Option<PathBuf>,
    /// Serial, operator, notes, site and bench for the file's `metadata`.
    pub metadata: Metadata,
    /// A `noise.json` (`memscal noise --out`): each segment mean's 1σ from its Allan curves,
    /// and its blocks copied into the calibration file.
    pub noise: Option<PathBuf>,
    /// Whether and where the calibration is recorded in the history.
    pub history: super::history::Recording,
    /// The local field, µT (`--field-ut`): the magnetometer's corrected norm.
    pub field_ut: Option<f64>,
}

/// What to fit and where to write it: shared by `fit` and `calibrate`.
pub struct FitJob<'a> {
    /// The plan the segments follow.
    pub plan: &'a Plan,
    /// The method of the file's top-level blocks.
    pub method: Method,
    /// Fit even when the plan was not completed.
    pub allow_partial: bool,
    /// The calibration file to write.
    pub out: &'a Path,
    /// The file's `metadata` (the recording's SHA-256 is added when `pending_sha` ends).
    pub metadata: Metadata,
    /// Another file written with the calibration, all or none (`--save-segments`).
    pub also: Option<(&'a Path, String)>,
    /// The history the calibration is recorded in (opened and checked before anything was
    /// read), or `None`.
    pub history: std::cell::RefCell<Option<crate::io::history::Store>>,
    /// The oscillating table's result (plans with `[dynamic]`), put into the file.
    pub dynamic: Option<crate::calib::dynamic::DynamicResult>,
    /// The recording's SHA-256 still being computed, for `metadata.recording_sha256`.
    pub pending_sha: std::cell::RefCell<Option<std::thread::JoinHandle<Option<String>>>>,
    /// The rate steps are hand turns (imucal's sessions): their nominal axes are kept.
    pub hand_turns: bool,
}

/// Where a fit's segments come from (`--segments`): found in the data, the sections a pre-cut
/// imucal file names, or a segments file (memscal's JSON or imucal's section list).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Segments {
    /// Detected in the recording (`auto`, the default).
    Auto,
    /// The sections of an imucal file's `part` column (`parts`).
    Parts,
    /// A segments file.
    File(PathBuf),
}

impl Segments {
    /// `auto`, `parts`, or any other text as the path of a segments file (clap's parser: the
    /// file itself is checked with every other input, before anything is read).
    pub fn parse(s: &str) -> Result<Segments, std::convert::Infallible> {
        Ok(match s {
            "auto" => Segments::Auto,
            "parts" => Segments::Parts,
            path => Segments::File(PathBuf::from(path)),
        })
    }

    /// The segments file, when one is named.
    pub fn file(&self) -> Option<&Path> {
        match self {
            Segments::File(p) => Some(p),
            _ => None,
        }
    }
}

impl std::fmt::Display for Segments {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Segments::Auto => write!(f, "auto"),
            Segments::Parts => write!(f, "parts"),
            Segments::File(p) => write!(f, "{}", p.display()),
        }
    }
}
