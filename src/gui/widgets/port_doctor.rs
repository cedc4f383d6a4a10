//! The port doctor (`io::ports`) on the Connect page: what stands in the way of the chosen port
//! (the group to join, a program holding it, brltty holding an adapter, an FTDI latency
//! timer), each in words with its command in a field that can be selected and copied.

use crate::gui::state::session::Session;
use crate::gui::state::settings::Settings;
use crate::gui::widgets::palette;
use crate::io::ports::{Finding, Findings, Weight};

/// How often the machine is looked at again while the page shows (the doctor reads `/proc`).
const EVERY_S: f64 = 2.0;

/// Seconds of stream before its rate is judged.
const RATE_AFTER_S: f64 = 8.0;

/// The findings for the port the settings name (or, with none typed, an adapter brltty took),
/// and once it has streamed a while, the rate that arrives against the unit's own clock.
pub fn show(ui: &mut egui::Ui, s: &Session, st: &Settings) {
    if st.use_sim || s.is_sim() {
        return;
    }
    let found = cached(ui, s, st.port.trim());
    if found.0.is_empty() {
        return;
    }
    ui.add_space(4.0);
    for f in &found.0 {
        finding(ui, f);
    }
    ui.ctx()
        .request_repaint_after(std::time::Duration::from_secs_f64(EVERY_S));
}

/// The samples that arrived since the port opened against their own time stamps' rate (the
/// unit's clock when the stream carries one): fewer in the span than that rate gives means
/// samples lost on the way.
fn rate(s: &Session) -> Option<Finding> {
    let link = s.link.as_ref()?;
    let got = s.samples.since(link.start);
    let seconds = got.last()?.t_s - got.first()?.t_s;
    let expected = crate::calib::core::samples::rate_from_time(got)?;
    let intervals = got.len() - 1;
    crate::io::ports::rate_check(&link.name, intervals, seconds, expected, RATE_AFTER_S)
}

/// The doctor's findings for `port` and the stream's rate, kept for [`EVERY_S`] in the page's
/// memory.
fn cached(ui: &egui::Ui, s: &Session, port: &str) -> Findings {
    let id = egui::Id::unique("port doctor");
    let now = ui.input(|i| i.time);
    let kept = ui.data(|d| d.get_temp::<(String, f64, Findings)>(id));
    if let Some((p, t, f)) = kept {
        if p == port && now - t < EVERY_S {
            return f;
        }
    }
    let mut f = if port.is_empty() {
        Findings(crate::io::ports::brltty(&crate::io::ports::Root::system()))
    } else {
        crate::io::ports::examine(port)
    };
    f.0.extend(rate(s));
    ui.data_mut(|d| d.insert_temp(id, (port.to_string(), now, f.clone())));
    f
}

/// One finding: its words, coloured by what it does, and its command with a Copy button.
pub fn finding(ui: &mut egui::Ui, f: &Finding) {
    let colour = match f.weight() {
        Weight::Blocks => palette::REJECTED,
        Weight::Harms => palette::HOLDING,
    };
    ui.group(|ui| {
        ui.colored_label(colour, f.to_string());
        if let Some(cmd) = f.command() {
            ui.horizontal(|ui| {
                // A &str is a read-only text buffer: it can be selected, not edited.
                ui.add(
                    egui::TextEdit::singleline(&mut cmd.as_str())
                        .font(egui::TextStyle::Monospace)
                        .desired_width(420.0),
                );
                if ui
                    .button("Copy")
                    .on_hover_text("copy the command")
                    .clicked()
                {
                    ui.ctx().copy_text(cmd.clone());
                }
            });
        }
    });
}
