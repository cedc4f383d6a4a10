//! The end of a verification capture: the check and its result file.

use crate::calib::verify::verify;
use crate::gui::state::errors::SaveError;
use crate::gui::state::session::Session;
use crate::io::magverify;
use crate::io::report::verification::{self};

impl Session {
    /// The capture is complete: run the checks and save them beside the calibration.
    pub fn finish_verify(&mut self) {
        // A verification capture is minutes long: read back here when it outgrew memory.
        let all = match self.samples.all() {
            Ok(all) => all.into_owned(),
            Err(e) => {
                self.error = Some(format!("the verification could not read its capture: {e}"));
                return;
            }
        };
        let (samples, segments, plan) = (&all, &self.tracker.captured, &self.plan);
        let Some(v) = &mut self.verify else { return };
        let mut result = verify(samples, segments, plan, &v.correction, &v.tolerances);
        // The magnetometer's block, as `memscal verify` checks it; not on the unit's own output,
        // whose field the unit may already correct (checking it again would correct it twice).
        let mut said = Vec::new();
        if let (Some(file), false) = (&v.file, v.on_unit) {
            let (checks, left_out) = magverify::checks(samples, file, plan, &v.tolerances);
            result.checks.extend(checks);
            said = left_out;
        }
        let path = v.saved_to();
        let text = verification::to_json(&result, &v.binding);
        let saved = crate::io::files::write_bytes(&path, text.as_bytes())
            .map_err(|source| SaveError {
                path: path.clone(),
                source,
            })
            .map(|_| path);
        let line = match &saved {
            // The verdict's first word: the page shows it whole (twice would be one too many).
            Ok(p) => format!(
                "verification {}: saved to {}",
                result
                    .verdict()
                    .split([':', ' '])
                    .next()
                    .unwrap_or_default(),
                p.display()
            ),
            Err(e) => format!("verification result not saved: {e}"),
        };
        v.result = Some(result);
        v.saved = Some(saved);
        for s in said {
            self.say(format!("magnetometer: {s}"));
        }
        self.say(line);
    }
}
