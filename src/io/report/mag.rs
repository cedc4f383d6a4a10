//! The certificate's magnetometer: its correction with 1σ, the field and its
//! inclination, MotionCal's four figures against their thresholds, and its in-sample checks.

use super::escape;
use super::verification::CheckRow;
use crate::calib::mag::figures::{
    FIT_ERROR_MAX_PCT, GAPS_MAX_PCT, VARIANCE_MAX_PCT, WOBBLE_MAX_PCT,
};
use crate::calib::mag::MagFrame;
use crate::calib::verify::{CheckKind, CheckUnit, Outcome, Tolerances};
use crate::io::magblock::MagBlock;
use std::fmt::Write as _;

/// The block's in-sample checks: the norm's rms, and the windows' dip rms when aligned.
pub fn checks(block: &MagBlock, tol: &Tolerances) -> Vec<CheckRow> {
    let q = &block.quality;
    let mut rows = vec![CheckRow {
        kind: CheckKind::MagNormRms,
        name: format!("magnetometer: rms norm error over {} samples", q.used),
        value: Some(q.norm_rms_ut),
        limit: tol.mag_norm_rms_ut,
        unit: CheckUnit::Ut,
        pass: Outcome::of(Some(q.norm_rms_ut), tol.mag_norm_rms_ut) == Outcome::Pass,
    }];
    if let Some(d) = q.dip_rms_deg {
        rows.push(CheckRow {
            kind: CheckKind::MagDipRms,
            name: format!(
                "magnetometer: rms dip error over {} still windows",
                q.window_dips_deg.len()
            ),
            value: Some(d),
            limit: tol.mag_dip_rms_deg,
            unit: CheckUnit::Deg,
            pass: Outcome::of(Some(d), tol.mag_dip_rms_deg) == Outcome::Pass,
        });
    }
    rows
}

/// The magnetometer's table.
pub fn section(h: &mut String, b: &MagBlock) {
    let frame = match b.frame {
        MagFrame::Accelerometer => "in the accelerometer's frame",
        MagFrame::Magnetometer => "on its own axes (symmetric soft iron)",
    };
    let _ = write!(
        h,
        "<h2>Magnetometer (± 1σ)</h2><p>corrected = W (raw − b), µT, {frame}.</p><table class=\"p\">"
    );
    for i in 0..3 {
        let head = if i == 0 {
            "<th rowspan=\"3\">W</th>"
        } else {
            ""
        };
        let cells: Vec<String> = (0..3)
            .map(|j| format!("{:+.5} ± {:.5}", b.soft_iron[i][j], b.std.soft_iron[i][j]))
            .collect();
        let _ = write!(
            h,
            "<tr>{head}<td class=\"num\">{}</td></tr>",
            cells.join(" &nbsp; ")
        );
    }
    let iron: Vec<String> = (0..3)
        .map(|k| format!("{:+.3} ± {:.3}", b.hard_iron[k], b.std.hard_iron[k]))
        .collect();
    let _ = write!(
        h,
        "<tr><th>b</th><td class=\"num\">{} µT</td></tr>",
        iron.join(" &nbsp; ")
    );
    let sd = b
        .std
        .field_ut
        .map_or(String::new(), |s| format!(" ± {s:.3}"));
    let _ = write!(
        h,
        "<tr><th>field</th><td class=\"num\">{:.3}{sd} µT ({})</td></tr>",
        b.field_ut,
        b.scale.note()
    );
    if let (Some(i), Some(s)) = (b.inclination_deg, b.std.inclination_deg) {
        let _ = write!(
            h,
            "<tr><th>inclination</th><td class=\"num\">{i:.3} ± {s:.3}° (chip turned {:.2}°)</td></tr>",
            b.rotation_deg
        );
    }
    let m = &b.quality.motioncal;
    let figure = |name: &str, v: f64, max: f64| {
        let mark = if v < max { "PASS" } else { "FAIL" };
        format!("{name} {v:.2} % (&lt; {max} %: {mark})")
    };
    let _ = write!(
        h,
        "<tr><th>MotionCal</th><td>{}; {}; {}; {}</td></tr></table>",
        figure("gaps", m.gaps_pct, GAPS_MAX_PCT),
        figure("magnitude variance", m.variance_pct, VARIANCE_MAX_PCT),
        figure("wobble", m.wobble_pct, WOBBLE_MAX_PCT),
        figure("fit error", m.fit_error_pct, FIT_ERROR_MAX_PCT)
    );
    for w in &b.quality.warnings {
        let _ = write!(h, "<p class=\"warn\">{}</p>", escape(w));
    }
}
