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

#[allow(non_snake_case)]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImucalFile {
    pub acc_unit: Option<String>,
    pub gyr_unit: Option<String>,
    pub from_acc_unit: Option<String>,
    pub from_gyr_unit: Option<String>,
    pub comment: Option<String>,
    pub K_a: M3,
    pub R_a: M3,
    pub b_a: [f64; 3],
    pub K_g: M3,
    pub R_g: M3,
    pub K_ga: M3,
    pub b_g: [f64; 3],
    pub cal_type: String,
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
fn triad(cal: &TriadCalibration, per_si: f64, what: &str) -> Result<(M3, M3, [f64; 3]), String> {
    let sensor = cal
        .raw_from_true()
        .ok_or_else(|| format!("the {what} correction matrix is singular"))?;
    let bias = -(sensor * cal.offset) * per_si;
    let (k, r) = scale_and_rotation(&sensor);
    Ok((rows(&k), rows(&r), bias.into()))
}

/// imucal JSON for the chosen method of a memscal calibration: accelerometer in and out in m/s²,
/// gyroscope in and out in deg/s (the units of imucal's own example session). `K_ga` is zero:
/// memscal does not estimate the gyroscope's sensitivity to specific force.
pub fn write(file: &CalibrationFile) -> Result<String, String> {
    if !file.accelerometer.is_calibrated() {
        return Err(format!(
            "imucal's file holds both triads, and this calibration's accelerometer is not calibrated (plan {} has no poses): export --format c or memscal, which mark it",
            crate::calib::core::text::quote_str(&file.plan.name)
        ));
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
    serde_json::to_string_pretty(&out).map_err(|e| e.to_string())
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

fn finite(name: &str, values: &[f64]) -> Result<(), String> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(k) => Err(format!("imucal file: {name}[{k}] is not finite")),
        None => Ok(()),
    }
}

/// Read an imucal Ferraris calibration (2.0.0, or the unversioned form with `gyro_unit`) as a
/// correction on SI readings. An input unit the file does not name is taken as its output unit;
/// each such assumption comes back as a warning.
pub fn read(text: &str) -> Result<(Correction, Vec<String>), String> {
    let text = crate::io::limits::strip_bom(text);
    let mut v: serde_json::Value =
        serde_json::from_str(text).map_err(|e| format!("imucal file: {}", clip(&e.to_string())))?;
    let Some(obj) = v.as_object_mut() else {
        return Err("imucal file: not a JSON object".into());
    };
    let mut warnings = Vec::new();
    normalise(obj, &mut warnings)?;
    let f: ImucalFile =
        serde_json::from_value(v).map_err(|e| format!("imucal file: {}", clip(&e.to_string())))?;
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
        .map_err(|e| format!("imucal file refused: {e}"))?;
    Ok((correction, warnings))
}

/// The file brought to the 2.0.0 form (the form before it renamed `gyro_unit` and had no input
/// units, said in `warnings`), and its calibration type checked.
fn normalise(
    obj: &mut serde_json::Map<String, serde_json::Value>,
    warnings: &mut Vec<String>,
) -> Result<(), String> {
    match obj.get("_format_version").and_then(|f| f.as_str()) {
        Some(FORMAT_VERSION) => {}
        Some(other) => {
            return Err(format!(
            "imucal file: _format_version {} is not supported (2.0.0 and the unversioned form are)",
            quote_str(other)
        ))
        }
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
        Some(other) => {
            return Err(format!(
                "imucal file: cal_type {} is not supported (Ferraris, Turntable)",
                quote_str(other)
            ))
        }
        None => return Err("imucal file: missing key 'cal_type'".into()),
    }
    Ok(())
}

/// The correction an imucal file describes, in SI, and whether its input units were named
/// (an unnamed one is taken as the output unit, said in `warnings`).
fn correction_of(f: &ImucalFile, warnings: &mut Vec<String>) -> Result<(Correction, bool), String> {
    let a_out = accel_si(&f.acc_unit).ok_or_else(|| {
        format!(
            "imucal file: acc_unit {} is not a unit memscal knows (m/s^2, g, mg)",
            quote_str(f.acc_unit.as_deref().unwrap_or("(missing)"))
        )
    })?;
    let g_out = gyro_si(&f.gyr_unit).ok_or_else(|| {
        format!(
            "imucal file: gyr_unit {} is not a unit memscal knows (deg/s, rad/s)",
            quote_str(f.gyr_unit.as_deref().unwrap_or("(missing)"))
        )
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
    let inverse = |k: &M3, r: &M3, what: &str| {
        (matrix(k) * matrix(r))
            .try_inverse()
            .ok_or_else(|| format!("imucal file: K_{what} R_{what} is singular"))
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
    pub accel: AccelUnit,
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
) -> Result<(Recording, Vec<Segment>), String> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err("an imucal session has no time column: --rate-hz is required".into());
    }
    let mut t = table::read_csv(reader).map_err(|e| e.to_string())?;
    let names = ["acc_x", "acc_y", "acc_z", "gyr_x", "gyr_y", "gyr_z"];
    let cols = t.columns(&names).map_err(|e| e.to_string())?;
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
                rec.samples.push(s);
                if let Some(p) = part {
                    labels.push(row[p].clone());
                }
            }
            Err(why) => t.skip(line, why),
        }
    }
    rec.has_time = true;
    // Short rows were set aside while reading, bad values after: report in file order.
    t.bad_lines.sort_by_key(|b| b.line);
    rec.bad_lines = t.bad_lines;
    rec.skipped = t.skipped;
    if rec.samples.is_empty() {
        return Err(format!("no usable rows ({} skipped)", rec.skipped));
    }
    let sections = sections_from_parts(&labels, rate_hz, turn_deg)?;
    Ok((rec, sections))
}

#[allow(clippy::too_many_arguments)]
fn session_row(
    row: &[String],
    cols: &[usize],
    names: &[&str],
    index: Option<usize>,
    position: usize,
    rate_hz: f64,
    a: f64,
    g: f64,
) -> Result<Sample, String> {
    let mut v = [0.0; 6];
    for (k, (&c, n)) in cols.iter().zip(names).enumerate() {
        v[k] = table::number(&row[c], n).map_err(|e| e.to_string())?;
    }
    let n = match index {
        Some(i) => table::number(&row[i], "the sample index").map_err(|e| e.to_string())?,
        None => position as f64,
    };
    let s = Sample {
        t_s: n / rate_hz,
        accel: Vector3::new(v[0], v[1], v[2]) * a,
        gyro: Vector3::new(v[3], v[4], v[5]) * g,
        temp_c: f64::NAN,
    };
    in_range(&s, names, &v)?;
    Ok(s)
}

/// A value beyond any sensor's range is a corrupt field, named with its value.
fn in_range(s: &Sample, names: &[&str], v: &[f64; 6]) -> Result<(), String> {
    let si = s.accel.iter().chain(s.gyro.iter());
    for (k, x) in si.enumerate() {
        let (max, unit) = if k < 3 {
            (MAX_ACCEL_MPS2, "m/s²")
        } else {
            (MAX_GYRO_RADS, "rad/s")
        };
        if x.abs() > max {
            return Err(format!(
                "{} = {:e} is beyond any sensor's range ({:e} {unit} in SI, the limit is {max:e})",
                names[k], v[k], x
            ));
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
) -> Result<SegmentKind, String> {
    let unknown = || {
        format!(
            "section {} is not one of x_p x_a y_p y_a z_p z_a x_rot y_rot z_rot",
            quote_str(name)
        )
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
) -> Result<Vec<Segment>, String> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Bounds {
        start: usize,
        end: usize,
    }
    let list: std::collections::BTreeMap<String, Bounds> =
        serde_json::from_str(crate::io::limits::strip_bom(text))
            .map_err(|e| format!("imucal section list: {}", clip(&e.to_string())))?;
    let mut out = Vec::new();
    for (name, b) in &list {
        if b.start >= b.end || b.end > n_samples {
            return Err(format!(
                "imucal section list: {} spans samples {}..{}, outside the recording's {n_samples}",
                quote_str(name),
                b.start,
                b.end
            ));
        }
        let kind = section_kind(name, b.end - b.start, rate_hz, turn_deg)
            .map_err(|e| format!("imucal section list: {e}"))?;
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
        return Err(format!(
            "imucal section list: '{}' ({}..{}) and '{}' ({}..{}) overlap: each sample may be used once",
            name(&a), a.start, a.end, name(&b), b.start, b.end
        ));
    }
    Ok(out)
}

/// Sections of a pre-cut file: each run of rows with the same `part`.
fn sections_from_parts(
    labels: &[String],
    rate_hz: f64,
    turn_deg: f64,
) -> Result<Vec<Segment>, String> {
    let mut out = Vec::new();
    let mut start = 0;
    for k in 1..=labels.len() {
        if k == labels.len() || labels[k] != labels[start] {
            let kind = section_kind(&labels[start], k - start, rate_hz, turn_deg)
                .map_err(|e| format!("column 'part', row {}: {e}", start + 1))?;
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
