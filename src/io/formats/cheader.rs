//! A C header for firmware: the correction matrix and offset of each triad as `static const float`,
//! with units and provenance in a comment.
//!
//! `corrected = T · raw + c`, per triad; raw and corrected values in SI (m/s², rad/s).

use super::literal;
use crate::io::calfile::{CalibrationFile, FrequencyResponse, TriadBlock};
use std::fmt::Write;

/// Text that may go into a C comment: no `*/` (it would end it), no `/*` (`-Wcomment` warns of a
/// comment within a comment), no control characters.
fn comment_safe(s: &str) -> String {
    s.replace("*/", "* /")
        .replace("/*", "/ *")
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect()
}

/// An identifier fragment: letters, digits and `_`, upper case.
fn guard_safe(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_uppercase()
            } else {
                '_'
            }
        })
        .collect()
}

fn triad(out: &mut String, prefix: &str, block: &TriadBlock) {
    let t = &block.correction_matrix;
    if !block.is_calibrated() {
        let _ = writeln!(
            out,
            "/* {prefix}: NOT CALIBRATED by this plan (no poses: a gyro-only oscillating table); \
             the identity below passes the raw readings through. */"
        );
    }
    let _ = writeln!(
        out,
        "/* {prefix}: corrected = {prefix}_correction * raw + {prefix}_offset, {} in and out. */",
        block.unit
    );
    let _ = writeln!(out, "static const float {prefix}_correction[3][3] = {{");
    for row in t {
        let cells: Vec<String> = row.iter().map(|&v| literal(v)).collect();
        let _ = writeln!(out, "    {{ {} }},", cells.join(", "));
    }
    let _ = writeln!(out, "}};");
    let offset: Vec<String> = block.offset.iter().map(|&v| literal(v)).collect();
    let _ = writeln!(
        out,
        "static const float {prefix}_offset[3] = {{ {} }}; /* {} */",
        offset.join(", "),
        block.unit
    );
}

/// The header of a calibration: its provenance in a comment, then per triad the correction
/// matrix and offset (`memscal_accel_…`, `memscal_gyro_…`), a thermal model's coefficients when
/// the file has one, and the gyroscope's dynamics when it has a frequency response; the include
/// guard is named after the serial.
pub fn write(file: &CalibrationFile) -> String {
    let m = &file.metadata;
    let guard = format!("MEMSCAL_CALIBRATION_{}_H", guard_safe(&m.unit_serial));
    let mut out = String::new();
    let _ = writeln!(out, "/* memscal calibration, generated: do not edit.");
    for (k, v) in [
        ("unit", m.unit_serial.as_str()),
        ("operator", m.operator.as_str()),
        ("created (UTC)", file.created_utc.as_str()),
        ("software", file.software.as_str()),
        ("method", file.method.as_str()),
        ("plan", file.plan.name.as_str()),
        ("recording", m.recording.as_str()),
        ("notes", m.notes.as_str()),
    ] {
        let _ = writeln!(out, " * {k}: {}", comment_safe(v));
    }
    let _ = writeln!(
        out,
        " * gravity: {} m/s^2, sample rate: {} Hz",
        file.gravity_mps2, file.sample_rate_hz
    );
    if let Some(t) = m.temperature_c {
        let _ = writeln!(out, " * temperature: {t:.1} degC");
    }
    let _ = writeln!(
        out,
        " * Raw readings in SI units: accelerometer m/s^2, gyroscope rad/s."
    );
    let _ = writeln!(out, " */");
    let _ = writeln!(out, "#ifndef {guard}\n#define {guard}\n");
    triad(&mut out, "memscal_accel", &file.accelerometer);
    out.push('\n');
    triad(&mut out, "memscal_gyro", &file.gyroscope);
    if let Some(model) = file.thermal.as_ref().and_then(|t| t.model().ok()) {
        out.push('\n');
        super::cheader_thermal::write(&mut out, &model);
    }
    if let Some(fr) = &file.gyroscope.frequency_response {
        dynamics(&mut out, fr);
    }
    if let Some(m) = &file.magnetometer {
        magnetometer(&mut out, m);
    }
    let _ = writeln!(out, "\n#endif /* {guard} */");
    out
}

/// The magnetometer: `corrected = soft_iron * (raw - hard_iron)` in µT, the field and
/// its inclination.
fn magnetometer(out: &mut String, m: &crate::io::magblock::MagBlock) {
    let frame = match m.frame {
        crate::calib::mag::MagFrame::Accelerometer => "the accelerometer's frame",
        crate::calib::mag::MagFrame::Magnetometer => "the magnetometer's own axes",
    };
    let _ = writeln!(
        out,
        "\n/* memscal_mag: corrected = memscal_mag_soft_iron * (raw - memscal_mag_hard_iron), uT in and out, in {frame}. */"
    );
    let _ = writeln!(out, "static const float memscal_mag_soft_iron[3][3] = {{");
    for row in &m.soft_iron {
        let cells: Vec<String> = row.iter().map(|&v| literal(v)).collect();
        let _ = writeln!(out, "    {{ {} }},", cells.join(", "));
    }
    let _ = writeln!(out, "}};");
    let b: Vec<String> = m.hard_iron.iter().map(|&v| literal(v)).collect();
    let _ = writeln!(
        out,
        "static const float memscal_mag_hard_iron[3] = {{ {} }}; /* uT */",
        b.join(", ")
    );
    let _ = writeln!(
        out,
        "static const float memscal_mag_field_ut = {}; /* uT, the corrected norm */",
        literal(m.field_ut)
    );
    if let Some(i) = m.inclination_deg {
        let _ = writeln!(
            out,
            "static const float memscal_mag_inclination_deg = {}; /* below the horizontal */",
            literal(i)
        );
    }
}

/// The oscillating table's figures per raw gyro axis (x, y, z): −3 dB bandwidth, pure delay
/// and low-frequency group delay; an axis without a figure reads 0 and the comment says so.
fn dynamics(out: &mut String, fr: &FrequencyResponse) {
    let _ = writeln!(
        out,
        "\n/* memscal_gyro dynamics, per axis x y z, from an oscillating table ({}); 0 = not measured. */",
        comment_safe(&fr.reference)
    );
    for (name, unit, values) in [
        ("bandwidth_hz", "-3 dB bandwidth, Hz", fr.bandwidth_hz),
        (
            "delay_s",
            "pure delay, s",
            fr.delay_ms.map(|v| v.map(|d| d / 1e3)),
        ),
        (
            "group_delay_s",
            "low-frequency group delay, s",
            fr.group_delay_ms.map(|v| v.map(|d| d / 1e3)),
        ),
    ] {
        let cells: Vec<String> = values.iter().map(|v| literal(v.unwrap_or(0.0))).collect();
        let _ = writeln!(
            out,
            "static const float memscal_gyro_{name}[3] = {{ {} }}; /* {unit} */",
            cells.join(", ")
        );
    }
}

#[cfg(test)]
mod tests {
    use super::comment_safe;

    #[test]
    fn comment_text_neither_opens_nor_closes_a_comment() {
        for s in ["bench/*2", "a*/b", "x/*/y", "/**/", "*//*", "a\n*/\x1b"] {
            let c = comment_safe(s);
            assert!(!c.contains("/*") && !c.contains("*/"), "{s:?} → {c:?}");
            assert!(!c.chars().any(char::is_control), "{c:?}");
        }
    }
}
