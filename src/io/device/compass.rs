//! The magnetometer into a flight stack: ArduPilot's
//! `COMPASS_OFS/DIA/ODI` and PX4's `CAL_MAGn_*` (docs/device.md, section 2.6, has the sources).
//!
//! Both hold a hard iron and a symmetric soft iron. ArduPilot corrects
//! `M · (raw + OFS)` in mGauss (`AP_Compass_Backend::correct_field`: the offsets are added),
//! `M = [[DIA_X, ODI_X, ODI_Y], [ODI_X, DIA_Y, ODI_Z], [ODI_Y, ODI_Z, DIA_Z]]`; PX4 corrects
//! `S · (raw − OFF)` in gauss, `S`'s diagonal `CAL_MAGn_{X,Y,Z}SCALE` and its off-diagonal
//! `XODIAG = S01`, `YODIAG = S02`, `ZODIAG = S12`. memscal's `W (raw − b)` in µT is `W = R P`
//! (polar): the boards take `P` and `b`; the rotation `R` into the accelerometer's frame, which
//! no flight stack holds, is left out and said.

use super::engine::ParamSpec;
use super::{DeviceError, ParamDevice};
use crate::io::magblock::MagBlock;
use nalgebra::{Matrix3, Vector3};

const AXES: [char; 3] = ['X', 'Y', 'Z'];

/// What a flight stack can hold of a calibration's magnetometer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MagTarget {
    /// `b`, µT: the raw field at zero input.
    pub hard_iron_ut: Vector3<f64>,
    /// `P`, symmetric: the soft iron on the magnetometer's own axes.
    pub soft_iron: Matrix3<f64>,
    /// The angle of the rotation `R` left out, degrees (0 for a block on its own axes).
    pub left_out_deg: f64,
}

impl MagTarget {
    /// The block's hard iron and the symmetric part of its soft iron.
    pub fn of(block: &MagBlock) -> MagTarget {
        let w = Matrix3::from_fn(|i, j| block.soft_iron[i][j]);
        MagTarget::from_w(&w, Vector3::from(block.hard_iron))
    }

    /// From `W` and `b` (µT).
    pub fn from_w(w: &Matrix3<f64>, hard_iron_ut: Vector3<f64>) -> MagTarget {
        let r = crate::calib::mag::polar_rotation(w);
        let p = r.transpose() * w;
        MagTarget {
            hard_iron_ut,
            soft_iron: (p + p.transpose()) / 2.0,
            left_out_deg: crate::calib::mag::rotation_angle_deg(&r),
        }
    }
}

fn spec(name: String, value: f64, (lo, hi): (f64, f64), what: &str, src: &str) -> ParamSpec {
    ParamSpec {
        name,
        value,
        lo,
        hi,
        what: what.to_string(),
        limit_source: src.to_string(),
    }
}

/// Which of a compass correction's nine values a parameter holds.
#[derive(Clone, Copy)]
enum Part {
    Offset,
    Diagonal,
    OffDiagonal,
}

/// The nine values of a compass correction as `name(part, axis)` parameters: the three
/// offsets, then the soft iron's diagonal and its upper off-diagonal (x–y, x–z, y–z on
/// axes X, Y, Z), bounded by `bounds` (offset, diagonal, off-diagonal).
fn nine(
    offsets: Vector3<f64>,
    soft_iron: &Matrix3<f64>,
    name: impl Fn(Part, char) -> String,
    bounds: [(f64, f64); 3],
    offset_what: &str,
    src: &str,
) -> Vec<ParamSpec> {
    let offsets = AXES
        .iter()
        .zip(offsets.iter())
        .map(|(&a, &v)| spec(name(Part::Offset, a), v, bounds[0], offset_what, src));
    let diagonal = AXES.iter().enumerate().map(|(i, &a)| {
        let what = "compass soft iron, diagonal";
        spec(
            name(Part::Diagonal, a),
            soft_iron[(i, i)],
            bounds[1],
            what,
            src,
        )
    });
    let off = AXES
        .iter()
        .zip([(0, 1), (0, 2), (1, 2)])
        .map(|(&a, (i, j))| {
            let what = "compass soft iron, off-diagonal";
            spec(
                name(Part::OffDiagonal, a),
                soft_iron[(i, j)],
                bounds[2],
                what,
                src,
            )
        });
    offsets.chain(diagonal).chain(off).collect()
}

/// ArduPilot's compass `n` (0 → `COMPASS_OFS_*`, 1 → `COMPASS_OFS2_*`, …): its values and its
/// device ID's name.
pub fn ardupilot(n: u8, m: &MagTarget) -> (Vec<ParamSpec>, String) {
    let s = if n == 0 {
        String::new()
    } else {
        (n + 1).to_string()
    };
    let src = "ArduPilot's compass calibrator's limits (|offset| < COMPASS_OFFS_MAX 1800, diagonal 0.2–5, |off-diagonal| < 1)";
    // Added by the board: the negative hard iron, µT → mGauss.
    let offsets = m.hard_iron_ut.map(|b| -b * 10.0);
    let name = |p: Part, a: char| match p {
        Part::Offset => format!("COMPASS_OFS{s}_{a}"),
        Part::Diagonal => format!("COMPASS_DIA{s}_{a}"),
        Part::OffDiagonal => format!("COMPASS_ODI{s}_{a}"),
    };
    let bounds = [(-1800.0, 1800.0), (0.2, 5.0), (-1.0, 1.0)];
    let w = nine(
        offsets,
        &m.soft_iron,
        name,
        bounds,
        "compass offset (mGauss, added)",
        src,
    );
    (w, format!("COMPASS_DEV_ID{s}"))
}

/// PX4's magnetometer slot `k`: `CAL_MAGk_{X,Y,Z}OFF` (gauss, subtracted), the scales and the
/// off-diagonals.
pub fn px4(k: u8, m: &MagTarget) -> Vec<ParamSpec> {
    let src = "PX4's module.yaml (scale 0.1–3.0); memscal's sanity limit on the offset (±2 gauss) and off-diagonal (±1)";
    let name = |p: Part, a: char| match p {
        Part::Offset => format!("CAL_MAG{k}_{a}OFF"),
        Part::Diagonal => format!("CAL_MAG{k}_{a}SCALE"),
        Part::OffDiagonal => format!("CAL_MAG{k}_{a}ODIAG"),
    };
    let bounds = [(-2.0, 2.0), (0.1, 3.0), (-1.0, 1.0)];
    // µT → gauss.
    let offsets = m.hard_iron_ut.map(|b| b / 100.0);
    nine(
        offsets,
        &m.soft_iron,
        name,
        bounds,
        "compass offset (gauss)",
        src,
    )
}

/// PX4: the magnetometer slot of the `n`th non-zero `CAL_MAGk_ID`, and every ID name read;
/// `None` when the board has no such slot.
pub fn px4_slot(
    dev: &mut dyn ParamDevice,
    n: u8,
) -> Result<Option<(u8, Vec<String>)>, DeviceError> {
    let mut names = Vec::new();
    let mut nonzero = 0;
    for slot in 0..super::flightstack::PX4_SLOTS {
        let name = format!("CAL_MAG{slot}_ID");
        let Some(v) = dev.probe(&name)? else { break };
        names.push(name);
        if v.round() as i64 != 0 {
            nonzero += 1;
            if nonzero == n as usize + 1 {
                return Ok(Some((slot, names)));
            }
        }
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_boards_take_the_symmetric_part_and_the_rotation_is_what_is_left_out() {
        // W = R P with R 2° about z: the boards get P, the 2° are said.
        let p = Matrix3::new(1.02, 0.01, -0.02, 0.01, 0.97, 0.015, -0.02, 0.015, 1.01);
        let r = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), 2f64.to_radians());
        let w = r.matrix() * p;
        let m = MagTarget::from_w(&w, Vector3::new(12.0, -25.0, 3.5));
        assert!((m.soft_iron - p).amax() < 1e-9, "{}", m.soft_iron);
        assert!((m.left_out_deg - 2.0).abs() < 1e-6, "{}", m.left_out_deg);
        // ArduPilot adds its offsets in mGauss: M (raw + OFS) = P (raw − b).
        let (w, id) = ardupilot(1, &m);
        assert_eq!(id, "COMPASS_DEV_ID2");
        assert_eq!(w[0].name, "COMPASS_OFS2_X");
        assert!((w[1].value - 250.0).abs() < 1e-9);
        assert_eq!(
            (w[8].name.as_str(), w[8].value),
            ("COMPASS_ODI2_Z", m.soft_iron[(1, 2)])
        );
        // PX4 subtracts gauss.
        let w = px4(0, &m);
        assert!((w[0].value - 0.12).abs() < 1e-12 && w[0].name == "CAL_MAG0_XOFF");
        assert_eq!(
            (w[7].name.as_str(), w[7].value),
            ("CAL_MAG0_YODIAG", m.soft_iron[(0, 2)])
        );
    }
}
