//! The free plan's fit started on its own thread.

use crate::calib::free::{self, FreeRefusal};
use crate::gui::state::free::*;
use crate::gui::state::session::{FitState, Session};

impl Session {
    /// Start the fit of the session's free capture in the background.
    pub fn start_free_fit(&mut self) {
        // A hand-held capture is minutes long: read back here when it outgrew memory.
        let samples = match self.samples.all() {
            Ok(all) => all.into_owned(),
            Err(e) => {
                self.fit =
                    FitState::Failed(format!("the fit could not read the capture back: {e}"));
                return;
            }
        };
        // What Results and Export show of the fit, when memory no longer holds it.
        self.keep_fitted(self.samples.whole().is_none().then(|| samples.clone()));
        let plan = self.plan.clone();
        let (tx, rx) = crossbeam_channel::bounded(1);
        let spawned = std::thread::Builder::new()
            .name("free fit".into())
            .spawn(move || {
                let outcome = fit_free(&samples, &plan).unwrap_or(FreeOutcome {
                    samples: samples.len(),
                    rate_hz: f64::NAN,
                    windows: Vec::new(),
                    result: Err(vec![FreeRefusal::TooFewOrientations {
                        found: 0,
                        needed: crate::calib::plan::MIN_FREE_POSES,
                        distinct_deg: free::DISTINCT_DEG,
                    }]),
                    mag: None,
                });
                let _ = tx.send(outcome);
            });
        self.fit_started = true;
        self.fit = match spawned {
            Ok(_) => FitState::Free(FreeFit::Running(rx)),
            Err(e) => FitState::Failed(format!("could not start the fit: {e}")),
        };
    }
}
