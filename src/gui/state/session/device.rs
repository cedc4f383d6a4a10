//! Export's write of the calibration into the unit and the check of what the unit then does.

use crate::calib::core::correction::Correction;
use crate::calib::core::model::TriadCalibration;
use crate::calib::device::Reduced;
use crate::gui::state::device::{self, DeviceStage, Failed};
use crate::gui::state::held::{Held, HeldChoice, HeldSource};
use crate::gui::state::session::Session;
use crate::io::device::{session, Firmware, ParamDevice, Patience};

impl Session {
    /// The unit's calibration storage: memscal's command set on the simulated unit; `None` for
    /// a port (the reader holds it: `memscal device write` writes it).
    fn device_link(&self) -> Option<Box<dyn ParamDevice>> {
        let link = self.source.as_ref()?.firmware()?;
        session::open(Firmware::Memscal, Box::new(link), Patience::default()).ok()
    }

    /// Whether the unit can take the calibration from the wizard (it speaks memscal's command
    /// set).
    pub fn can_write_device(&self) -> bool {
        self.source.as_ref().is_some_and(|s| s.firmware().is_some())
    }

    /// What writing the exported calibration into the unit would do, read from the unit.
    pub fn device_preview(&mut self) {
        let Some(cal) = self.exported.first().cloned() else {
            self.error =
                Some("write the files first: the unit takes the exported calibration".into());
            return;
        };
        let Some(mut dev) = self.device_link() else {
            self.error = Some("this unit does not speak memscal's command set here: write it with `memscal device write CAL.json --port P --firmware F`".into());
            return;
        };
        self.device = Some(
            match device::preview(
                dev.as_mut(),
                Firmware::Memscal,
                std::path::Path::new(&cal),
                self.on_top(),
            ) {
                Ok(p) => DeviceStage::Preview(Box::new(p)),
                Err(e) => DeviceStage::Failed(Failed {
                    cause: e.to_string(),
                    rows: Vec::new(),
                }),
            },
        );
    }

    /// Write the previewed values (backup first, each echoed and read back).
    pub fn device_write(&mut self) {
        let Some(DeviceStage::Preview(p)) = &self.device else {
            return;
        };
        let p = p.clone();
        let stage = match self.device_link() {
            Some(mut dev) => device::write(dev.as_mut(), &p),
            None => DeviceStage::Failed(Failed {
                cause: "the unit is gone: nothing written".into(),
                rows: Vec::new(),
            }),
        };
        let line = match &stage {
            DeviceStage::Written(w) => format!(
                "written into the unit: {} values, each read back; its values before are in {}",
                w.rows.len(),
                w.backup.display()
            ),
            DeviceStage::Failed(f) => format!("not written into the unit: {}", f.cause),
            DeviceStage::Preview(_) => String::new(),
        };
        self.say(line);
        self.device = Some(stage);
    }

    /// Before a calibration capture: what the unit holds now, read over memscal's command set
    /// (false when the unit cannot be read here). A correction that does something is asked
    /// about before anything is captured.
    pub fn read_unit_held(&mut self) -> bool {
        self.held = None;
        self.held_choice = None;
        let Some(mut dev) = self.device_link() else {
            return false;
        };
        match session::read_held(dev.as_mut(), &device::options(Firmware::Memscal)) {
            Ok(h) => self.held = Held::read(h.correction),
            Err(e) => self.say(format!(
                "what the unit holds could not be read ({e}): if a calibration was written into \
                 it, reset it before calibrating"
            )),
        }
        true
    }

    /// The correction the unit applies now, read over memscal's command set (`None` when the
    /// unit cannot be read here).
    pub fn unit_correction(&self) -> Option<Result<Correction, crate::io::device::DeviceError>> {
        let mut dev = self.device_link()?;
        Some(
            session::read_held(dev.as_mut(), &device::options(Firmware::Memscal))
                .map(|h| h.correction),
        )
    }

    /// Whether the capture waits for the technician's word on what the unit holds.
    pub fn held_pending(&self) -> bool {
        self.held.is_some() && self.held_choice.is_none() && !self.verifying()
    }

    /// The correction the unit applied while it was calibrated on top of it.
    pub fn on_top(&self) -> Option<&Correction> {
        match self.held_choice {
            Some(HeldChoice::OnTop) => self.held.as_ref()?.correction.as_ref(),
            _ => None,
        }
    }

    /// Calibrate on top of what the unit holds.
    pub fn calibrate_on_top(&mut self) {
        if self.held.is_none() {
            return;
        }
        self.held_choice = Some(HeldChoice::OnTop);
        self.say(
            "calibrating on top of the unit's correction: Write to the unit will write the two \
             combined"
                .into(),
        );
    }

    /// Reset the unit's correction (memscal's firmware: its values saved first in `backup`),
    /// then start the capture again on its raw output. A unit the wizard cannot write is reset
    /// by the technician, whose word this is.
    pub fn reset_unit(&mut self, backup: &std::path::Path) {
        let Some(held) = &self.held else { return };
        if held.source != HeldSource::Unit {
            self.held = None;
            self.held_choice = Some(HeldChoice::Reset);
            self.say(
                "the unit's correction reset by the technician: the capture is of its raw output"
                    .into(),
            );
            return;
        }
        let identity = TriadCalibration::identity();
        let target = session::Target {
            accel: Reduced::identity(),
            gyro: Reduced::identity(),
            full: Correction::new(identity, identity),
            mag: None,
        };
        let written = self
            .device_link()
            .ok_or_else(|| "the unit is gone".to_string())
            .and_then(|mut dev| {
                let plan =
                    session::plan(dev.as_mut(), &device::options(Firmware::Memscal), &target)
                        .map_err(|e| e.to_string())?;
                if let Some(dir) = backup.parent() {
                    let _ = std::fs::create_dir_all(dir);
                }
                session::write_with_backup(dev.as_mut(), &plan, backup, &mut |_| {})
                    .map_err(|e| e.to_string())
            });
        match written {
            Ok(_) => {
                self.held = None;
                self.held_choice = Some(HeldChoice::Reset);
                let plan = self.plan.clone();
                self.restart_capture(plan);
                self.say(format!(
                    "the unit's correction is reset (its values before are in {}): the capture \
                     is of its raw output",
                    backup.display()
                ));
            }
            Err(e) => {
                self.error = Some(format!(
                    "the unit's correction was not reset ({e}): nothing captured yet; calibrate \
                     on top of it, or reset it with memscal device restore"
                ))
            }
        }
    }
}
