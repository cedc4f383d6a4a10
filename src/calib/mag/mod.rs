//! The magnetometer: hard iron `b` and soft iron `W`, `corrected = W (raw − b)` in µT,
//! aligned to the accelerometer's frame where the session has still windows, with each
//! parameter's 1σ, MotionCal's four figures and the outliers a passing magnet makes.
//!
//! 1. The algebraic ellipsoid fit of Li & Griffiths ([`ellipsoid`]) of every sample: the start.
//! 2. Levenberg–Marquardt on the field norm over every sample ([`lm`]), `W` symmetric: the norm
//!    of `W (x − b)` is the field `F` in every attitude. Outliers ([`robust`]) are found on the
//!    residuals, left out, and the fit run again until they no longer change.
//! 3. With still windows (gravity known in the accelerometer's frame), the rotation into that
//!    frame: the angle between gravity and the field is the same in every attitude, so
//!    `ĝ · m̂ = −sin(inclination)` in each window. `W` becomes general (`R W_sym`), and the
//!    inclination a parameter. All three angles of `R` are determined once the attitudes are
//!    varied (for `R ≠ I`, `up · C R Cᵀ m` changes with the attitude `C` unless the field is
//!    vertical), the rotation about gravity included; the start is the linear solution of
//!    `ĝᵀ M v = s` over the windows (`M = αR`, the one solution up to scale), turned into the
//!    nearest rotation.
//! 4. The plain norm fit's errors-in-variables bias removed ([`debias`]): the adjusted least
//!    squares of the squared norm, the noise's own share subtracted, from the plain minimum.
//!    The 1σ: `(JᵀJ)⁻¹` with the residuals' correlation, or the sandwich of the session's
//!    blocks in time where that is larger ([`blocks`]).
//! 5. The ellipsoid's hard iron drifts in the model ([`drift`]): `b(t) = b + d (t − t̄)`, fitted
//!    jointly, `b` the session's mean and its 1σ the joint fit's; the drift said where its F
//!    statistic shows it.
//!
//! Scale: `|W (x − b)| = F` holds for `k W` and `k F` alike, so the data do not determine the
//! field's magnitude. With a given field (`--field-ut`) the corrected norm is that field; without,
//! `W` is scaled to `det W = 1` (the sensor's own mean scale) and the field it then reads is
//! reported, without a 1σ: it is the convention's number, not the site's field. `W`'s 1σ are
//! those under the convention (the scale direction projected out).

pub mod blocks;
pub mod clip;
pub mod debias;
pub mod drift;
pub mod ellipsoid;
pub mod figures;
pub mod heading;
pub mod lm;
pub mod moving;
pub mod robust;
mod solve;
pub mod verify;
pub mod windows;

pub use heading::fit_checked;
pub use lm::Shape;
pub use moving::fit_checked_moving;
pub use solve::{fit, fit_shape, polar_rotation, rotation_angle_deg};

use self::figures::MotionCalFigures;
use nalgebra::{DMatrix, Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// The fewest magnetometer samples the fit accepts.
pub const MIN_SAMPLES: usize = 100;
/// The fewest still windows that align the magnetometer to the accelerometer.
pub const MIN_DIP_WINDOWS: usize = 10;
/// A field outside this range, µT, is said: a magnet near, or the wrong unit.
pub const FIELD_RANGE_UT: (f64, f64) = (20.0, 70.0);
/// The windows' dip scattering more than this many times its noise (χ² per degree of freedom)
/// is said: a magnetised fixture, or iron that moved with the unit.
pub const DIP_SCATTER_MAX: f64 = 4.0;

/// One still window of the session: samples `start..end` and gravity there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MagWindow {
    /// First sample, an index into the samples given to [`fit`].
    pub start: usize,
    /// One past the last.
    pub end: usize,
    /// Gravity's direction (up, unit) in the accelerometer's frame: the calibrated mean.
    pub up: Vector3<f64>,
    /// The variance of each component of `up` across it (the mean's noise), dimensionless.
    pub up_var: f64,
}

/// What the fit is told.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct MagSettings {
    /// The local field, µT (the World Magnetic Model's): the corrected norm is then this.
    pub field_ut: Option<f64>,
}

/// The frame the corrected field is in.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema, Default,
)]
#[serde(rename_all = "snake_case")]
pub enum MagFrame {
    /// The magnetometer's own axes, `W` symmetric (no still windows to align it).
    #[default]
    Magnetometer,
    /// The accelerometer's frame of the same calibration.
    Accelerometer,
}

/// A span of samples left out: the field bent by something passing.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct OutlierSpan {
    /// First sample, an index into the recording.
    pub start: usize,
    /// One past the last.
    pub end: usize,
    /// Its first sample's time, s.
    pub start_s: f64,
    /// Its last sample's time, s.
    pub end_s: f64,
    /// The largest norm residual in it, µT.
    pub peak_ut: f64,
}

impl std::fmt::Display for OutlierSpan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the field bent by {:+.1} µT at {:.2}–{:.2} s ({} samples; a magnet or a tool passing?): left out",
            self.peak_ut,
            self.start_s,
            self.end_s,
            self.end - self.start
        )
    }
}

/// Why the magnetometer cannot be calibrated.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MagError {
    /// Too few samples with a field.
    #[error("magnetometer: only {found} sample(s) with a field, at least {needed} are needed")]
    TooFew {
        /// Samples with `mx,my,mz`.
        found: usize,
        /// [`MIN_SAMPLES`].
        needed: usize,
    },
    /// The points do not lie on an ellipsoid.
    #[error("magnetometer: the field readings do not span an ellipsoid (turned about one axis only?): turn the unit through as many attitudes as possible")]
    NoEllipsoid,
    /// Levenberg–Marquardt stopped without converging.
    #[error("magnetometer: the fit did not settle on one ellipsoid ({0}): the field changed during the session (a magnet or iron nearby, the unit carried through a field that is not the same everywhere) or the attitudes leave it loose. Turn the unit in place, away from iron and magnets, through every face")]
    NotConverged(String),
    /// The readings do not determine every parameter.
    #[error("magnetometer: the attitudes do not determine every parameter (singular fit): turn the unit through more attitudes")]
    Singular,
    /// Checked on moves it was not fitted on, the calibration turns the heading more than the
    /// raw readings do.
    #[error("magnetometer: not calibrated: on the moves it was not fitted on, its best fit ({shape}) turns the heading {held_out_deg:.2}° rms against the gyroscope's turns, the raw readings {raw_deg:.2}° (over {moves} moves): it does not beat them by more than chance (2 standard errors, move by move), and would make the heading no better or worse. Turn the unit through every face slowly, in place and away from iron and magnets, and record again")]
    WorseThanRaw {
        /// The held-out heading error of the shape kept, degrees.
        held_out_deg: f64,
        /// The raw readings', degrees.
        raw_deg: f64,
        /// Moves it is over.
        moves: usize,
        /// The shape, said.
        shape: &'static str,
    },
    /// Checked on heading, no shape of the correction fits the session without each part of
    /// its moves.
    #[error("magnetometer: not calibrated: no correction (the hard iron alone, with the soft iron's diagonal, the ellipsoid) fits the session without each part of its moves: the field is not one ellipsoid over the session (a magnet or iron near, the unit carried through a field that changes) or the attitudes leave it loose. Turn the unit through every face, in place and away from iron and magnets, and record again")]
    NoShapeHolds,
    /// A session with a gyroscope that turns the unit too little between its instants: the
    /// attitudes then leave the correction loose, and nothing can check it on heading.
    #[error("magnetometer: not calibrated: the gyroscope turns the unit by {min_deg}° or more between only {turns} of its calm instants a second or more apart ({needed} are needed to check a calibration on heading): the attitudes do not determine it. Turn the unit through every face, in place, and record again")]
    TooFewTurns {
        /// Moves found.
        turns: usize,
        /// [`heading::MIN_TURNS`].
        needed: usize,
        /// [`moving::MIN_TURN_DEG`].
        min_deg: f64,
    },
    /// The chip sits at its full scale and what is left does not determine the correction.
    #[error("magnetometer: {} of {samples} samples at the chip's full scale ({}); {why}: not calibrated. Lower the chip's gain (a wider range) or keep iron and magnets away, and record again", .clipped, clip_list(.levels))]
    Clipped {
        /// The levels found.
        levels: Vec<clip::ClipLevel>,
        /// Samples at them (left out).
        clipped: usize,
        /// Samples with a field.
        samples: usize,
        /// Why what is left does not do.
        why: ClipWhy,
    },
}

/// Why a clipped magnetometer is refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ClipWhy {
    /// Too few samples are left.
    #[error("only {left} samples are left, at least {needed} are needed")]
    TooFewLeft {
        /// Samples not at a level.
        left: usize,
        /// [`MIN_SAMPLES`].
        needed: usize,
    },
    /// The fit of what is left does not reach a level the chip sat at: it contradicts them.
    #[error("the fit of the rest reaches {reach:.1} on {axis}, short of the level {level:.1} the chip sat at")]
    NotReached {
        /// The axis.
        axis: char,
        /// The level.
        level: f64,
        /// How far the fitted ellipsoid reaches on that side.
        reach: f64,
    },
    /// The fit of the rest fails.
    #[error("the rest does not fit ({0})")]
    NoFit(Box<MagError>),
    /// The rest leaves the hard iron loose.
    #[error(
        "the rest leaves the hard iron's {axis} loose (1σ {std_ut:.2} µT, over {limit_ut:.2} µT)"
    )]
    Undetermined {
        /// The axis.
        axis: char,
        /// Its 1σ, µT.
        std_ut: f64,
        /// The most a clipped fit may leave, µT.
        limit_ut: f64,
    },
}

fn clip_list(levels: &[clip::ClipLevel]) -> String {
    levels
        .iter()
        .map(|c| format!("{} at {:+.1}", c.axis_name(), c.level))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The magnetometer's calibration and everything said about it.
#[derive(Clone, Debug, PartialEq)]
pub struct MagFit {
    /// `W`: corrected = `W (raw − b)`.
    pub soft_iron: Matrix3<f64>,
    /// `b`, µT.
    pub hard_iron: Vector3<f64>,
    /// The corrected norm, µT: the given field, or the one the sensor's own scale reads
    /// (`det W = 1`). The data do not determine the field's magnitude (`k W` and `k F` fit
    /// alike): it is the convention's number, not a measurement of the site's field.
    pub field_ut: f64,
    /// Whether `field_ut` was given (else fitted).
    pub field_given: bool,
    /// The field's inclination below the horizontal, degrees (with still windows).
    pub inclination_deg: Option<f64>,
    /// The frame of the corrected field.
    pub frame: MagFrame,
    /// 1σ of each cell of `W`.
    pub soft_iron_std: Matrix3<f64>,
    /// 1σ of `b`, µT.
    pub hard_iron_std: Vector3<f64>,
    /// 1σ of `field_ut`: none, since the data do not determine it (given, or fixed by the
    /// convention `det W = 1`); kept so that a fit that could measure it says so.
    pub field_std: Option<f64>,
    /// 1σ of the inclination, degrees.
    pub inclination_std: Option<f64>,
    /// The covariance of the parameters in [`lm`]'s order (`W`, `b`, then `s`, then the hard
    /// iron's drift when it is modelled).
    pub covariance: DMatrix<f64>,
    /// The rotation part of `W` (its polar factor) and its angle, degrees: how far the chip is
    /// turned against the accelerometer.
    pub rotation: Matrix3<f64>,
    /// See `rotation`.
    pub rotation_deg: f64,
    /// Samples with a field.
    pub samples: usize,
    /// Samples used (outliers left out).
    pub used: usize,
    /// The rms of `|W (x − b)| − F` over the samples used, µT.
    pub norm_rms_ut: f64,
    /// The same of the Li & Griffiths fit of the same samples (scaled to the same field), µT.
    pub algebraic_norm_rms_ut: f64,
    /// MotionCal's four figures.
    pub motioncal: MotionCalFigures,
    /// Each window's inclination, degrees (empty without alignment).
    pub window_dips_deg: Vec<f64>,
    /// Their rms about the fitted inclination, degrees.
    pub dip_rms_deg: f64,
    /// The dip residuals' χ² per degree of freedom against their noise alone.
    pub dip_chi2_dof: f64,
    /// The spans left out.
    pub outliers: Vec<OutlierSpan>,
    /// What `W` was fitted as.
    pub shape: Shape,
    /// The heading check on moves the fit did not see ([`heading`]), when made.
    pub heading: Option<heading::HeadingCheck>,
    /// The full-scale levels the chip sat at (their samples left out).
    pub clip_levels: Vec<clip::ClipLevel>,
    /// Samples at them.
    pub clipped: usize,
    /// The hard iron's linear drift during the session, modelled on the ellipsoid's fits
    /// ([`drift`]; `found()` where the data show one): `hard_iron` is then its mean over the
    /// session, its 1σ the joint fit's.
    pub iron_drift: Option<drift::IronDrift>,
    /// Said with the result.
    pub warnings: Vec<String>,
}

impl MagFit {
    /// The corrected field of a raw reading, µT.
    pub fn apply(&self, raw: &Vector3<f64>) -> Vector3<f64> {
        self.soft_iron * (raw - self.hard_iron)
    }
}

#[cfg(test)]
mod tests;
