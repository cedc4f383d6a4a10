//! Several units calibrated side by side on one fixture (docs/units.md, "The wizard"): the
//! capture path holds one [`Session`] per unit, each with its own source, decoder, samples and
//! recording, tracker and fit. One of them is selected: the app's session, whose plots and
//! pages are shown; the others wait here in the order they were added. What a unit shows, in
//! the words of its card and of the pose tiles, is decided here, from that unit's own samples
//! and tracker alone. No egui.

use crate::calib::core::axis::SignedAxis;
use crate::calib::plan::segments::SegmentKind;
use crate::calib::plan::Plan;
use crate::gui::state::session::Session;

pub use crate::gui::state::unit_tag::{sim_serial, UnitTag};

/// The units beside the selected one, in the order they were added.
#[derive(Default)]
pub struct Units {
    /// Every unit but the selected one.
    pub others: Vec<Session>,
    /// The batch's summary the last export of several units wrote.
    pub batch: Option<std::path::PathBuf>,
}

impl Units {
    /// How many units there are, the selected one with them.
    pub fn count(&self) -> usize {
        1 + self.others.len()
    }

    /// Whether several units are calibrated together.
    pub fn several(&self) -> bool {
        !self.others.is_empty()
    }

    /// Every unit, the selected one among them, in the order they were added.
    pub fn all<'a>(&'a self, selected: &'a Session) -> Vec<&'a Session> {
        let mut v: Vec<&Session> = self.others.iter().chain([selected]).collect();
        v.sort_by_key(|s| s.unit.index);
        v
    }

    /// The seed for a new simulated unit: one past the highest in use.
    pub fn next_seed(&self, selected: &Session) -> u64 {
        self.all(selected)
            .iter()
            .map(|s| s.unit.seed)
            .max()
            .unwrap_or(0)
            + 1
    }
}

/// Why a plan is not offered for several units at once (`None`: it is).
pub fn not_offered(plan: &Plan) -> Option<&'static str> {
    if plan.is_free() {
        Some("a free plan (turned by hand) calibrates one unit at a time")
    } else if plan.dynamic.is_some() {
        Some("the oscillating table ([dynamic]) is run for one unit at a time")
    } else if plan.thermal.is_some() {
        Some("the temperature chamber ([thermal]) is run for one unit at a time")
    } else {
        None
    }
}

/// The plans offered with several units, in the Plan page's words.
pub const OFFERED: &str = "with several units only the fixture's plans are offered: the six \
    poses, with or without rate steps on the simulated table; a plan with an oscillating table, \
    a temperature chamber or turned by hand (free) calibrates one unit at a time";

/// What a unit reads now: the pose nearest its gravity and how far from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reading {
    /// The unit's axis nearest to up.
    pub up: SignedAxis,
    /// Its angle from that axis, degrees.
    pub off_deg: f64,
    /// Whether it lies still (below the detector's limit, not turning).
    pub still: bool,
}

/// What `s` reads now, from its own last samples (`None` before it has any).
pub fn reading(s: &Session) -> Option<Reading> {
    let mean = s.recent_mean(200)?;
    let (up, angle) = SignedAxis::nearest(&mean)?;
    let still = s
        .stillness()
        .is_some_and(|st| st.ratio < 1.0 && st.turning_dps.is_none());
    Some(Reading {
        up,
        off_deg: angle.to_degrees(),
        still,
    })
}

/// A unit's name in the wizard's words: its serial, else "unit N".
pub fn name(s: &Session, first_serial: &str) -> String {
    let serial = if s.unit.serial.trim().is_empty() && s.unit.index == 0 {
        first_serial.trim()
    } else {
        s.unit.serial.trim()
    };
    if serial.is_empty() {
        format!("unit {}", s.unit.index + 1)
    } else {
        serial.to_string()
    }
}

/// A pose's tile over every unit: filled when every unit holds it captured.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseOverUnits {
    /// How many units hold it captured.
    pub done: usize,
    /// How many units there are.
    pub of: usize,
    /// How many units are holding it now (a hold under way on their own tracker).
    pub holding: usize,
    /// Each unit that holds it neither captured nor under way and does not lie still in it,
    /// with what it reads now ("SIM-2 reads +y up 4° off").
    pub off: Vec<String>,
}

impl PoseOverUnits {
    /// Whether every unit holds the pose captured.
    pub fn filled(&self) -> bool {
        self.done == self.of
    }
}

/// Where `pose` stands over `units`: which hold it captured or under way, and what each of the
/// others reads (each unit by its own gravity and stillness; the fixture's pose is no unit's
/// word).
pub fn pose_over(units: &[&Session], pose: SignedAxis, first_serial: &str) -> PoseOverUnits {
    let kind = SegmentKind::Pose { pose };
    let mut out = PoseOverUnits {
        done: 0,
        of: units.len(),
        holding: 0,
        off: Vec::new(),
    };
    for s in units {
        if s.tracker.captured.iter().any(|c| c.kind == kind) {
            out.done += 1;
            continue;
        }
        if s.holding.is_some_and(|h| h.kind == kind) {
            out.holding += 1;
            continue;
        }
        let who = name(s, first_serial);
        match reading(s) {
            Some(r) if r.up == pose && r.still => {}
            Some(r) => {
                let moving = if r.still { "" } else { ", moving" };
                out.off.push(format!(
                    "{who} reads {} up {:.0}° off{moving}",
                    r.up, r.off_deg
                ));
            }
            None => out.off.push(format!("{who}: no data")),
        }
    }
    out
}

/// A unit's card in words: its live state and its captured counts, one line each.
pub fn card_lines(s: &Session) -> (String, String) {
    let live = if s.source.is_none() {
        "not connected".to_string()
    } else if !s.decoding() && !s.is_sim() {
        "no sample decoded yet".to_string()
    } else {
        match reading(s) {
            None => "streaming, waiting for data".into(),
            Some(r) => {
                let state = if r.still { "still" } else { "moving" };
                let held = s
                    .holding
                    .map(|h| format!(", holding {:.0} %", h.fraction * 100.0))
                    .unwrap_or_default();
                format!("{state}: sees {} up {:.1}° off{held}", r.up, r.off_deg)
            }
        }
    };
    let poses = s.plan.accelerometer.poses.len();
    let steps = s
        .plan
        .gyroscope
        .as_ref()
        .map_or(0, |g| g.rates_dps.len() * g.mountings.len());
    let kinds = |pose: bool| {
        let mut k: Vec<SegmentKind> = s
            .tracker
            .captured
            .iter()
            .map(|c| c.kind)
            .filter(|k| k.is_pose() == pose)
            .collect();
        k.sort_by_key(|k| k.label());
        k.dedup();
        k.len()
    };
    let mut counts = format!("poses {}/{poses}", kinds(true));
    if steps > 0 {
        counts.push_str(&format!(", rate steps {}/{steps}", kinds(false)));
    }
    counts.push_str(&format!(", {} samples", s.samples.len()));
    (live, counts)
}

/// One unit's row in Results' table of the units (as a row of the batch's summary).
#[derive(Clone, Debug, PartialEq)]
pub struct ResultRow {
    /// The unit's index (its card's, its page's).
    pub index: usize,
    /// Its name.
    pub serial: String,
    /// `PASS`, `FAIL`, `refused`, `failed`, `fitting` or `not fitted`.
    pub status: &'static str,
    /// The parameter nearest its sanity limit, with its value and limit (a `FAIL`: the limit
    /// broken; a refusal: what is missing).
    pub worst: String,
    /// How much of its limit that parameter uses.
    pub of_limit: Option<f64>,
    /// The largest residual RMS of each triad, SI (accelerometer m/s², gyroscope rad/s).
    pub residual: Option<(f64, f64)>,
}

/// `s`'s row in Results' table of the units, its fit's figures by `method`.
pub fn result_row(
    s: &Session,
    method: crate::calib::estimate::fit::Method,
    first_serial: &str,
) -> ResultRow {
    use crate::gui::state::session::FitState;
    use crate::io::calfile::TriadBlock;
    let mut row = ResultRow {
        index: s.unit.index,
        serial: name(s, first_serial),
        status: "not fitted",
        worst: String::new(),
        of_limit: None,
        residual: None,
    };
    match &s.fit {
        FitState::Done(r) => {
            let accel = TriadBlock::new(&r.accel, r.accel.estimate(method), method, &s.plan);
            let gyro = TriadBlock::new(&r.gyro, r.gyro.estimate(method), method, &s.plan);
            let (worst, of) = crate::io::batch::worst(&accel, &gyro);
            row.worst = worst;
            row.of_limit = Some(of);
            row.residual = Some(crate::io::batch::residuals(&accel, &gyro));
            row.status = if r.accepted() { "PASS" } else { "FAIL" };
            if let Some(b) = r.rejections().first() {
                row.worst = b.to_string();
            }
        }
        FitState::Refused(why) => {
            row.status = "refused";
            row.worst = why.first().map(|w| w.to_string()).unwrap_or_default();
        }
        FitState::Failed(e) => {
            row.status = "failed";
            row.worst = e.clone();
        }
        FitState::Running(_) => row.status = "fitting",
        FitState::Idle | FitState::Free(_) => {}
    }
    row
}

/// One unit's row in Verify's table of the units: the batch verified again, each unit against
/// its own calibration.
#[derive(Clone, Debug, PartialEq)]
pub struct VerifyRow {
    /// The unit's index (its card's, its page's).
    pub index: usize,
    /// Its name.
    pub serial: String,
    /// `PASS`, `FAIL`, `capturing` or `not verified`.
    pub status: &'static str,
    /// The verdict whole ("PASS: all 36 checks within tolerance"), with what the plan checked
    /// on cannot see; or why the unit is not verified.
    pub verdict: String,
    /// What was checked: the unit's own calibration file, or its own output after the write.
    pub checked: String,
}

/// `s`'s row in Verify's table of the units.
pub fn verify_row(s: &Session, first_serial: &str) -> VerifyRow {
    let mut row = VerifyRow {
        index: s.unit.index,
        serial: name(s, first_serial),
        status: "not verified",
        verdict: "no verification under way for this unit".into(),
        checked: String::new(),
    };
    let Some(v) = &s.verify else {
        return row;
    };
    row.checked = match v.on_unit {
        true => format!("its own output after {} was written", v.path.display()),
        false => v.path.display().to_string(),
    };
    match &v.result {
        None => {
            row.status = "capturing";
            row.verdict = "capturing the plan again".into();
        }
        Some(r) => {
            row.status = if r.passed() { "PASS" } else { "FAIL" };
            row.verdict = r.verdict_on(&s.plan);
        }
    }
    row
}
