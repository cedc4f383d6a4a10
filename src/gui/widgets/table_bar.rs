//! The rate table's row on every page while one is connected: what it reads, and the red
//! "Stop the table" (Esc does the same); and the rate and oscillation pages' run panel — which
//! step of how many, the commanded and measured rate beside the gyro's, Pause and Skip.

use crate::calib::plan::segments::SegmentKind;
use crate::gui::state::session::Session;
use crate::gui::state::table::RunKind;
use crate::gui::state::wizard::Action;
use crate::gui::widgets::palette::{DONE, HOLDING, REJECTED, ROW};

/// The red stop's label.
pub const STOP: &str = "Stop the table (Esc)";

/// The row on every page while a table is connected (a fault that ends it is on the error line).
pub fn show(ui: &mut egui::Ui, s: &Session) -> Option<Action> {
    let t = &s.rate_table;
    let link = t.link.as_ref()?;
    let mut out = None;
    if ui.input(|i| i.key_pressed(egui::Key::Escape)) {
        out = Some(Action::StopTableNow);
    }
    ui.horizontal(|ui| {
        ui.set_min_height(ROW);
        let stop = egui::Button::new(
            egui::RichText::new(STOP)
                .color(egui::Color32::WHITE)
                .strong(),
        )
        .fill(REJECTED);
        if ui
            .add(stop)
            .on_hover_text("stop the table now, whatever runs")
            .clicked()
        {
            out = Some(Action::StopTableNow);
        }
        let rate = match link.rate_dps() {
            Some((r, true)) => format!("reads {r:+.2} °/s"),
            Some((r, false)) => format!("commanded {r:+.2} °/s (no measured rate)"),
            None => "no reading yet".into(),
        };
        ui.label(format!("{}: {rate}", link.name));
    });
    out
}

/// The run panel of the rate steps' or the oscillations' page: "Run the steps", and while they
/// run the step under way and the buttons.
pub fn run_panel(ui: &mut egui::Ui, s: &Session, kind: RunKind) -> Option<Action> {
    let t = &s.rate_table;
    let mut out = None;
    if let Some(link) = &t.link {
        out = steps(ui, s, kind, link);
    }
    if let Some((note, alarm)) = &t.note {
        ui.colored_label(
            if *alarm { REJECTED } else { DONE },
            crate::gui::plain(note),
        );
    }
    out
}

fn steps(
    ui: &mut egui::Ui,
    s: &Session,
    kind: RunKind,
    link: &crate::gui::state::table::TableLink,
) -> Option<Action> {
    let t = &s.rate_table;
    let mut out = None;
    let run_label = match kind {
        RunKind::Rates => "Run the steps",
        RunKind::Oscillations => "Run the oscillations",
    };
    match t.run.as_ref().filter(|r| r.kind == kind) {
        None => {
            ui.horizontal(|ui| {
                ui.set_min_height(ROW);
                let b = ui
                    .add_enabled(t.run.is_none(), egui::Button::new(run_label))
                    .on_hover_text("the table turns through every step still missing, by itself; each hold starts once it is settled and the gyro agrees")
                    .on_disabled_hover_text("the table runs the other page's steps");
                if b.clicked() {
                    out = Some(Action::RunTableSteps(kind));
                }
                ui.label(format!("on {}", link.name));
            });
        }
        Some(run) => {
            let (at, total) = run.steps.step_of();
            // The step under way, or, once it is captured, the one the run goes to next: the
            // grid marks the same one.
            let captured = |k: SegmentKind| s.tracker.captured.iter().any(|c| c.kind == k);
            let upcoming = at.and(run.steps.upcoming(&captured));
            let now = match upcoming {
                Some((i, _, crate::io::table::steps::Step::Rate(r))) => {
                    format!("step {i} of {total}: {r:+} °/s")
                }
                Some((
                    i,
                    _,
                    crate::io::table::steps::Step::Sine {
                        freq_hz,
                        amplitude_dps,
                        ..
                    },
                )) => {
                    format!("step {i} of {total}: ±{amplitude_dps} °/s at {freq_hz} Hz")
                }
                _ if run.steps.stopping() => format!("{total} steps: the table is stopping"),
                _ => match run.steps.waiting_for_mount() {
                    Some(m) => format!(
                        "{total} steps: waiting for the unit held still with {m} up on the table"
                    ),
                    None => format!("{total} steps"),
                },
            };
            ui.horizontal(|ui| {
                ui.set_min_height(ROW);
                ui.colored_label(HOLDING, egui::RichText::new(now).size(18.0));
                let pause = if run.paused { "Resume" } else { "Pause" };
                if ui.button(pause).clicked() {
                    out = Some(Action::PauseTableSteps);
                }
                if ui
                    .add_enabled(
                        run.steps.step_index().is_some(),
                        egui::Button::new("Skip this step"),
                    )
                    .clicked()
                {
                    out = Some(Action::SkipTableStep);
                }
            });
            let commanded = link
                .commanded_dps()
                .map_or("—".into(), |r| format!("{r:+.2}"));
            let table = match link.rate_dps() {
                Some((r, true)) => format!("{r:+.2} °/s"),
                Some((_, false)) | None => "— (no measured rate)".into(),
            };
            let gyro = s
                .recent_turn()
                .map_or("—".into(), |(up, w)| format!("{w:+.2} °/s about {up}"));
            ui.monospace(format!(
                "commanded {commanded} °/s   table {table}   gyro {gyro}"
            ));
            ui.label(crate::gui::plain(&run.said));
        }
    }
    out
}
