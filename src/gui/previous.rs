//! A section of the Results page: the unit's previous calibration from the history beside the
//! new one, each parameter's change against its 1σ, those that moved by more than 3σ marked.

use super::session::ResultsView;
use super::settings::Settings;
use crate::calib::fit::FitReport;
use crate::io::calfile::{CalibrationFile, Metadata};
use crate::io::history::compare::{self, Change, MOVED_SIGMA};
use crate::io::history::Filter;

/// The previous calibration and the changes, looked up once per fit, serial and database.
#[derive(Default)]
pub struct Cache {
    key: Option<(usize, String, String, bool, crate::calib::fit::Method)>,
    found: Option<Result<Option<Previous>, String>>,
}

/// The unit's latest recorded calibration and what changed since.
pub struct Previous {
    pub id: i64,
    pub created_utc: String,
    pub database: String,
    pub changes: Result<Vec<Change>, compare::OtherFrame>,
}

/// Look the previous calibration of `serial` up and compare it with `new`.
pub fn look_up(st: &Settings, new: &CalibrationFile) -> Option<Result<Option<Previous>, String>> {
    let store = super::records::open(st)?;
    Some(store.and_then(|mut store| {
        let filter = Filter {
            serial: Some(new.metadata.unit_serial.clone()),
            since: None,
        };
        let records = store.calibrations(&filter).map_err(|e| e.to_string())?;
        let Some(last) = records.last() else {
            return Ok(None);
        };
        let before: CalibrationFile = serde_json::from_str(&last.entry.calibration_json)
            .map_err(|e| format!("history #{}: its calibration does not read: {e}", last.id))?;
        Ok(Some(Previous {
            id: last.id,
            created_utc: last.entry.created_utc.clone(),
            database: store.target().to_string(),
            changes: compare::changes(&before, new),
        }))
    }))
}

/// The section, under the parameters.
pub fn section(
    ui: &mut egui::Ui,
    s: &ResultsView,
    st: &Settings,
    cache: &mut Cache,
    r: &FitReport,
) {
    let key = (
        r as *const FitReport as usize,
        st.unit_serial.clone(),
        st.history_db.clone(),
        st.record_history,
        st.method,
    );
    if cache.key.as_ref() != Some(&key) {
        let metadata = Metadata {
            unit_serial: st.unit_serial.clone(),
            ..Default::default()
        };
        let new = CalibrationFile::new(r, s.plan, st.method, s.rate_hz(), s.samples, metadata);
        cache.found = look_up(st, &new);
        cache.key = Some(key);
    }
    ui.separator();
    match &cache.found {
        None => {
            ui.label("History off: the previous calibration is not looked up.");
        }
        Some(Err(e)) => {
            ui.colored_label(
                super::poses::REJECTED,
                format!("History not read: {}", super::plain(e)),
            );
        }
        Some(Ok(None)) => {
            ui.label(format!(
                "No earlier calibration of {} in the history.",
                st.unit_serial
            ));
        }
        Some(Ok(Some(p))) => table(ui, &st.unit_serial, p),
    }
}

fn table(ui: &mut egui::Ui, serial: &str, p: &Previous) {
    let changes = match &p.changes {
        Ok(c) => c,
        Err(other) => {
            ui.label(format!(
                "Previous calibration of {serial}: {} (#{}): {other}.",
                p.created_utc, p.id
            ));
            return;
        }
    };
    let moved = changes.iter().filter(|c| c.moved()).count();
    let title = format!(
        "Previous calibration of {serial}: {} (#{}), {moved} parameter(s) moved by more than {MOVED_SIGMA} σ",
        p.created_utc, p.id
    );
    egui::CollapsingHeader::new(title)
        .id_salt("previous calibration")
        .default_open(true)
        .show(ui, |ui| {
            ui.label(format!("from {}", p.database));
            egui::Grid::new("previous-vs-new")
                .striped(true)
                .show(ui, |ui| {
                    for h in ["parameter", "previous ± 1σ", "new ± 1σ", "change", ""] {
                        ui.strong(h);
                    }
                    ui.end_row();
                    for c in changes {
                        row(ui, c);
                    }
                });
        });
}

/// Digits that show a 1σ to two significant figures, at most six.
fn digits(sigma: f64) -> usize {
    if !(sigma.is_finite() && sigma > 0.0) {
        return 3;
    }
    (1.0 - sigma.log10().floor()).clamp(0.0, 6.0) as usize
}

fn row(ui: &mut egui::Ui, c: &Change) {
    let unit = c.after.unit;
    let d = digits(c.before.sigma.min(c.after.sigma));
    let (b, a) = (&c.before, &c.after);
    ui.label(format!("{} {}", a.triad.name(), a.name));
    ui.monospace(format!("{:+.d$} ± {:.d$} {unit}", b.value, b.sigma));
    ui.monospace(format!("{:+.d$} ± {:.d$} {unit}", a.value, a.sigma));
    ui.monospace(format!("{:+.d$} {unit} ({:.1} σ)", c.delta, c.ratio));
    if c.moved() {
        ui.colored_label(super::poses::REJECTED, "MOVED");
    } else {
        ui.label("");
    }
    ui.end_row();
}
