//! The UI tests' pace: after each frame, the background work catches up with what the frame
//! sent, so a test sees what a technician on a fast machine would, on any machine.

use crate::gui::state::free::FreeFit;
use crate::gui::state::session::{FitState, Session};
use std::time::{Duration, Instant};

/// Longer than any background job of the tests takes on a loaded machine: past it, a worker
/// has hung, and the test says so rather than waiting for ever.
pub(crate) const HANG: Duration = Duration::from_secs(300);

impl Session {
    /// Wait until the tracker has looked at every sample drained so far and a fit under way has
    /// answered (it is read at the next frame, as in the window).
    pub(crate) fn settle(&mut self) {
        if let Some(t) = self.tracking.as_mut() {
            assert!(
                t.sync(HANG),
                "the segment tracker did not answer in {HANG:?}"
            );
        }
        let end = Instant::now() + HANG;
        while self.fit_pending() {
            assert!(Instant::now() < end, "the fit did not answer in {HANG:?}");
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// A fit on its thread that has not answered yet.
    fn fit_pending(&self) -> bool {
        match &self.fit {
            FitState::Running(rx) => rx.is_empty(),
            FitState::Free(FreeFit::Running(rx)) => rx.is_empty(),
            _ => false,
        }
    }
}
