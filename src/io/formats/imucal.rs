//! imucal's files (github.com/mad-lab-fau/imucal): the Ferraris calibration JSON (format 2.0.0 and
//! the older unversioned form), session CSVs and section lists.
//!
//! imucal's model: `a = R_a⁻¹ K_a⁻¹ (u_a − b_a)`, `ω = R_g⁻¹ K_g⁻¹ (u_g − b_g − K_ga a)`, with `K`
//! positive diagonal and the rows of `R` of unit norm. Ours is `a = T u + c`, so `K R = T⁻¹` (the
//! sensor matrix): `K` holds its row norms and `R` the rows divided by them; `b = −T⁻¹ c`.

use super::table;
use crate::calib::core::axis::SignedAxis;
use crate::calib::core::correction::Correction;
use crate::calib::core::model::TriadCalibration;
use crate::calib::core::samples::Sample;
use crate::calib::core::text::{clip, quote_str};
use crate::calib::plan::segments::{Segment, SegmentKind};
use crate::io::calfile::CalibrationFile;
use crate::io::decode::units::{AccelUnit, GyroUnit};
use crate::io::recording::{Recording, MAX_ACCEL_MPS2, MAX_GYRO_RADS};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::str::FromStr;

/// The format version this module writes.
pub const FORMAT_VERSION: &str = "2.0.0";

type M3 = [[f64; 3]; 3];

/// Why an imucal file could not be written, or read as a calibration, a session or a section
/// list. Every refusal of a file read names the file's kind ("imucal file", "imucal section
/// list") and the key or section at fault.
#[derive(Debug, thiserror::Error)]
pub enum ImucalError {
    /// Writing: imucal's file holds both triads, and this calibration's accelerometer is
    /// marked not calibrated (a gyroscope-only plan).
    #[error(
        "imucal's file holds both triads, and this calibration's accelerometer is not calibrated (plan {} has no poses): export --format c or memscal, which mark it",
        quote_str(.plan)
    )]
    AccelNotCalibrated {
        /// The calibration's plan name.
        plan: String,
    },
    /// Writing: a triad's correction matrix `T` has no inverse, so it has no sensor form `K R`.
    #[error("the {triad} correction matrix is singular")]
    SingularCorrection {
        /// `accelerometer` or `gyroscope`.
        triad: &'static str,
    },
    /// Writing: serde_json could not serialise the file.
    #[error("{0}")]
    Serialise(#[source] serde_json::Error),
    /// Reading: the text is not JSON, or not of imucal's shape (a key missing, a wrong type).
    #[error("imucal file: {}", clip(&.0.to_string()))]
    Json(#[source] serde_json::Error),
    /// Reading: the JSON is an array or a value, not an object.
    #[error("imucal file: not a JSON object")]
    NotAnObject,
    /// Reading: a `_format_version` other than 2.0.0.
    #[error("imucal file: _format_version {} is not supported (2.0.0 and the unversioned form are)", quote_str(.0))]
    Version(String),
    /// Reading: a `cal_type` memscal does not read.
    #[error("imucal file: cal_type {} is not supported (Ferraris, Turntable)", quote_str(.0))]
    CalType(String),
    /// Reading: no `cal_type` key.
    #[error("imucal file: missing key 'cal_type'")]
    NoCalType,
    /// Reading: an element of a matrix or bias that is an infinity or NaN.
    #[error("imucal file: {key}[{index}] is not finite")]
    NotFinite {
        /// The key: `K_a`, `R_a`, `b_a`, `K_g`, `R_g`, `K_ga` or `b_g`.
        key: &'static str,
        /// The element's index, row-major for a matrix.
        index: usize,
    },
    /// Reading: an output unit (`acc_unit`, `gyr_unit`) memscal cannot convert to SI.
    #[error(
        "imucal file: {key} {} is not a unit memscal knows ({known})",
        quote_str(.unit.as_deref().unwrap_or("(missing)"))
    )]
    UnknownUnit {
        /// `acc_unit` or `gyr_unit`.
        key: &'static str,
        /// The unit the file names; `None` when the key is missing or null.
        unit: Option<String>,
        /// The units that key may name.
        known: &'static str,
    },
    /// Reading: `K R` of a triad has no inverse.
    #[error("imucal file: K_{triad} R_{triad} is singular")]
    Singular {
        /// `a` (accelerometer) or `g` (gyroscope), as in the key names.
        triad: &'static str,
    },
    /// Reading: the correction is not a plausible calibration (memscal's sanity limits, or
    /// only its structure when an input unit had to be assumed).
    #[error("imucal file refused: {0}")]
    Refused(#[source] crate::io::calcheck::CalibrationCheck),
    /// A session: its time is the sample index over the rate, and no rate was given.
    #[error("an imucal session has no time column: --rate-hz is required")]
    NoRate,
    /// A session's table could not be read, or lacks a column.
    #[error(transparent)]
    Table(#[from] table::TableError),
    /// A session where no row held six finite readings within range.
    #[error("no usable rows ({skipped} skipped)")]
    NoUsableRows {
        /// Rows skipped.
        skipped: usize,
    },
    /// A session's `part` column names no section memscal knows.
    #[error("column 'part', row {row}: {source}")]
    Part {
        /// The first row of the run of that name, 1-based, counting rows (not lines).
        row: usize,
        /// The name.
        #[source]
        source: UnknownSection,
    },
    /// A section list that is not JSON of `{"name": {"start": …, "end": …}}`.
    #[error("imucal section list: {}", clip(&.0.to_string()))]
    SectionJson(#[source] serde_json::Error),
    /// A section list naming a section memscal does not know.
    #[error("imucal section list: {0}")]
    SectionName(#[source] UnknownSection),
    /// A section that is empty, reversed, or past the recording's end.
    #[error("imucal section list: {} spans samples {start}..{end}, outside the recording's {n_samples}", quote_str(.name))]
    SectionSpan {
        /// The section's name.
        name: String,
        /// Its first sample.
        start: usize,
        /// One past its last sample.
        end: usize,
        /// Samples in the recording.
        n_samples: usize,
    },
    /// Two sections share samples.
    #[error("imucal section list: '{first}' ({}..{}) and '{second}' ({}..{}) overlap: each sample may be used once", .first_span.0, .first_span.1, .second_span.0, .second_span.1)]
    Overlap {
        /// The section that starts first.
        first: String,
        /// Its samples, `start..end`.
        first_span: (usize, usize),
        /// The one that starts inside it.
        second: String,
        /// Its samples, `start..end`.
        second_span: (usize, usize),
    },
}

/// A section name that is none of imucal's (`x_p` … `z_rot`).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("section {} is not one of x_p x_a y_p y_a z_p z_a x_rot y_rot z_rot", quote_str(.name))]
pub struct UnknownSection {
    /// The name as the file gives it.
    pub name: String,
}

/// Why a row of a session is skipped: the reason its [`BadLine`](crate::io::recording::BadLine) gives.
#[derive(Debug, thiserror::Error)]
enum RowError {
    /// A reading or the index is not a finite number.
    #[error(transparent)]
    Number(#[from] table::NumberError),
    /// A reading beyond any sensor's range once in SI: a corrupt field.
    #[error("{column} = {value:e} is beyond any sensor's range ({si:e} {unit} in SI, the limit is {max:e})")]
    OutOfRange {
        /// The column (`acc_x` … `gyr_z`).
        column: &'static str,
        /// The value in the file's unit.
        value: f64,
        /// The value in SI.
        si: f64,
        /// `m/s²` or `rad/s`.
        unit: &'static str,
        /// The largest magnitude accepted, in `unit`.
        max: f64,
    },
}

/// imucal's Ferraris calibration JSON (format 2.0.0), key for key: the model of the module's
/// heading, `a = R_a⁻¹ K_a⁻¹ (u_a − b_a)`, `ω = R_g⁻¹ K_g⁻¹ (u_g − b_g − K_ga a)`.
#[allow(non_snake_case)]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImucalFile {
    /// The unit of the corrected accelerometer output (`m/s^2`, `g`, `mg`); `None` when the key is null.
    pub acc_unit: Option<String>,
    /// The unit of the corrected gyroscope output (`deg/s`, `rad/s`); the unversioned form spelt
    /// the key `gyro_unit`.
    pub gyr_unit: Option<String>,
    /// The unit of the raw accelerometer readings `u_a`; `None` (files before 2.0) is taken as
    /// `acc_unit`, with a warning.
    pub from_acc_unit: Option<String>,
    /// The unit of the raw gyroscope readings `u_g`; `None` is taken as `gyr_unit`, with a warning.
    pub from_gyr_unit: Option<String>,
    /// Free text; memscal writes the serial, time, operator and method there.
    pub comment: Option<String>,
    /// `K_a`: the accelerometer's scale, diagonal, raw units per output unit.
    pub K_a: M3,
    /// `R_a`: its misalignment, rows of unit norm.
    pub R_a: M3,
    /// `b_a`: its bias, in raw units.
    pub b_a: [f64; 3],
    /// `K_g`: the gyroscope's scale, diagonal, raw units per output unit.
    pub K_g: M3,
    /// `R_g`: its misalignment, rows of unit norm.
    pub R_g: M3,
    /// `K_ga`: the gyroscope's sensitivity to specific force, raw gyroscope units per accelerometer
    /// output unit (memscal writes zero: it does not estimate it).
    pub K_ga: M3,
    /// `b_g`: the gyroscope's bias, in raw units.
    pub b_g: [f64; 3],
    /// `Ferraris` (what memscal writes) or `Turntable`; another is refused.
    pub cal_type: String,
    /// `2.0.0`; a file without the key is the form before it, normalised on reading.
    pub _format_version: String,
}

fn rows(m: &Matrix3<f64>) -> M3 {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

fn matrix(m: &M3) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| m[i][j])
}

/// `K R = sensor`: `K` the row norms, `R` the rows scaled to unit norm.
pub fn scale_and_rotation(sensor: &Matrix3<f64>) -> (Matrix3<f64>, Matrix3<f64>) {
    let norms = Vector3::from_fn(|i, _| sensor.row(i).norm());
    let k = Matrix3::from_diagonal(&norms);
    let r = Matrix3::from_fn(|i, j| sensor[(i, j)] / norms[i]);
    (k, r)
}

/// One triad in imucal's terms, the input in `from` units per SI unit (`1/to_si`).
fn triad(
    cal: &TriadCalibration,
    per_si: f64,
    what: &'static str,
) -> Result<(M3, M3, [f64; 3]), ImucalError> {
    let sensor = cal
        .raw_from_true()
        .ok_or(ImucalError::SingularCorrection { triad: what })?;
    let bias = -(sensor * cal.offset) * per_si;
    let (k, r) = scale_and_rotation(&sensor);
    Ok((rows(&k), rows(&r), bias.into()))
}

/// imucal JSON for the chosen method of a memscal calibration: accelerometer in and out in m/s²,
/// gyroscope in and out in deg/s (the units of imucal's own example session). `K_ga` is zero:
/// memscal does not estimate the gyroscope's sensitivity to specific force.
pub fn write(file: &CalibrationFile) -> Result<String, ImucalError> {
    if !file.accelerometer.is_calibrated() {
        return Err(ImucalError::AccelNotCalibrated {
            plan: file.plan.name.clone(),
        });
    }
    let accel = file.accelerometer.calibration();
    let gyro = file.gyroscope.calibration();
    let (k_a, r_a, b_a) = triad(&accel, 1.0, "accelerometer")?;
    let (k_g, r_g, b_g) = triad(&gyro, 1.0 / 1f64.to_radians(), "gyroscope")?;
    // `software` already reads "memscal 0.1.0".
    let comment = format!(
        "{} calibration of unit '{}' ({}, {}), method {}",
        file.software,
        file.metadata.unit_serial,
        file.created_utc,
        file.metadata.operator,
        file.method
    );
    let out = ImucalFile {
        acc_unit: Some("m/s^2".into()),
        gyr_unit: Some("deg/s".into()),
        from_acc_unit: Some("m/s^2".into()),
        from_gyr_unit: Some("deg/s".into()),
        comment: Some(comment),
        K_a: k_a,
        R_a: r_a,
        b_a,
        K_g: k_g,
        R_g: r_g,
        K_ga: [[0.0; 3]; 3],
        b_g,
        cal_type: "Ferraris".into(),
        _format_version: FORMAT_VERSION.into(),
    };
    serde_json::to_string_pretty(&out).map_err(ImucalError::Serialise)
}

/// SI per file unit, or `None` (with the reason) when the file names no unit we know.
fn accel_si(unit: &Option<String>) -> Option<f64> {
    unit.as_deref()
        .and_then(|u| AccelUnit::from_str(u).ok())
        .map(AccelUnit::to_si)
}

fn gyro_si(unit: &Option<String>) -> Option<f64> {
    unit.as_deref()
        .and_then(|u| GyroUnit::from_str(u).ok())
        .map(GyroUnit::to_si)
}

fn finite(key: &'static str, values: &[f64]) -> Result<(), ImucalError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(ImucalError::NotFinite { key, index }),
        None => Ok(()),
    }
}

/// Read an imucal Ferraris calibration (2.0.0, or the unversioned form with `gyro_unit`) as a
/// correction on SI readings. An input unit the file does not name is taken as its output unit;
/// each such assumption comes back as a warning.
pub fn read(text: &str) -> Result<(Correction, Vec<String>), ImucalError> {
    let text = crate::io::limits::strip_bom(text);
    let mut v: serde_json::Value = serde_json::from_str(text).map_err(ImucalError::Json)?;
    let Some(obj) = v.as_object_mut() else {
        return Err(ImucalError::NotAnObject);
    };
    let mut warnings = Vec::new();
    normalise(obj, &mut warnings)?;
    let f: ImucalFile = serde_json::from_value(v).map_err(ImucalError::Json)?;
    for (name, m) in [
        ("K_a", &f.K_a),
        ("R_a", &f.R_a),
        ("K_g", &f.K_g),
        ("R_g", &f.R_g),
        ("K_ga", &f.K_ga),
    ] {
        finite(name, m.as_flattened())?;
    }
    finite("b_a", &f.b_a)?;
    finite("b_g", &f.b_g)?;
    let (correction, units_known) = correction_of(&f, &mut warnings)?;
    // With its input unit unknown (counts, most often) a scale of 1/208 is right: only the
    // structure is checked then, and the warnings say the unit was assumed.
    let scope = if units_known {
        crate::io::calcheck::Scope::Sanity
    } else {
        crate::io::calcheck::Scope::Structural
    };
    crate::io::calcheck::check(&correction, crate::calib::plan::STANDARD_GRAVITY, scope)
        .map_err(ImucalError::Refused)?;
    Ok((correction, warnings))
}

/// The file brought to the 2.0.0 form (the form before it renamed `gyro_unit` and had no input
/// units, said in `warnings`), and its calibration type checked.
fn normalise(
    obj: &mut serde_json::Map<String, serde_json::Value>,
    warnings: &mut Vec<String>,
) -> Result<(), ImucalError> {
    match obj.get("_format_version").and_then(|f| f.as_str()) {
        Some(FORMAT_VERSION) => {}
        Some(other) => return Err(ImucalError::Version(other.to_string())),
        None => {
            // The form before 2.0 spelt gyr_unit "gyro_unit" and had no input units.
            if let Some(u) = obj.remove("gyro_unit") {
                obj.insert("gyr_unit".into(), u);
            }
            obj.insert("_format_version".into(), FORMAT_VERSION.into());
            warnings.push("imucal file of the form before 2.0 (no _format_version)".into());
        }
    }
    for key in [
        "acc_unit",
        "gyr_unit",
        "from_acc_unit",
        "from_gyr_unit",
        "comment",
    ] {
        obj.entry(key).or_insert(serde_json::Value::Null);
    }
    match obj.get("cal_type").and_then(|c| c.as_str()) {
        Some("Ferraris") | Some("Turntable") => {}
        Some(other) => return Err(ImucalError::CalType(other.to_string())),
        None => return Err(ImucalError::NoCalType),
    }
    Ok(())
}

/// The correction an imucal file describes, in SI, and whether its input units were named
/// (an unnamed one is taken as the output unit, said in `warnings`).
fn correction_of(
    f: &ImucalFile,
    warnings: &mut Vec<String>,
) -> Result<(Correction, bool), ImucalError> {
    let a_out = accel_si(&f.acc_unit).ok_or_else(|| ImucalError::UnknownUnit {
        key: "acc_unit",
        unit: f.acc_unit.clone(),
        known: "m/s^2, g, mg",
    })?;
    let g_out = gyro_si(&f.gyr_unit).ok_or_else(|| ImucalError::UnknownUnit {
        key: "gyr_unit",
        unit: f.gyr_unit.clone(),
        known: "deg/s, rad/s",
    })?;
    // A file before 2.0 names no input unit: take it as the output unit, as imucal does when it
    // is asked for no unit check, and say so.
    let mut units_known = true;
    let mut input_unit =
        |si: Option<f64>, key: &str, value: &Option<String>, out_si: f64, out: &Option<String>| {
            si.unwrap_or_else(|| {
                units_known = false;
                warnings.push(format!(
                    "imucal file: {key} is {}: taken as {}, the file's output unit",
                    value.as_deref().map_or("missing".to_string(), quote_str),
                    out.as_deref().unwrap_or("?")
                ));
                out_si
            })
        };
    let a_in = input_unit(
        accel_si(&f.from_acc_unit),
        "from_acc_unit",
        &f.from_acc_unit,
        a_out,
        &f.acc_unit,
    );
    let g_in = input_unit(
        gyro_si(&f.from_gyr_unit),
        "from_gyr_unit",
        &f.from_gyr_unit,
        g_out,
        &f.gyr_unit,
    );
    let inverse = |k: &M3, r: &M3, triad: &'static str| {
        (matrix(k) * matrix(r))
            .try_inverse()
            .ok_or(ImucalError::Singular { triad })
    };
    let ma = inverse(&f.K_a, &f.R_a, "a")?;
    let mg = inverse(&f.K_g, &f.R_g, "g")?;
    // a_SI = a_out · M_a⁻¹ (u/a_in − b_a); ω_SI = g_out · M_g⁻¹ (u/g_in − b_g − K_ga a_SI/a_out).
    let accel = TriadCalibration {
        corrected_from_raw: ma * (a_out / a_in),
        offset: -(ma * Vector3::from(f.b_a)) * a_out,
    };
    let gyro = TriadCalibration {
        corrected_from_raw: mg * (g_out / g_in),
        offset: -(mg * Vector3::from(f.b_g)) * g_out,
    };
    let correction = Correction {
        accel,
        gyro,
        gyro_from_accel: -(mg * matrix(&f.K_ga)) * (g_out / a_out),
    };
    Ok((correction, units_known))
}

/// Units of an imucal session CSV (imucal's example has m/s² and deg/s; raw sessions counts).
#[derive(Clone, Copy, Debug)]
pub struct SessionUnits {
    /// The accelerometer columns' unit.
    pub accel: AccelUnit,
    /// The gyroscope columns' unit.
    pub gyro: GyroUnit,
}

impl Default for SessionUnits {
    fn default() -> Self {
        SessionUnits {
            accel: AccelUnit::Mps2,
            gyro: GyroUnit::Dps,
        }
    }
}

/// A session CSV: `acc_x … gyr_z` by name, an optional `n_samples` or `samples` index (the time
/// is index / rate; the file keeps no rate), and, in a pre-cut file, a `part` column naming the
/// section of each row. Returns the recording and the sections found in `part`.
pub fn read_session<R: std::io::BufRead>(
    reader: R,
    rate_hz: f64,
    units: SessionUnits,
    turn_deg: f64,
) -> Result<(Recording, Vec<Segment>), ImucalError> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(ImucalError::NoRate);
    }
    let mut t = table::read_csv(reader)?;
    let names = ["acc_x", "acc_y", "acc_z", "gyr_x", "gyr_y", "gyr_z"];
    let cols = t.columns(&names)?;
    let index = t.column("n_samples").or_else(|| t.column("samples"));
    let part = t.column("part");
    let (a, g) = (units.accel.to_si(), units.gyro.to_si());
    let mut rec = Recording::default();
    let mut labels: Vec<String> = Vec::new();
    let rows = std::mem::take(&mut t.rows);
    let lines = std::mem::take(&mut t.lines);
    for (row, line) in rows.iter().zip(lines) {
        match session_row(row, &cols, &names, index, rec.samples.len(), rate_hz, a, g) {
            Ok(s) => {
                let k = rec.samples.len();
                rec.note_line(k, line);
                rec.samples.push_sample(s);
                if let Some(p) = part {
                    labels.push(row[p].clone());
                }
            }
            Err(why) => t.skip(line, why.to_string()),
        }
    }
    rec.has_time = true;
    // Short rows were set aside while reading, bad values after: report in file order.
    t.bad_lines.sort_by_key(|b| b.line);
    rec.bad_lines = t.bad_lines;
    rec.skipped = t.skipped;
    if rec.samples.is_empty() {
        return Err(ImucalError::NoUsableRows {
            skipped: rec.skipped,
        });
    }
    let sections = sections_from_parts(&labels, rate_hz, turn_deg)?;
    Ok((rec, sections))
}

#[allow(clippy::too_many_arguments)]
fn session_row(
    row: &[String],
    cols: &[usize],
    names: &[&'static str],
    index: Option<usize>,
    position: usize,
    rate_hz: f64,
    a: f64,
    g: f64,
) -> Result<Sample, RowError> {
    let mut v = [0.0; 6];
    for (k, (&c, n)) in cols.iter().zip(names).enumerate() {
        v[k] = table::number(&row[c], n)?;
    }
    let n = match index {
        Some(i) => table::number(&row[i], "the sample index")?,
        None => position as f64,
    };
    let s = Sample {
        t_s: n / rate_hz,
        accel: Vector3::new(v[0], v[1], v[2]) * a,
        gyro: Vector3::new(v[3], v[4], v[5]) * g,
    };
    in_range(&s, names, &v)?;
    Ok(s)
}

/// A value beyond any sensor's range is a corrupt field, named with its value.
fn in_range(s: &Sample, names: &[&'static str], v: &[f64; 6]) -> Result<(), RowError> {
    let si = s.accel.iter().chain(s.gyro.iter());
    for (k, x) in si.enumerate() {
        let (max, unit) = if k < 3 {
            (MAX_ACCEL_MPS2, "m/s²")
        } else {
            (MAX_GYRO_RADS, "rad/s")
        };
        if x.abs() > max {
            return Err(RowError::OutOfRange {
                column: names[k],
                value: v[k],
                si: *x,
                unit,
                max,
            });
        }
    }
    Ok(())
}

/// The segment a section name stands for: `x_p` (+x up), `x_a` (−x up), `x_rot` (a turn of
/// `turn_deg` about +x, up, made in `len` samples: its mean rate is what segment-mean LS needs).
pub fn section_kind(
    name: &str,
    len: usize,
    rate_hz: f64,
    turn_deg: f64,
) -> Result<SegmentKind, UnknownSection> {
    let unknown = || UnknownSection {
        name: name.to_string(),
    };
    let (axis, what) = name.split_once('_').ok_or_else(unknown)?;
    let up = SignedAxis::from_str(&format!("+{axis}")).map_err(|_| unknown())?;
    match what {
        "p" => Ok(SegmentKind::Pose { pose: up }),
        "a" => Ok(SegmentKind::Pose {
            pose: up.opposite(),
        }),
        "rot" => Ok(SegmentKind::Rate {
            mounting: up,
            rate_dps: turn_deg * rate_hz / len as f64,
        }),
        _ => Err(unknown()),
    }
}

/// imucal's section list, `{"x_p": {"start": 540, "end": 1271}, …}`, sample positions with the end
/// exclusive, as segments in recording order.
pub fn read_sections(
    text: &str,
    n_samples: usize,
    rate_hz: f64,
    turn_deg: f64,
) -> Result<Vec<Segment>, ImucalError> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Bounds {
        start: usize,
        end: usize,
    }
    let list: std::collections::BTreeMap<String, Bounds> =
        serde_json::from_str(crate::io::limits::strip_bom(text))
            .map_err(ImucalError::SectionJson)?;
    let mut out = Vec::new();
    for (name, b) in &list {
        if b.start >= b.end || b.end > n_samples {
            return Err(ImucalError::SectionSpan {
                name: name.clone(),
                start: b.start,
                end: b.end,
                n_samples,
            });
        }
        let kind = section_kind(name, b.end - b.start, rate_hz, turn_deg)
            .map_err(ImucalError::SectionName)?;
        out.push(Segment {
            kind,
            start: b.start,
            end: b.end,
        });
    }
    out.sort_by_key(|s| s.start);
    if let Some(((_, a), (_, b))) = crate::io::segfile::first_overlap(&out) {
        let name = |s: &Segment| {
            list.iter()
                .find(|(_, x)| x.start == s.start && x.end == s.end)
                .map_or(String::from("?"), |(n, _)| n.clone())
        };
        return Err(ImucalError::Overlap {
            first: name(&a),
            first_span: (a.start, a.end),
            second: name(&b),
            second_span: (b.start, b.end),
        });
    }
    Ok(out)
}

/// Sections of a pre-cut file: each run of rows with the same `part`.
fn sections_from_parts(
    labels: &[String],
    rate_hz: f64,
    turn_deg: f64,
) -> Result<Vec<Segment>, ImucalError> {
    let mut out = Vec::new();
    let mut start = 0;
    for k in 1..=labels.len() {
        if k == labels.len() || labels[k] != labels[start] {
            let kind =
                section_kind(&labels[start], k - start, rate_hz, turn_deg).map_err(|source| {
                    ImucalError::Part {
                        row: start + 1,
                        source,
                    }
                })?;
            out.push(Segment {
                kind,
                start,
                end: k,
            });
            start = k;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refusals_name_the_key_and_read_as_before() {
        let e = read(r#"{"cal_type": "Ferraris", "_format_version": "9.9"}"#).unwrap_err();
        assert!(matches!(&e, ImucalError::Version(v) if v == "9.9"));
        assert_eq!(
            e.to_string(),
            "imucal file: _format_version '9.9' is not supported (2.0.0 and the unversioned form are)"
        );
        assert!(matches!(read("[1]"), Err(ImucalError::NotAnObject)));
        assert!(matches!(read("{}"), Err(ImucalError::NoCalType)));
        let e = section_kind("w_p", 10, 100.0, 360.0).unwrap_err();
        assert_eq!(e.name, "w_p");
        let parts = ["x_p".to_string(), "q".to_string()];
        let e = sections_from_parts(&parts, 100.0, 360.0).unwrap_err();
        assert!(matches!(e, ImucalError::Part { row: 2, .. }), "{e}");
    }
}
