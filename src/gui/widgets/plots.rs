//! Live plots: channels over a rolling window with min/max decimation per pixel column, and
//! Welch spectra on log-log axes.

use crate::calib::core::samples::Sample;
use crate::calib::noise::spectra::{noise_floor, Welch};
use crate::gui::state::settings::PlotSettings;
use egui_plot::{GridMark, Legend, Line, Plot, PlotPoints};

/// Min and max of `y` in each of `columns` equal slices of `[t0, t1]`, in time order: every peak
/// survives, and the cost follows the visible samples, not the whole history.
pub fn minmax_decimate(
    samples: &[Sample],
    value: impl Fn(&Sample) -> f64,
    t0: f64,
    t1: f64,
    columns: usize,
) -> Vec<[f64; 2]> {
    let lo = samples.partition_point(|s| s.t_s < t0);
    let hi = samples.partition_point(|s| s.t_s <= t1);
    let visible = &samples[lo..hi];
    let columns = columns.max(1);
    if visible.len() <= 2 * columns {
        return visible.iter().map(|s| [s.t_s, value(s)]).collect();
    }
    let width = (t1 - t0) / columns as f64;
    let mut out = Vec::with_capacity(2 * columns);
    let mut i = 0;
    for c in 0..columns {
        let end_t = t0 + (c + 1) as f64 * width;
        let start = i;
        while i < visible.len() && (visible[i].t_s < end_t || c + 1 == columns) {
            i += 1;
        }
        let col = &visible[start..i];
        let Some(first) = col.first() else { continue };
        let (mut min, mut max) = ((first.t_s, value(first)), (first.t_s, value(first)));
        for s in col {
            let v = value(s);
            if v < min.1 {
                min = (s.t_s, v);
            }
            if v > max.1 {
                max = (s.t_s, v);
            }
        }
        let (a, b) = if min.0 <= max.0 {
            (min, max)
        } else {
            (max, min)
        };
        out.push([a.0, a.1]);
        out.push([b.0, b.1]);
    }
    out
}

/// The live accelerometer plot's id (its view is found by it in the tests).
pub const ACCEL_PLOT: &str = "live accelerometer plot";

/// The six channels' names.
pub const CHANNELS: [&str; 6] = ["ax", "ay", "az", "gx", "gy", "gz"];

/// Display value of channel `k`: g for the accelerometer, °/s for the gyroscope.
pub fn channel(s: &Sample, k: usize) -> f64 {
    let g = crate::calib::plan::STANDARD_GRAVITY;
    match k {
        0..=2 => s.accel[k] / g,
        _ => s.gyro[k - 3].to_degrees(),
    }
}

/// One colour per axis, the same in every plot: x red, y green, z blue.
pub const AXIS_COLOURS: [egui::Color32; 3] = [
    egui::Color32::from_rgb(220, 80, 70),
    egui::Color32::from_rgb(70, 170, 80),
    egui::Color32::from_rgb(70, 120, 230),
];

/// The colour of channel `k` (its axis's).
pub fn colour(k: usize) -> egui::Color32 {
    AXIS_COLOURS[k % 3]
}

/// A plot as every page wants it: about four labelled 1-2-5 ticks per axis (see
/// `nice_grid`; a log axis asks for [`log_axis`]), the mouse wheel scrolls the page (Ctrl+wheel zooms about
/// the pointer), dragging pans, a double-click or the reset button beside it (see
/// [`reset_row`]) brings back the automatic view, and `reset` does so now. Boxed zoom is off: a
/// right-drag that changed the view without a word was one more way to lose a curve.
pub fn plot<'a>(id: impl egui::AsIdSalt, height: f32, reset: bool) -> Plot<'a> {
    keyless(id, height, reset).legend(Legend::default())
}

/// [`plot`] without a legend over the data: for one series (a bar chart named by its caption)
/// or curves whose colours a row above the plot names.
pub fn keyless<'a>(id: impl egui::AsIdSalt, height: f32, reset: bool) -> Plot<'a> {
    let p = Plot::new(id)
        .height(height)
        .allow_scroll(false)
        .allow_zoom(true)
        .allow_boxed_zoom(false)
        .allow_double_click_reset(true)
        .x_grid_spacer(nice_grid)
        .y_grid_spacer(nice_grid)
        .x_axis_formatter(tick)
        .y_axis_formatter(tick);
    if reset {
        p.reset()
    } else {
        p
    }
}

/// What the reset button says when hovered.
pub const RESET_TIP: &str = "back to the automatic view (after dragging or Ctrl+wheel zooming; a double-click on the plot does the same)";

/// A plot's caption with its "Reset the view" button at the right; true when it was clicked.
pub fn reset_row(ui: &mut egui::Ui, caption: impl Into<egui::WidgetText>) -> bool {
    ui.horizontal(|ui| {
        ui.label(caption);
        ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
            ui.small_button("Reset the view")
                .on_hover_text(RESET_TIP)
                .clicked()
        })
        .inner
    })
    .inner
}

/// Channel toggles, pause, the view's reset and the two time-series plots. The accelerometer
/// is shown about its mean over the window, in mg, so its noise is visible next to 1 g.
pub fn time_series(
    ui: &mut egui::Ui,
    samples: &[Sample],
    settings: &mut PlotSettings,
    frozen_end: &mut f64,
) {
    let mut reset = false;
    ui.horizontal(|ui| {
        ui.checkbox(&mut settings.paused, "Pause");
        for (k, name) in CHANNELS.iter().enumerate() {
            ui.checkbox(
                &mut settings.show[k],
                egui::RichText::new(*name).color(colour(k)),
            );
        }
        ui.add(
            egui::Slider::new(&mut settings.window_s, 1.0..=120.0)
                .text("window, s")
                .logarithmic(true),
        );
        reset = ui
            .button("Reset the view")
            .on_hover_text(RESET_TIP)
            .clicked();
    });
    // A dragged or zoomed view stays where it was put while the stream runs on: say so, or the
    // chart looks frozen.
    let moved_id = egui::Id::unique("live charts moved");
    if !reset
        && ui
            .ctx()
            .data(|d| d.get_temp::<bool>(moved_id))
            .unwrap_or(false)
    {
        ui.colored_label(
            crate::gui::widgets::palette::HOLDING,
            "A chart was moved or zoomed, so it no longer follows the stream: \
             Reset the view (or double-click it) to follow it again.",
        );
    }
    let end = if settings.paused {
        *frozen_end
    } else {
        samples.last().map_or(0.0, |s| s.t_s)
    };
    *frozen_end = end;
    let start = end - settings.window_s;
    // A min and a max every two points: every peak still shows, with half the vertices to lay
    // out and rasterise of one column per point (under software OpenGL the frame's cost
    // follows the triangles).
    let columns = (ui.available_width() / 2.0).max(100.0) as usize;
    let lo = samples.partition_point(|s| s.t_s < start);
    let hi = samples.partition_point(|s| s.t_s <= end);
    let visible = &samples[lo..hi];
    let n = visible.len().max(1) as f64;
    let means: Vec<f64> = (0..3)
        .map(|k| visible.iter().map(|s| channel(s, k)).sum::<f64>() / n)
        .collect();
    let accel = plot("accelerometer", 150.0, reset)
        .id(egui::Id::unique(ACCEL_PLOT))
        .y_axis_label("accel − mean, mg")
        .x_axis_label("time, s")
        .show(ui, |p| {
            for k in 0..3 {
                if settings.show[k] {
                    let m = means[k];
                    let pts = minmax_decimate(
                        samples,
                        |s| (channel(s, k) - m) * 1e3,
                        start,
                        end,
                        columns,
                    );
                    let name = format!("{} (mean {m:+.4} g)", CHANNELS[k]);
                    p.line(Line::new(name, PlotPoints::new(pts)).color(colour(k)));
                }
            }
            p.auto_bounds().all()
        });
    let gyro = plot("gyroscope", 150.0, reset)
        .y_axis_label("gyro, °/s")
        .x_axis_label("time, s")
        .show(ui, |p| {
            for k in 3..6 {
                if settings.show[k] {
                    let pts = minmax_decimate(samples, |s| channel(s, k), start, end, columns);
                    p.line(Line::new(CHANNELS[k], PlotPoints::new(pts)).color(colour(k)));
                }
            }
            p.auto_bounds().all()
        });
    // Said above the charts on the next frame (below them it was off the page, under the
    // gyroscope's chart), from what this frame's charts report.
    let moved = !(accel.inner && gyro.inner);
    ui.ctx().data_mut(|d| d.insert_temp(moved_id, moved));
}

/// Grid lines at 1-2-5 steps, about four labelled ones over the visible range: egui_plot's
/// default powers of ten leave a ±3 mg noise band with one label ("0"), since a label needs
/// 20 px and 1 mg is less than that at this height.
pub fn nice_grid(input: egui_plot::GridInput) -> Vec<GridMark> {
    let (lo, hi) = input.bounds;
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return Vec::new();
    }
    let major = nice_step(span / 4.0);
    let minor = major / 5.0;
    let first = (lo / minor).ceil() as i64;
    let last = (hi / minor).floor() as i64;
    if last - first > 1000 {
        return Vec::new();
    }
    (first..=last)
        .map(|i| {
            let value = i as f64 * minor;
            let step_size = if i % 5 == 0 { major } else { minor };
            GridMark { value, step_size }
        })
        .collect()
}

/// A linear axis's tick to the decimals of its grid step, and never "-0" (a value a rounding
/// error below zero printed "0, -0, -1" on the gyro's axis).
pub fn tick(m: GridMark, _: &std::ops::RangeInclusive<f64>) -> String {
    let step = m.step_size.abs();
    if !(step.is_finite() && step > 0.0) {
        return String::new();
    }
    let d = (-step.log10().floor()).clamp(0.0, 8.0) as usize;
    let v = if m.value.abs() < step * 1e-6 {
        0.0
    } else {
        m.value
    };
    let t = format!("{v:.d$}");
    match t.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => t,
    }
}

/// The 1, 2 or 5 × 10ⁿ at or above `x` (> 0).
fn nice_step(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| *s >= x * (1.0 - 1e-12))
        .unwrap_or(10.0 * p)
}

/// The marks of a log10 axis over `lo..hi` (in decades) as `(log10 value, step, labelled)`,
/// `step` being the distance to the next labelled mark in decades (egui paints a label only
/// where that leaves room). Over three decades or more only the decades are labelled; over one
/// to three, 2 and 5 too; under one decade the marks are a linear 1-2-5 grid of the values, so
/// a floor read between 140 and 160 µg/√Hz still gets numbers on its axis (egui's decades left
/// such a plot with none).
fn log_marks(lo: f64, hi: f64) -> Vec<(f64, f64, bool)> {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) || span > 60.0 {
        return Vec::new();
    }
    if span < 1.0 {
        let (a, b) = (10f64.powf(lo), 10f64.powf(hi));
        let major = nice_step((b - a) / 4.0);
        let minor = major / 5.0;
        // A hair of slack: 10^log10(140) comes back as 139.99999999999997.
        let first = (a / minor - 1e-9).ceil() as i64;
        let last = (b / minor + 1e-9).floor() as i64;
        return (first..=last)
            .filter(|i| *i > 0)
            .map(|i| {
                let v = i as f64 * minor;
                let labelled = i % 5 == 0;
                let next = if labelled { major } else { minor };
                (v.log10(), ((v + next) / v).log10(), labelled)
            })
            .collect();
    }
    let some = span < 3.0;
    let mut out = Vec::new();
    for n in lo.floor() as i64..=hi.ceil() as i64 {
        for m in 1..=9 {
            let x = n as f64 + (m as f64).log10();
            if x < lo - 1e-12 || x > hi + 1e-12 {
                continue;
            }
            let labelled = m == 1 || (some && (m == 2 || m == 5));
            let step = match (labelled, some) {
                (true, true) => 2f64.log10(),
                (true, false) => 1.0,
                (false, _) => 0.05,
            };
            out.push((x, step, labelled));
        }
    }
    out
}

/// The grid of a log10 axis: see `log_marks`.
pub fn log_grid(input: egui_plot::GridInput) -> Vec<GridMark> {
    let (lo, hi) = input.bounds;
    log_marks(lo, hi)
        .into_iter()
        .map(|(value, step_size, _)| GridMark { value, step_size })
        .collect()
}

/// A log10 axis's tick as a plain number (0.01, 1, 150, or 1e-6 when far from 1), on the
/// labelled marks of `log_marks` only.
pub fn log_tick(m: GridMark, range: &std::ops::RangeInclusive<f64>) -> String {
    let marks = log_marks(*range.start(), *range.end());
    let Some(&(x, _, true)) = marks.iter().find(|(x, _, _)| (x - m.value).abs() < 1e-9) else {
        return String::new();
    };
    let v = 10f64.powf(x);
    if !(1e-3..1e5).contains(&v) {
        return format!("{v:.0e}");
    }
    // Enough decimals for the value's own leading digits (a 1-2-5 grid has two at most).
    let d = (1 - v.log10().floor() as i32).clamp(0, 6) as usize;
    let t = format!("{v:.d$}");
    if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        t
    }
}

/// A plot whose x axis (and y axis when `both`) is log10: [`log_grid`] and [`log_tick`].
pub fn log_axis(p: Plot<'_>, both: bool) -> Plot<'_> {
    let p = p.x_grid_spacer(log_grid).x_axis_formatter(log_tick);
    if both {
        p.y_grid_spacer(log_grid).y_axis_formatter(log_tick)
    } else {
        p
    }
}

/// The spectra as last computed: a Welch estimate over 20 s changes little in half a second,
/// and computing it on every frame was a share of the frame for nothing.
pub struct Spectra {
    welch: Welch,
    shown: Option<Computed>,
}

/// Spectra of the shown channels at one moment of the stream.
struct Computed {
    /// The time of the last sample they include.
    end_s: f64,
    /// The channels shown when they were computed.
    show: [bool; 6],
    rate_hz: f64,
    /// Per channel, log10 frequency against log10 amplitude density.
    lines: Vec<(usize, Vec<[f64; 2]>)>,
    /// Per channel, the noise floor in the plot's unit.
    floors: Vec<(usize, f64)>,
    /// The floors' 95 % half-width, a fraction of each ([`floor_rel95`]).
    rel95: f64,
}

/// The 95 % half-width of a Welch noise floor, a fraction of it, over `n` samples in segments of
/// `segment` overlapping by half: each bin's density averages K segments (a relative spread of
/// 1/(2√K) on the amplitude), and the floor, the median of the upper half's M bins, has
/// 1.2533/√M of that; 1.96 of it either side. It sets the live N's digits by the Noise page's one
/// rounding ([`crate::gui::widgets::numbers::interval_digits`]).
pub fn floor_rel95(n: usize, segment: usize) -> f64 {
    let half = (segment / 2).max(1);
    let k = (n.saturating_sub(segment) / half + 1) as f64;
    let m = (segment / 2 + 1).div_ceil(2).max(1) as f64;
    1.96 * 1.2533 / (2.0 * (k * m).sqrt())
}

impl Default for Spectra {
    fn default() -> Self {
        Spectra {
            welch: Welch::new(256),
            shown: None,
        }
    }
}

impl Spectra {
    /// How often the spectra follow the stream, in the stream's seconds.
    pub const EVERY_S: f64 = 0.5;

    /// The spectra for these samples: the last ones again unless the stream has moved on by
    /// [`Spectra::EVERY_S`], the channels shown changed, or the samples were replaced.
    fn update(&mut self, samples: &[Sample], rate_hz: f64, show: [bool; 6]) -> &Computed {
        let end_s = samples.last().map_or(f64::NAN, |s| s.t_s);
        let fresh = self.shown.as_ref().is_some_and(|c| {
            c.show == show
                && c.rate_hz == rate_hz
                && end_s >= c.end_s
                && end_s < c.end_s + Self::EVERY_S
        });
        if !fresh {
            self.shown = None;
        }
        self.shown
            .get_or_insert_with(|| compute(samples, rate_hz, &self.welch, show, end_s))
    }
}

/// Welch amplitude spectral density of the shown channels over the last 20 s.
fn compute(
    samples: &[Sample],
    rate_hz: f64,
    welch: &Welch,
    show: [bool; 6],
    end_s: f64,
) -> Computed {
    let n = ((20.0 * rate_hz) as usize).min(samples.len());
    let tail = &samples[samples.len() - n..];
    let freqs = welch.freqs(rate_hz);
    let mut floors = Vec::new();
    let lines: Vec<(usize, Vec<[f64; 2]>)> = (0..6)
        .filter(|&k| show[k])
        .filter_map(|k| {
            // One definition everywhere: Kalibr's continuous-time density N (the Noise page's),
            // which is the one-sided ASD Welch gives over √2; in the Noise page's units, µg/√Hz
            // for the accelerometer and °/√h (60 × °/s/√Hz) for the gyroscope.
            let scale = std::f64::consts::FRAC_1_SQRT_2 * if k < 3 { 1e6 } else { 60.0 };
            let x: Vec<f64> = tail.iter().map(|s| channel(s, k) * scale).collect();
            let asd = welch.asd(&x, rate_hz)?;
            floors.push((k, noise_floor(&asd)));
            Some((
                k,
                freqs
                    .iter()
                    .zip(&asd)
                    .skip(1)
                    .filter(|(_, a)| **a > 0.0)
                    .map(|(f, a)| [f.log10(), a.log10()])
                    .collect(),
            ))
        })
        .collect();
    Computed {
        end_s,
        show,
        rate_hz,
        lines,
        floors,
        rel95: floor_rel95(n, welch.len()),
    }
}

/// Welch amplitude spectral density of the shown channels over the last 20 s, log-log, one
/// plot per triad in its own unit, each with its noise floor as a dashed line.
pub fn spectrum(
    ui: &mut egui::Ui,
    samples: &[Sample],
    rate_hz: f64,
    spectra: &mut Spectra,
    settings: &PlotSettings,
) {
    let needs = spectra.welch.len();
    let freqs = spectra.welch.freqs(rate_hz);
    let c = spectra.update(samples, rate_hz, settings.show);
    let (lines, floors) = (&c.lines, &c.floors);
    ui.horizontal_wrapped(|ui| {
        ui.label("white noise N (the dashed floor; as the Noise page and Kalibr define it), each axis in its plot's colour:")
            .on_hover_text("the continuous-time noise density: the one-sided spectral density over √2. A random walk in the gyroscope's angle, °/√h, is the same figure as its rate density, 60 × °/s/√Hz");
        for (k, f) in floors {
            let unit = if *k < 3 { "µg/√Hz" } else { "°/√h" };
            let (lo, hi) = (f * (1.0 - c.rel95), f * (1.0 + c.rel95));
            let d = crate::gui::widgets::numbers::interval_digits(lo, hi);
            ui.colored_label(colour(*k), format!("{} {f:.d$} {unit}", CHANNELS[*k]))
                .on_hover_text(format!(
                    "over the last 20 s: {} {unit} (95 %), to the digits that interval supports, as the Noise page rounds its N",
                    crate::gui::widgets::numbers::within(*f, lo, hi)
                ));
        }
        if lines.is_empty() {
            ui.label(format!("(needs {needs} samples)"));
        }
    });
    let f_max = freqs.last().copied().unwrap_or(1.0).max(1e-3);
    let f_min = freqs.get(1).copied().unwrap_or(1e-3).max(1e-3);
    ui.columns(2, |cols| {
        for (col, (title, range, unit)) in cols.iter_mut().zip([
            ("accel spectrum", 0..3, "N, µg/√Hz"),
            ("gyro spectrum", 3..6, "N, °/√h"),
        ]) {
            let reset = reset_row(col, title);
            log_axis(keyless(title, 170.0, reset), true)
                .x_axis_label("frequency, Hz")
                .y_axis_label(unit)
                .show(col, |p| {
                    for (k, pts) in lines.iter().filter(|(k, _)| range.contains(k)) {
                        p.line(
                            Line::new(CHANNELS[*k], PlotPoints::new(pts.clone())).color(colour(*k)),
                        );
                    }
                    for (k, f) in floors.iter().filter(|(k, _)| range.contains(k)) {
                        if *f > 0.0 {
                            let y = f.log10();
                            let floor = vec![[f_min.log10(), y], [f_max.log10(), y]];
                            p.line(
                                Line::new(
                                    format!("{} floor", CHANNELS[*k]),
                                    PlotPoints::new(floor),
                                )
                                .color(colour(*k))
                                .style(egui_plot::LineStyle::dashed_loose()),
                            );
                        }
                    }
                });
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn at(t: f64, y: f64) -> Sample {
        Sample {
            t_s: t,
            accel: Vector3::new(y, 0.0, 0.0),
            gyro: Vector3::zeros(),
        }
    }

    #[test]
    fn grid_labels_about_four_round_values() {
        assert_eq!(nice_step(0.7), 1.0);
        assert_eq!(nice_step(1.5), 2.0);
        assert_eq!(nice_step(3.0), 5.0);
        assert_eq!(nice_step(0.02), 0.02);
        let marks = nice_grid(egui_plot::GridInput {
            bounds: (-3.2, 3.1),
            base_step_size: 0.01,
        });
        let labelled: Vec<f64> = marks
            .iter()
            .filter(|m| m.step_size == 2.0)
            .map(|m| m.value)
            .collect();
        assert_eq!(labelled, vec![-2.0, 0.0, 2.0]);
        assert!(marks.iter().all(|m| (-3.2..=3.1).contains(&m.value)));
    }

    fn labels(lo: f64, hi: f64) -> Vec<String> {
        log_marks(lo, hi)
            .into_iter()
            .map(|(value, step_size, _)| log_tick(GridMark { value, step_size }, &(lo..=hi)))
            .filter(|t| !t.is_empty())
            .collect()
    }

    #[test]
    fn a_log_axis_has_numbers_however_narrow_or_wide_its_range() {
        // Five decades: the decades alone.
        assert_eq!(labels(-2.5, 2.5), ["0.01", "0.1", "1", "10", "100"]);
        // Two decades: 1, 2, 5 in each.
        assert_eq!(labels(0.0, 2.0), ["1", "2", "5", "10", "20", "50", "100"]);
        // 140 to 160 (a noise floor read on the poses page): a linear grid, 5 apart.
        let (lo, hi) = (140f64.log10(), 160f64.log10());
        assert_eq!(labels(lo, hi), ["140", "145", "150", "155", "160"]);
        // Small values keep their decimals; tiny ones go to exponents.
        assert_eq!(
            labels(0.02f64.log10(), 0.03f64.log10()),
            ["0.02", "0.025", "0.03"]
        );
        assert_eq!(labels(-7.0, -5.0).first().map(String::as_str), Some("1e-7"));
        assert!(labels(0.0, 0.0).is_empty() && labels(f64::NAN, 1.0).is_empty());
    }

    #[test]
    fn decimation_keeps_every_spike_and_the_range() {
        let mut s: Vec<Sample> = (0..100_000)
            .map(|k| at(k as f64 * 0.001, (k % 7) as f64 * 1e-3))
            .collect();
        s[54_321].accel.x = 5.0;
        s[77_777].accel.x = -4.0;
        let pts = minmax_decimate(&s, |x| x.accel.x, 10.0, 90.0, 400);
        assert!(pts.len() <= 800);
        assert!(pts.iter().any(|p| p[1] == 5.0) && pts.iter().any(|p| p[1] == -4.0));
        assert!(pts.windows(2).all(|w| w[0][0] <= w[1][0]), "time order");
        assert!(pts.first().unwrap()[0] >= 10.0 && pts.last().unwrap()[0] <= 90.0);
    }
}
