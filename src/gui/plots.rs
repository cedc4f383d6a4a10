//! Live plots: channels over a rolling window with min/max decimation per pixel column, and
//! Welch spectra on log-log axes.

use crate::calib::samples::Sample;
use crate::calib::spectra::{noise_floor, Welch};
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

pub const CHANNELS: [&str; 6] = ["ax", "ay", "az", "gx", "gy", "gz"];

/// Display value of channel `k`: g for the accelerometer, °/s for the gyroscope.
pub fn channel(s: &Sample, k: usize) -> f64 {
    let g = crate::calib::plan::STANDARD_GRAVITY;
    match k {
        0..=2 => s.accel[k] / g,
        _ => s.gyro[k - 3].to_degrees(),
    }
}

#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct PlotSettings {
    pub window_s: f64,
    pub paused: bool,
    pub show: [bool; 6],
}

impl Default for PlotSettings {
    fn default() -> Self {
        PlotSettings {
            window_s: 10.0,
            paused: false,
            show: [true; 6],
        }
    }
}

/// Channel toggles, pause and the two time-series plots.
pub fn time_series(
    ui: &mut egui::Ui,
    samples: &[Sample],
    settings: &mut PlotSettings,
    frozen_end: &mut f64,
) {
    ui.horizontal(|ui| {
        ui.checkbox(&mut settings.paused, "Pause");
        for (k, name) in CHANNELS.iter().enumerate() {
            ui.checkbox(&mut settings.show[k], *name);
        }
        ui.add(
            egui::Slider::new(&mut settings.window_s, 1.0..=120.0)
                .text("window, s")
                .logarithmic(true),
        );
    });
    let end = if settings.paused {
        *frozen_end
    } else {
        samples.last().map_or(0.0, |s| s.t_s)
    };
    *frozen_end = end;
    let start = end - settings.window_s;
    let columns = ui.available_width().max(100.0) as usize;
    for (title, range, unit) in [("accelerometer", 0..3, "g"), ("gyroscope", 3..6, "°/s")] {
        Plot::new(title)
            .height(150.0)
            .legend(Legend::default())
            .y_axis_label(unit)
            .allow_scroll(false)
            .show(ui, |p| {
                for k in range {
                    if settings.show[k] {
                        let pts = minmax_decimate(samples, |s| channel(s, k), start, end, columns);
                        p.line(Line::new(CHANNELS[k], PlotPoints::new(pts)));
                    }
                }
            });
    }
}

/// Welch amplitude spectral density of the shown channels over the last `window_s`, log-log.
pub fn spectrum(
    ui: &mut egui::Ui,
    samples: &[Sample],
    rate_hz: f64,
    welch: &Welch,
    settings: &PlotSettings,
) {
    let n = ((20.0 * rate_hz) as usize).min(samples.len());
    let tail = &samples[samples.len() - n..];
    let freqs = welch.freqs(rate_hz);
    let mut floors = Vec::new();
    let lines: Vec<(usize, Vec<[f64; 2]>)> = (0..6)
        .filter(|&k| settings.show[k])
        .filter_map(|k| {
            let x: Vec<f64> = tail.iter().map(|s| channel(s, k)).collect();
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
    ui.horizontal_wrapped(|ui| {
        ui.label("noise floor:");
        for (k, f) in &floors {
            let unit = if *k < 3 { "µg/√Hz" } else { "°/s/√Hz" };
            let v = if *k < 3 { f * 1e6 } else { *f };
            ui.label(format!("{} {v:.3} {unit}", CHANNELS[*k]));
        }
        if lines.is_empty() {
            ui.label(format!("(needs {} samples)", welch.len()));
        }
    });
    let log_fmt =
        |m: GridMark, _: &std::ops::RangeInclusive<f64>| format!("{:.3e}", 10f64.powf(m.value));
    Plot::new("spectrum")
        .height(170.0)
        .legend(Legend::default())
        .x_axis_label("Hz")
        .y_axis_label("g/√Hz, °/s/√Hz")
        .x_axis_formatter(log_fmt)
        .y_axis_formatter(log_fmt)
        .show(ui, |p| {
            for (k, pts) in lines {
                p.line(Line::new(CHANNELS[k], PlotPoints::new(pts)));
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
            temp_c: f64::NAN,
        }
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
