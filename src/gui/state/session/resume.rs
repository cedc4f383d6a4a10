//! A capture an earlier run left unfinished, taken up again.

use crate::calib::plan::segments::Segment;
use crate::calib::plan::Plan;
use crate::gui::state::session::Session;

impl Session {
    /// Take up a capture an earlier run left: its plan, its samples as recorded, and its
    /// captures as found again in them. The hold that was under way when it stopped starts
    /// again once the unit streams.
    pub fn resume(
        &mut self,
        plan: Plan,
        samples: &crate::calib::core::samples::Samples,
        captured: Vec<Segment>,
    ) {
        self.verify = None;
        self.calibrated = None;
        self.exported.clear();
        self.device = None;
        self.restart_capture(plan);
        self.push_samples(samples);
        self.tracker.captured = captured.clone();
        if let Some(w) = &mut self.tracking {
            w.restore(captured);
        }
        self.interrupt();
        let kinds: std::collections::BTreeSet<String> = self
            .tracker
            .captured
            .iter()
            .map(|s| s.kind.label())
            .collect();
        let missing = self.tracker.missing().len();
        self.say(format!(
            "resumed: {} samples, {} captures found again in the recording ({}); {missing} \
             still to capture: connect the unit and go on",
            self.samples.len(),
            kinds.len(),
            kinds.into_iter().collect::<Vec<_>>().join(", ")
        ));
    }
}
