//! Form rows shared by the pages.

/// A label in front of a widget, tied to it for screen readers (and the UI tests).
pub fn labelled(ui: &mut egui::Ui, label: &str, add: impl FnOnce(&mut egui::Ui) -> egui::Response) {
    ui.horizontal(|ui| {
        let l = ui.label(label);
        add(ui).labelled_by(l.id);
    });
}
