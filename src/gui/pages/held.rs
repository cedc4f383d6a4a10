//! Before a calibration capture on a unit that already corrects itself: what it holds, and the
//! technician's choice (calibrate on top of it, or reset it first). Nothing is captured until
//! then.

use crate::gui::state::held::HeldSource;
use crate::gui::state::session::Session;
use crate::gui::state::wizard::Action;

/// The question, in place of the capture page.
pub fn ui(ui: &mut egui::Ui, s: &Session) -> Option<Action> {
    let held = s.held.as_ref()?;
    ui.heading("Before the capture: the unit corrects itself already");
    for line in held.words() {
        ui.label(line);
    }
    let mut out = None;
    ui.horizontal(|ui| {
        if ui
            .button("Calibrate on top of it")
            .on_hover_text("the capture is of the corrected output; the write into the unit combines the two")
            .clicked()
        {
            out = Some(Action::OnTop);
        }
        let (reset, hover) = match held.source {
            HeldSource::Unit => (
                "Reset the unit's correction first",
                "its values are saved in the export folder first, then it holds no correction",
            ),
            HeldSource::History { .. } => (
                "I have reset the unit's correction",
                "memscal device restore (or the flight controller's own reset) puts it back to none",
            ),
        };
        if ui.button(reset).on_hover_text(hover).clicked() {
            out = Some(Action::ResetUnit);
        }
    });
    out
}
