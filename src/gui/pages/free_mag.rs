//! The magnetometer's part of the free pages: on the capture page, MotionCal's
//! coverage sphere filling as the unit turns and its four figures live against their
//! thresholds; on Results, the fit (field, inclination, hard and soft iron with 1σ), the raw and
//! corrected clouds in two projections with the fitted field's circle, the norm residual over
//! the session, the dip of each still window and what the fit warns of.

use crate::calib::mag::figures::{centre, gaps_pct, GAPS_MAX_PCT, REGIONS};
use crate::calib::mag::{MagFit, MagFrame};
use crate::gui::state::free_mag::{judged, Judged, MagLive, MagOutcome};
use crate::gui::widgets::globe::{self, Dot};
use crate::gui::widgets::numbers::digits;
use crate::gui::widgets::palette::{DONE, HOLDING, REJECTED, TODO};
use egui_plot::{Bar, BarChart, Line, PlotPoints, Points};
use nalgebra::Vector3;

/// A region with this many samples or more counts as covered (MotionCal: gaps add nothing).
const COVERED: usize = 3;

/// The raw cloud's colour on the Results plots.
const RAW: egui::Color32 = egui::Color32::from_rgb(150, 150, 160);

/// MotionCal's four figures against their thresholds: the name, the number and the limit, and
/// pass or FAIL in its colour.
fn figures_grid(ui: &mut egui::Ui, id: &str, rows: &[Judged]) {
    egui::Grid::new(id).striped(true).show(ui, |ui| {
        for j in rows {
            ui.label(format!("MotionCal {}", j.name));
            let value = if j.value.is_finite() {
                format!("{:.1} %", j.value)
            } else {
                "—".into()
            };
            let (mark, c) = if j.pass() {
                ("pass", DONE)
            } else {
                ("FAIL", REJECTED)
            };
            ui.colored_label(c, format!("{value} (limit {} %)", j.limit));
            ui.colored_label(c, mark);
            ui.end_row();
        }
    });
}

fn coverage_dots(live: &MagLive) -> Vec<Dot> {
    let mut dots: Vec<Dot> = (0..REGIONS)
        .map(|k| {
            let n = live.regions.get(k).copied().unwrap_or(0);
            Dot {
                direction: centre(k),
                colour: match n {
                    0 => TODO.gamma_multiply(0.5),
                    n if n < COVERED => HOLDING,
                    _ => DONE,
                },
                ring: false,
            }
        })
        .collect();
    if let Some(d) = live.now {
        dots.push(Dot {
            direction: d,
            colour: REJECTED,
            ring: true,
        });
    }
    dots
}

/// How much of the sphere the field has covered, by MotionCal's one rule (its gaps figure of
/// the regions' counts against its limit): the sphere's colour, its count and the verdict all
/// say this.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coverage {
    /// Regions with `COVERED` (3) samples or more.
    pub full: usize,
    /// Regions with one sample or two (they count in part).
    pub partial: usize,
    /// MotionCal's gaps figure, % of the sphere not covered.
    pub gaps_pct: f64,
}

impl Coverage {
    /// Of the regions' sample counts.
    pub fn of(regions: &[usize]) -> Self {
        Self {
            full: regions.iter().filter(|&&n| n >= COVERED).count(),
            partial: regions
                .iter()
                .filter(|&&n| (1..COVERED).contains(&n))
                .count(),
            gaps_pct: gaps_pct(regions),
        }
    }

    /// Covered enough: the gaps figure below MotionCal's limit.
    pub fn enough(&self) -> bool {
        self.gaps_pct < GAPS_MAX_PCT
    }

    /// The count and the verdict in one sentence.
    pub fn said(&self) -> String {
        let verdict = if self.enough() {
            "covered enough"
        } else {
            "not yet: turn the unit so the field points into the grey regions"
        };
        format!(
            "Sphere {:.0} % covered ({} of {REGIONS} regions with {COVERED} samples or more, {} with one or two; MotionCal asks for {:.0} % or more): {verdict}",
            (100.0 - self.gaps_pct).max(0.0),
            self.full,
            self.partial,
            100.0 - GAPS_MAX_PCT
        )
    }
}

/// The capture page's magnetometer panel: the coverage sphere and the live figures.
pub fn live_panel(ui: &mut egui::Ui, live: &MagLive) {
    ui.strong(format!(
        "Magnetometer: turn the unit through every attitude until the sphere turns green ({:.0} % of it covered)",
        100.0 - GAPS_MAX_PCT
    ));
    let cover = Coverage::of(&live.regions);
    let how = if live.corrected {
        "corrected by the live fit"
    } else {
        "raw, before a live fit"
    };
    let tint = cover.enough().then_some(DONE);
    globe::tinted(ui, 75.0, &coverage_dots(live), tint).on_hover_text(format!(
        "MotionCal's 100 regions of the sphere by the field's direction ({how}): green with {COVERED} samples or more, amber with one or two, grey none; the ring where the field points now. MotionCal's gaps figure counts a region with no sample 1 %, with one 0.2 %, with two 0.01 %; the sphere turns green when the gaps are under {GAPS_MAX_PCT} %."
    ));
    ui.colored_label(if cover.enough() { DONE } else { HOLDING }, cover.said());
    ui.label(format!("{} samples with a field", live.samples));
    let Some(f) = &live.figures else {
        ui.colored_label(
            TODO,
            format!(
                "MotionCal's figures: once the field can be fitted ({})",
                live.why.as_deref().unwrap_or("more attitudes")
            ),
        );
        return;
    };
    let rows = judged(f);
    let failing = rows.iter().filter(|j| !j.pass()).count();
    if failing == 0 {
        ui.colored_label(DONE, "All four figures within MotionCal's limits");
    } else {
        ui.colored_label(
            HOLDING,
            format!("{failing} of 4 figures not yet within MotionCal's limits"),
        );
    }
    figures_grid(ui, "mag live figures", &rows);
    if let Some(field) = live.field_ut {
        ui.label(format!(
            "Field so far: {field:.1} µT (the sensor's own scale; the holds align it on Results)"
        ));
    }
}

/// A vector and its 1σ to the digits the largest 1σ supports.
fn vec3(v: &Vector3<f64>, sd: &Vector3<f64>) -> String {
    let d = digits(sd.amax());
    format!(
        "({:+.d$} {:+.d$} {:+.d$}) ± ({:.d$} {:.d$} {:.d$})",
        v.x, v.y, v.z, sd.x, sd.y, sd.z
    )
}

/// The fitted numbers with their 1σ.
fn numbers(ui: &mut egui::Ui, f: &MagFit) {
    let frame = match f.frame {
        MagFrame::Accelerometer => "the accelerometer's frame (aligned by the holds)",
        MagFrame::Magnetometer => {
            "the magnetometer's own axes (symmetric soft iron: too few holds to align it)"
        }
    };
    ui.label(format!("corrected = W (raw − b), µT, in {frame}"));
    egui::Grid::new("mag numbers").striped(true).show(ui, |ui| {
        let how = if f.field_given {
            "given by the plan"
        } else {
            "not measured: the scale is fixed by det W = 1 (the sensor's mean gain); give the site's field in the plan"
        };
        ui.label("field");
        ui.monospace(format!("{:.2} µT ({how})", f.field_ut));
        ui.end_row();
        if let (Some(i), Some(s)) = (f.inclination_deg, f.inclination_std) {
            ui.label("inclination (dip)");
            let d = digits(s);
            ui.monospace(format!("{i:.d$} ± {s:.d$}°"));
            ui.end_row();
            ui.label("chip turned against the accelerometer");
            ui.monospace(format!("{:.2}°", f.rotation_deg));
            ui.end_row();
        }
        ui.label("hard iron b");
        ui.monospace(format!("{} µT", vec3(&f.hard_iron, &f.hard_iron_std)));
        ui.end_row();
        for i in 0..3 {
            ui.label(if i == 0 { "soft iron W" } else { "" });
            let row = f.soft_iron.row(i).transpose();
            let sd = f.soft_iron_std.row(i).transpose();
            ui.monospace(vec3(&row, &sd));
            ui.end_row();
        }
        ui.label("field strength residual");
        ui.monospace(format!(
            "{:.3} µT rms over {} of {} samples (the first, direct ellipsoid fit: {:.3} µT)",
            f.norm_rms_ut, f.used, f.samples, f.algebraic_norm_rms_ut
        ))
        .on_hover_text("the rms of |W (raw − b)| − field, the corrected reading's strength against the fitted field; the first fit is Li & Griffiths' least-squares ellipsoid, which the final fit refines on the strength itself");
        ui.end_row();
    });
}

/// The points of one projection (`a`, `b` the axes) of a cloud.
fn projection(cloud: &[Vector3<f64>], a: usize, b: usize) -> PlotPoints<'static> {
    PlotPoints::new(cloud.iter().map(|v| [v[a], v[b]]).collect())
}

fn circle(r: f64) -> PlotPoints<'static> {
    PlotPoints::new(
        (0..=120)
            .map(|k| {
                let t = k as f64 / 120.0 * std::f64::consts::TAU;
                [r * t.cos(), r * t.sin()]
            })
            .collect(),
    )
}

/// The raw and corrected clouds in the x–y and x–z projections, the fitted field's circle.
fn clouds(ui: &mut egui::Ui, m: &MagOutcome, field: f64) {
    ui.columns(2, |cols| {
        for (col, (b, name)) in cols.iter_mut().zip([(1, "y"), (2, "z")]) {
            let reset = crate::gui::widgets::plots::reset_row(
                col,
                format!("Field x–{name}, µT: raw (grey) and corrected (green), the fitted field's circle"),
            );
            crate::gui::widgets::plots::plot(("mag cloud", name), 260.0, reset)
                .data_aspect(1.0)
                .x_axis_label("x, µT")
                .y_axis_label(format!("{name}, µT"))
                .show(col, |p| {
                    p.points(
                        Points::new("raw", projection(&m.raw, 0, b))
                            .color(RAW)
                            .radius(1.5),
                    );
                    p.points(
                        Points::new("corrected", projection(&m.corrected, 0, b))
                            .color(DONE)
                            .radius(1.5),
                    );
                    p.line(Line::new(format!("{field:.1} µT"), circle(field)).color(HOLDING));
                });
        }
    });
}

/// The norm residual over the session and the dip of each still window about the fitted one.
fn residuals(ui: &mut egui::Ui, m: &MagOutcome, f: &MagFit) {
    ui.columns(2, |cols| {
        let reset = crate::gui::widgets::plots::reset_row(
            &mut cols[0],
            egui::RichText::new(
                "Corrected field strength against the fitted field, over the session, µT",
            ),
        );
        crate::gui::widgets::plots::plot("mag norm residual", 160.0, reset)
            .x_axis_label("time, s")
            .show(&mut cols[0], |p| {
                p.points(
                    Points::new("µT", PlotPoints::new(m.residual.clone()))
                        .color(egui::Color32::LIGHT_BLUE)
                        .radius(1.2),
                );
            });
        let Some(incl) = f.inclination_deg else {
            cols[1].label("No dip per hold: the fit is not aligned by the holds.");
            return;
        };
        let reset = crate::gui::widgets::plots::reset_row(
            &mut cols[1],
            format!("Dip per hold about the fitted {incl:.2}°, °"),
        );
        let bars: Vec<Bar> = f
            .window_dips_deg
            .iter()
            .enumerate()
            .map(|(k, d)| {
                Bar::new((k + 1) as f64, d - incl)
                    .width(0.7)
                    .fill(egui::Color32::LIGHT_BLUE)
            })
            .collect();
        crate::gui::widgets::plots::keyless("mag window dips", 160.0, reset)
            .x_axis_label("hold")
            .show(&mut cols[1], |p| {
                p.bar_chart(BarChart::new("°", bars));
            });
    });
}

/// One line under the Results card: the magnetometer fitted, its field and dip, its figures.
pub fn summary(ui: &mut egui::Ui, f: &MagFit) {
    let failing = judged(&f.motioncal).iter().filter(|j| !j.pass()).count();
    let dip = f
        .inclination_deg
        .map_or(String::new(), |i| format!(", dip {i:.2}°"));
    let (verdict, c) = if failing == 0 {
        ("MotionCal's four figures pass".to_string(), DONE)
    } else {
        (format!("{failing} of MotionCal's 4 figures fail"), REJECTED)
    };
    ui.colored_label(
        c,
        format!(
            "Magnetometer fitted: {}{dip}; {verdict} (its section below, after the tables)",
            field_words(f)
        ),
    );
}

/// The corrected field's strength in words: the data do not measure it (`k W` and `k F` fit
/// alike), so it is the site's field the plan gives, or the number the normalisation
/// (`det W = 1`, the sensor's mean gain) fixes, as `memscal fit` says it.
pub fn field_words(f: &MagFit) -> String {
    if f.field_given {
        format!(
            "field {:.2} µT (the site's field, as the plan gives it)",
            f.field_ut
        )
    } else {
        format!(
            "field strength not measured ({:.2} µT is fixed by the normalisation det W = 1, the \
             sensor's mean gain; give the site's field in the plan's [magnetometer] field_ut)",
            f.field_ut
        )
    }
}

/// The dip's scatter over the holds in words: how far, and whether the noise explains it (its
/// χ² per degree of freedom under 2).
pub fn dip_words(holds: usize, rms_deg: f64, chi2_dof: f64) -> String {
    let why = if chi2_dof < 2.0 {
        "as the readings' noise alone scatters it".to_string()
    } else {
        format!(
            "{:.1}× what the readings' noise explains: iron nearby, or a field that changed during the session",
            chi2_dof.sqrt()
        )
    };
    format!("The field's dip over the {holds} holds: {rms_deg:.3}° rms about the fitted dip, {why}")
}

/// The Results page's magnetometer section.
pub fn results(ui: &mut egui::Ui, m: &MagOutcome) {
    ui.separator();
    ui.strong("Magnetometer");
    let f = match &m.fit {
        Ok(f) => f,
        Err(e) => {
            ui.colored_label(
                REJECTED,
                format!(
                    "Not calibrated, left out of the file: {}",
                    crate::gui::plain(&e.to_string())
                ),
            );
            ui.label("The accelerometer and gyroscope above are calibrated without it. To include it: back to the orientations, turn the unit through more attitudes (every face, and about each face's vertical), then fit again.");
            return;
        }
    };
    let rows = judged(&f.motioncal);
    let failing = rows.iter().filter(|j| !j.pass()).count();
    if failing == 0 {
        ui.colored_label(
            DONE,
            "Magnetometer: MotionCal's four figures within their limits",
        );
    } else {
        ui.colored_label(
            REJECTED,
            format!("Magnetometer: {failing} of MotionCal's 4 figures out of their limits"),
        );
    }
    // Full width, one after the other: a column too narrow for a row would widen the page.
    figures_grid(ui, "mag results figures", &rows);
    if !f.window_dips_deg.is_empty() {
        ui.label(dip_words(f.window_dips_deg.len(), f.dip_rms_deg, f.dip_chi2_dof))
            .on_hover_text(format!(
                "the dip of each hold about the fitted inclination: χ²/dof {:.2} (1 when the scatter is the readings' noise alone)",
                f.dip_chi2_dof
            ));
    }
    numbers(ui, f);
    for w in &f.warnings {
        ui.colored_label(HOLDING, crate::gui::plain(&format!("warning: {w}")));
    }
    clouds(ui, m, f.field_ut);
    residuals(ui, m, f);
}
