//! Step 5: first whether the unit meets its tolerance (PASS/FAIL on the calibration data),
//! then its parameters in the units technicians use; the three methods, both forms and the
//! estimators' plots under "Details".

use crate::calib::core::model::{Triad, PARAM_NAMES};
use crate::calib::estimate::fit::{FitReport, TriadFit};
use crate::calib::estimate::ls::ModelScope;
use crate::calib::estimate::quality::agreement;
use crate::calib::verify::{Check, Verification};
use crate::gui::state::errors::VerifyLoadError;
use crate::gui::state::session::{FitState, ResultsView, Session};
use crate::gui::state::settings::Settings;
use crate::gui::state::wizard::{Action, Step};
use crate::gui::widgets::numbers::{digits, signed_against, technician, to_two};
use crate::gui::widgets::palette::{DONE, REJECTED};
use egui::Color32;
use egui_plot::{Bar, BarChart, Line, PlotPoints, Points};

/// The Results page's own state: the PASS/FAIL checks, computed once per fit and tolerance.
#[derive(Default)]
pub struct Form {
    card: Option<(
        usize,
        String,
        crate::calib::estimate::fit::Method,
        Result<Verification, VerifyLoadError>,
    )>,
    /// The unit's previous calibration from the history.
    previous: crate::gui::pages::previous::Cache,
}

/// Blue for what is about the simulated unit.
pub const SIMULATED: Color32 = Color32::from_rgb(40, 110, 200);

/// The Results page.
pub fn ui(ui: &mut egui::Ui, s: &Session, st: &mut Settings, form: &mut Form) -> Option<Action> {
    ui.heading("Results");
    if s.data_simulated() {
        ui.colored_label(
            SIMULATED,
            "Simulated unit: these figures are the built-in simulator's, not a real IMU's.",
        );
    }
    let view = s.results();
    if s.on_top().is_some() && !view.kept {
        ui.colored_label(
            SIMULATED,
            "Calibrated on top of the correction the unit holds: the parameters below are what \
             is left after it (near zero while that correction still holds), not the unit's \
             whole calibration; Export's \"Write to the unit…\" writes the two combined.",
        );
    }
    if view.kept {
        ui.label("The calibration under verification, as it was fitted. The verification capture goes on: its tabs lead back to it.");
    }
    match view.fit {
        FitState::Idle | FitState::Running(_) => {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label("fitting…");
            });
            None
        }
        FitState::Failed(why) => {
            ui.colored_label(REJECTED, why);
            ui.button("Fit again").clicked().then_some(Action::Refit)
        }
        FitState::Refused(why) => refused(ui, &view, why),
        FitState::Free(fit) => crate::gui::pages::free_results::ui(ui, &view, fit),
        FitState::Done(report) => {
            crate::gui::pages::thermal_step::results(ui, s);
            done(ui, &view, st, form, report)
        }
    }
}

fn refused(
    ui: &mut egui::Ui,
    s: &ResultsView,
    why: &[crate::calib::estimate::fit::Refusal],
) -> Option<Action> {
    let lines: Vec<String> = why
        .iter()
        .map(|r| crate::gui::plain(&r.to_string()))
        .collect();
    ui.colored_label(
        REJECTED,
        format!("Calibration refused:\n{}", lines.join("\n")),
    );
    ui.label("Redo the poses or steps it names, then fit again.");
    let mut out = None;
    ui.horizontal(|ui| {
        if ui.button("Back to the poses").clicked() {
            out = Some(Action::GoTo(Step::Poses));
        }
        let rates = s.plan.gyroscope.is_some() && why.iter().any(|r| r.needs_rate_steps());
        if rates && ui.button("Back to the rate steps").clicked() {
            out = Some(Action::GoTo(Step::Rates));
        }
    });
    out
}

/// The in-sample checks of the calibration file the fit gives: the certificate's own list
/// ([`crate::io::report::in_sample_checks`]), so that the card and the certificate count and
/// round the same checks.
fn in_sample(
    s: &ResultsView,
    st: &Settings,
    report: &FitReport,
) -> Result<Verification, VerifyLoadError> {
    let t = st.tolerance_path.trim();
    let tolerances =
        crate::io::formats::load::tolerances((!t.is_empty()).then(|| std::path::Path::new(t)))
            .map_err(|e| VerifyLoadError::Tolerances {
                path: t.into(),
                reason: e.to_string(),
            })?;
    let file = crate::io::calfile::CalibrationFile::new(
        report,
        s.plan,
        st.method,
        s.rate_hz(),
        s.samples,
        Default::default(),
    );
    let rows = crate::io::report::in_sample_checks(&file, &tolerances);
    Ok(Verification {
        checks: rows.iter().map(|r| r.check()).collect(),
    })
}

fn done(
    ui: &mut egui::Ui,
    s: &ResultsView,
    st: &mut Settings,
    form: &mut Form,
    report: &FitReport,
) -> Option<Action> {
    let key = report as *const FitReport as usize;
    let stale = form
        .card
        .as_ref()
        .is_none_or(|(k, t, m, _)| *k != key || *t != st.tolerance_path || *m != st.method);
    if stale {
        let card = in_sample(s, st, report);
        form.card = Some((key, st.tolerance_path.clone(), st.method, card));
    }
    let mut out = None;
    if let Some((_, _, _, card)) = &form.card {
        out = verdict(ui, report, card, &mut st.gyro_full_scale_dps, s.kept);
    }
    for w in report
        .warnings
        .iter()
        .chain(&report.accel.warnings)
        .chain(&report.gyro.warnings)
    {
        ui.label(crate::gui::plain(&format!("warning: {w}")));
    }
    // As `fit` says it: a magnetometer in the stream is not calibrated by this plan.
    if s.samples.mag(s.samples.len().saturating_sub(1)).is_some() {
        ui.label(
            "note: the unit has a magnetometer, which the six poses and rate steps do not \
             calibrate (a quarter-turn apart they leave its soft iron poorly determined, and a \
             fixture's own iron bends the field): calibrate it on the \"By hand\" plan.",
        );
    }
    let h = &report.handedness;
    // Green only for what was shown: an axis too few moves decided is not "as wired".
    let decided = !h.moves.is_empty()
        && h.votes
            .iter()
            .all(|v| v.of >= crate::calib::estimate::handedness::MIN_DECIDING_MOVES);
    let colour = match (h.reversed().is_empty(), decided) {
        (false, _) => REJECTED,
        (true, true) => DONE,
        (true, false) => ui.visuals().weak_text_color(),
    };
    ui.colored_label(colour, crate::gui::widgets::words::handedness(h))
        .on_hover_text(crate::gui::widgets::words::handedness_detail(h));
    ui.separator();
    ui.strong(format!("Parameters ({}, ± 1σ)", method_words(st.method)));
    parameters(ui, &report.accel, st.method);
    parameters(ui, &report.gyro, st.method);
    crate::gui::pages::previous::section(ui, s, st, &mut form.previous, report);
    // Side by side, one bar per pose or step, named on the axis.
    ui.columns(2, |cols| {
        residual_bars(&mut cols[0], &report.accel);
        residual_bars(&mut cols[1], &report.gyro);
    });
    if let Some(d) = s.dynamic {
        ui.separator();
        crate::gui::pages::bode::ui(ui, d);
    }
    egui::CollapsingHeader::new("Details: the three methods, both forms, convergence and FT")
        .default_open(false)
        .show(ui, |ui| {
            triad(ui, &report.accel, s.samples, s.plan);
            triad(ui, &report.gyro, s.samples, s.plan);
        });
    out
}

/// A method in words.
pub fn method_words(m: crate::calib::estimate::fit::Method) -> &'static str {
    match m {
        crate::calib::estimate::fit::Method::Ls => "least squares on segment means",
        crate::calib::estimate::fit::Method::Rls => "recursive least squares, sample by sample",
        crate::calib::estimate::fit::Method::Ft => "Fourier-transform method",
    }
}

/// Why the way on is closed after a sanity limit is broken.
const BROKEN: &str =
    "the result breaks a sanity limit (above): no file is written for it; redo what it names";

/// PASS or FAIL first, in large type, with what it rests on and the way to the independent check.
fn verdict(
    ui: &mut egui::Ui,
    report: &FitReport,
    card: &Result<Verification, VerifyLoadError>,
    full_scale_dps: &mut f64,
    kept: bool,
) -> Option<Action> {
    let breaks = report.rejections();
    let (title, colour, lines): (String, Color32, Vec<String>) = if !breaks.is_empty() {
        (
            "FAIL: the result breaks a sanity limit".into(),
            REJECTED,
            breaks
                .iter()
                .map(|b| crate::gui::plain(&b.to_string()))
                .collect(),
        )
    } else {
        match card {
            Err(e) => (format!("No verdict: {e}"), REJECTED, Vec::new()),
            Ok(v) if v.passed() => (v.verdict(), DONE, Vec::new()),
            Ok(v) => (
                v.verdict(),
                REJECTED,
                v.failures()
                    .iter()
                    .map(|c| crate::gui::plain(&check_words(c)))
                    .collect(),
            ),
        }
    };
    let mut out = None;
    egui::Frame::group(ui.style())
        .stroke(egui::Stroke::new(2.0, colour))
        .show(ui, |ui| {
            ui.set_width(ui.available_width());
            ui.label(egui::RichText::new(title).size(22.0).strong().color(colour));
            for l in &lines {
                ui.label(l);
            }
            if let Ok(v) = card {
                summary(ui, v, full_scale_dps);
                ui.label(in_sample_words(v));
            }
            if kept {
                return;
            }
            ui.horizontal(|ui| {
                if ui
                    .add_enabled(breaks.is_empty(), egui::Button::new("Next: export"))
                    .on_disabled_hover_text(BROKEN)
                    .clicked()
                {
                    out = Some(Action::ToExport);
                }
                if ui
                    .add_enabled(breaks.is_empty(), egui::Button::new("Export and verify on a fresh capture"))
                    .on_hover_text("writes the files, then captures the plan again with the calibration applied")
                    .on_disabled_hover_text(BROKEN)
                    .clicked()
                {
                    out = Some(Action::ExportAndVerify);
                }
                if ui
                    .add_enabled(breaks.is_empty(), egui::Button::new("Certificate"))
                    .on_hover_text("the unit's certificate as it would be exported, to look at (HTML): nothing is exported or recorded until 6 Export")
                    .on_disabled_hover_text(BROKEN)
                    .clicked()
                {
                    out = Some(Action::Certificate(None));
                }
            });
        });
    out
}

/// The card's caveat, naming only the checks it holds (a poses-only card has no rate step).
fn in_sample_words(v: &Verification) -> String {
    use crate::calib::verify::CheckKind;
    let has = |is: fn(&CheckKind) -> bool| v.checks.iter().any(|c| is(&c.kind));
    let mut kinds = Vec::new();
    if has(|k| matches!(k, CheckKind::GravityNorm)) {
        kinds.push("|g| error per pose in mg");
    }
    if has(|k| matches!(k, CheckKind::RateError { .. })) {
        kinds.push("rate error per step in °/s and ppm of full scale");
    }
    if has(|k| matches!(k, CheckKind::AccelBias | CheckKind::GyroBias)) {
        kinds.push("residual biases");
    }
    format!(
        "In-sample: these checks ({}) use the same data the calibration was fitted to. Verify on \
         a fresh capture is the independent check.",
        kinds.join(", ")
    )
}

/// The worst check of each kind, with how many of that kind pass: the figures a technician
/// quotes (|g| error in mg, rate error in °/s and ppm of full scale), then every check folded.
fn summary(ui: &mut egui::Ui, v: &Verification, full_scale_dps: &mut f64) {
    use crate::calib::verify::CheckKind;
    type Is = fn(&CheckKind) -> bool;
    let groups: [(&str, Is); 4] = [
        ("|g| error per pose", |k| {
            matches!(k, CheckKind::GravityNorm)
        }),
        ("rate error per step", |k| {
            matches!(k, CheckKind::RateError { .. })
        }),
        ("residual accelerometer bias", |k| {
            matches!(k, CheckKind::AccelBias)
        }),
        ("residual gyroscope bias", |k| {
            matches!(k, CheckKind::GyroBias)
        }),
    ];
    egui::Grid::new("card summary")
        .striped(true)
        .show(ui, |ui| {
            for (title, is) in groups {
                let of: Vec<&Check> = v.checks.iter().filter(|c| is(&c.kind)).collect();
                let Some(worst) = of.iter().filter(|c| c.value.is_finite()).max_by(|a, b| {
                    (a.value / a.limit)
                        .abs()
                        .total_cmp(&(b.value / b.limit).abs())
                }) else {
                    continue;
                };
                let passing = of.iter().filter(|c| c.pass).count();
                let (value, limit, unit) = crate::gui::widgets::numbers::display_units(worst);
                ui.label(title);
                ui.monospace(format!(
                    "nearest its limit: {} {unit} (±{} {unit})",
                    signed_against(value, limit),
                    to_two(limit)
                ));
                if matches!(worst.kind, CheckKind::RateError { .. }) {
                    let ppm = value / full_scale_dps.max(1e-9) * 1e6;
                    ui.monospace(format!("{ppm:+.1} ppm of full scale"));
                } else {
                    ui.label("");
                }
                // The check's subject: "pose +z", "rate x -50 °/s", "… residual bias z".
                ui.label(worst.name.split(':').next().unwrap_or_default());
                let colour = if passing == of.len() { DONE } else { REJECTED };
                ui.colored_label(colour, format!("{passing} of {} pass", of.len()));
                ui.end_row();
            }
        });
    if v.checks
        .iter()
        .any(|c| matches!(c.kind, CheckKind::RateError { .. }))
    {
        ui.horizontal(|ui| {
            ui.label("gyroscope full scale");
            ui.add(
                egui::DragValue::new(full_scale_dps)
                    .range(1.0..=100_000.0)
                    .suffix(" °/s"),
            )
            .on_hover_text("the gyroscope's range from its datasheet (±2000 °/s is common): the card gives the rate error in ppm of it");
        });
    }
    egui::CollapsingHeader::new(format!("All {} checks", v.checks.len()))
        .id_salt("card checks")
        .show(ui, |ui| {
            for c in &v.checks {
                let colour = if c.pass { DONE } else { REJECTED };
                ui.colored_label(colour, check_words(c));
            }
        });
}

/// A check in the units of the card: mg for gravity, °/s for rates.
pub fn check_words(c: &crate::calib::verify::Check) -> String {
    let (v, l, unit) = crate::gui::widgets::numbers::display_units(c);
    let mark = match c.outcome() {
        crate::calib::verify::Outcome::Pass => "pass",
        crate::calib::verify::Outcome::Fail => "FAIL",
        crate::calib::verify::Outcome::NotMeasured => {
            return format!("—  {}: not measured", c.name)
        }
    };
    if v.is_finite() {
        format!(
            "{mark}  {}: {} {unit} (limit ±{} {unit})",
            c.name,
            signed_against(v, l),
            to_two(l)
        )
    } else {
        format!("{mark}  {}: not measured", c.name)
    }
}

/// Scale error, misalignment and offset of one triad, chosen method, with 1σ: one row per
/// group of three, so the table fits the window.
fn parameters(ui: &mut egui::Ui, f: &TriadFit, method: crate::calib::estimate::fit::Method) {
    let est = f.estimate(method);
    let p = est.cal.params();
    ui.label(egui::RichText::new(f.triad.name()).strong());
    egui::Grid::new(format!("technician {}", f.triad.name()))
        .striped(true)
        .min_col_width(90.0)
        .show(ui, |ui| {
            for (title, range, tip) in [
                ("scale error", 0..3, "k − 1 in parts per million: 1000 ppm is 0.1 %"),
                ("misalignment", 3..6, "cross-axis terms in milliradians: 1 mrad is 0.057°"),
                ("", 6..9, "cross-axis terms in milliradians: 1 mrad is 0.057°"),
                ("offset", 9..12, "what is added after the matrix: mg for the accelerometer, °/s for the gyroscope"),
            ] {
                // A parameter held fixed has no 1σ to show: "+0.000 ± 0.000" would read as
                // measured exactly.
                let fixed = est.scope == ModelScope::OffsetOnly && range.start < 9;
                if fixed && range.start == 6 {
                    continue;
                }
                ui.label(title).on_hover_text(tip);
                if fixed {
                    ui.label(match range.start {
                        0 => "not estimated: no rate steps (scale factor 1 assumed)",
                        _ => "not estimated: no rate steps (no misalignment assumed)",
                    });
                    ui.end_row();
                    continue;
                }
                for k in range {
                    let (v, sd, unit) = technician(f.triad, k, p[k], est.std[k]);
                    let d = digits(sd);
                    ui.monospace(format!("{} {v:+.d$} ± {sd:.d$} {unit}", PARAM_NAMES[k]));
                }
                ui.end_row();
            }
        });
}

/// Mean residual per segment, each bar named by its pose or step.
fn residual_bars(ui: &mut egui::Ui, f: &TriadFit) {
    let (scale, unit) = match f.triad {
        Triad::Accelerometer => (1e3 / crate::calib::plan::STANDARD_GRAVITY, "mg"),
        Triad::Gyroscope => (180.0 / std::f64::consts::PI, "°/s"),
    };
    let names: Vec<String> = f.residuals.iter().map(|r| short_label(&r.label)).collect();
    let n = names.len();
    // Top to bottom in capture order.
    let bars: Vec<Bar> = f
        .residuals
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let m = (r.mean[0].powi(2) + r.mean[1].powi(2) + r.mean[2].powi(2)).sqrt();
            Bar::new((n - 1 - i) as f64, m * scale)
                .name(&r.label)
                .width(0.7)
        })
        .collect();
    // Not the card's figure: a pose whose |g| is right can still lean (its residual is the
    // whole vector), so the chart says which it shows.
    ui.label(format!(
        "{}: length of the mean residual vector per pose and step, {unit}",
        f.triad.name()
    ))
    .on_hover_text(
        "|corrected mean − reference| of each segment, all three axes: the card's |g| error is \
         the error of the length alone, so a bar can be longer than the card's figure",
    );
    // Nothing on it moves (no wheel, zoom or pan), so it needs no reset.
    egui_plot::Plot::new(format!("residuals {}", f.triad.name()))
        .height(18.0 * n as f32 + 40.0)
        .x_axis_label(unit)
        .x_grid_spacer(crate::gui::widgets::plots::nice_grid)
        .x_axis_formatter(crate::gui::widgets::plots::tick)
        .allow_scroll(false)
        .allow_zoom(false)
        .allow_drag(false)
        .allow_boxed_zoom(false)
        .y_grid_spacer(egui_plot::uniform_grid_spacer(|_| [1.0, 1.0, 1.0]))
        .custom_y_axes(vec![egui_plot::AxisHints::new_y()
            // One label per bar, rows of 18 points: closer than egui_plot's default spacing.
            .label_spacing(10.0..=14.0)
            .min_thickness(48.0)
            .formatter(move |m, _| {
                let i = m.value.round();
                if (m.value - i).abs() > 1e-6 || i < 0.0 || i as usize >= n {
                    return String::new();
                }
                names.get(n - 1 - i as usize).cloned().unwrap_or_default()
            })])
        .show(ui, |p| {
            p.bar_chart(BarChart::new("mean residual", bars).horizontal())
        });
}

/// "pose +x" as "+x", "rate +z -300 °/s" as "z-300": short enough for 30 bars side by side.
fn short_label(label: &str) -> String {
    match label.strip_prefix("rate ") {
        Some(rate) => rate
            .trim_end_matches(" °/s")
            .trim_start_matches('+')
            .replace(' ', ""),
        None => label.trim_start_matches("pose ").to_string(),
    }
}

fn triad(
    ui: &mut egui::Ui,
    f: &TriadFit,
    samples: &[crate::calib::core::samples::Sample],
    plan: &crate::calib::plan::Plan,
) {
    ui.separator();
    ui.strong(format!("{} ({} samples)", f.triad.name(), f.ls.n));
    let methods = [&f.ls, &f.rls.estimate, &f.ft.refined];
    let ag = [
        agreement(&f.ls, &f.rls.estimate),
        agreement(&f.ls, &f.ft.refined),
    ];
    egui::Grid::new(format!("params {}", f.triad.name()))
        .striped(true)
        .show(ui, |ui| {
            for (h, tip) in [
                (
                    "parameter",
                    "k: scale (ppm off 1), m: misalignment (mrad), c: offset",
                ),
                ("LS ± 1σ", "batch least squares on the segment means"),
                (
                    "RLS ± 1σ",
                    "recursive least squares, sample by sample, as the seed paper",
                ),
                ("FT ± 1σ", "the seed paper's Fourier-transform method"),
                (
                    "agree",
                    "the larger of |RLS − LS| and |FT − LS| in LS standard deviations",
                ),
            ] {
                ui.strong(h).on_hover_text(tip);
            }
            ui.end_row();
            for k in 0..12 {
                ui.label(PARAM_NAMES[k]);
                for m in methods {
                    let (v, sd, unit) = technician(f.triad, k, m.cal.params()[k], m.std[k]);
                    let d = digits(sd);
                    ui.monospace(format!("{v:+.d$} ± {sd:.d$} {unit}"));
                }
                let worst = ag[0][k].max(ag[1][k]);
                let mark = if worst <= 3.0 { "agrees" } else { "DIFFERS" };
                ui.label(format!("{mark} {worst:.1}σ"));
                ui.end_row();
            }
        });
    forms(ui, f);
    ui.horizontal(|ui| {
        ui.vertical(|ui| {
            ui.set_width(ui.available_width() / 2.0);
            convergence(ui, f);
        });
        ui.vertical(|ui| ft_spectrum(ui, f));
    });
    per_sample(ui, f, samples, plan);
}

/// RLS: each scale factor's distance from its final value against samples, with the ±1σ band
/// of its covariance.
fn convergence(ui: &mut egui::Ui, f: &TriadFit) {
    let tr = &f.rls.trajectory;
    let Some(last) = tr.theta.last() else { return };
    let reset = crate::gui::widgets::plots::reset_row(
        ui,
        "RLS convergence: scale factors minus their final value, ±1σ band",
    );
    crate::gui::widgets::plots::plot(format!("rls {}", f.triad.name()), 140.0, reset)
        .x_axis_label("samples")
        .show(ui, |p| {
            for k in 0..3 {
                let pts = |sign: f64| -> Vec<[f64; 2]> {
                    tr.epoch
                        .iter()
                        .zip(&tr.theta)
                        .zip(&tr.p_diag)
                        .map(|((e, th), pd)| [*e as f64, th[k] - last[k] + sign * pd[k].sqrt()])
                        .collect()
                };
                p.line(Line::new(PARAM_NAMES[k], PlotPoints::new(pts(0.0))));
                p.line(
                    Line::new(format!("{} ±σ", PARAM_NAMES[k]), PlotPoints::new(pts(1.0)))
                        .style(egui_plot::LineStyle::dashed_dense()),
                );
                p.line(
                    Line::new(format!("{} ±σ", PARAM_NAMES[k]), PlotPoints::new(pts(-1.0)))
                        .style(egui_plot::LineStyle::dashed_dense()),
                );
            }
        });
}

/// The Fourier method's reference and reading spectra, with the bins it used marked.
fn ft_spectrum(ui: &mut egui::Ui, f: &TriadFit) {
    let s = &f.ft.spectrum;
    let reset = crate::gui::widgets::plots::reset_row(
        ui,
        format!(
            "FT: spectra of the concatenated segments, {} bins used (dots)",
            f.ft.bins.len()
        ),
    );
    crate::gui::widgets::plots::plot(format!("ft {}", f.triad.name()), 140.0, reset)
        .x_axis_label("bin")
        .show(ui, |p| {
            for k in 0..3 {
                let line: Vec<[f64; 2]> = s.reading[k]
                    .iter()
                    .enumerate()
                    .map(|(b, a)| [b as f64, *a])
                    .collect();
                p.line(Line::new(
                    format!("reading {}", ["x", "y", "z"][k]),
                    PlotPoints::new(line),
                ));
            }
            let height = |b: usize| {
                (0..3)
                    .map(|k| s.reading[k].get(b).copied().unwrap_or(0.0))
                    .fold(0.0, f64::max)
            };
            let used: Vec<[f64; 2]> = f.ft.bins.iter().map(|&b| [b as f64, height(b)]).collect();
            p.points(Points::new("bins used", PlotPoints::new(used)).radius(2.5));
        });
}

/// Residual of every used sample under the LS result, `r − (T u + c)` per axis, segment after
/// segment (at most 4000 points, evenly spaced).
fn per_sample(
    ui: &mut egui::Ui,
    f: &TriadFit,
    samples: &[crate::calib::core::samples::Sample],
    plan: &crate::calib::plan::Plan,
) {
    let total: usize = f.items.iter().map(|(_, s, _)| s.len()).sum();
    let stride = (total / 4000).max(1);
    let mut lines: [Vec<[f64; 2]>; 3] = Default::default();
    let mut k = 0usize;
    for (_, seg, _) in &f.items {
        let Some(part) = samples.get(seg.start..seg.end) else {
            continue;
        };
        let reference = seg.reference(f.triad, plan);
        for s in part.iter().step_by(stride) {
            let e = reference - f.ls.cal.apply(&s.reading(f.triad));
            for (i, line) in lines.iter_mut().enumerate() {
                line.push([k as f64, e[i]]);
            }
            k += stride;
        }
    }
    let reset = crate::gui::widgets::plots::reset_row(
        ui,
        format!(
            "residual per sample (LS), {}, used segments one after another",
            f.triad.unit()
        ),
    );
    crate::gui::widgets::plots::plot(format!("per-sample {}", f.triad.name()), 120.0, reset)
        .x_axis_label("used sample")
        .show(ui, |p| {
            for (i, pts) in lines.into_iter().enumerate() {
                p.line(Line::new(["x", "y", "z"][i], PlotPoints::new(pts)));
            }
        });
}

/// Both forms of the LS result as matrices: what firmware applies (correction form) and what
/// the sensor does (sensor form).
fn forms(ui: &mut egui::Ui, f: &TriadFit) {
    let cal = &f.ls.cal;
    let unit = f.triad.unit();
    let matrix =
        |ui: &mut egui::Ui, id: String, m: &nalgebra::Matrix3<f64>, v: &nalgebra::Vector3<f64>| {
            egui::Grid::new(id).show(ui, |ui| {
                for i in 0..3 {
                    for j in 0..3 {
                        ui.monospace(format!("{:+.6}", m[(i, j)]));
                    }
                    ui.monospace(format!("| {:+.6}", v[i]));
                    ui.end_row();
                }
            });
        };
    ui.horizontal(|ui| {
        ui.vertical(|ui| {
            ui.label(format!(
                "correction form (LS): corrected = T u + c   [T | c], c in {unit}"
            ));
            matrix(
                ui,
                format!("T {}", f.triad.name()),
                &cal.corrected_from_raw,
                &cal.offset,
            );
        });
        ui.add_space(24.0);
        ui.vertical(|ui| match (cal.raw_from_true(), cal.bias()) {
            (Some(m), Some(b)) => {
                ui.label(format!(
                    "sensor form: u = T^-1 r + b   [T^-1 | b], b in {unit}"
                ));
                let scale = m.diagonal();
                matrix(ui, format!("S {}", f.triad.name()), &m, &b);
                ui.label(format!(
                    "scale factors (raw per true) {:+.6} {:+.6} {:+.6}",
                    scale.x, scale.y, scale.z
                ));
            }
            _ => {
                ui.label("sensor form: T is singular");
            }
        });
    });
}
