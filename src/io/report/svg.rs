//! The certificate's plots, drawn as inline SVG by hand: horizontal bars (a residual per pose
//! and rate step) and log-log curves (the Allan deviation). System fonts only; nothing fetched.

use super::escape;
use std::fmt::Write as _;

/// Plot width in SVG units (the page's content width at 96 dpi is about 680).
const WIDTH: f64 = 680.0;
const FONT: &str = "font-family=\"system-ui, 'DejaVu Sans', Arial, sans-serif\" font-size=\"10\"";
/// One colour per axis x, y, z.
pub const AXIS_COLOURS: [&str; 3] = ["#c0392b", "#27ae60", "#2c6fbb"];

/// One bar: its label and value (≥ 0 drawn from 0; NaN is "not measured").
pub struct Bar {
    /// The text under the bar.
    pub label: String,
    /// Its height, in the chart's unit.
    pub value: f64,
}

/// A round step for about `n` ticks over `0..max`.
fn tick_step(max: f64, n: f64) -> f64 {
    let raw = (max / n).max(f64::MIN_POSITIVE);
    let mag = 10f64.powf(raw.log10().floor());
    let f = raw / mag;
    let nice = if f <= 1.0 {
        1.0
    } else if f <= 2.0 {
        2.0
    } else if f <= 5.0 {
        5.0
    } else {
        10.0
    };
    nice * mag
}

/// Horizontal bars, one row per bar, with `unit` under the axis.
pub fn bars(title: &str, unit: &str, bars: &[Bar]) -> String {
    let (left, right, top, row) = (120.0, 20.0, 24.0, 14.0);
    let plot_w = WIDTH - left - right;
    let height = top + row * bars.len().max(1) as f64 + 34.0;
    let max = bars
        .iter()
        .map(|b| b.value.abs())
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let step = tick_step(if max > 0.0 { max } else { 1.0 }, 5.0);
    let top_value = (max / step).ceil().max(1.0) * step;
    let x = |v: f64| left + plot_w * (v / top_value);
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"plot\" viewBox=\"0 0 {WIDTH} {height}\" width=\"{WIDTH}\" height=\"{height}\" role=\"img\" aria-label=\"{}\" {FONT}>",
        escape(title)
    );
    let _ = write!(
        s,
        "<text x=\"{left}\" y=\"14\" font-weight=\"bold\">{}</text>",
        escape(title)
    );
    let axis_y = top + row * bars.len().max(1) as f64;
    let mut t = 0.0;
    while t <= top_value * (1.0 + 1e-9) {
        let _ = write!(
            s,
            "<line x1=\"{0:.1}\" y1=\"{top}\" x2=\"{0:.1}\" y2=\"{axis_y}\" stroke=\"#ddd\"/><text x=\"{0:.1}\" y=\"{1:.1}\" text-anchor=\"middle\">{2}</text>",
            x(t),
            axis_y + 12.0,
            format_tick(t)
        );
        t += step;
    }
    for (i, b) in bars.iter().enumerate() {
        let y = top + row * i as f64;
        let _ = write!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>",
            left - 4.0,
            y + row - 3.0,
            escape(&b.label)
        );
        if b.value.is_finite() {
            let _ = write!(
                s,
                "<rect x=\"{left}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"#2c6fbb\"><title>{}: {:.4} {}</title></rect>",
                y + 2.0,
                (x(b.value.abs()) - left).max(0.5),
                row - 4.0,
                escape(&b.label),
                b.value,
                escape(unit)
            );
        } else {
            let _ = write!(
                s,
                "<text x=\"{:.1}\" y=\"{:.1}\">not measured</text>",
                left + 4.0,
                y + row - 3.0
            );
        }
    }
    let _ = write!(
        s,
        "<line x1=\"{left}\" y1=\"{axis_y}\" x2=\"{:.1}\" y2=\"{axis_y}\" stroke=\"#333\"/><text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text></svg>",
        WIDTH - right,
        left + plot_w / 2.0,
        axis_y + 28.0,
        escape(unit)
    );
    s
}

/// A tick's number: few digits, no trailing zeros.
fn format_tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.len() > 8 {
        format!("{v:.1e}")
    } else {
        s.to_string()
    }
}

/// One curve: a name and points (x, y), both > 0 to be drawn on log axes.
pub struct Curve {
    /// The legend's text.
    pub name: String,
    /// Its colour, CSS (`#c0392b`; [`AXIS_COLOURS`] per axis).
    pub colour: &'static str,
    /// The points, in order of x.
    pub points: Vec<(f64, f64)>,
}

/// Log-log curves with decade grid lines.
pub fn loglog(title: &str, x_unit: &str, y_unit: &str, curves: &[Curve]) -> String {
    let (left, right, top, bottom) = (70.0, 90.0, 24.0, 36.0);
    let height = 260.0;
    let pts = || {
        curves
            .iter()
            .flat_map(|c| &c.points)
            .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
    };
    let lg = |v: f64| v.log10();
    let range = |f: &dyn Fn(&(f64, f64)) -> f64| {
        let (lo, hi) = pts().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(lg(f(p))), hi.max(lg(f(p))))
        });
        if lo.is_finite() {
            (lo.floor(), hi.ceil().max(lo.floor() + 1.0))
        } else {
            (0.0, 1.0)
        }
    };
    let (x0, x1) = range(&|p| p.0);
    let (y0, y1) = range(&|p| p.1);
    let (pw, ph) = (WIDTH - left - right, height - top - bottom);
    let px = |v: f64| left + pw * (lg(v) - x0) / (x1 - x0);
    let py = |v: f64| top + ph * (1.0 - (lg(v) - y0) / (y1 - y0));
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"plot\" viewBox=\"0 0 {WIDTH} {height}\" width=\"{WIDTH}\" height=\"{height}\" role=\"img\" aria-label=\"{}\" {FONT}><text x=\"{left}\" y=\"14\" font-weight=\"bold\">{}</text>",
        escape(title),
        escape(title)
    );
    for d in x0 as i32..=x1 as i32 {
        let v = 10f64.powi(d);
        let _ = write!(
            s,
            "<line x1=\"{0:.1}\" y1=\"{top}\" x2=\"{0:.1}\" y2=\"{1:.1}\" stroke=\"#ddd\"/><text x=\"{0:.1}\" y=\"{2:.1}\" text-anchor=\"middle\">1e{d}</text>",
            px(v),
            top + ph,
            top + ph + 12.0
        );
    }
    for d in y0 as i32..=y1 as i32 {
        let v = 10f64.powi(d);
        let _ = write!(
            s,
            "<line x1=\"{left}\" y1=\"{0:.1}\" x2=\"{1:.1}\" y2=\"{0:.1}\" stroke=\"#ddd\"/><text x=\"{2:.1}\" y=\"{3:.1}\" text-anchor=\"end\">1e{d}</text>",
            py(v),
            left + pw,
            left - 4.0,
            py(v) + 3.0
        );
    }
    for (k, c) in curves.iter().enumerate() {
        let path: Vec<String> = c
            .points
            .iter()
            .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
            .map(|&(x, y)| format!("{:.1},{:.1}", px(x), py(y)))
            .collect();
        let _ = write!(
            s,
            "<polyline fill=\"none\" stroke=\"{0}\" stroke-width=\"1.5\" points=\"{1}\"/><text x=\"{2:.1}\" y=\"{3:.1}\" fill=\"{0}\">{4}</text>",
            c.colour,
            path.join(" "),
            left + pw + 8.0,
            top + 12.0 + 14.0 * k as f64,
            escape(&c.name)
        );
    }
    let _ = write!(
        s,
        "<rect x=\"{left}\" y=\"{top}\" width=\"{pw:.1}\" height=\"{ph:.1}\" fill=\"none\" stroke=\"#333\"/><text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text><text x=\"12\" y=\"{:.1}\" transform=\"rotate(-90 12 {:.1})\" text-anchor=\"middle\">{}</text></svg>",
        left + pw / 2.0,
        height - 6.0,
        escape(x_unit),
        top + ph / 2.0,
        top + ph / 2.0,
        escape(y_unit)
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_numbers() {
        assert_eq!(tick_step(7.3, 5.0), 2.0);
        assert_eq!(tick_step(0.42, 5.0), 0.1);
        assert_eq!(format_tick(0.5), "0.5");
        assert_eq!(format_tick(20.0), "20");
    }

    #[test]
    fn a_bar_is_as_long_as_its_value_and_labels_are_escaped() {
        let svg = bars(
            "t",
            "mg",
            &[
                Bar {
                    label: "a<b".into(),
                    value: 10.0,
                },
                Bar {
                    label: "c".into(),
                    value: 5.0,
                },
            ],
        );
        assert!(svg.contains("a&lt;b"));
        // The axis ends at 10 (ticks of 2): bar 1 spans the whole plot, bar 2 half of it.
        let plot_w = WIDTH - 120.0 - 20.0;
        assert!(svg.contains(&format!("width=\"{:.1}\"", plot_w)));
        assert!(svg.contains(&format!("width=\"{:.1}\"", plot_w / 2.0)));
    }
}
