//! Export's write of the calibration into the unit and the check of what the unit then does.

use crate::gui::state::device::{self, DeviceStage, Failed};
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
            match device::preview(dev.as_mut(), Firmware::Memscal, std::path::Path::new(&cal)) {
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
}
