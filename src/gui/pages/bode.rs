//! The Bode plot of the oscillating table's result: per gyro axis, the measured gain
//! (dB) and phase (°) against log frequency, with the fitted delay-plus-low-pass model.

use crate::calib::core::axis::AXIS_NAMES;
use crate::calib::dynamic::{AxisResponse, DynamicResult};
use egui_plot::{Line, PlotPoints, Points};

/// Points of the model curve per decade.
const PER_DECADE: usize = 40;

/// The model over the measured band and a little beyond, as `(log10 f, gain dB, phase °)`.
fn model_curve(a: &AxisResponse) -> Vec<[f64; 3]> {
    let (Some(m), Some(lo), Some(hi)) = (a.model, a.samples.first(), a.samples.last()) else {
        return Vec::new();
    };
    let (l0, l1) = ((lo.freq_hz / 2.0).log10(), (hi.freq_hz * 2.0).log10());
    let n = ((l1 - l0) * PER_DECADE as f64).ceil().max(2.0) as usize;
    (0..=n)
        .map(|k| {
            let lf = l0 + (l1 - l0) * k as f64 / n as f64;
            let f = 10f64.powf(lf);
            let phase = if m.with_phase {
                m.model.phase_deg(f)
            } else {
                f64::NAN
            };
            [lf, 20.0 * m.model.relative_gain(f).log10(), phase]
        })
        .collect()
}

/// `value ± σ` with σ to two significant figures and the value to the same decimals (at
/// least `min`, at most 6): a σ far below the last printed decimal would read as ± 0.
pub(crate) fn with_std(value: f64, std: f64, min: usize) -> String {
    let decimals = if std.is_finite() && std > 0.0 {
        (1.0 - std.log10().floor()).clamp(min as f64, 6.0) as usize
    } else {
        min
    };
    format!("{value:.decimals$} ± {std:.decimals$}")
}

/// Whether a bandwidth lies beyond the highest frequency measured, and then the words for it:
/// the model's −3 dB point is an extrapolation there, not a measurement.
pub fn beyond(a: &AxisResponse, bandwidth_hz: f64) -> Option<String> {
    let top = a.samples.iter().map(|s| s.freq_hz).fold(f64::NAN, f64::max);
    (bandwidth_hz > top).then(|| {
        // The frequency as the table's own estimate of it, to four significant figures (the
        // estimate carries digits nothing else supports).
        let decimals = (3.0 - top.abs().log10().floor()).clamp(0.0, 6.0) as usize;
        format!(
            " (extrapolated: beyond the highest frequency measured, {top:.decimals$} Hz, by {:.1}×)",
            bandwidth_hz / top
        )
    })
}

/// One sentence per axis: the bandwidth and the pure delay with their 1σ, and the total
/// low-frequency lag (the group delay, with its 1σ) said in words: a technician reads it as a lag.
pub fn summary(a: &AxisResponse) -> String {
    let name = AXIS_NAMES[a.axis];
    match a.model {
        Some(m) if m.with_phase => format!(
            "gyro {name}: −3 dB at {} Hz{}, pure delay {} ms; at low frequencies the output lags \
             the table by {} ms in all (the delay plus the low-pass filter's own lag)",
            with_std(m.model.bandwidth_hz(), m.bandwidth_std_hz, 2),
            beyond(a, m.model.bandwidth_hz()).unwrap_or_default(),
            with_std(m.model.delay_s * 1e3, m.std[1] * 1e3, 3),
            with_std(m.model.group_delay_s() * 1e3, m.group_delay_std_s * 1e3, 3)
        ),
        Some(m) => format!(
            "gyro {name}: −3 dB at {} Hz{} (gain only: no table_dps, no delay)",
            with_std(m.model.bandwidth_hz(), m.bandwidth_std_hz, 2),
            beyond(a, m.model.bandwidth_hz()).unwrap_or_default()
        ),
        None => format!("gyro {name}: too few frequencies for a model"),
    }
}

/// The Bode plots, one pair per driven axis, under the result's reference note.
pub fn ui(ui: &mut egui::Ui, r: &DynamicResult) {
    ui.strong("Frequency response (oscillating table)");
    ui.label(crate::gui::plain(r.reference_note()));
    for a in r.axes.iter().flatten() {
        ui.label(crate::gui::plain(&summary(a)));
        let name = AXIS_NAMES[a.axis];
        let curve = model_curve(a);
        let measured: Vec<[f64; 3]> = a
            .samples
            .iter()
            .map(|s| {
                [
                    s.freq_hz.log10(),
                    20.0 * s.gain.log10(),
                    s.phase_deg.unwrap_or(f64::NAN),
                ]
            })
            .collect();
        ui.columns(2, |cols| {
            for (k, (col, (what, unit))) in cols
                .iter_mut()
                .zip([("gain", "dB"), ("phase", "°")])
                .enumerate()
            {
                let pick = |v: &[[f64; 3]]| -> Vec<[f64; 2]> {
                    v.iter()
                        .filter(|p| p[k + 1].is_finite())
                        .map(|p| [p[0], p[k + 1]])
                        .collect()
                };
                let reset =
                    crate::gui::widgets::plots::reset_row(col, format!("gyro {name} {what}"));
                let p =
                    crate::gui::widgets::plots::plot(format!("bode {name} {what}"), 150.0, reset);
                crate::gui::widgets::plots::log_axis(p, false)
                    .x_axis_label("frequency, Hz")
                    .y_axis_label(unit)
                    .show(col, |p| {
                        p.line(Line::new("model", PlotPoints::new(pick(&curve))));
                        p.points(
                            Points::new(
                                format!("{name} measured"),
                                PlotPoints::new(pick(&measured)),
                            )
                            .radius(3.0),
                        );
                    });
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::dynamic::ResponseSample;

    fn measured_at(freqs: &[f64]) -> AxisResponse {
        let samples = freqs
            .iter()
            .enumerate()
            .map(|(k, &f)| ResponseSample {
                planned_hz: f.round(),
                freq_hz: f,
                gain: 1.0,
                gain_std: 1e-4,
                phase_deg: Some(0.0),
                phase_std_deg: 0.01,
                segment: k,
            })
            .collect();
        AxisResponse {
            axis: 0,
            samples,
            model: None,
        }
    }

    #[test]
    fn an_extrapolated_bandwidth_names_the_highest_frequency_to_four_figures() {
        // The table's frequency as estimated from the data: digits nothing supports.
        let a = measured_at(&[1.0000000001, 5.00000000033, 20.00000000202384]);
        let said = beyond(&a, 72.63).unwrap();
        assert!(said.contains(" 20.00 Hz, by 3.6×"), "{said}");
        assert!(!said.contains("0000000"), "{said}");
        let low = beyond(&measured_at(&[0.1, 0.5000000123]), 2.0).unwrap();
        assert!(low.contains(" 0.5000 Hz, by 4.0×"), "{low}");
        // Within the measured range there is nothing to say.
        assert_eq!(beyond(&a, 15.0), None);
    }
}
