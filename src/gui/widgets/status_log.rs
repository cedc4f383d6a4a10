//! The status log under every page: the session's lines, the latest at the bottom, in a
//! window of whole rows. Each line is one row (a longer one is cut with "…" and said whole on
//! hover), and the window scrolls by whole rows, so its top line is never cut in half.

/// The status log's height, in lines.
pub const LINES: usize = 4;

/// Where the log's window was drawn last (its visible rectangle, kept in the context's
/// memory under this name): what the UI tests hold its lines to.
pub const VIEW: &str = "status log view";

/// The log's lines, scrolled to the latest.
pub fn show(ui: &mut egui::Ui, log: &[String]) {
    let text = ui.text_style_height(&egui::TextStyle::Body);
    let gap = ui.spacing().item_spacing.y;
    let height = LINES as f32 * (text + gap) - gap;
    let out = egui::ScrollArea::vertical()
        .id_salt("status log")
        .max_height(height)
        .min_scrolled_height(height)
        .auto_shrink([false, true])
        .stick_to_bottom(true)
        .show(ui, |ui| {
            for l in log {
                ui.add(egui::Label::new(l.as_str()).truncate());
            }
        });
    ui.ctx()
        .data_mut(|d| d.insert_temp(egui::Id::unique(VIEW), out.inner_rect));
}
