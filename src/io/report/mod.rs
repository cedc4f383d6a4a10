//! The calibration certificate: one self-contained HTML page per unit (no script, no network,
//! system fonts, plots as inline SVG), printable on A4. Pure: a [`Certificate`] in, the page's
//! text out; `cmd::report` gathers the inputs and writes the file.

pub mod device;
pub mod figures;
pub mod load;
pub mod mag;
pub mod svg;
pub mod trust;
pub mod verification;

use crate::calib::core::model::{Triad, PARAM_NAMES};
use crate::calib::plan::segments::SegmentKind;
use crate::calib::plan::STANDARD_GRAVITY;
use crate::calib::verify::CheckUnit;
use crate::calib::verify::{CheckKind, Outcome, Tolerances};
use crate::io::calfile::{CalibrationFile, TriadBlock};
use crate::io::history::compare;
use serde::Deserialize;
use std::fmt::Write as _;

pub use verification::{CheckRow, VerifyFile};

/// An Allan deviation curve per axis of each triad, when the calibration carries a noise block.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NoiseCurves {
    /// Cluster time, s, and σ per axis, SI (m/s², rad/s).
    pub accelerometer: Option<(Vec<f64>, [Vec<f64>; 3])>,
    /// The gyroscope's, likewise; `None` when the noise block has no curve for it.
    pub gyroscope: Option<(Vec<f64>, [Vec<f64>; 3])>,
}

/// Everything the page shows.
pub struct Certificate<'a> {
    /// The calibration the certificate is of.
    pub cal: &'a CalibrationFile,
    /// The calibration file as given.
    pub calibration_path: String,
    /// The SHA-256 of its bytes, lower-case hex.
    pub calibration_sha256: String,
    /// A verification (on a fresh capture, or in-sample), and the file it came from.
    pub verification: Option<(String, VerifyFile)>,
    /// What the verification is and how far it is believed (in-sample, recorded, limits).
    pub verification_notes: trust::Notes,
    /// The tolerances the in-sample checks are judged by.
    pub tolerances: Tolerances,
    /// The Allan curves of the file's noise block, drawn when present.
    pub noise: Option<NoiseCurves>,
    /// The memscal that rendered the page.
    pub renderer: String,
    /// The history's writes of this calibration file into a unit (its SHA-256), oldest first.
    pub device_writes: Vec<crate::io::history::devices::DeviceWriteRecord>,
}

/// The overall verdict and what it rests on.
#[derive(Clone, Debug, PartialEq)]
pub struct Verdict {
    /// `None`: nothing to judge by (no check in-sample, no verification).
    pub pass: Option<bool>,
    /// What the verdict rests on, in words (which checks, in-sample or on a fresh capture).
    pub basis: String,
}

/// Text for HTML: `& < > " '` escaped, and control characters and bidirectional overrides
/// shown as `\u{202e}` (a serial holding U+202E would read backwards, as another unit's);
/// line breaks and tabs stay.
pub fn escape(s: &str) -> String {
    let s = crate::calib::core::text::visible_keeping(s, &['\n', '\t']);
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// Whether the unit was the simulator: the flag, or the note the wizard wrote before it.
pub fn simulated(cal: &CalibrationFile) -> bool {
    cal.metadata.simulated || cal.metadata.notes.starts_with("Simulated unit")
}

/// The in-sample checks the calibration file itself supports: each pose's gravity-norm error
/// and each rate step's rate error against the tolerances (the same quantities and limits as
/// `calib::verify`, on the fit's own segments), and a free calibration's two judging figures.
pub fn in_sample_checks(cal: &CalibrationFile, tol: &Tolerances) -> Vec<CheckRow> {
    let mut rows = free_checks(cal, tol);
    if let Some(m) = &cal.magnetometer {
        rows.extend(mag::checks(m, tol));
    }
    for r in &cal.quality.accelerometer.segments {
        if let Some(e) = r.norm_error {
            rows.push(CheckRow {
                kind: CheckKind::GravityNorm,
                name: format!("{}: gravity norm error", r.label),
                value: Some(e),
                limit: tol.gravity_norm_mps2,
                unit: CheckUnit::Mps2,
                pass: e.is_finite() && e.abs() <= tol.gravity_norm_mps2,
            });
        }
    }
    for r in &cal.quality.gyroscope.segments {
        let kind = cal.segments.get(r.segment).map(|s| s.segment.kind);
        if let (Some(e), Some(SegmentKind::Rate { rate_dps, .. })) = (r.rate_error_dps, kind) {
            let limit = tol.rate_abs_dps + tol.rate_rel * rate_dps.abs();
            rows.push(CheckRow {
                kind: CheckKind::RateError { rate_dps },
                name: format!("{}: rate error", r.label),
                value: Some(e),
                limit,
                unit: CheckUnit::Dps,
                pass: e.is_finite() && e.abs() <= limit,
            });
        }
    }
    rows
}

/// A free (by hand) calibration's checks: the RMS gravity-norm error over its still windows and
/// the RMS gravity-direction error over its moves, against `free_norm_rms_mps2` and
/// `free_move_rms_deg` (a figure over no window or move is no check).
fn free_checks(cal: &CalibrationFile, tol: &Tolerances) -> Vec<CheckRow> {
    let Some(free) = &cal.quality.free else {
        return Vec::new();
    };
    let f = &free.figures;
    let mut rows = Vec::new();
    if f.windows > 0 {
        rows.push(CheckRow {
            kind: CheckKind::FreeNormRms,
            name: format!("RMS gravity norm error over {} still windows", f.windows),
            value: Some(f.norm_rms_mps2),
            limit: tol.free_norm_rms_mps2,
            unit: CheckUnit::Mps2,
            pass: Outcome::of(Some(f.norm_rms_mps2), tol.free_norm_rms_mps2) == Outcome::Pass,
        });
    }
    if f.moves > 0 {
        rows.push(CheckRow {
            kind: CheckKind::FreeMoveRms,
            name: format!("RMS gravity direction error over {} moves", f.moves),
            value: Some(f.move_rms_deg),
            limit: tol.free_move_rms_deg,
            unit: CheckUnit::Deg,
            pass: Outcome::of(Some(f.move_rms_deg), tol.free_move_rms_deg) == Outcome::Pass,
        });
    }
    rows
}

/// A verification on a fresh capture decides (its verdicts recomputed from its numbers, saying
/// what it covers); without one, the in-sample checks do.
pub fn verdict(c: &Certificate, in_sample: &[CheckRow]) -> Verdict {
    match &c.verification {
        Some((path, v)) => Verdict {
            pass: Some(v.passed()),
            basis: format!(
                "{} ({path}): {}",
                c.verification_notes.words(),
                v.tally().text()
            ),
        },
        None if in_sample.is_empty() => Verdict {
            pass: None,
            basis: "nothing to check: the calibration file holds no per-pose, per-step or \
                    free-session error, and no verification on a fresh capture is attached \
                    (memscal verify CAL REC --out V.json, then report --verify V.json)"
                .into(),
        },
        None => {
            let passing = in_sample
                .iter()
                .filter(|c| c.outcome() == Outcome::Pass)
                .count();
            Verdict {
                pass: Some(passing == in_sample.len()),
                basis: format!(
                    "in-sample: {passing} of {} checks on the calibration's own data within tolerance; no verification on a fresh capture attached",
                    in_sample.len()
                ),
            }
        }
    }
}

/// The whole page.
pub fn render(c: &Certificate) -> String {
    let in_sample = in_sample_checks(c.cal, &c.tolerances);
    let v = verdict(c, &in_sample);
    let m = &c.cal.metadata;
    let mut h = String::new();
    let title = format!("Calibration certificate {}", m.unit_serial);
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>{STYLE}</style></head><body>",
        escape(&title)
    );
    if simulated(c.cal) {
        h.push_str("<div class=\"sim\">SIMULATED UNIT</div><p class=\"simnote\">These figures are memscal's built-in simulator's, not a real IMU's.</p>");
    }
    let _ = write!(
        h,
        "<h1>Calibration certificate</h1><p class=\"serial\">Unit <b>{}</b></p>",
        escape(or_dash(&m.unit_serial))
    );
    verdict_box(&mut h, &v);
    identity(&mut h, c);
    parameters(&mut h, c.cal);
    if let Some(m) = &c.cal.magnetometer {
        mag::section(&mut h, m);
    }
    checks_section(&mut h, c, &in_sample);
    device::section(&mut h, &c.device_writes);
    residual_plots(&mut h, c.cal);
    if let Some(n) = &c.noise {
        noise_plots(&mut h, n);
    }
    let _ = writeln!(
        h,
        "<p class=\"foot\">Rendered by {}. Parameters: corrected = T · reading + c; k − 1 in ppm, misalignment (off-diagonal of T) in mrad, offsets c in mg (g = {STANDARD_GRAVITY} m/s²) and °/s; ± 1σ.</p></body></html>",
        escape(&c.renderer)
    );
    h
}

fn or_dash(s: &str) -> &str {
    if s.trim().is_empty() {
        "—"
    } else {
        s
    }
}

fn verdict_box(h: &mut String, v: &Verdict) {
    let (class, word) = match v.pass {
        Some(true) => ("pass", "PASS"),
        Some(false) => ("fail", "FAIL"),
        None => ("none", "NO CHECKS"),
    };
    let _ = write!(
        h,
        "<div class=\"verdict {class}\"><span class=\"word\">{word}</span><span class=\"basis\">{}</span></div>",
        escape(&v.basis)
    );
}

/// Who, when, where, with what, and the hashes.
fn identity(h: &mut String, c: &Certificate) {
    let cal = c.cal;
    let m = &cal.metadata;
    let plan = &cal.plan;
    let rates = plan
        .gyroscope
        .as_ref()
        .map_or("no rate table".to_string(), |g| {
            format!(
                "{} mounting(s) × {} rate(s)",
                g.mountings.len(),
                g.rates_dps.len()
            )
        });
    let temperature = m
        .temperature_c
        .map_or("not measured".to_string(), |t| format!("{t:.1} °C"));
    let rec_hash = m
        .recording_sha256
        .clone()
        .unwrap_or_else(|| "not recorded".into());
    let rows: [(&str, String); 13] = [
        ("Serial number", or_dash(&m.unit_serial).into()),
        ("Operator", or_dash(&m.operator).into()),
        ("Date (UTC)", cal.created_utc.clone()),
        ("Site", or_dash(&m.site).into()),
        ("Equipment (bench)", or_dash(&m.bench).into()),
        (
            "Plan",
            format!(
                "{}: {} pose(s), {rates}; g = {} m/s²",
                plan.name,
                plan.accelerometer.poses.len(),
                cal.gravity_mps2
            ),
        ),
        (
            "Method",
            format!("{}, {:.1} Hz", cal.method, cal.sample_rate_hz),
        ),
        ("Temperature", temperature),
        ("Software", cal.software.clone()),
        ("Recording", or_dash(&m.recording).into()),
        ("SHA-256 of the recording", rec_hash),
        ("Calibration file", c.calibration_path.clone()),
        (
            "SHA-256 of the calibration file",
            c.calibration_sha256.clone(),
        ),
    ];
    h.push_str("<table class=\"id\">");
    for (k, v) in rows {
        let class = if k.starts_with("SHA") {
            " class=\"hash\""
        } else {
            ""
        };
        let _ = write!(h, "<tr><th>{k}</th><td{class}>{}</td></tr>", escape(&v));
    }
    if !m.notes.trim().is_empty() {
        let _ = write!(h, "<tr><th>Notes</th><td>{}</td></tr>", escape(&m.notes));
    }
    h.push_str("</table>");
}

/// Digits that show the 1σ to two significant figures, at most six.
fn digits(sigma: f64) -> usize {
    if !(sigma.is_finite() && sigma > 0.0) {
        return 3;
    }
    (1.0 - sigma.log10().floor()).clamp(0.0, 6.0) as usize
}

fn parameters(h: &mut String, cal: &CalibrationFile) {
    // Side by side in a layout table: a flex row or inline tables wrap in print.
    h.push_str("<h2>Parameters (± 1σ)</h2><table class=\"params\"><tr>");
    for (triad, block) in [
        (Triad::Accelerometer, &cal.accelerometer),
        (Triad::Gyroscope, &cal.gyroscope),
    ] {
        h.push_str("<td>");
        triad_table(h, triad, block);
        h.push_str("</td>");
    }
    h.push_str("</tr></table>");
}

fn triad_table(h: &mut String, triad: Triad, block: &TriadBlock) {
    if !block.is_calibrated() {
        let _ = write!(
            h,
            "<table class=\"p\"><caption>{}</caption><tr><td>not calibrated by this plan \
             (no poses): no parameters</td></tr></table>",
            triad.name()
        );
        return;
    }
    let ps = compare::params(triad, block);
    let _ = write!(
        h,
        "<table class=\"p\"><caption>{} ({})</caption>",
        triad.name(),
        escape(&block.scope)
    );
    for (group, range) in [
        ("scale error", 0..3),
        ("misalignment", 3..9),
        ("offset", 9..12),
    ] {
        for k in range.clone() {
            let p = &ps[k];
            let d = digits(p.sigma);
            let head = if k == range.start {
                format!("<th rowspan=\"{}\">{group}</th>", range.len())
            } else {
                String::new()
            };
            let _ = write!(
                h,
                "<tr>{head}<td>{}</td><td class=\"num\">{:+.d$} ± {:.d$} {}</td></tr>",
                PARAM_NAMES[k],
                p.value,
                p.sigma,
                escape(p.unit)
            );
        }
    }
    let rms = block.residual_rms;
    let (k, unit) = match triad {
        Triad::Accelerometer => (1e3 / STANDARD_GRAVITY, "mg"),
        Triad::Gyroscope => (180.0 / std::f64::consts::PI, "°/s"),
    };
    let _ = write!(
        h,
        "<tr><th>residual RMS</th><td>x y z</td><td class=\"num\">{:.4} {:.4} {:.4} {unit}</td></tr></table>",
        rms[0] * k,
        rms[1] * k,
        rms[2] * k
    );
}

/// A check's value and limit in people's units: mg for m/s².
fn shown(c: &CheckRow) -> (Option<f64>, f64, String) {
    let (limit, unit) = c.unit.shown(c.limit);
    (c.value.map(|v| c.unit.shown(v).0), limit, unit.into())
}

fn check_table(h: &mut String, rows: &[CheckRow]) {
    h.push_str("<table class=\"checks\"><tr><th>check</th><th>value</th><th>tolerance</th><th>result</th></tr>");
    for c in rows {
        let (v, l, unit) = shown(c);
        let outcome = c.outcome();
        let value = match (outcome, v.filter(|v| v.is_finite())) {
            (Outcome::NotMeasured, _) => "not measured".to_string(),
            (_, Some(v)) => format!("{} {unit}", figures::signed_against(v, l)),
            (_, None) => "not a number".to_string(),
        };
        // A check not made has no tolerance to show (its limit is no limit).
        let tolerance = match outcome {
            Outcome::NotMeasured => "—".to_string(),
            _ => format!("± {} {unit}", figures::to_two(l)),
        };
        let class = match outcome {
            Outcome::Pass => "pass",
            Outcome::Fail => "fail",
            Outcome::NotMeasured => "nm",
        };
        let _ = write!(
            h,
            "<tr><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"{class}\">{}</td></tr>",
            escape(&c.name),
            escape(&value),
            escape(&tolerance),
            outcome.word()
        );
    }
    h.push_str("</table>");
}

fn checks_section(h: &mut String, c: &Certificate, in_sample: &[CheckRow]) {
    if let Some((path, v)) = &c.verification {
        let n = &c.verification_notes;
        let title = match n.in_sample {
            true => "Verification on the calibration's own recording (in-sample)",
            false => "Verification on a fresh capture",
        };
        let _ = write!(
            h,
            "<h2>{title}</h2><p class=\"small\">{}: {}</p>",
            escape(path),
            escape(&n.words())
        );
        check_table(h, &v.checks);
    }
    let t = &c.tolerances;
    let limits = if c.cal.quality.free.is_some() {
        format!(
            "RMS gravity norm over the still windows ± {:.3} mg, RMS gravity direction over the moves ± {}°",
            t.free_norm_rms_mps2 / STANDARD_GRAVITY * 1e3,
            t.free_move_rms_deg
        )
    } else {
        format!(
            "gravity norm ± {:.3} mg, rate ± ({} °/s + {} × rate)",
            t.gravity_norm_mps2 / STANDARD_GRAVITY * 1e3,
            t.rate_abs_dps,
            t.rate_rel
        )
    };
    let _ = write!(
        h,
        "<h2>In-sample checks</h2><p class=\"small\">On the data the calibration was fitted to. Tolerances: {limits}.</p>"
    );
    if in_sample.is_empty() {
        h.push_str("<p>Nothing to check: the calibration file holds no per-pose, per-step or free-session errors.</p>");
    } else if c.verification.is_some() {
        // The fresh capture decides; the fit's own data in one line, the failures named.
        let failed: Vec<CheckRow> = in_sample
            .iter()
            .filter(|r| r.outcome() == Outcome::Fail)
            .cloned()
            .collect();
        let _ = write!(
            h,
            "<p>{} of {} in-sample checks within tolerance.</p>",
            in_sample.len() - failed.len(),
            in_sample.len()
        );
        if !failed.is_empty() {
            check_table(h, &failed);
        }
    } else {
        check_table(h, in_sample);
    }
}

fn residual_plots(h: &mut String, cal: &CalibrationFile) {
    h.push_str("<h2>Residual per pose and rate step</h2>");
    for (triad, q) in [
        (Triad::Accelerometer, &cal.quality.accelerometer),
        (Triad::Gyroscope, &cal.quality.gyroscope),
    ] {
        let (k, unit) = match triad {
            Triad::Accelerometer => (1e3 / STANDARD_GRAVITY, "mg"),
            Triad::Gyroscope => (180.0 / std::f64::consts::PI, "°/s"),
        };
        let bars: Vec<svg::Bar> = q
            .segments
            .iter()
            .map(|r| svg::Bar {
                label: r.label.clone(),
                value: (r.mean[0].powi(2) + r.mean[1].powi(2) + r.mean[2].powi(2)).sqrt() * k,
            })
            .collect();
        let title = format!("{}: |mean residual| per segment", triad.name());
        h.push_str(&svg::bars(&title, unit, &bars));
    }
}

fn noise_plots(h: &mut String, n: &NoiseCurves) {
    h.push_str("<h2>Noise: Allan deviation</h2>");
    for (name, curves, k, unit) in [
        ("accelerometer", &n.accelerometer, 1.0, "σ(τ), m/s²"),
        (
            "gyroscope",
            &n.gyroscope,
            180.0 / std::f64::consts::PI,
            "σ(τ), °/s",
        ),
    ] {
        let Some((tau, adev)) = curves else { continue };
        let lines: Vec<svg::Curve> = ["x", "y", "z"]
            .iter()
            .enumerate()
            .map(|(i, axis)| svg::Curve {
                name: format!("{name} {axis}"),
                colour: svg::AXIS_COLOURS[i],
                points: tau.iter().zip(&adev[i]).map(|(t, s)| (*t, s * k)).collect(),
            })
            .collect();
        h.push_str(&svg::loglog(
            &format!("{name}: overlapping Allan deviation"),
            "τ, s",
            unit,
            &lines,
        ));
    }
}

/// Screen and print: A4 portrait, 15 mm margins, tables kept whole across pages.
const STYLE: &str = "
@page { size: A4; margin: 15mm; }
* { box-sizing: border-box; }
body { font-family: system-ui, 'DejaVu Sans', 'Liberation Sans', Arial, sans-serif; font-size: 10pt; color: #111; max-width: 180mm; margin: 0 auto; padding: 8px; }
h1 { font-size: 18pt; margin: 4px 0; }
h2 { font-size: 12pt; margin: 14px 0 4px; border-bottom: 1px solid #999; }
.serial { font-size: 14pt; margin: 2px 0 8px; }
.sim { font-size: 40pt; font-weight: bold; color: #c0392b; border: 4px solid #c0392b; text-align: center; letter-spacing: 4px; padding: 4px; }
.simnote { color: #c0392b; text-align: center; margin: 2px 0 6px; }
.verdict { border: 3px solid; padding: 6px 10px; margin: 6px 0 10px; display: flex; align-items: baseline; gap: 14px; }
.verdict .word { font-size: 26pt; font-weight: bold; }
.verdict .basis { font-size: 9.5pt; }
.verdict.pass { border-color: #1e8449; color: #1e8449; }
.verdict.fail { border-color: #c0392b; color: #c0392b; }
.verdict.none { border-color: #777; color: #444; }
table { border-collapse: collapse; margin: 4px 0; }
table.id, table.p, table.params { page-break-inside: avoid; }
tr { page-break-inside: avoid; }
h2 { page-break-after: avoid; }
th, td { border: 1px solid #bbb; padding: 2px 5px; text-align: left; vertical-align: top; }
th { background: #f0f0f0; font-weight: 600; }
table.id { width: 100%; }
table.id th { width: 32%; }
td.hash { font-family: 'DejaVu Sans Mono', monospace; font-size: 8pt; word-break: break-all; }
table.params, table.params > tbody > tr > td { border: none; padding: 0 6px 0 0; }
table.p { margin: 0; font-size: 8pt; }
table.p th, table.p td { padding: 1px 3px; }
table.p caption { font-weight: bold; text-align: left; }
td.num { font-family: 'DejaVu Sans Mono', monospace; text-align: right; white-space: nowrap; }
table.checks { width: 100%; font-size: 9pt; }
td.pass { color: #1e8449; font-weight: bold; }
td.fail { color: #c0392b; font-weight: bold; }
td.nm { color: #555; font-style: italic; }
.small { font-size: 8.5pt; color: #444; margin: 2px 0; }
svg.plot { display: block; max-width: 100%; height: auto; margin: 6px 0; page-break-inside: avoid; }
.foot { font-size: 8pt; color: #555; margin-top: 14px; }
@media print { body { padding: 0; } }
";

/// The Allan curves of a calibration's optional `noise` block (its triads' `allan.tau_s` and
/// `allan.adev`, as in `noise.json`); `None` when absent or of another shape.
pub fn noise_of(raw: &serde_json::Value) -> Option<NoiseCurves> {
    #[derive(Deserialize)]
    struct Allan {
        tau_s: Vec<f64>,
        adev: [Vec<f64>; 3],
    }
    #[derive(Deserialize)]
    struct TriadNoise {
        allan: Allan,
    }
    let block = raw.get("noise")?;
    let triad = |k: &str| {
        let t: TriadNoise = serde_json::from_value(block.get(k)?.clone()).ok()?;
        Some((t.allan.tau_s, t.allan.adev))
    };
    let n = NoiseCurves {
        accelerometer: triad("accelerometer"),
        gyroscope: triad("gyroscope"),
    };
    (n.accelerometer.is_some() || n.gyroscope.is_some()).then_some(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_covers_markup() {
        assert_eq!(
            escape("<a href=\"x\">&'"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&#39;"
        );
        assert_eq!(escape("SN-\u{202e}1-A\x1b"), "SN-\\u{202e}1-A\\u{1b}");
    }

    #[test]
    fn a_noise_block_is_read_when_present_and_absence_is_none() {
        let none = serde_json::json!({"format": "memscal-calibration"});
        assert_eq!(noise_of(&none), None);
        let some = serde_json::json!({"noise": {"gyroscope": {"allan": {
            "tau_s": [0.1, 1.0], "adev": [[1e-3, 3e-4], [1e-3, 3e-4], [1e-3, 3e-4]]}}}});
        let n = noise_of(&some).unwrap();
        assert!(n.accelerometer.is_none());
        assert_eq!(n.gyroscope.unwrap().0, vec![0.1, 1.0]);
    }
}
