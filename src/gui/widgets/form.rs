//! Form rows shared by the pages, and the scroll area every page is shown in.

use crate::gui::state::wizard::Step;

/// A label in front of a widget, tied to it for screen readers (and the UI tests).
pub fn labelled(ui: &mut egui::Ui, label: &str, add: impl FnOnce(&mut egui::Ui) -> egui::Response) {
    ui.horizontal(|ui| {
        let l = ui.label(label);
        add(ui).labelled_by(l.id);
    });
}

/// The scroll area the page `step` is shown in: a page opens at its top, never at the offset
/// the page before it was left at (the area is one for every page, so its offset would stay).
pub fn page_scroll(ui: &egui::Ui, step: Step) -> egui::ScrollArea {
    let shown = egui::Id::unique("the page shown");
    let area = egui::ScrollArea::vertical();
    if ui.ctx().data(|d| d.get_temp::<Step>(shown)) == Some(step) {
        return area;
    }
    ui.ctx().data_mut(|d| d.insert_temp(shown, step));
    area.vertical_scroll_offset(0.0)
}
