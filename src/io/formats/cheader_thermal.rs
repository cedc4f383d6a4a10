//! The thermal part of the C header: each triad's `T₀`, `T₁` and offset polynomial
//! as `static const float`, and inline functions that correct a raw reading at a temperature
//! exactly as `memscal apply` does (the same clamping to the calibrated range ± 5 °C, the
//! reference temperature for a NaN).

use super::literal;
use crate::calib::thermal::{ThermalModel, ThermalTriad, EXTRAPOLATION_C};
use nalgebra::Matrix3;
use std::fmt::Write;

fn matrix(out: &mut String, name: &str, m: &Matrix3<f64>) {
    let _ = writeln!(out, "static const float {name}[3][3] = {{");
    for i in 0..3 {
        let cells: Vec<String> = (0..3).map(|j| literal(m[(i, j)])).collect();
        let _ = writeln!(out, "    {{ {} }},", cells.join(", "));
    }
    let _ = writeln!(out, "}};");
}

fn triad(out: &mut String, prefix: &str, t: &ThermalTriad) {
    matrix(out, &format!("{prefix}_t0"), &t.t0);
    matrix(out, &format!("{prefix}_t1"), &t.t1);
    let _ = writeln!(out, "static const float {prefix}_c[4][3] = {{");
    for c in &t.offset {
        let cells: Vec<String> = c.iter().map(|&v| literal(v)).collect();
        let _ = writeln!(out, "    {{ {} }},", cells.join(", "));
    }
    let _ = writeln!(out, "}};");
}

/// Append the thermal coefficients and the evaluation functions.
pub fn write(out: &mut String, m: &ThermalModel) {
    let [lo, hi] = m.range_c;
    let _ = writeln!(
        out,
        "/* Thermal model: with dT = temperature_c - MEMSCAL_THERMAL_REFERENCE_C,\n * corrected = (t0 + t1 dT) raw + c[0] + c[1] dT + c[2] dT^2 + c[3] dT^3 (SI, degC).\n * Calibrated {lo:.2} ... {hi:.2} degC; a temperature more than {EXTRAPOLATION_C} degC outside is clamped,\n * a NaN one is taken as the reference. */"
    );
    let _ = writeln!(
        out,
        "#define MEMSCAL_THERMAL_REFERENCE_C {}",
        literal(m.reference_c)
    );
    let _ = writeln!(
        out,
        "static const float memscal_thermal_valid_c[2] = {{ {}, {} }};",
        literal(lo - EXTRAPOLATION_C),
        literal(hi + EXTRAPOLATION_C)
    );
    triad(out, "memscal_accel_thermal", &m.accel);
    triad(out, "memscal_gyro_thermal", &m.gyro);
    out.push_str(FUNCTIONS);
}

const FUNCTIONS: &str = r#"
/* dT of a temperature, clamped as memscal apply clamps it. */
static inline float memscal_thermal_dt(float temperature_c)
{
    float t = temperature_c;
    if (t != t) {
        t = MEMSCAL_THERMAL_REFERENCE_C;
    } else if (t < memscal_thermal_valid_c[0]) {
        t = memscal_thermal_valid_c[0];
    } else if (t > memscal_thermal_valid_c[1]) {
        t = memscal_thermal_valid_c[1];
    }
    return t - MEMSCAL_THERMAL_REFERENCE_C;
}

/* corrected = (t0 + t1 dT) raw + c(dT), one triad. */
static inline void memscal_thermal_apply(const float t0[3][3], const float t1[3][3],
                                         const float c[4][3], float temperature_c,
                                         const float raw[3], float corrected[3])
{
    const float dt = memscal_thermal_dt(temperature_c);
    int i, j;
    for (i = 0; i < 3; i++) {
        float v = c[0][i] + dt * (c[1][i] + dt * (c[2][i] + dt * c[3][i]));
        for (j = 0; j < 3; j++) {
            v += (t0[i][j] + t1[i][j] * dt) * raw[j];
        }
        corrected[i] = v;
    }
}

/* The accelerometer (m/s^2) at temperature_c (degC). */
static inline void memscal_accel_correct_at(float temperature_c, const float raw[3], float corrected[3])
{
    memscal_thermal_apply(memscal_accel_thermal_t0, memscal_accel_thermal_t1,
                          memscal_accel_thermal_c, temperature_c, raw, corrected);
}

/* The gyroscope (rad/s) at temperature_c (degC). */
static inline void memscal_gyro_correct_at(float temperature_c, const float raw[3], float corrected[3])
{
    memscal_thermal_apply(memscal_gyro_thermal_t0, memscal_gyro_thermal_t1,
                          memscal_gyro_thermal_c, temperature_c, raw, corrected);
}
"#;
