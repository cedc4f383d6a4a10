//! ArduPilot's and PX4's calibration parameters, instance by instance, and the values a
//! reduced calibration gives them (docs/device.md has the sources).
//!
//! Both correct `corrected = (raw − offset) ⊙ scale` for the accelerometer and `raw − offset`
//! for the gyroscope, in the sensor's frame before the board's rotation: ArduPilot's
//! `AP_InertialSensor_Backend::_rotate_and_correct_accel`, PX4's
//! `calibration::Accelerometer::Correct` (`src/lib/sensor_calibration`).

use super::engine::{ParamSpec, WritePlan};
use super::{DeviceError, Firmware, ParamDevice};
use crate::calib::device::Reduced;

/// memscal's own sanity limit on a gyroscope offset where the firmware documents none, rad/s (30 °/s).
pub const GYRO_OFFSET_LIMIT: f64 = 30.0 * std::f64::consts::PI / 180.0;

const AXES: [char; 3] = ['X', 'Y', 'Z'];

/// ArduPilot's name suffix of IMU instance `n` (0 → "", 1 → "2", 2 → "3").
fn ap_suffix(n: u8) -> String {
    if n == 0 {
        String::new()
    } else {
        (n + 1).to_string()
    }
}

/// ArduPilot: the accelerometer offset, scale and gyroscope offset names of instance `n`
/// (`INS_ACCOFFS_X`, `INS_ACC2SCAL_Y`, `INS_GYR3OFFS_Z`), and its two ID parameters.
pub fn ardupilot_names(n: u8) -> ([String; 3], [String; 3], [String; 3], [String; 2]) {
    let s = ap_suffix(n);
    (
        AXES.map(|a| format!("INS_ACC{s}OFFS_{a}")),
        AXES.map(|a| format!("INS_ACC{s}SCAL_{a}")),
        AXES.map(|a| format!("INS_GYR{s}OFFS_{a}")),
        [format!("INS_ACC{s}_ID"), format!("INS_GYR{s}_ID")],
    )
}

/// ArduPilot's "gyro calibration at startup" switch: 0 never, 1 at every boot (which would
/// replace the offsets written).
pub const AP_GYR_CAL: &str = "INS_GYR_CAL";

/// PX4: the names of calibration slot `k` (`CAL_ACC0_XOFF`, `CAL_ACC0_XSCALE`, `CAL_GYRO0_XOFF`).
pub fn px4_names(acc: u8, gyro: u8) -> ([String; 3], [String; 3], [String; 3]) {
    (
        AXES.map(|a| format!("CAL_ACC{acc}_{a}OFF")),
        AXES.map(|a| format!("CAL_ACC{acc}_{a}SCALE")),
        AXES.map(|a| format!("CAL_GYRO{gyro}_{a}OFF")),
    )
}

/// PX4 has this many calibration slots per sensor kind (`MAX_SENSOR_COUNT`).
pub const PX4_SLOTS: u8 = 4;

fn triple(
    names: &[String; 3],
    values: [f64; 3],
    (lo, hi): (f64, f64),
    what: &str,
    limit_source: &str,
) -> Vec<ParamSpec> {
    names
        .iter()
        .zip(values)
        .zip(AXES)
        .map(|((n, v), a)| ParamSpec {
            name: n.clone(),
            value: v,
            lo,
            hi,
            what: format!("{what} {}", a.to_ascii_lowercase()),
            limit_source: limit_source.to_string(),
        })
        .collect()
}

/// ArduPilot's write of IMU instance `n`: offsets, scales, gyro offsets, `INS_GYR_CAL` = 0; the
/// two IDs read and never written.
pub fn ardupilot_plan(n: u8, accel: &Reduced, gyro: &Reduced) -> Result<WritePlan, DeviceError> {
    if n > 2 {
        return Err(DeviceError::Instance(n, 2));
    }
    let (ao, asc, go, ids) = ardupilot_names(n);
    let doc = "ArduPilot's @Range";
    let mut writes = triple(
        &ao,
        accel.offset.into(),
        (-3.5, 3.5),
        "accelerometer offset (m/s²)",
        doc,
    );
    writes.extend(triple(
        &asc,
        accel.scale.into(),
        (0.8, 1.2),
        "accelerometer scale",
        doc,
    ));
    writes.extend(triple(
        &go,
        gyro.offset.into(),
        (-GYRO_OFFSET_LIMIT, GYRO_OFFSET_LIMIT),
        "gyroscope offset (rad/s)",
        "memscal's sanity limit (30 °/s; ArduPilot documents none)",
    ));
    writes.push(ParamSpec {
        name: AP_GYR_CAL.into(),
        value: 0.0,
        lo: 0.0,
        hi: 1.0,
        what: "gyro calibration at boot: 0 (never), or the board replaces the gyro offsets at every start".into(),
        limit_source: "ArduPilot's @Values 0:Never, 1:Start-up only".into(),
    });
    Ok(WritePlan {
        firmware: Firmware::Ardupilot,
        instance: n,
        slots: format!("IMU {n} (INS_ACC{s}*, INS_GYR{s}*)", s = ap_suffix(n)),
        writes,
        ids: ids.to_vec(),
    })
}

/// PX4: the calibration slots whose `CAL_ACCk_ID`/`CAL_GYROk_ID` hold the unit's device IDs —
/// the IDs given, else the `n`th non-zero ID in slot order — read from the board.
pub fn px4_slots(
    dev: &mut dyn ParamDevice,
    n: u8,
    accel_id: Option<i64>,
    gyro_id: Option<i64>,
) -> Result<(u8, u8, Vec<String>), DeviceError> {
    let mut chosen = [0u8; 2];
    let mut id_names = Vec::new();
    for (k, (kind, want)) in [("CAL_ACC", accel_id), ("CAL_GYRO", gyro_id)]
        .into_iter()
        .enumerate()
    {
        let mut found: Vec<(u8, i64, String)> = Vec::new();
        let mut hit = None;
        for slot in 0..PX4_SLOTS {
            let name = format!("{kind}{slot}_ID");
            // Asked until answered (a lossy link loses replies); a slot the board does not
            // have is never answered, which ends the search. The slots after the unit's are
            // not asked for.
            let Some(v) = dev.probe(&name)? else { break };
            let id = v.round() as i64;
            found.push((slot, id, name));
            let nonzero = found.iter().filter(|(_, v, _)| *v != 0).count();
            let is_it = match want {
                Some(w) => id == w,
                None => id != 0 && nonzero == n as usize + 1,
            };
            if is_it {
                hit = Some(slot);
                break;
            }
        }
        let Some(slot) = hit else {
            let list: Vec<String> = found
                .iter()
                .map(|(_, v, name)| format!("{name} = {v}"))
                .collect();
            let wanted = match want {
                Some(w) => format!("ID {w}"),
                None => format!(
                    "sensor {n}, the {} non-zero ID",
                    super::ordinal(n as usize + 1)
                ),
            };
            return Err(DeviceError::NoSlot {
                kind: kind.into(),
                found: format!("{wanted} not among {}", list.join(", ")),
            });
        };
        id_names.extend(found.into_iter().map(|(_, _, name)| name));
        chosen[k] = slot;
    }
    Ok((chosen[0], chosen[1], id_names))
}

/// PX4's write to slots `acc`/`gyro`: offsets and scales; every ID read and never written.
pub fn px4_plan(
    (acc, gyro_slot): (u8, u8),
    ids: Vec<String>,
    instance: u8,
    accel: &Reduced,
    gyro: &Reduced,
) -> WritePlan {
    let (ao, asc, go) = px4_names(acc, gyro_slot);
    let src = "memscal's sanity limit (PX4's module.yaml allows 0.1 to 3.0)";
    let mut writes = triple(
        &ao,
        accel.offset.into(),
        (-4.903325, 4.903325),
        "accelerometer offset (m/s²)",
        src,
    );
    writes.extend(triple(
        &asc,
        accel.scale.into(),
        (0.8, 1.2),
        "accelerometer scale",
        src,
    ));
    writes.extend(triple(
        &go,
        gyro.offset.into(),
        (-GYRO_OFFSET_LIMIT, GYRO_OFFSET_LIMIT),
        "gyroscope offset (rad/s)",
        src,
    ));
    WritePlan {
        firmware: Firmware::Px4,
        instance,
        slots: format!("CAL_ACC{acc}_*, CAL_GYRO{gyro_slot}_*"),
        writes,
        ids,
    }
}

/// The reduced calibration a flight stack holds now, from its parameters' values.
pub fn held(
    names: &([String; 3], [String; 3], [String; 3]),
    dev: &mut dyn ParamDevice,
) -> Result<(Reduced, Reduced), DeviceError> {
    let mut read3 = |n: &[String; 3]| -> Result<[f64; 3], DeviceError> {
        Ok([dev.read(&n[0])?, dev.read(&n[1])?, dev.read(&n[2])?])
    };
    let accel = Reduced {
        offset: read3(&names.0)?.into(),
        scale: read3(&names.1)?.into(),
    };
    let gyro = Reduced {
        offset: read3(&names.2)?.into(),
        scale: nalgebra::Vector3::repeat(1.0),
    };
    Ok((accel, gyro))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_follow_each_stack() {
        let (ao, asc, go, ids) = ardupilot_names(0);
        assert_eq!(ao[0], "INS_ACCOFFS_X");
        assert_eq!(asc[2], "INS_ACCSCAL_Z");
        assert_eq!(go[1], "INS_GYROFFS_Y");
        assert_eq!(ids, ["INS_ACC_ID".to_string(), "INS_GYR_ID".to_string()]);
        let (ao, asc, go, ids) = ardupilot_names(1);
        assert_eq!(ao[0], "INS_ACC2OFFS_X");
        assert_eq!(asc[0], "INS_ACC2SCAL_X");
        assert_eq!(go[2], "INS_GYR2OFFS_Z");
        assert_eq!(ids[1], "INS_GYR2_ID");
        let (ao, asc, go) = px4_names(1, 0);
        assert_eq!(
            (ao[0].as_str(), asc[1].as_str(), go[2].as_str()),
            ("CAL_ACC1_XOFF", "CAL_ACC1_YSCALE", "CAL_GYRO0_ZOFF")
        );
        assert!(ardupilot_plan(3, &Reduced::identity(), &Reduced::identity()).is_err());
    }
}
