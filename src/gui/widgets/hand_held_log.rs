//! "Or fit a recording" of a hand-held session: memscal's CSV, or a flight log or a bag (the
//! topic chooser and the reader's notes of [`crate::gui::widgets::open_log`]), fitted on the
//! free plan as `memscal fit LOG --plan free` fits it, in place of a capture.

use crate::calib::plan::Plan;
use crate::gui::state::open_recording::HandHeld;
use crate::gui::state::wizard::Action;
use crate::gui::widgets::open_log::{self, Opener, Outcome};

/// The button that fits the recording.
pub const FIT: &str = "Fit the recording";

/// A page's hand-held recording: its path, its log's topics, what was said of it.
#[derive(Default)]
pub struct HandHeldLog {
    /// The recording, as typed.
    pub path: String,
    /// The log's topics and the ones chosen.
    pub opener: Opener,
    /// What to do next, or what the reader said (before the fit).
    pub told: Vec<String>,
    /// Why it could not be opened.
    pub error: Option<String>,
}

impl HandHeldLog {
    /// The field, the log's topics to choose, what was said; the fit once asked for and opened.
    pub fn ui(&mut self, ui: &mut egui::Ui, plan: Option<&Plan>) -> Option<Action> {
        let what = "a hand-held session: the still start, then one still face after another";
        let mut out = None;
        if open_log::field(ui, "or fit a recording", &mut self.path, FIT, what) {
            out = plan.and_then(|p| self.open(p));
        }
        let typed = self.path.clone();
        self.opener.chooser(ui, &typed);
        for l in &self.told {
            ui.label(crate::gui::plain(l));
        }
        if let Some(e) = &self.error {
            ui.colored_label(crate::gui::widgets::palette::REJECTED, crate::gui::plain(e));
        }
        out
    }

    /// Open the recording: the fit, or the topics to choose first, or why not.
    fn open(&mut self, plan: &Plan) -> Option<Action> {
        self.told.clear();
        self.error = None;
        match self.opener.open(&self.path) {
            Ok(Outcome::Opened(o)) => Some(Action::FitHandHeld(Box::new(HandHeld {
                name: o.name,
                samples: o.recording.samples,
                plan: plan.clone(),
                told: o.lines,
            }))),
            Ok(Outcome::Choose) => {
                self.told = vec![open_log::choose_line(FIT)];
                None
            }
            Err(e) => {
                self.error = Some(e.to_string());
                None
            }
        }
    }
}
