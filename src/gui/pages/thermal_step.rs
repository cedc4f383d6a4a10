//! The wizard's thermal parts: the chamber panel of the capture pages — the live
//! temperature, the plateaus as columns of tiles (the current one highlighted), whether the
//! chamber has settled — and, on Results, each offset and scale against temperature with the
//! fitted curve and each plateau's own fit as a point.

use crate::calib::thermal::{PlateauPoint, ThermalModel};
use crate::gui::state::session::Session;
use crate::gui::state::wizard::Action;
use crate::gui::widgets::palette::CURRENT;
use crate::gui::widgets::palette::{DONE, TODO};
use egui::Color32;
use egui_plot::{Line, PlotPoints, Points};

/// The chamber panel at the top of the capture pages (nothing without a `[thermal]` plan).
pub fn panel(ui: &mut egui::Ui, s: &Session) -> Option<Action> {
    let tp = s.plan.thermal.as_ref()?;
    let mut out = None;
    ui.group(|ui| {
        ui.strong(s.thermal_status());
        ui.horizontal(|ui| {
            for (k, &t) in tp.temperatures_c.iter().enumerate() {
                column(ui, s, k, t);
            }
        });
        let planned = s.tracker.planned().len();
        ui.horizontal(|ui| {
            if let (true, Some(p)) = (s.is_sim(), s.thermal.plateau_c(&s.plan)) {
                if ui
                    .button(format!("Set the simulated chamber to {p} °C"))
                    .clicked()
                {
                    out = Some(Action::SetChamber(p));
                }
            }
            let next = tp.temperatures_c.get(s.thermal.current + 1);
            if let Some(n) = next {
                let enabled = s.tracker.complete();
                if ui
                    .add_enabled(enabled, egui::Button::new(format!("Next plateau: {n} °C")))
                    .on_disabled_hover_text(format!(
                        "all {planned} poses and steps at this plateau first"
                    ))
                    .clicked()
                {
                    out = Some(Action::NextPlateau);
                }
            }
        });
    });
    out
}

/// One plateau's column: its temperature and how far its captures are.
fn column(ui: &mut egui::Ui, s: &Session, k: usize, t: f64) {
    let planned = s.tracker.planned().len();
    let (fill, text) = if k < s.thermal.current {
        let n = s.thermal.done.get(k).map_or(0, |d| d.1.len());
        (DONE, format!("done\n{n} captured"))
    } else if k == s.thermal.current {
        let n = s.tracker.captured.len().min(planned);
        (CURRENT, format!("now\n{n} of {planned}"))
    } else {
        (TODO, "to come".to_string())
    };
    egui::Frame::new()
        .fill(fill)
        .inner_margin(6.0)
        .corner_radius(4.0)
        .show(ui, |ui| {
            ui.set_min_width(90.0);
            ui.vertical(|ui| {
                ui.colored_label(
                    Color32::BLACK,
                    egui::RichText::new(format!("{t} °C")).strong(),
                );
                ui.colored_label(Color32::BLACK, text);
            });
        });
}

/// On Results: each offset and scale against temperature, the fitted curve and the points.
pub fn results(ui: &mut egui::Ui, s: &Session) {
    let Some((m, points)) = &s.thermal.model else {
        if s.plan.thermal.is_some() {
            ui.label("thermal model: fitting…");
        }
        return;
    };
    ui.heading(format!(
        "Thermal model: ΔT = T − {} °C, calibrated {:.1} … {:.1} °C",
        m.reference_c, m.range_c[0], m.range_c[1]
    ));
    for r in &m.residuals {
        let name = match r.plateau_c {
            Some(p) => format!("{p} °C: {} segments", r.segments),
            None => format!(
                "ramps and still stretches: {} windows of {} s",
                r.segments,
                crate::calib::thermal::RAMP_WINDOW_S
            ),
        };
        ui.label(format!(
            "{name}, accelerometer residual up to {:.4} m/s², gyroscope up to {:.4} °/s",
            r.accelerometer_max, r.gyroscope_max_dps
        ));
    }
    let curves: [(&str, f64, Curve); 4] = [
        ("accelerometer offset (m/s²)", 1.0, |c, i| c.0.offset[i]),
        ("accelerometer scale − 1", 1.0, |c, i| {
            c.0.corrected_from_raw[(i, i)] - 1.0
        }),
        (
            "gyroscope offset (°/s)",
            180.0 / std::f64::consts::PI,
            |c, i| c.1.offset[i],
        ),
        ("gyroscope scale − 1", 1.0, |c, i| {
            c.1.corrected_from_raw[(i, i)] - 1.0
        }),
    ];
    ui.columns(2, |cols| {
        for (k, (title, f, get)) in curves.iter().enumerate() {
            let ui = &mut cols[k % 2];
            let reset = crate::gui::widgets::plots::reset_row(ui, *title);
            plot(ui, m, points, title, *f, *get, reset);
        }
    });
}

type Curve = fn(
    &(
        crate::calib::core::model::TriadCalibration,
        crate::calib::core::model::TriadCalibration,
    ),
    usize,
) -> f64;

fn plot(
    ui: &mut egui::Ui,
    m: &ThermalModel,
    points: &[PlateauPoint],
    title: &str,
    f: f64,
    get: Curve,
    reset: bool,
) {
    let [lo, hi] = m.range_c;
    let colours = [
        Color32::RED,
        Color32::from_rgb(0, 160, 0),
        Color32::from_rgb(40, 110, 220),
    ];
    crate::gui::widgets::plots::plot(format!("thermal {title}"), 180.0, reset)
        .x_axis_label("°C")
        .show(ui, |p| {
            for i in 0..3 {
                let curve: PlotPoints = (0..=60)
                    .map(|n| {
                        let t = lo - 5.0 + (hi - lo + 10.0) * n as f64 / 60.0;
                        let c = m.correction_at(t);
                        [t, f * get(&(c.accel, c.gyro), i)]
                    })
                    .collect();
                let axis = ["x", "y", "z"][i];
                p.line(Line::new(axis.to_string(), curve).color(colours[i]));
                let pts: PlotPoints = points
                    .iter()
                    .map(|q| [q.temp_c, f * get(&(q.accel, q.gyro), i)])
                    .collect();
                p.points(
                    Points::new(format!("{axis} plateaus"), pts)
                        .radius(4.0)
                        .color(colours[i]),
                );
            }
        });
}
