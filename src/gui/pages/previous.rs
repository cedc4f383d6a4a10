//! A section of the Results page: the unit's previous calibration from the history beside the
//! new one, each parameter's change against its 1σ, those that moved by more than 3σ marked.

use crate::calib::estimate::fit::FitReport;
use crate::gui::pages::records::RecordError;
use crate::gui::state::session::ResultsView;
use crate::gui::state::settings::Settings;
use crate::io::calfile::{CalibrationFile, Metadata};
use crate::io::history::compare::{self, Change, MOVED_SIGMA};
use crate::io::history::Filter;

/// The previous calibration and the changes, looked up once per fit, serial and database.
#[derive(Default)]
pub struct Cache {
    key: Option<(
        usize,
        String,
        String,
        bool,
        crate::calib::estimate::fit::Method,
    )>,
    found: Option<Result<Option<Previous>, RecordError>>,
}

/// The unit's latest recorded calibration and what changed since.
pub struct Previous {
    /// The record's id in the history database.
    pub id: i64,
    /// When it was recorded, UTC (RFC 3339).
    pub created_utc: String,
    /// The history database it came from (a path or a PostgreSQL URL without its password).
    pub database: String,
    /// Each compared parameter's change, or why the two cannot be compared (another frame).
    pub changes: Result<Vec<Change>, compare::OtherFrame>,
    /// Parameters one of the two did not estimate (a poses-only calibration's gyroscope `T`).
    pub not_compared: Vec<compare::Param>,
}

/// Whether a recorded calibration is the one on the page, written from this very fit: every
/// parameter and 1σ equal to within what a round trip through JSON text can change (1e-9 of
/// the value, or 1e-6 of its 1σ; two captures of a unit never agree that closely).
fn same_calibration(a: &CalibrationFile, b: &CalibrationFile) -> bool {
    let close = |x: f64, y: f64, sigma: f64| {
        let slack = (1e-9 * x.abs().max(y.abs())).max(1e-6 * sigma.abs());
        (x.is_nan() && y.is_nan()) || (x - y).abs() <= slack
    };
    a.frame == b.frame
        && compare::all_params(a)
            .iter()
            .zip(compare::all_params(b).iter())
            .all(|(p, q)| {
                let sigma = if p.sigma.is_finite() { p.sigma } else { 0.0 };
                close(p.value, q.value, sigma) && close(p.sigma, q.sigma, sigma)
            })
}

/// Look the previous calibration of `serial` up and compare it with `new`.
pub fn look_up(
    st: &Settings,
    new: &CalibrationFile,
) -> Option<Result<Option<Previous>, RecordError>> {
    let store = crate::gui::pages::records::open(st)?;
    Some(store.and_then(|mut store| {
        let filter = Filter {
            serial: Some(new.metadata.unit_serial.clone()),
            since: None,
        };
        let records = store.calibrations(&filter)?;
        // The latest record that is not this very calibration (Export and Certificate record
        // it: compared with itself, nothing would ever have moved).
        for last in records.iter().rev() {
            let before: CalibrationFile = serde_json::from_str(&last.entry.calibration_json)
                .map_err(|e| RecordError::Unreadable {
                    id: last.id,
                    reason: e.to_string(),
                })?;
            if same_calibration(&before, new) {
                continue;
            }
            return Ok(Some(Previous {
                id: last.id,
                created_utc: last.entry.created_utc.clone(),
                database: store.target().to_string(),
                not_compared: compare::not_compared(&before, new),
                changes: compare::changes(&before, new),
            }));
        }
        Ok(None)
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
                crate::gui::widgets::palette::REJECTED,
                format!("History not read: {}", crate::gui::plain(&e.to_string())),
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
            if !p.not_compared.is_empty() {
                let names: Vec<String> = p
                    .not_compared
                    .iter()
                    .map(|q| format!("{} {}", q.triad.name(), q.name))
                    .collect();
                ui.label(format!(
                    "Not compared (held fixed, not estimated, in one of the two): {}",
                    names.join(", ")
                ));
            }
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
        ui.colored_label(crate::gui::widgets::palette::REJECTED, "MOVED");
    } else {
        ui.label("");
    }
    ui.end_row();
}
