//! The Export step's write of the calibration into the unit, with no egui: what the
//! unit can hold of the calibration and what leaving the rest out costs, the values it holds
//! now beside those to be written, and the write's outcome parameter by parameter. The write
//! itself is `io::device::session`'s, the one `memscal device write` goes through.

use crate::calib::device::mapping::{map, Mapping};
use crate::calib::device::Holds;
use crate::calib::plan::STANDARD_GRAVITY;
use crate::io::device::engine::{self, Row, State};
use crate::io::device::session::{self, Target};
use crate::io::device::{DeviceError, Firmware, ParamDevice, Patience};
use std::path::{Path, PathBuf};

/// Where the wizard's write into the unit stands.
#[derive(Clone, Debug)]
pub enum DeviceStage {
    /// What would be written, waiting for the technician's word.
    Preview(Box<Preview>),
    /// Written, stored and read back.
    Written(Written),
    /// Refused before anything was written, or stopped (with what each parameter is now).
    Failed(Failed),
}

/// What a write would do, shown before anything is sent.
#[derive(Clone, Debug)]
pub struct Preview {
    /// The calibration file it comes from.
    pub calibration: PathBuf,
    /// The unit's firmware.
    pub firmware: Firmware,
    /// The mapping in words: the formula, what is left out and its worst cost.
    pub lines: Vec<String>,
    /// Each value: its name, what the unit holds now, what would be written.
    pub values: Vec<(String, f64, f64)>,
    /// Values outside what the firmware takes, named (the write is then refused).
    pub refused: Vec<String>,
    /// What is written.
    pub target: Target,
}

/// A write that went through.
#[derive(Clone, Debug)]
pub struct Written {
    /// Each parameter: before, written, its state.
    pub rows: Vec<Row>,
    /// Where the values found before were saved.
    pub backup: PathBuf,
}

/// A write that did not go through.
#[derive(Clone, Debug)]
pub struct Failed {
    /// Why, in words.
    pub cause: String,
    /// Each parameter's state where the write had started (empty when nothing was written).
    pub rows: Vec<Row>,
}

/// Why there is nothing to preview.
#[derive(Debug, thiserror::Error)]
pub enum PreviewError {
    /// The calibration file could not be read.
    #[error(transparent)]
    Load(#[from] crate::io::formats::load::LoadFileError),
    /// An imucal file: no plan to judge the mapping on.
    #[error("{}: an imucal file has no plan to judge the mapping on: export it from memscal", .0.display())]
    NoPlan(PathBuf),
    /// Nothing the firmware holds follows from the calibration.
    #[error("the calibration's matrix is singular or its plan has no poses: nothing to map onto the unit")]
    Unmappable,
    /// The unit did not answer as its firmware should.
    #[error(transparent)]
    Device(#[from] DeviceError),
}

/// The preview of writing the calibration file `cal` into `dev`: its mapping for the firmware,
/// the values the unit holds now and those to be written, and any value it would refuse. With
/// `on_top` (the correction the unit applied while it was calibrated) the values written are
/// the two combined, so the unit's earlier correction is kept, not undone.
pub fn preview(
    dev: &mut dyn ParamDevice,
    firmware: Firmware,
    cal: &Path,
    on_top: Option<&crate::calib::core::correction::Correction>,
) -> Result<Preview, PreviewError> {
    let loaded = crate::io::formats::load::from_file(cal)?;
    let file = loaded
        .memscal
        .ok_or_else(|| PreviewError::NoPlan(cal.to_path_buf()))?;
    let m = map(&loaded.correction, &file.plan, firmware.holds(), None)
        .ok_or(PreviewError::Unmappable)?;
    let target = Target {
        accel: m.accel,
        gyro: m.gyro,
        full: loaded.correction,
        // memscal's command set (v1) has no magnetometer.
        mag: None,
    };
    let target = match on_top {
        Some(held) => session::compose(&target, held),
        None => target,
    };
    let opts = options(firmware);
    let plan = session::plan(dev, &opts, &target)?;
    let before = engine::read_backup(dev, &plan, &mut |_| {})?;
    let values = plan
        .writes
        .iter()
        .zip(&before.params)
        .map(|(w, h)| (w.name.clone(), h.value, w.value))
        .collect();
    let mut lines = mapping_lines(&m, firmware, file.magnetometer.is_some());
    if on_top.is_some() {
        lines.push(
            "calibrated on top of the correction the unit held: the values written are the two \
             combined, so what the unit corrected before stays corrected"
                .into(),
        );
    }
    Ok(Preview {
        calibration: cal.to_path_buf(),
        firmware,
        lines,
        values,
        refused: engine::refusals(&plan),
        target,
    })
}

/// Write what `p` previews into `dev`: the backup saved first beside the calibration, every
/// value echoed and read back; on a failure half-way, what was changed put back.
pub fn write(dev: &mut dyn ParamDevice, p: &Preview) -> DeviceStage {
    if !p.refused.is_empty() {
        return DeviceStage::Failed(Failed {
            cause: format!("refused, nothing written: {}", p.refused.join("; ")),
            rows: Vec::new(),
        });
    }
    let backup = crate::io::device::backup_path(&p.calibration, p.firmware, 0);
    let plan = match session::plan(dev, &options(p.firmware), &p.target) {
        Ok(plan) => plan,
        Err(e) => return failed(&e),
    };
    match session::write_with_backup(dev, &plan, &backup, &mut |_| {}) {
        Ok(w) => DeviceStage::Written(Written {
            rows: w.rows,
            backup,
        }),
        Err(session::SessionError::Write(f)) => DeviceStage::Failed(Failed {
            cause: f.cause.to_string(),
            rows: f.rows,
        }),
        Err(e) => DeviceStage::Failed(Failed {
            cause: e.to_string(),
            rows: Vec::new(),
        }),
    }
}

fn failed(e: &DeviceError) -> DeviceStage {
    DeviceStage::Failed(Failed {
        cause: e.to_string(),
        rows: Vec::new(),
    })
}

/// The unit's storage options for the wizard: the first IMU, no device IDs asked.
pub fn options(firmware: Firmware) -> session::Options {
    session::Options {
        firmware,
        instance: 0,
        compass: 0,
        accel_id: None,
        gyro_id: None,
        patience: Patience::default(),
    }
}

/// Whether every row was written and read back as asked.
pub fn all_read_back(rows: &[Row]) -> bool {
    !rows.is_empty() && rows.iter().all(|r| r.state == State::Written)
}

/// The mapping in words: the firmware's formula, then what each triad leaves out and its worst
/// error at the plan's poses (mg) and rates (°/s).
pub fn mapping_lines(m: &Mapping, firmware: Firmware, mag: bool) -> Vec<String> {
    let mut lines = triad_lines(m, firmware);
    if mag {
        // Only the flight stacks hold a compass calibration (`memscal device write`).
        lines.push("the magnetometer is not written: memscal's command set (version 1) holds the accelerometer and the gyroscope only".into());
    }
    lines
}

fn triad_lines(m: &Mapping, firmware: Firmware) -> Vec<String> {
    let (title, words) = (firmware.title(), firmware.mapping_words());
    let (ha, hg) = m.holds;
    if (ha, hg) == (Holds::Full, Holds::Full) {
        return vec![
            format!(
                "{title} holds the whole model: every scale, misalignment and offset of both \
                 sensors"
            ),
            "nothing left out: the unit corrects as the file does".into(),
        ];
    }
    let formula = format!("{title} holds part of the model: {words}");
    vec![
        formula,
        format!(
            "accelerometer, left out: {}: worst {:.2} mg at the plan's poses",
            ha.left_out(),
            m.accel_cost.worst / STANDARD_GRAVITY * 1000.0
        ),
        format!(
            "gyroscope, left out: {}: worst {:.3} °/s at {}",
            hg.left_out(),
            m.gyro_cost.worst.to_degrees(),
            if m.nominal_rates {
                "±100 °/s (the plan has no rate steps)"
            } else {
                "the plan's rates"
            }
        ),
    ]
}
