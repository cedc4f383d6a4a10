//! The calibration file: JSON, `format: "memscal-calibration"`, `version: 1` (docs/formats.md, "Calibration file (JSON)"; its schema docs/calibration.schema.json).
//!
//! `corrected = T · reading + c`, reading in SI units. The top-level `accelerometer` and
//! `gyroscope` blocks hold the chosen method's result; `methods` holds every method's.

use crate::calib::core::correction::Correction;
use crate::calib::core::model::{Triad, TriadCalibration, PARAM_NAMES};
use crate::calib::core::samples::Samples;
use crate::calib::core::text::{clip, quote_str};
use crate::calib::dynamic::freqresp::ModelFit;
use crate::calib::dynamic::{DynamicResult, ResponseSample};
use crate::calib::estimate::fit::{FitReport, Method, TriadFit};
use crate::calib::estimate::ls::{Estimate, ModelScope};
use crate::calib::estimate::quality::{self, SegmentResidual};
use crate::calib::plan::segments::Segment;
use crate::calib::plan::Plan;
use crate::io::noisefile::TriadNoise;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The `format` key of every calibration file: what tells a memscal file from imucal's
/// (`cal_type`) or any other JSON.
pub const FORMAT: &str = "memscal-calibration";
/// The `version` this memscal writes and reads; another is refused naming it.
pub const VERSION: u32 = 1;
/// The highest sample rate a calibration file may state, Hz.
pub const MAX_SAMPLE_RATE_HZ: f64 = 1e6;

/// What a `version` that is not a whole number is, in words.
fn version_words(found: Option<&str>) -> String {
    match found {
        None => "missing key 'version' (expected \"version\": 1)".into(),
        Some(f) => format!(
            "'version' is {}, not a whole number (expected \"version\": 1, without quotes)",
            clip(f)
        ),
    }
}

/// Why a calibration file's text is not a file this version reads, naming the key.
#[derive(Debug, thiserror::Error)]
pub enum CalfileError {
    /// Not JSON (serde_json's words, clipped).
    #[error("calibration file: {}", clip(&.0.to_string()))]
    Json(#[source] serde_json::Error),
    /// A `format` other than [`FORMAT`].
    #[error("calibration file: format is {}, expected '{FORMAT}'", quote_str(.0))]
    Format(String),
    /// No `format` key (or not a string).
    #[error("calibration file: missing key 'format'")]
    NoFormat,
    /// A `version` other than [`VERSION`].
    #[error(
        "calibration file: version {0} is not supported (this memscal reads version {VERSION})"
    )]
    Version(u64),
    /// No `version` key, or one that is not a whole number (what it is then, as JSON).
    #[error("calibration file: {}", version_words(.0.as_deref()))]
    NoVersion(Option<String>),
    /// A key missing, unknown or of the wrong type; a NaN written as `null` where a number
    /// belongs reads as `accelerometer.bias[1]: invalid type: null, expected f64`.
    #[error("calibration file: {}: {}", clip(.path), clip(&.source.to_string()))]
    Key {
        /// Where in the document, as `gyroscope.std.k_x` (`.` for the top level).
        path: String,
        /// serde_json's words for what is wrong there.
        #[source]
        source: serde_json::Error,
    },
    /// Well-formed, but its numbers fail [`CalibrationFile::check`].
    #[error("calibration file refused: {0}")]
    Refused(#[source] CheckError),
}

/// What [`CalibrationFile::check`] refuses in a well-formed file, naming the key.
#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    /// The plan's sizes are beyond its limits.
    #[error("{0}")]
    Plan(#[from] crate::calib::plan::PlanError),
    /// `gravity_mps2` outside 9.7 … 9.9 m/s².
    #[error("gravity_mps2 = {0:e}: local gravity must lie in 9.7 … 9.9 m/s²")]
    Gravity(f64),
    /// `sample_rate_hz` not positive, or above `max` ([`MAX_SAMPLE_RATE_HZ`]).
    #[error("sample_rate_hz = {value:e}: must lie in (0, {max:e}] Hz")]
    SampleRate {
        /// The rate the file gives, Hz.
        value: f64,
        /// The highest accepted, Hz.
        max: f64,
    },
    /// `metadata.temperature_c` outside −273.15 … 1000 °C.
    #[error("metadata.temperature_c = {0:e}: not a temperature (−273.15 … 1000 °C)")]
    Temperature(f64),
    /// A `method` other than `ls`, `rls` or `ft`.
    #[error("method = {}: expected ls, rls or ft", quote_str(.0))]
    Method(String),
    /// The top-level correction is singular, not finite or beyond the sanity limits.
    #[error("{0}")]
    Correction(#[source] crate::io::calcheck::CalibrationCheck),
    /// The `thermal` block is malformed.
    #[error("{0}")]
    Thermal(#[from] crate::io::thermalblock::ThermalBlockError),
    /// The `magnetometer` block is malformed.
    #[error("{0}")]
    Magnetometer(#[from] crate::io::magblock::MagBlockError),
    /// The `thermal` block's model breaks the sanity limits somewhere in its range.
    #[error("{0}")]
    ThermalModel(#[source] crate::io::calcheck::CalibrationCheck),
    /// What is wrong with the triad blocks (top level and `methods`), each naming its key.
    #[error("{}", crate::io::limits::summarise(.0, "; "))]
    Blocks(Vec<String>),
}

/// The six off-diagonal entries of a triad's `T`, keyed `m_ij` = row i (corrected axis), column j
/// (raw axis): how much of raw axis j leaks into corrected axis i, dimensionless.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Misalignment {
    /// `T[0][1]`: raw y in corrected x.
    pub xy: f64,
    /// `T[0][2]`: raw z in corrected x.
    pub xz: f64,
    /// `T[1][0]`: raw x in corrected y.
    pub yx: f64,
    /// `T[1][2]`: raw z in corrected y.
    pub yz: f64,
    /// `T[2][0]`: raw x in corrected z.
    pub zx: f64,
    /// `T[2][1]`: raw y in corrected z.
    pub zy: f64,
}

/// One triad's result in both forms.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TriadBlock {
    /// The SI unit of the readings and of `c`: `"m/s^2"` (accelerometer) or `"rad/s"` (gyroscope).
    pub unit: String,
    /// The method that estimated this block: `ls`, `rls` or `ft`.
    pub method: String,
    /// "full", "offset_only" when only the offset was estimated (T = I held fixed), or
    /// "not_calibrated" for a triad the plan does not calibrate (the accelerometer of a gyro-only
    /// oscillating-table plan): then `T = I`, `c = 0`, `std` empty ([`TriadBlock::not_calibrated`]).
    pub scope: String,
    /// `T`, rows of the corrected axes.
    pub correction_matrix: [[f64; 3]; 3],
    /// `c`.
    pub offset: [f64; 3],
    /// Sensor form: `b = −T⁻¹ c`, the raw reading at zero input.
    pub bias: [f64; 3],
    /// Sensor form: `T⁻¹`, the raw reading per unit of true input.
    pub sensor_matrix: [[f64; 3]; 3],
    /// Diagonal of `T`.
    pub scale_factors: [f64; 3],
    /// Off-diagonal of `T`: `m_ij` = row i, column j.
    pub misalignment: Misalignment,
    /// 1σ of each parameter, keyed `k_x … m_xy … c_z`; 0 for a parameter held fixed.
    pub std: BTreeMap<String, f64>,
    /// RMS of `r − (T u + c)` per axis over the used samples, SI.
    pub residual_rms: [f64; 3],
    /// The gyro's frequency response from an oscillating table (plans with `[dynamic]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency_response: Option<FrequencyResponse>,
}

fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

impl TriadBlock {
    /// The block of one method's estimate of a fitted triad, its residual RMS over the plan's
    /// segments.
    pub fn new(fit: &TriadFit, est: &Estimate, method: Method, plan: &Plan) -> TriadBlock {
        let residuals = fit.residuals_of(est, plan);
        let mut block = TriadBlock::from_estimate(fit.triad, est, quality::overall_rms(&residuals));
        block.method = method.name().into();
        block
    }

    /// `T` and `c` as the correction applied to samples (the derived sensor-form fields are not read).
    pub fn calibration(&self) -> TriadCalibration {
        let t = Matrix3::from_fn(|i, j| self.correction_matrix[i][j]);
        TriadCalibration {
            corrected_from_raw: t,
            offset: Vector3::from(self.offset),
        }
    }
}

/// One method's result for both triads: an entry of `methods`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Pair {
    /// The accelerometer's block.
    pub accelerometer: TriadBlock,
    /// The gyroscope's block.
    pub gyroscope: TriadBlock,
}

/// A segment the fit used, with its time span in the recording.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SegmentRecord {
    /// What the segment is (a pose, or a rate step with its mounting and rate) and its samples
    /// `start..end` (indices into the recording, end exclusive).
    #[serde(flatten)]
    pub segment: Segment,
    /// Time of its first sample, s (the recording's clock); NaN when the samples are not at hand.
    pub start_s: f64,
    /// Time of its last sample, s.
    pub end_s: f64,
}

/// How well one triad's fit explains its segments, and how the methods agree.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct TriadQuality {
    /// Each segment's residual: mean and RMS per axis, the norm error of a pose, the rate error of
    /// a rate step.
    pub segments: Vec<SegmentResidual>,
    /// `|θ_method − θ_LS| / σ_LS` per parameter.
    pub agreement_rls: BTreeMap<String, f64>,
    /// `|θ_FT − θ_LS| / σ_LS` per parameter, keyed `k_x … c_z`.
    pub agreement_ft: BTreeMap<String, f64>,
    /// Frequency bins the FT method used, and the peak bin of each axis.
    pub ft_bins: Vec<usize>,
    /// The peak bin of each axis (x, y, z) among `ft_bins`.
    pub ft_peak_bins: [usize; 3],
}

/// The fit's quality figures (`quality` in the file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Quality {
    /// The accelerometer's segment residuals and method agreement.
    pub accelerometer: TriadQuality,
    /// The gyroscope's.
    pub gyroscope: TriadQuality,
    /// Every warning the fit printed, in words.
    pub warnings: Vec<String>,
    /// A free session's figures, windows and moves (absent for the six-pose plans).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub free: Option<FreeQuality>,
}

/// The quality of a free calibration: the two judging figures, each still window's norm
/// residual and each move's gravity-direction error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct FreeQuality {
    /// RMS of `|T ū + c| − g` over the windows (m/s²) and of the angle error after each move (°).
    pub figures: crate::calib::free::Figures,
    /// Each still window.
    pub windows: Vec<WindowRecord>,
    /// Each move used for the gyroscope.
    pub moves: Vec<MoveRecord>,
    /// Each move not used, and why.
    pub dropped: Vec<String>,
    /// Handedness votes per gyroscope axis x, y, z: moves read reversed, of moves that decide.
    pub handedness: [[usize; 2]; 3],
    /// χ² per degree of freedom of the accelerometer's window norms, and the factor its 1σ
    /// figures were widened by.
    pub accel_chi2_dof: f64,
    /// See `accel_chi2_dof`.
    pub accel_widened: f64,
}

/// One still window of a free session.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct WindowRecord {
    /// Its first sample, an index into the recording.
    pub start: usize,
    /// One past its last sample.
    pub end: usize,
    /// Time of its first sample, s.
    pub start_s: f64,
    /// Time of its last sample, s.
    pub end_s: f64,
    /// `|T ū + c| − g`, m/s².
    pub norm_error: f64,
}

/// One move of a free session between windows `from` and `to` (1-based).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct MoveRecord {
    /// The window before the move, 1-based.
    pub from: usize,
    /// The window after it, 1-based.
    pub to: usize,
    /// Time the move starts (the end of window `from`), s.
    pub start_s: f64,
    /// Time it ends (the start of window `to`), s.
    pub end_s: f64,
    /// Gravity turned this much, degrees.
    pub turned_deg: f64,
    /// Angle between the measured and the predicted gravity direction after it, degrees.
    pub error_deg: f64,
}

/// Who and what the calibration is of.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Metadata {
    /// The unit's serial number as the technician typed it (empty when none was given); the
    /// history's key and what a verification must name.
    #[serde(default)]
    pub unit_serial: String,
    /// Who calibrated the unit.
    #[serde(default)]
    pub operator: String,
    /// Free text: what the technician wants kept with the calibration.
    #[serde(default)]
    pub notes: String,
    /// The recording the fit used.
    #[serde(default)]
    pub recording: String,
    /// Mean temperature over the used segments, when the device sends one.
    #[serde(default)]
    pub temperature_c: Option<f64>,
    /// Where the unit was calibrated: the lab, the line.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub site: String,
    /// The bench: fixture, rate table, the equipment used.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub bench: String,
    /// SHA-256 of the recording file (hex), when the fit read or wrote one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recording_sha256: Option<String>,
    /// The unit is memscal's built-in simulator, not a real IMU.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub simulated: bool,
}

/// A memscal calibration file (`format: "memscal-calibration"`, `version: 1`; docs/formats.md),
/// as `fit`, `calibrate` and the wizard write it; read strictly, every key named.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct CalibrationFile {
    /// Always `memscal-calibration`.
    pub format: String,
    /// Always 1.
    pub version: u32,
    /// What wrote the file: `memscal` and its version.
    pub software: String,
    /// When it was written, UTC, `YYYY-MM-DDTHH:MM:SSZ`.
    pub created_utc: String,
    /// The method of the top-level blocks: `ls`, `rls` or `ft`.
    pub method: String,
    /// Local gravity the fit used, m/s² (9.7 … 9.9).
    pub gravity_mps2: f64,
    /// The recording's sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Who and what the calibration is of.
    pub metadata: Metadata,
    /// The plan the session followed, as in its TOML form.
    pub plan: Plan,
    /// The chosen method's accelerometer result: what `apply`, `verify` and every export use.
    pub accelerometer: TriadBlock,
    /// The chosen method's gyroscope result.
    pub gyroscope: TriadBlock,
    /// Every method's result, keyed `ls`, `rls`, `ft` and `ft_seed` (the Fourier method's single
    /// pass); a free session's file has `ls` alone.
    pub methods: BTreeMap<String, Pair>,
    /// The segments the fit used (none for a free session or a gyro-only table plan).
    pub segments: Vec<SegmentRecord>,
    /// Residuals, method agreement and the fit's warnings.
    pub quality: Quality,
    /// The correction as a function of temperature (a chamber session).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thermal: Option<crate::io::thermalblock::ThermalBlock>,
    /// The unit's noise, when the fit had it (`fit --noise noise.json`, or a long still hold of
    /// the session): each triad's block as `noise.json` has it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<NoiseBlock>,
    /// The frame the corrected axes are in: `fixture` (the six-pose plans: the fixture's axes)
    /// or `accelerometer` (a free session: x along the accelerometer's raw x, y in its x–y
    /// plane). Files before it are `fixture`.
    #[serde(default)]
    pub frame: Frame,
    /// The magnetometer: hard and soft iron, the field and its inclination, when the
    /// session had one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub magnetometer: Option<crate::io::magblock::MagBlock>,
}

/// The noise figures and Allan curves of both triads, the shape of `noise.json`'s blocks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct NoiseBlock {
    /// Where they come from: the noise file's recording, or `session hold …` for a hold of the
    /// calibration's own recording.
    pub source: String,
    /// m/s²/√Hz, m/s², m/s³/√Hz.
    pub accelerometer: TriadNoise,
    /// rad/s/√Hz, rad/s, rad/s²/√Hz.
    pub gyroscope: TriadNoise,
}

impl NoiseBlock {
    /// A noise file's blocks, its recording as the source.
    pub fn of_file(n: &crate::io::noisefile::NoiseFile) -> NoiseBlock {
        NoiseBlock {
            source: n.recording.clone(),
            accelerometer: n.accelerometer.clone(),
            gyroscope: n.gyroscope.clone(),
        }
    }
}

/// The frame of a calibration's corrected axes (docs/estimators.md, "Frames").
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum Frame {
    /// The fixture's axes, as the six poses and the rate table define them.
    #[default]
    Fixture,
    /// The accelerometer's own: x along its raw x axis, y in its raw x–y plane, z completing a
    /// right-handed frame (so its `T` is upper triangular).
    Accelerometer,
}

fn agreement_map(a: &Estimate, b: &Estimate) -> BTreeMap<String, f64> {
    let ag = quality::agreement(a, b);
    PARAM_NAMES
        .iter()
        .zip(ag.iter())
        .map(|(n, v)| (n.to_string(), *v))
        .collect()
}

fn triad_quality(f: &TriadFit) -> TriadQuality {
    TriadQuality {
        segments: f.residuals.clone(),
        agreement_rls: agreement_map(&f.ls, &f.rls.estimate),
        agreement_ft: agreement_map(&f.ls, &f.ft.refined),
        ft_bins: f.ft.bins.clone(),
        ft_peak_bins: f.ft.peak_bins,
    }
}

fn mean_temperature(samples: &Samples, segments: &[Segment]) -> Option<f64> {
    samples.temp_c.as_ref()?;
    let (sum, n) = segments
        .iter()
        .filter(|s| samples.get(s.start..s.end).is_some())
        .flat_map(|s| samples.temps(s.start..s.end))
        .filter(|t| t.is_finite())
        .fold((0.0, 0usize), |(a, n), t| (a + f64::from(t), n + 1));
    (n > 0).then(|| sum / n as f64)
}

impl CalibrationFile {
    /// The file of a fit: `method`'s blocks on top, every method's in `methods`, each segment's time
    /// span from `samples`, and the metadata's temperature, when not given, the mean over the segments.
    pub fn new(
        report: &FitReport,
        plan: &Plan,
        method: Method,
        rate_hz: f64,
        samples: &Samples,
        mut metadata: Metadata,
    ) -> Self {
        let pair = |m: Method| Pair {
            accelerometer: TriadBlock::new(&report.accel, report.accel.estimate(m), m, plan),
            gyroscope: TriadBlock::new(&report.gyro, report.gyro.estimate(m), m, plan),
        };
        let mut methods: BTreeMap<String, Pair> = Method::ALL
            .iter()
            .map(|&m| (m.name().to_string(), pair(m)))
            .collect();
        let ft_seed = Pair {
            accelerometer: TriadBlock::new(&report.accel, &report.accel.ft.seed, Method::Ft, plan),
            gyroscope: TriadBlock::new(&report.gyro, &report.gyro.ft.seed, Method::Ft, plan),
        };
        methods.insert("ft_seed".into(), ft_seed);
        let chosen = pair(method);
        metadata.temperature_c = metadata
            .temperature_c
            .or(mean_temperature(samples, &report.segments));
        let time_of = |i: usize| samples.get(i).map_or(f64::NAN, |s| s.t_s);
        CalibrationFile {
            format: FORMAT.into(),
            version: VERSION,
            software: format!("memscal {}", env!("CARGO_PKG_VERSION")),
            created_utc: chrono::Utc::now().format("%Y-%m-%dT%H:%M:%SZ").to_string(),
            method: method.name().into(),
            gravity_mps2: plan.gravity(),
            sample_rate_hz: rate_hz,
            metadata,
            plan: plan.clone(),
            accelerometer: chosen.accelerometer,
            gyroscope: chosen.gyroscope,
            methods,
            segments: report
                .segments
                .iter()
                .map(|s| SegmentRecord {
                    segment: *s,
                    start_s: time_of(s.start),
                    end_s: time_of(s.end.saturating_sub(1)),
                })
                .collect(),
            quality: Quality {
                accelerometer: triad_quality(&report.accel),
                gyroscope: triad_quality(&report.gyro),
                warnings: report
                    .warnings
                    .iter()
                    .chain(&report.accel.warnings)
                    .chain(&report.gyro.warnings)
                    .cloned()
                    .collect(),
                free: None,
            },
            noise: None,
            thermal: None,
            frame: Frame::Fixture,
            magnetometer: None,
        }
    }

    /// The file's text: pretty-printed JSON (a NaN is written `null`, which [`CalibrationFile::from_json`]
    /// refuses naming the key).
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        serde_json::to_string_pretty(self)
    }

    /// Read a file this version wrote; wrong format or version, a missing key or a null where a
    /// number belongs is an error that names it.
    pub fn from_json(text: &str) -> Result<CalibrationFile, CalfileError> {
        let text = crate::io::limits::strip_bom(text);
        let v: serde_json::Value = serde_json::from_str(text).map_err(CalfileError::Json)?;
        match v.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            Some(other) => return Err(CalfileError::Format(other.to_string())),
            None => return Err(CalfileError::NoFormat),
        }
        match v.get("version").and_then(|f| f.as_u64()) {
            Some(1) => {}
            Some(other) => return Err(CalfileError::Version(other)),
            None => {
                let found = v.get("version").map(|f| f.to_string());
                return Err(CalfileError::NoVersion(found));
            }
        }
        // The path names the key: `accelerometer.bias[1]: invalid type: null, expected f64`
        // is what a NaN written as null reads back as.
        let file: CalibrationFile = serde_path_to_error::deserialize(v).map_err(|e| {
            let path = e.path().to_string();
            CalfileError::Key {
                path,
                source: e.into_inner(),
            }
        })?;
        file.check().map_err(CalfileError::Refused)?;
        Ok(file)
    }

    /// The semantic checks of a file read: the plan valid, gravity, rate and temperature
    /// plausible, and the top-level calibration finite, non-singular and within the sanity limits
    /// (what `apply`, `verify` and every export use).
    pub fn check(&self) -> Result<(), CheckError> {
        self.plan.validate_sizes()?;
        let g = self.gravity_mps2;
        if !(9.7..=9.9).contains(&g) {
            return Err(CheckError::Gravity(g));
        }
        let r = self.sample_rate_hz;
        if !(r > 0.0 && r <= MAX_SAMPLE_RATE_HZ) {
            return Err(CheckError::SampleRate {
                value: r,
                max: MAX_SAMPLE_RATE_HZ,
            });
        }
        if let Some(t) = self.metadata.temperature_c {
            if !(-273.15..=1000.0).contains(&t) {
                return Err(CheckError::Temperature(t));
            }
        }
        if self.method.parse::<Method>().is_err() {
            return Err(CheckError::Method(self.method.clone()));
        }
        // The numbers that correct samples first: a singular or absurd `T` is named as such,
        // before the derived fields that then cannot match it.
        let correction = Correction::new(
            self.accelerometer.calibration(),
            self.gyroscope.calibration(),
        );
        crate::io::calcheck::check(&correction, g, crate::io::calcheck::Scope::Sanity)
            .map_err(CheckError::Correction)?;
        if let Some(m) = &self.magnetometer {
            m.check()?;
        }
        if let Some(t) = &self.thermal {
            let model = t.model()?;
            crate::io::calcheck::check_thermal(&model, g).map_err(CheckError::ThermalModel)?;
        }
        let mut problems = self
            .accelerometer
            .problems("accelerometer", Triad::Accelerometer);
        problems.extend(self.gyroscope.problems("gyroscope", Triad::Gyroscope));
        for (name, pair) in &self.methods {
            problems.extend(pair.accelerometer.problems(
                &format!("methods.{name}.accelerometer"),
                Triad::Accelerometer,
            ));
            problems.extend(
                pair.gyroscope
                    .problems(&format!("methods.{name}.gyroscope"), Triad::Gyroscope),
            );
        }
        if problems.is_empty() {
            Ok(())
        } else {
            Err(CheckError::Blocks(problems))
        }
    }
}

impl TriadBlock {
    /// A block from an estimate alone, as least squares (a free fit has that one method;
    /// [`TriadBlock::new`] names the method and adds the residuals).
    pub fn from_estimate(triad: Triad, est: &Estimate, residual_rms: [f64; 3]) -> TriadBlock {
        let cal = &est.cal;
        let m = cal.misalignment();
        TriadBlock {
            unit: triad.unit().into(),
            method: Method::Ls.name().into(),
            scope: match est.scope {
                ModelScope::Full => "full",
                ModelScope::OffsetOnly => "offset_only",
            }
            .into(),
            correction_matrix: rows(&cal.corrected_from_raw),
            offset: cal.offset.into(),
            bias: cal
                .bias()
                .unwrap_or_else(|| Vector3::repeat(f64::NAN))
                .into(),
            sensor_matrix: rows(
                &cal.raw_from_true()
                    .unwrap_or_else(|| Matrix3::repeat(f64::NAN)),
            ),
            scale_factors: cal.scale_factors().into(),
            misalignment: Misalignment {
                xy: m[0],
                xz: m[1],
                yx: m[2],
                yz: m[3],
                zx: m[4],
                zy: m[5],
            },
            std: PARAM_NAMES
                .iter()
                .zip(est.std.iter())
                .map(|(n, s)| (n.to_string(), *s))
                .collect(),
            residual_rms,
            frequency_response: None,
        }
    }
}

/// Larger than any calibration number can be (a scale, an offset, a 1σ); the C header and every
/// export must never carry one.
const ABSURD: f64 = 1e6;

impl TriadBlock {
    /// What is wrong with a block read from a file: its unit, method and scope words, numbers
    /// beyond [`ABSURD`] (NaN is allowed, for a parameter a method could not determine), a
    /// negative 1σ. The derived fields (sensor form, scale factors) are informational: `T` and `c`
    /// are what is applied, and a hand edit of `T` alone is a legitimate "what if".
    fn problems(&self, at: &str, triad: Triad) -> Vec<String> {
        let mut out = Vec::new();
        if self.unit != triad.unit() {
            out.push(format!(
                "{at}.unit = {}: expected {}",
                quote_str(&self.unit),
                triad.unit()
            ));
        }
        if self.method.parse::<Method>().is_err() {
            let m = quote_str(&self.method);
            out.push(format!("{at}.method = {m}: expected ls, rls or ft"));
        }
        if !matches!(self.scope.as_str(), "full" | "offset_only" | NOT_CALIBRATED) {
            let sc = quote_str(&self.scope);
            out.push(format!(
                "{at}.scope = {sc}: expected full, offset_only or not_calibrated"
            ));
        }
        if !self.is_calibrated() && self.calibration() != TriadCalibration::identity() {
            out.push(format!(
                "{at}: marked not_calibrated, yet its correction is not the identity (T = I, c = 0)"
            ));
        }
        let numbers = self
            .correction_matrix
            .iter()
            .flatten()
            .chain(&self.offset)
            .chain(self.std.values())
            .chain(&self.residual_rms);
        if let Some(v) = numbers.into_iter().find(|v| v.abs() > ABSURD) {
            out.push(format!(
                "{at}: a value of {v:e} is beyond any calibration (|x| ≤ {ABSURD:e})"
            ));
        }
        if let Some((k, v)) = self.std.iter().find(|(_, v)| **v < 0.0) {
            out.push(format!("{at}.std.{k} = {v}: a 1σ is never negative"));
        }
        out
    }
}

/// The gyro's frequency response on an oscillating table. Per axis `i` (the axis
/// driven about), `gain` is `|H_i|` and `phase_deg` its phase, where `H_i` is the raw channel's
/// response to the table's rate over its static gain (so 1 and 0° at low frequency); lists run
/// over `frequency_hz`, `null` where the axis has no segment at that frequency.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FrequencyResponse {
    /// `table_dps` (gain and phase against the table's recorded rate) or `amplitude_dps`
    /// (gain only, against the planned amplitude).
    pub reference: String,
    /// What the figures rest on, in words.
    pub note: String,
    /// The planned frequencies found, ascending, Hz.
    pub frequency_hz: Vec<f64>,
    /// The excitation frequency read from the data, per axis, Hz.
    pub measured_hz: [Vec<Option<f64>>; 3],
    /// `|H|` per axis and frequency.
    pub gain: [Vec<Option<f64>>; 3],
    /// 1σ of each gain.
    pub gain_std: [Vec<Option<f64>>; 3],
    /// Phase of `H`, degrees, continuous from 0; `null` throughout without `table_dps`.
    pub phase_deg: [Vec<Option<f64>>; 3],
    /// −3 dB bandwidth of the fitted model, Hz.
    pub bandwidth_hz: [Option<f64>; 3],
    /// The fitted model's pure delay τ, ms (`null` without `table_dps`).
    pub delay_ms: [Option<f64>; 3],
    /// Low-frequency group delay `τ + 2ζ/ωn`, ms: the lag a control loop sees.
    pub group_delay_ms: [Option<f64>; 3],
    /// The fitted model per axis.
    pub model: [Option<ResponseModel>; 3],
    /// `T` from the oscillations alone (all three axes driven).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub correction_matrix: Option<[[f64; 3]; 3]>,
    /// `c` from the still parts with that `T`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<[f64; 3]>,
}

/// `H(s) = gain · e^{−sτ} ωn² / (s² + 2ζωn s + ωn²)`, with 1σ of each figure.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ResponseModel {
    /// `delay_second_order`, or `second_order` when fitted to the gain alone (no delay).
    pub kind: String,
    /// Static gain of the raw channel (a diagonal element of `T⁻¹`).
    pub gain: f64,
    /// Pure delay τ, ms (`null` for a gain-only fit).
    pub delay_ms: Option<f64>,
    /// Natural frequency fn, Hz.
    pub natural_hz: f64,
    /// Damping ratio ζ.
    pub damping: f64,
    /// 1σ keyed `gain`, `delay_ms`, `natural_hz`, `damping`, `bandwidth_hz`, `group_delay_ms`.
    pub std: BTreeMap<String, f64>,
    /// χ² per degree of freedom of the fit.
    pub chi2_dof: f64,
}

impl CalibrationFile {
    /// Put the dynamic result into the file: `gyroscope.frequency_response`, and where the
    /// rate-table fit estimated the gyro's offset only (no `[gyroscope]` steps), the 12
    /// parameters from the oscillations in the top-level gyroscope block (`memscal fit` and
    /// the wizard's export alike).
    pub fn attach_dynamic(&mut self, r: &DynamicResult) {
        let g = &mut self.gyroscope;
        g.frequency_response = Some(FrequencyResponse::new(r));
        if g.scope != "offset_only" {
            return;
        }
        if let Some(block) = TriadBlock::of_dynamic(r, g.residual_rms) {
            *g = block;
        }
    }

    /// The calibration of a gyro-only oscillating-table plan ([`Plan::is_dynamic_only`]): the
    /// gyroscope block from the oscillations (its 12 parameters, 1σ and frequency response),
    /// the accelerometer block [`TriadBlock::not_calibrated`], no segments (the oscillations
    /// are in `gyroscope.frequency_response`). `None` unless all three axes were driven.
    pub fn dynamic_only(
        r: &DynamicResult,
        plan: &Plan,
        rate_hz: f64,
        metadata: Metadata,
    ) -> Option<CalibrationFile> {
        let gyroscope = TriadBlock::of_dynamic(r, r.still_residual_rms)?;
        let accelerometer = TriadBlock::not_calibrated(Triad::Accelerometer);
        let empty = || TriadQuality {
            segments: Vec::new(),
            agreement_rls: BTreeMap::new(),
            agreement_ft: BTreeMap::new(),
            ft_bins: Vec::new(),
            ft_peak_bins: [0; 3],
        };
        let pair = Pair {
            accelerometer: accelerometer.clone(),
            gyroscope: gyroscope.clone(),
        };
        Some(CalibrationFile {
            format: FORMAT.into(),
            version: VERSION,
            software: format!("memscal {}", env!("CARGO_PKG_VERSION")),
            created_utc: chrono::Utc::now().format("%Y-%m-%dT%H:%M:%SZ").to_string(),
            method: Method::Ft.name().into(),
            gravity_mps2: plan.gravity(),
            sample_rate_hz: rate_hz,
            metadata,
            plan: plan.clone(),
            accelerometer,
            gyroscope,
            methods: BTreeMap::from([(Method::Ft.name().to_string(), pair)]),
            segments: Vec::new(),
            quality: Quality {
                accelerometer: empty(),
                gyroscope: empty(),
                warnings: vec![NOT_CALIBRATED_NOTE.into()],
                free: None,
            },
            thermal: None,
            noise: None,
            frame: Frame::Fixture,
            magnetometer: None,
        })
    }
}

/// The `scope` of a block the plan did not calibrate (a gyro-only oscillating-table plan's
/// accelerometer).
pub const NOT_CALIBRATED: &str = "not_calibrated";
/// What a gyro-only plan's file and printout say about the accelerometer.
pub const NOT_CALIBRATED_NOTE: &str = "accelerometer not calibrated: the plan has no \
     [accelerometer] poses (a gyro-only oscillating-table session); its block is the identity, \
     marked not_calibrated";

impl TriadBlock {
    /// A triad the plan did not calibrate: `scope` [`NOT_CALIBRATED`], `T = I` and `c = 0` (so
    /// that applying the file passes the triad's readings through as read), no 1σ (`std`
    /// empty: nothing was estimated) and a zero residual (nothing was fitted).
    pub fn not_calibrated(triad: Triad) -> TriadBlock {
        let identity = rows(&Matrix3::identity());
        TriadBlock {
            unit: triad.unit().into(),
            method: Method::Ft.name().into(),
            scope: NOT_CALIBRATED.into(),
            correction_matrix: identity,
            offset: [0.0; 3],
            bias: [0.0; 3],
            sensor_matrix: identity,
            scale_factors: [1.0; 3],
            misalignment: Misalignment {
                xy: 0.0,
                xz: 0.0,
                yx: 0.0,
                yz: 0.0,
                zx: 0.0,
                zy: 0.0,
            },
            std: BTreeMap::new(),
            residual_rms: [0.0; 3],
            frequency_response: None,
        }
    }

    /// Whether this triad was calibrated (not [`TriadBlock::not_calibrated`]).
    pub fn is_calibrated(&self) -> bool {
        self.scope != NOT_CALIBRATED
    }

    /// The gyroscope block of a dynamic result: its 12 parameters (method `ft`), their 1σ and
    /// the frequency response; `None` without the 12 parameters.
    fn of_dynamic(r: &DynamicResult, residual_rms: [f64; 3]) -> Option<TriadBlock> {
        let cal = r.calibration?;
        let est = Estimate {
            cal,
            std: r.std.map(|s| if s.is_finite() { s } else { 0.0 }),
            scope: ModelScope::Full,
            noise_var: Vector3::zeros(),
            misfit: Vector3::zeros(),
            n: r.still_samples,
        };
        let mut block = TriadBlock::from_estimate(Triad::Gyroscope, &est, residual_rms);
        block.method = Method::Ft.name().into();
        block.frequency_response = Some(FrequencyResponse::new(r));
        Some(block)
    }
}

impl FrequencyResponse {
    /// The block for a dynamic result.
    pub fn new(r: &DynamicResult) -> FrequencyResponse {
        let mut freqs: Vec<f64> = r.detection.segments.iter().map(|s| s.planned_hz).collect();
        freqs.sort_by(f64::total_cmp);
        freqs.dedup();
        let per_axis = |get: &dyn Fn(&ResponseSample) -> Option<f64>| {
            std::array::from_fn(|i| {
                freqs
                    .iter()
                    .map(|f| {
                        let axis = r.axes[i].as_ref()?;
                        let s = axis.samples.iter().find(|s| s.planned_hz == *f)?;
                        get(s)
                    })
                    .collect()
            })
        };
        let fits: [Option<ModelFit>; 3] =
            std::array::from_fn(|i| r.axes[i].as_ref().and_then(|a| a.model));
        let phase = |f: Option<ModelFit>| f.filter(|f| f.with_phase);
        FrequencyResponse {
            reference: if r.with_reference {
                "table_dps"
            } else {
                "amplitude_dps"
            }
            .into(),
            note: r.reference_note().into(),
            measured_hz: per_axis(&|s| Some(s.freq_hz)),
            gain: per_axis(&|s| Some(s.gain)),
            gain_std: per_axis(&|s| Some(s.gain_std)),
            phase_deg: per_axis(&|s| s.phase_deg),
            frequency_hz: freqs.clone(),
            bandwidth_hz: fits.map(|f| f.map(|f| f.model.bandwidth_hz())),
            delay_ms: fits.map(|f| phase(f).map(|f| f.model.delay_s * 1e3)),
            group_delay_ms: fits.map(|f| phase(f).map(|f| f.model.group_delay_s() * 1e3)),
            model: fits.map(|f| f.map(|f| ResponseModel::new(&f))),
            correction_matrix: r.calibration.map(|c| rows(&c.corrected_from_raw)),
            offset: r.calibration.map(|c| c.offset.into()),
        }
    }
}

impl ResponseModel {
    fn new(f: &ModelFit) -> ResponseModel {
        let m = &f.model;
        let mut std = BTreeMap::new();
        std.insert("gain".into(), f.std[0]);
        if f.with_phase {
            std.insert("delay_ms".into(), f.std[1] * 1e3);
            std.insert("group_delay_ms".into(), f.group_delay_std_s * 1e3);
        }
        std.insert("natural_hz".into(), f.std[2]);
        std.insert("damping".into(), f.std[3]);
        std.insert("bandwidth_hz".into(), f.bandwidth_std_hz);
        ResponseModel {
            kind: if f.with_phase {
                "delay_second_order"
            } else {
                "second_order"
            }
            .into(),
            gain: m.gain,
            delay_ms: f.with_phase.then_some(m.delay_s * 1e3),
            natural_hz: m.natural_hz,
            damping: m.damping,
            std,
            chi2_dof: f.chi2_dof,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refused_number_is_named_with_its_value() {
        let text = std::fs::read_to_string("tests/golden/cal.json").unwrap();
        let mut file = CalibrationFile::from_json(&text).unwrap();
        file.gravity_mps2 = 1.0;
        let e = file.check().unwrap_err();
        assert!(matches!(e, CheckError::Gravity(g) if g == 1.0), "{e}");
        // The words a user reads.
        assert_eq!(
            e.to_string(),
            "gravity_mps2 = 1e0: local gravity must lie in 9.7 … 9.9 m/s²"
        );
        file.gravity_mps2 = 9.81;
        file.method = "best".into();
        assert!(matches!(file.check(), Err(CheckError::Method(m)) if m == "best"));
    }
}
