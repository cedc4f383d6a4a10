//! A unit's calibration storage end to end, for the command line and the wizard alike: open it
//! by firmware, plan what to write for a calibration, read what it holds, and write with the
//! backup saved first (through `io::files`) and a progress callback.

use super::compass::{self, MagTarget};
use super::engine::{self, Backup, Held, ParamSpec, Progress, Row, WriteFailed, WritePlan};
use super::flightstack;
use super::link::Link;
use super::mavparam::MavParams;
use super::memscal_cmd::out_of_range;
use super::memscal_fw::{param_name, MemscalFw};
use super::witmotion::{counts_per_si, offsets_in_counts, WitModule, OFFSET_REGISTERS};
use super::{DeviceError, Firmware, ParamDevice, Patience};
use crate::calib::core::correction::Correction;
use crate::calib::core::model::{Params, Triad, TriadCalibration};
use crate::calib::device::Reduced;
use crate::io::decode::witmotion::WitConfig;
use nalgebra::Vector3;
use std::path::{Path, PathBuf};

/// Which unit and which of its IMUs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// The unit's firmware.
    pub firmware: Firmware,
    /// `--imu N`: ArduPilot's instance, PX4's Nth sensor (0 for the others).
    pub instance: u8,
    /// The compass instance (ArduPilot's `COMPASS_OFS{n}`, PX4's Nth non-zero `CAL_MAGk_ID`).
    pub compass: u8,
    /// PX4: the accelerometer's device ID, when given (else the Nth non-zero `CAL_ACCk_ID`).
    pub accel_id: Option<i64>,
    /// PX4: the gyroscope's device ID, when given.
    pub gyro_id: Option<i64>,
    /// Reply timeouts and retries.
    pub patience: Patience,
}

/// What is to be written: the reduced model for a flight stack or a module, the full one for
/// memscal's firmware.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    /// The accelerometer's reduced correction.
    pub accel: Reduced,
    /// The gyroscope's reduced correction (scale 1).
    pub gyro: Reduced,
    /// The full correction (memscal's firmware takes it whole).
    pub full: Correction,
    /// The magnetometer a flight stack takes, when the calibration has one.
    pub mag: Option<MagTarget>,
}

/// Open the unit's storage on `link` (MAVLink: its heartbeat and encoding; memscal: `MC INFO`).
pub fn open(
    firmware: Firmware,
    link: Box<dyn Link>,
    patience: Patience,
) -> Result<Box<dyn ParamDevice>, DeviceError> {
    Ok(match firmware {
        Firmware::Ardupilot | Firmware::Px4 => {
            Box::new(MavParams::connect(link, firmware, patience)?)
        }
        Firmware::Witmotion => Box::new(WitModule::new(link, patience)),
        Firmware::Memscal => Box::new(MemscalFw::connect(link, patience)?),
    })
}

/// What writing `target` to this unit is, parameter by parameter (PX4's slots read first).
pub fn plan(
    dev: &mut dyn ParamDevice,
    opts: &Options,
    target: &Target,
) -> Result<WritePlan, DeviceError> {
    match opts.firmware {
        Firmware::Ardupilot => {
            let mut p = flightstack::ardupilot_plan(opts.instance, &target.accel, &target.gyro)?;
            with_compass(dev, opts, target.mag.as_ref(), &mut p)?;
            Ok(p)
        }
        Firmware::Px4 => {
            let (a, g, ids) =
                flightstack::px4_slots(dev, opts.instance, opts.accel_id, opts.gyro_id)?;
            let mut p =
                flightstack::px4_plan((a, g), ids, opts.instance, &target.accel, &target.gyro);
            with_compass(dev, opts, target.mag.as_ref(), &mut p)?;
            Ok(p)
        }
        Firmware::Witmotion => {
            if opts.instance != 0 {
                return Err(DeviceError::Instance(opts.instance, 0));
            }
            let counts = offsets_in_counts(&target.accel, &target.gyro, &WitConfig::default());
            Ok(witmotion_plan(counts))
        }
        Firmware::Memscal => {
            if opts.instance != 0 {
                return Err(DeviceError::Instance(opts.instance, 0));
            }
            Ok(memscal_plan(&target.full))
        }
    }
}

/// A flight stack's compass values added to `plan` when the board has the compass; when it has
/// not, the plan's slots say so and nothing of the magnetometer is written.
fn with_compass(
    dev: &mut dyn ParamDevice,
    opts: &Options,
    mag: Option<&MagTarget>,
    plan: &mut WritePlan,
) -> Result<(), DeviceError> {
    let Some(m) = mag else { return Ok(()) };
    let n = opts.compass;
    let found = match opts.firmware {
        Firmware::Ardupilot => {
            let (writes, id) = compass::ardupilot(n, m);
            dev.probe(&writes[0].name)?.map(|_| (writes, vec![id]))
        }
        Firmware::Px4 => compass::px4_slot(dev, n)?.map(|(k, ids)| (compass::px4(k, m), ids)),
        _ => None,
    };
    match found {
        Some((writes, ids)) => {
            plan.slots += &format!(
                ", compass {n} (its {:.2}° turn against the accelerometer left out)",
                m.left_out_deg
            );
            plan.writes.extend(writes);
            plan.ids.extend(ids);
        }
        None => plan.slots += &format!(", not compass {n}: the board has none to write"),
    }
    Ok(())
}

/// WitMotion's write: the six offset registers, in counts, each within its 16 bits.
pub fn witmotion_plan(counts: [f64; 6]) -> WritePlan {
    let writes = OFFSET_REGISTERS
        .iter()
        .zip(counts)
        .map(|((name, reg), v)| ParamSpec {
            name: name.to_string(),
            // Whole counts: what the register holds.
            value: v.round(),
            lo: i16::MIN as f64,
            hi: i16::MAX as f64,
            what: format!("register 0x{reg:02X}, counts"),
            limit_source: "the register's 16 bits".into(),
        })
        .collect();
    WritePlan {
        firmware: Firmware::Witmotion,
        instance: 0,
        slots: "AXOFFSET … GZOFFSET".into(),
        writes,
        ids: Vec::new(),
    }
}

/// memscal firmware's write: both triads' 12 parameters, each within the command set's limits.
pub fn memscal_plan(full: &Correction) -> WritePlan {
    let mut writes = Vec::new();
    for (t, cal) in [
        (Triad::Accelerometer, full.accel),
        (Triad::Gyroscope, full.gyro),
    ] {
        let p = cal.params();
        let mut arr = [0.0; 12];
        arr.copy_from_slice(p.as_slice());
        let bad = out_of_range(&arr);
        for i in 0..12 {
            let (lo, hi) = match i {
                0..=2 => (0.5, 2.0),
                3..=8 => (-0.4999, 0.4999),
                _ => (-999.9999, 999.9999),
            };
            writes.push(ParamSpec {
                name: param_name(t, i),
                value: arr[i],
                lo,
                hi,
                what: format!("{} {}", t.name(), crate::calib::core::model::PARAM_NAMES[i]),
                limit_source: if bad == Some(i) {
                    "the command set's limits (the unit would answer MC ERR range)".into()
                } else {
                    "the command set's limits".into()
                },
            });
        }
    }
    WritePlan {
        firmware: Firmware::Memscal,
        instance: 0,
        slots: "both triads, 12 parameters each".into(),
        writes,
        ids: Vec::new(),
    }
}

/// What a unit holds now: its correction in the file's form, each value read, its IDs.
#[derive(Clone, Debug, PartialEq)]
pub struct HeldCalibration {
    /// The correction the unit applies (the reduced model's in the full form).
    pub correction: Correction,
    /// Every calibration value read, in the firmware's units.
    pub values: Vec<Held>,
    /// The device IDs read.
    pub ids: Vec<Held>,
    /// The slots, in words.
    pub slots: String,
}

/// Read the calibration the unit holds now.
pub fn read_held(
    dev: &mut dyn ParamDevice,
    opts: &Options,
) -> Result<HeldCalibration, DeviceError> {
    let identity = Target {
        accel: Reduced::identity(),
        gyro: Reduced::identity(),
        full: Correction::new(TriadCalibration::identity(), TriadCalibration::identity()),
        mag: None,
    };
    let p = plan(dev, opts, &identity)?;
    let backup = engine::read_backup(dev, &p, &mut |_| {})?;
    let v: Vec<f64> = backup.params.iter().map(|h| h.value).collect();
    let v3 = |k: usize| Vector3::new(v[k], v[k + 1], v[k + 2]);
    let correction = match opts.firmware {
        Firmware::Ardupilot | Firmware::Px4 => {
            let accel = Reduced {
                offset: v3(0),
                scale: v3(3),
            };
            let gyro = Reduced {
                offset: v3(6),
                scale: Vector3::repeat(1.0),
            };
            Correction::new(accel.as_triad(), gyro.as_triad())
        }
        Firmware::Witmotion => {
            let (a, g) = counts_per_si(&WitConfig::default());
            let r = |o: Vector3<f64>| Reduced {
                offset: o,
                scale: Vector3::repeat(1.0),
            };
            Correction::new(r(v3(0) / a).as_triad(), r(v3(3) / g).as_triad())
        }
        Firmware::Memscal => {
            let t =
                |k: usize| TriadCalibration::from_params(&Params::from_column_slice(&v[k..k + 12]));
            Correction::new(t(0), t(12))
        }
    };
    Ok(HeldCalibration {
        correction,
        values: backup.params,
        ids: backup.ids,
        slots: p.slots,
    })
}

/// `target` as fitted on what the unit outputs while it applies `held` (a flight controller's
/// SCALED_IMU, a WitMotion module's output): the one correction that does both, from the raw
/// reading. The reduced forms compose exactly (offsets and per-axis scales stay that), the full
/// one as matrices: `T = T_f T_h`, `c = T_f c_h + c_f`.
pub fn compose(target: &Target, held: &Correction) -> Target {
    let reduced = |f: &Reduced, h: &TriadCalibration| {
        let h = Reduced::from_triad(h);
        Reduced {
            offset: h.offset + f.offset.component_div(&h.scale),
            scale: h.scale.component_mul(&f.scale),
        }
    };
    let full = |f: &TriadCalibration, h: &TriadCalibration| TriadCalibration {
        corrected_from_raw: f.corrected_from_raw * h.corrected_from_raw,
        offset: f.corrected_from_raw * h.offset + f.offset,
    };
    Target {
        accel: reduced(&target.accel, &held.accel),
        gyro: reduced(&target.gyro, &held.gyro),
        full: Correction::new(
            full(&target.full.accel, &held.accel),
            full(&target.full.gyro, &held.gyro),
        ),
        // A magnetometer fitted on a corrected output does not compose into a symmetric soft
        // iron: `--on-top` leaves it out (cmd::device says so).
        mag: None,
    }
}

/// Why a write session stopped.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// Talking to the unit failed before anything was written.
    #[error("{0}")]
    Device(#[from] DeviceError),
    /// The backup file could not be written: nothing was written to the unit.
    #[error("writing the backup {}: {source}: nothing was written to the unit", .path.display())]
    Backup {
        /// The backup file.
        path: PathBuf,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// A backup's device IDs are not the unit's: it was read from another board or slot.
    #[error("the backup is of another unit or slot: {0}; nothing was written")]
    OtherUnit(String),
    /// The write stopped half-way (what was changed has been put back where it could be).
    #[error("the write stopped: {0}")]
    Write(#[from] WriteFailed),
}

/// A write done: the backup, and where each parameter stands.
#[derive(Clone, Debug)]
pub struct Written {
    /// What the unit held before.
    pub backup: Backup,
    /// Where the backup was saved.
    pub backup_path: PathBuf,
    /// Each parameter: before, asked, state.
    pub rows: Vec<Row>,
}

/// Read the backup, save it to `backup_path` (before anything is written), then write `plan`.
pub fn write_with_backup(
    dev: &mut dyn ParamDevice,
    plan: &WritePlan,
    backup_path: &Path,
    progress: &mut dyn FnMut(Progress),
) -> Result<Written, SessionError> {
    let backup = engine::read_backup(dev, plan, progress)?;
    write_backup_then(dev, plan, backup, backup_path, progress)
}

/// Save `backup` (read from the unit for `plan`) to `backup_path`, then write `plan`: nothing
/// is sent when the backup cannot be saved.
pub fn write_backup_then(
    dev: &mut dyn ParamDevice,
    plan: &WritePlan,
    backup: Backup,
    backup_path: &Path,
    progress: &mut dyn FnMut(Progress),
) -> Result<Written, SessionError> {
    let text = serde_json::to_string_pretty(&backup).map_err(|e| SessionError::Backup {
        path: backup_path.to_path_buf(),
        source: std::io::Error::other(e),
    })?;
    crate::io::files::write_bytes(backup_path, format!("{text}\n").as_bytes()).map_err(
        |source| SessionError::Backup {
            path: backup_path.to_path_buf(),
            source,
        },
    )?;
    let rows = engine::write(dev, plan, &backup, progress)?;
    Ok(Written {
        backup,
        backup_path: backup_path.to_path_buf(),
        rows,
    })
}

/// Put a backup back through `plan` (its [`super::restore::checked_plan`]): its IDs and the
/// unit's identity compared with the unit's before anything is written, then its values
/// written, echoed and read back.
pub fn restore(
    dev: &mut dyn ParamDevice,
    plan: &WritePlan,
    backup: &Backup,
    progress: &mut dyn FnMut(Progress),
) -> Result<Vec<Row>, SessionError> {
    let now = engine::read_backup(dev, plan, progress)?;
    let mut differ: Vec<String> = backup
        .ids
        .iter()
        .filter_map(|b| {
            let n = now.ids.iter().find(|n| n.name == b.name)?;
            (n.value != b.value).then(|| {
                format!(
                    "{} is {} on the unit, {} in the backup",
                    n.name, n.value, b.value
                )
            })
        })
        .collect();
    if let (Some(want), Some(got)) = (&backup.unit, &now.unit) {
        if want != got {
            differ.push(format!("the unit is {got}, the backup is of {want}"));
        }
    }
    if !differ.is_empty() {
        return Err(SessionError::OtherUnit(differ.join("; ")));
    }
    Ok(engine::write(dev, plan, &now, progress)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_composed_target_corrects_the_raw_reading_as_both_in_turn() {
        let t = crate::calib::sim::Truth::random(5);
        let h = crate::calib::sim::Truth::random(6);
        let held = Correction::new(
            Reduced::from_triad(&h.accel).as_triad(),
            Reduced::from_triad(&h.gyro).as_triad(),
        );
        let target = Target {
            accel: Reduced::from_triad(&t.accel),
            gyro: Reduced::from_triad(&t.gyro),
            full: Correction::new(t.accel, t.gyro),
            mag: None,
        };
        let c = compose(&target, &held);
        let full_held = Correction::new(h.accel, h.gyro);
        let cf = compose(&target, &full_held);
        for u in [Vector3::new(9.7, -0.3, 0.2), Vector3::new(-1.0, 4.0, -8.9)] {
            let twice = target.accel.apply(&held.accel.apply(&u));
            assert!((c.accel.apply(&u) - twice).amax() < 1e-12, "{twice}");
            let g = target.gyro.apply(&held.gyro.apply(&u));
            assert!((c.gyro.apply(&u) - g).amax() < 1e-12);
            let f = target.full.accel.apply(&h.accel.apply(&u));
            assert!((cf.full.accel.apply(&u) - f).amax() < 1e-12);
        }
    }
    use crate::io::device::memscal_cmd::Unit;
    use crate::io::device::memscal_fw::UnitLink;
    use std::sync::{Arc, Mutex};

    #[test]
    fn the_full_model_goes_into_memscal_firmware_and_comes_back() {
        let unit = Arc::new(Mutex::new(Unit::new("S1")));
        let opts = Options {
            firmware: Firmware::Memscal,
            instance: 0,
            compass: 0,
            accel_id: None,
            gyro_id: None,
            patience: Patience::default(),
        };
        let mut dev = open(
            Firmware::Memscal,
            Box::new(UnitLink::new(unit.clone())),
            opts.patience,
        )
        .unwrap();
        let truth = crate::calib::sim::Truth::random(3);
        let full = Correction::new(truth.accel, truth.gyro);
        let target = Target {
            accel: Reduced::identity(),
            gyro: Reduced::identity(),
            full,
            mag: None,
        };
        let p = plan(dev.as_mut(), &opts, &target).unwrap();
        assert!(engine::refusals(&p).is_empty());
        let dir = tempfile::tempdir().unwrap();
        let w =
            write_with_backup(dev.as_mut(), &p, &dir.path().join("b.json"), &mut |_| {}).unwrap();
        assert_eq!(w.rows.len(), 24);
        let held = read_held(dev.as_mut(), &opts).unwrap();
        assert!((held.correction.accel.params() - full.accel.params()).amax() < 1e-15);
        // Saved: a restart keeps it.
        unit.lock().unwrap().restart();
        assert!(
            (unit.lock().unwrap().correction().gyro.params() - full.gyro.params()).amax() < 1e-15
        );
        // The write's own plan with the backup's values: what a restore writes.
        let mut rp = p.clone();
        for (spec, held) in rp.writes.iter_mut().zip(&w.backup.params) {
            spec.value = held.value;
        }
        restore(dev.as_mut(), &rp, &w.backup, &mut |_| {}).unwrap();
        assert_eq!(
            unit.lock().unwrap().correction().accel,
            TriadCalibration::identity()
        );
    }
}
