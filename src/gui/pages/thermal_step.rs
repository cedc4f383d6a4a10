//! The wizard's thermal parts (issue 13): the chamber panel of the capture pages — the live
//! temperature, the plateaus as columns of tiles (the current one highlighted), whether the
//! chamber has settled — and, on Results, each offset and scale against temperature with the
//! fitted curve and each plateau's own fit as a point.

use crate::calib::core::samples::Sample;
use crate::calib::plan::segments::Segment;
use crate::calib::plan::Plan;
use crate::calib::thermal::{PlateauPoint, ThermalModel};
use crate::gui::pages::poses::{DONE, TODO};
use crate::gui::state::session::Session;
use crate::gui::state::wizard::Action;
use crossbeam_channel::Receiver;
use egui::Color32;
use egui_plot::{Line, PlotPoints, Points};

/// Highlight of the plateau under way.
pub const CURRENT: Color32 = Color32::from_rgb(255, 200, 60);
/// Within this of its plateau, °C, and changing slower than [`SETTLED_C_PER_MIN`], the
/// chamber has settled.
pub const SETTLED_WITHIN_C: f64 = 0.5;
/// The largest rate of change of a settled chamber, °C/min.
pub const SETTLED_C_PER_MIN: f64 = 1.0;
/// The temperature rate is taken over this much of the newest data, seconds.
const RATE_WINDOW_S: f64 = 20.0;

/// A chamber session in the wizard: the plateaus done, the one under way, the fitted model.
#[derive(Default)]
pub struct ThermalRun {
    /// The captures of each finished plateau.
    pub done: Vec<(f64, Vec<Segment>)>,
    /// The index of the plateau under way.
    pub current: usize,
    /// The fitted model and each plateau's own fit, once the fit is done.
    pub model: Option<(ThermalModel, Vec<PlateauPoint>)>,
    /// The fit thread's answer, while it runs.
    pub pending: Option<Receiver<(ThermalModel, Vec<PlateauPoint>)>>,
    /// The sample count up to which the tracker was held back while the chamber moved.
    pub held_back_at: usize,
}

impl ThermalRun {
    /// Every capture: the finished plateaus' and the current one's.
    pub fn all_segments(&self, current: &[Segment]) -> Vec<Segment> {
        let mut all: Vec<Segment> = self.done.iter().flat_map(|d| d.1.clone()).collect();
        all.extend_from_slice(current);
        all
    }

    /// Take a finished fit's model.
    pub fn poll(&mut self) {
        if let Some(m) = self.pending.as_ref().and_then(|rx| rx.try_recv().ok()) {
            self.model = Some(m);
            self.pending = None;
        }
    }

    /// The plateau under way, °C.
    pub fn plateau_c(&self, plan: &Plan) -> Option<f64> {
        plan.thermal
            .as_ref()?
            .temperatures_c
            .get(self.current)
            .copied()
    }
}

/// The newest temperature and its rate of change (°C/min), from the samples' temp_c.
pub fn chamber_reading(samples: &[Sample]) -> Option<(f64, f64)> {
    let last = samples.iter().rev().find(|s| s.temp_c.is_finite())?;
    let from = samples
        .iter()
        .rev()
        .take_while(|s| last.t_s - s.t_s <= RATE_WINDOW_S)
        .filter(|s| s.temp_c.is_finite())
        .last()?;
    let dt = last.t_s - from.t_s;
    let rate = if dt > 1.0 {
        (last.temp_c - from.temp_c) / dt * 60.0
    } else {
        0.0
    };
    Some((last.temp_c, rate))
}

/// Whether the chamber has settled at the plateau under way.
pub fn settled(s: &Session) -> bool {
    let (Some(target), Some((t, rate))) =
        (s.thermal.plateau_c(&s.plan), chamber_reading(&s.samples))
    else {
        return false;
    };
    (t - target).abs() <= SETTLED_WITHIN_C && rate.abs() <= SETTLED_C_PER_MIN
}

/// The chamber line: where it is and whether it has settled.
pub fn status_text(s: &Session) -> String {
    let Some((t, rate)) = chamber_reading(&s.samples) else {
        return "no temperature from the unit (the temp_c channel): a chamber plan needs it".into();
    };
    let motion = if rate.abs() < 0.05 {
        "steady".to_string()
    } else if rate > 0.0 {
        format!("rising {rate:.1} °C/min")
    } else {
        format!("falling {:.1} °C/min", -rate)
    };
    match s.thermal.plateau_c(&s.plan) {
        Some(p) if settled(s) => {
            format!("at the {p} °C plateau: {t:.1} °C, {motion}: hold the poses and rate steps")
        }
        // Far from the plateau it is on its way there, steady or not; near it, settling.
        Some(p) if (t - p).abs() > SETTLED_WITHIN_C => format!(
            "waiting for the chamber to reach {p} °C: now {t:.1} °C ({:.1} °C to go), {motion}",
            (t - p).abs()
        ),
        Some(p) => format!("waiting for the chamber to settle at {p} °C: now {t:.1} °C, {motion}"),
        None => format!("chamber: {t:.1} °C, {motion}; every plateau is done"),
    }
}

/// The plan page's total for a chamber plan: the plan is held at every plateau.
pub fn hold_time_text(plan: &Plan) -> Option<String> {
    let n = plan.thermal.as_ref()?.temperatures_c.len();
    let once = crate::gui::state::settings::hold_time_s(plan);
    Some(format!(
        "Total hold time: {}: {} at each of {n} chamber plateaus (moving the unit, the chamber's ramps and settling not counted).",
        crate::gui::state::settings::duration_text(once * n as f64),
        crate::gui::state::settings::duration_text(once)
    ))
}

/// The chamber panel at the top of the capture pages (nothing without a `[thermal]` plan).
pub fn panel(ui: &mut egui::Ui, s: &Session) -> Option<Action> {
    let tp = s.plan.thermal.as_ref()?;
    let mut out = None;
    ui.group(|ui| {
        ui.strong(status_text(s));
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
