//! The test plan (method.md §3): which poses and rate steps, for how long, under which gravity.

pub mod coverage;
pub mod detect;
pub mod mag;
pub mod progress;
pub mod segments;
pub mod thermal;

use crate::calib::core::axis::SignedAxis;
use crate::calib::core::text::{clip, quote_str};
use serde::{Deserialize, Serialize};

/// Standard gravity, the default local gravity.
pub const STANDARD_GRAVITY: f64 = 9.80665;
/// Earth's rotation rate, rad/s.
pub const EARTH_RATE: f64 = 7.292115e-5;

/// A test plan (method.md §3): the poses and rate steps to hold and for how long, the local
/// gravity, and the optional thermal, dynamic and free sections. Read from TOML
/// ([`Plan::from_toml`]) or a preset ([`Plan::preset`]), checked by [`Plan::validate`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
// `schemars(description = "")` on an item documented keeps its doc out of the
// calibration file's JSON Schema (docs/calibration.schema.json, tested against these types): the
// schema stays as it was.
#[schemars(description = "")]
pub struct Plan {
    /// The plan's name, as files and the wizard show it (a preset's, or the file's own; at most
    /// [`MAX_NAME_CHARS`] characters).
    #[schemars(description = "")]
    pub name: String,
    /// Local gravity. When absent it follows from `latitude_deg` and `height_m` (WGS-84),
    /// else standard gravity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity_mps2: Option<f64>,
    /// Latitude, degrees north (−90 … 90), for the WGS-84 gravity when `gravity_mps2` is absent
    /// and for the Earth rate's vertical part; `None` when unknown (`earth_rate` then refused).
    #[schemars(description = "")]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub latitude_deg: Option<f64>,
    /// Height above the WGS-84 ellipsoid, m (|h| ≤ 100 km), for the normal gravity; `None`: 0 m.
    /// Used only with `latitude_deg` and without `gravity_mps2`.
    #[schemars(description = "")]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height_m: Option<f64>,
    /// Add the vertical component of the Earth's rate to the gyro references (needs a latitude).
    #[serde(default)]
    pub earth_rate: bool,
    /// Absent in a free plan (its `[free]` section says what to hold).
    #[serde(default = "AccelPlan::none")]
    pub accelerometer: AccelPlan,
    /// Without it only the gyro bias is estimated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gyroscope: Option<GyroPlan>,
    /// The automatic segment detector's settings; the defaults when the file has no `[detection]`.
    #[schemars(description = "")]
    #[serde(default)]
    pub detection: Detection,
    /// Chamber plateaus: the poses and rate steps are repeated at each.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thermal: Option<Box<thermal::ThermalPlan>>,
    /// Sinusoidal rate-table excitation for the gyro's frequency response (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamic: Option<Box<DynamicPlan>>,
    /// A session without a fixture (plan kind `free`): any still orientations, the gyroscope
    /// from the moves between them. Absent for the six-pose plans.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub free: Option<Box<FreePlan>>,
    /// The magnetometer alone (the preset `mag`): turned through every attitude.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub magnetometer: Option<Box<mag::MagPlan>>,
}

/// The oscillating table: about each mounting's (vertical) axis the table turns at
/// `ω(t) = A sin(2π f t)`, at each frequency in turn, for `hold_s` each.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DynamicPlan {
    /// The axes put up along the table's spin axis.
    pub mountings: Vec<SignedAxis>,
    /// Excitation frequencies, Hz (any order).
    pub frequencies_hz: Vec<f64>,
    /// Amplitude `A` of the table rate, °/s.
    pub amplitude_dps: f64,
    /// Oscillation time per frequency, seconds.
    pub hold_s: f64,
}

/// A fixture-free session (method.md §6): a still start, then `poses` distinct still
/// orientations held by hand, with moves between them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FreePlan {
    /// Still at the start, seconds (gyro offset and noise).
    pub init_s: f64,
    /// Distinct still orientations wanted (at least [`MIN_FREE_POSES`] accepted).
    pub poses: usize,
    /// Each still window at least this long, seconds.
    pub hold_s: f64,
    /// A move between two windows longer than this (seconds) is not used for the gyroscope.
    pub max_move_s: f64,
}

/// The fewest still orientations a free fit accepts (9 parameters, with a margin).
pub const MIN_FREE_POSES: usize = 12;

impl Default for FreePlan {
    fn default() -> Self {
        FreePlan {
            init_s: 30.0,
            poses: 24,
            hold_s: 2.0,
            max_move_s: 10.0,
        }
    }
}

/// The `[accelerometer]` section: the static poses to hold (method.md §3.1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(description = "")]
pub struct AccelPlan {
    /// The axes to put up, one static pose each, held in any order (the standard plans: all six,
    /// [`SignedAxis::ALL`]); empty in a free plan or a dynamic-only one.
    #[schemars(description = "")]
    pub poses: Vec<SignedAxis>,
    /// How long each pose is held still, s (more than 0, at most [`MAX_HOLD_S`]); the detector
    /// takes a hold of `min_hold_fraction` of this or more.
    #[schemars(description = "")]
    pub hold_s: f64,
}

impl AccelPlan {
    /// No fixture poses: what a plan without an `[accelerometer]` section has (a free plan; any
    /// other plan is then refused for having no pose).
    fn none() -> AccelPlan {
        AccelPlan {
            poses: Vec::new(),
            hold_s: FreePlan::default().hold_s,
        }
    }
}

/// The `[gyroscope]` section: the rate-table steps (method.md §3.2), every rate at every mounting.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(description = "")]
pub struct GyroPlan {
    /// The axes put up along the table's spin axis, one mounting each (the standard plans: `+x`,
    /// `+y`, `+z`); at least one.
    #[schemars(description = "")]
    pub mountings: Vec<SignedAxis>,
    /// The table rates held at each mounting, °/s, positive counter-clockwise seen from above;
    /// finite and non-zero (the zero rate is observed in the static poses), at least one.
    #[schemars(description = "")]
    pub rates_dps: Vec<f64>,
    /// How long each rate step is held at its rate, s (more than 0).
    #[schemars(description = "")]
    pub hold_s: f64,
}

/// Settings of the automatic segment detector (method.md §3.3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Detection {
    /// A steady interval shorter than this fraction of the planned hold is not used.
    pub min_hold_fraction: f64,
    /// Trimmed from each end of a steady interval, seconds.
    pub trim_s: f64,
    /// Largest angle between the measured gravity direction and the nearest axis, degrees.
    pub pose_tolerance_deg: f64,
    /// Largest relative difference between a measured and a planned rate (allows scale errors).
    pub rate_tolerance: f64,
    /// Length of the sliding stillness window, seconds.
    pub window_s: f64,
    /// A window is steady while its variance stays under this many times the noise floor.
    pub noise_factor: f64,
}

impl Default for Detection {
    fn default() -> Self {
        Detection {
            min_hold_fraction: 0.5,
            trim_s: 0.5,
            pose_tolerance_deg: 10.0,
            rate_tolerance: 0.2,
            window_s: 1.0,
            noise_factor: 6.0,
        }
    }
}

/// Why a plan cannot be used; the message names the key, the value and what is allowed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PlanError {
    /// A plan name that is neither a preset (`seed`, `quick`, `poses`, `free`) nor a file: the
    /// name.
    #[error("unknown plan preset '{0}' (presets: seed, quick, poses, free) and no such file")]
    UnknownPreset(String),
    /// Not a plan in TOML (syntax, an unknown key, a wrong type): the parser's message, clipped.
    #[error("plan file: {0}")]
    Toml(String),
    /// A value the method does not allow.
    #[error("plan: {key} = {value}: {why}")]
    Invalid {
        /// The key as the file spells it (`gyroscope.rates_dps`).
        key: &'static str,
        /// The value as read, or a summary of it (`1200 poses`).
        value: String,
        /// What is allowed instead (`must be > 0`).
        why: &'static str,
    },
}

/// The most poses a plan may list.
pub const MAX_POSES: usize = 1000;
/// The most rate steps (mountings × rates) a plan may have.
pub const MAX_RATE_STEPS: usize = 1000;
/// The longest hold, seconds (24 h).
pub const MAX_HOLD_S: f64 = 86_400.0;
/// The longest plan, all holds together, seconds (7 days).
pub const MAX_PLAN_S: f64 = 7.0 * 86_400.0;
/// The fastest planned rate, °/s (well past any rate table).
pub const MAX_RATE_DPS: f64 = 50_000.0;
/// The longest plan name, characters.
pub const MAX_NAME_CHARS: usize = 200;

const SEED_RATES: [f64; 8] = [-300.0, -200.0, -100.0, -50.0, 50.0, 100.0, 200.0, 300.0];

impl Plan {
    /// The paper's plan: 10 minutes per pose, 60 s per rate step.
    pub fn seed() -> Plan {
        Plan::with_holds("seed", 600.0, 60.0)
    }

    /// Short holds for a demonstration or a quick check.
    pub fn quick() -> Plan {
        Plan::with_holds("quick", 20.0, 10.0)
    }

    fn with_holds(name: &str, pose_s: f64, rate_s: f64) -> Plan {
        Plan {
            name: name.into(),
            gravity_mps2: Some(STANDARD_GRAVITY),
            latitude_deg: None,
            height_m: None,
            earth_rate: false,
            accelerometer: AccelPlan {
                poses: SignedAxis::ALL.to_vec(),
                hold_s: pose_s,
            },
            gyroscope: Some(GyroPlan {
                mountings: vec![
                    SignedAxis::new(0, true),
                    SignedAxis::new(1, true),
                    SignedAxis::new(2, true),
                ],
                rates_dps: SEED_RATES.to_vec(),
                hold_s: rate_s,
            }),
            detection: Detection::default(),
            thermal: None,
            dynamic: None,
            free: None,
            magnetometer: None,
        }
    }

    /// The six poses by hand, 5 s each, no rate table (only the gyro bias is estimated).
    pub fn poses() -> Plan {
        let mut plan = Plan::with_holds("poses", 5.0, 0.0);
        plan.gyroscope = None;
        plan
    }

    /// By hand, no fixture and no rate table: a still start and 24 orientations (plan kind
    /// `free`).
    pub fn free() -> Plan {
        let free = FreePlan::default();
        let mut plan = Plan::with_holds("free", free.hold_s, 0.0);
        plan.gyroscope = None;
        plan.accelerometer.poses = Vec::new();
        plan.free = Some(Box::new(free));
        plan
    }

    /// Whether the plan calibrates the gyroscope alone, on the oscillating table: a `[dynamic]`
    /// section and no `[accelerometer]` poses, rate steps or `[free]` session. Its
    /// calibration file marks the accelerometer block `not_calibrated`.
    pub fn is_dynamic_only(&self) -> bool {
        self.dynamic.is_some()
            && self.accelerometer.poses.is_empty()
            && self.gyroscope.is_none()
            && self.free.is_none()
    }

    /// The magnetometer alone, turned through every attitude (preset `mag`): a
    /// `[magnetometer]` section and no poses, rate steps, `[free]` or `[dynamic]` session.
    pub fn mag() -> Plan {
        let mut plan = Plan::with_holds("mag", FreePlan::default().hold_s, 0.0);
        plan.gyroscope = None;
        plan.accelerometer.poses = Vec::new();
        plan.magnetometer = Some(Box::default());
        plan
    }

    /// Whether the plan fits the magnetometer alone ([`Plan::mag`]).
    pub fn is_mag_only(&self) -> bool {
        self.magnetometer.is_some()
            && self.accelerometer.poses.is_empty()
            && self.gyroscope.is_none()
            && self.free.is_none()
            && self.dynamic.is_none()
    }

    /// Whether this is a fixture-free plan (kind `free`).
    pub fn is_free(&self) -> bool {
        self.free.is_some()
    }

    /// The preset of this name (`seed`, `quick`, `poses`, `free` or `mag`); `None` for any other name.
    pub fn preset(name: &str) -> Option<Plan> {
        match name {
            "seed" => Some(Plan::seed()),
            "quick" => Some(Plan::quick()),
            "poses" => Some(Plan::poses()),
            "free" => Some(Plan::free()),
            "mag" => Some(Plan::mag()),
            _ => None,
        }
    }

    /// Read and validate a plan from TOML text (a leading byte-order mark is skipped). A free plan
    /// without poses takes its pose hold from its `[free]` section.
    pub fn from_toml(text: &str) -> Result<Plan, PlanError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut plan: Plan =
            toml::from_str(text).map_err(|e| PlanError::Toml(clip(&e.to_string())))?;
        if let (Some(free), true) = (&plan.free, plan.accelerometer.poses.is_empty()) {
            plan.accelerometer.hold_s = free.hold_s;
        }
        plan.validate()?;
        Ok(plan)
    }

    /// The plan as TOML, which [`Plan::from_toml`] reads back to the same plan.
    pub fn to_toml(&self) -> String {
        // A plan is plain data: serialising it cannot fail.
        toml::to_string_pretty(self).unwrap_or_default()
    }

    /// Local gravity in m/s².
    pub fn gravity(&self) -> f64 {
        match (self.gravity_mps2, self.latitude_deg) {
            (Some(g), _) => g,
            (None, Some(lat)) => normal_gravity(lat, self.height_m.unwrap_or(0.0)),
            (None, None) => STANDARD_GRAVITY,
        }
    }

    /// Vertical Earth rate in rad/s, zero unless enabled.
    pub fn earth_rate_vertical(&self) -> f64 {
        match (self.earth_rate, self.latitude_deg) {
            (true, Some(lat)) => EARTH_RATE * lat.to_radians().sin(),
            _ => 0.0,
        }
    }

    /// Check every value against the method's limits (gravity 9.7 … 9.9 m/s², holds more than 0,
    /// rates finite and non-zero, the sizes of [`Plan::validate_sizes`], the detector's settings,
    /// the thermal, dynamic and free sections). The first problem found is the error.
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |key, value: String, why| Err(PlanError::Invalid { key, value, why });
        let g = self.gravity();
        if !(g.is_finite() && (9.7..=9.9).contains(&g)) {
            return bad(
                "gravity_mps2",
                g.to_string(),
                "local gravity must lie in 9.7 … 9.9 m/s²",
            );
        }
        if let Some(lat) = self.latitude_deg {
            if !(lat.is_finite() && lat.abs() <= 90.0) {
                return bad("latitude_deg", lat.to_string(), "must lie in −90 … 90");
            }
        }
        if self.earth_rate && self.latitude_deg.is_none() {
            return bad("earth_rate", "true".into(), "needs latitude_deg");
        }
        if self.name.chars().count() > MAX_NAME_CHARS {
            return bad(
                "name",
                quote_str(&self.name),
                "a plan name has at most 200 characters",
            );
        }
        if let Some(h) = self.height_m {
            if !(h.is_finite() && h.abs() <= 100_000.0) {
                return bad("height_m", h.to_string(), "must lie in −100 … 100 km");
            }
        }
        (self.free.as_deref()).map_or(Ok(()), |f| validate_free(f, self))?;
        validate_mag(self)?;
        self.validate_sizes()?;
        if let Some(t) = &self.thermal {
            t.validate()?;
        }
        let acc = &self.accelerometer;
        if acc.poses.is_empty() && self.free.is_none() {
            validate_without_poses(self)?;
        }
        if !(acc.hold_s.is_finite() && acc.hold_s > 0.0) {
            return bad(
                "accelerometer.hold_s",
                acc.hold_s.to_string(),
                "must be > 0",
            );
        }
        if let Some(gy) = &self.gyroscope {
            if !(gy.hold_s.is_finite() && gy.hold_s > 0.0) {
                return bad("gyroscope.hold_s", gy.hold_s.to_string(), "must be > 0");
            }
            if gy.mountings.is_empty() {
                return bad(
                    "gyroscope.mountings",
                    "[]".into(),
                    "at least one mounting is needed",
                );
            }
            if let Some(r) = gy.rates_dps.iter().find(|r| !r.is_finite() || **r == 0.0) {
                return bad(
                    "gyroscope.rates_dps",
                    r.to_string(),
                    "rates must be finite and non-zero (zero rate is observed in the static poses)",
                );
            }
            if gy.rates_dps.is_empty() {
                return bad(
                    "gyroscope.rates_dps",
                    "[]".into(),
                    "at least one rate is needed",
                );
            }
        }
        if let Some(dy) = &self.dynamic {
            dy.validate()?;
        }
        let d = &self.detection;
        let finite = [
            d.min_hold_fraction,
            d.trim_s,
            d.pose_tolerance_deg,
            d.rate_tolerance,
            d.window_s,
            d.noise_factor,
        ]
        .iter()
        .all(|v| v.is_finite());
        if !(finite && d.window_s > 0.0 && d.trim_s >= 0.0 && d.noise_factor > 1.0) {
            return bad(
                "detection",
                format!(
                    "window_s={} trim_s={} noise_factor={}",
                    d.window_s, d.trim_s, d.noise_factor
                ),
                "all finite, window_s must be > 0, trim_s ≥ 0, noise_factor > 1",
            );
        }
        Ok(())
    }

    /// Counts and durations within bounds: a plan is read from a file, and a 10,000-step or
    /// 100-year plan is a typing error, not a bench session. Part of [`Plan::validate`]; alone,
    /// for the plan recorded in a calibration file (which may be one `fit` built, such as imucal's
    /// turns with no planned rate).
    pub fn validate_sizes(&self) -> Result<(), PlanError> {
        let bad = |key, value: String, why| Err(PlanError::Invalid { key, value, why });
        let acc = &self.accelerometer;
        if acc.poses.len() > MAX_POSES {
            return bad(
                "accelerometer.poses",
                format!("{} poses", acc.poses.len()),
                "at most 1000 poses",
            );
        }
        if !(acc.hold_s > 0.0 && acc.hold_s <= MAX_HOLD_S) {
            return bad(
                "accelerometer.hold_s",
                acc.hold_s.to_string(),
                "a hold is more than 0 s and at most 86400 s (24 h)",
            );
        }
        let mut total = acc.poses.len() as f64 * acc.hold_s;
        if let Some(gy) = &self.gyroscope {
            let steps = gy.mountings.len().saturating_mul(gy.rates_dps.len());
            if steps > MAX_RATE_STEPS {
                return bad(
                    "gyroscope.rates_dps",
                    format!(
                        "{} rates × {} mountings = {steps} steps",
                        gy.rates_dps.len(),
                        gy.mountings.len()
                    ),
                    "at most 1000 rate steps",
                );
            }
            if let Some(r) = gy.rates_dps.iter().find(|r| r.abs() > MAX_RATE_DPS) {
                return bad(
                    "gyroscope.rates_dps",
                    r.to_string(),
                    "a rate is at most 50000 °/s",
                );
            }
            if !(gy.hold_s > 0.0 && gy.hold_s <= MAX_HOLD_S) {
                return bad(
                    "gyroscope.hold_s",
                    gy.hold_s.to_string(),
                    "a hold is more than 0 s and at most 86400 s (24 h)",
                );
            }
            total += steps as f64 * gy.hold_s;
        }
        // Every plateau repeats the plan.
        total *= self
            .thermal
            .as_ref()
            .map_or(1, |t| t.temperatures_c.len().max(1)) as f64;
        if let Some(dy) = &self.dynamic {
            total += dy.duration_s();
        }
        if let Some(free) = &self.free {
            total += free.init_s + free.poses as f64 * free.hold_s;
        }
        if total > MAX_PLAN_S {
            return bad(
                "accelerometer.hold_s, gyroscope.hold_s",
                format!("{total} s in all"),
                "a plan lasts at most 604800 s (7 days)",
            );
        }
        Ok(())
    }

    /// Planned rates in rad/s.
    pub fn rates_rad_s(&self) -> Vec<f64> {
        self.gyroscope
            .as_ref()
            .map(|g| g.rates_dps.iter().map(|r| r.to_radians()).collect())
            .unwrap_or_default()
    }

    /// The shortest planned hold, seconds.
    pub fn min_hold_s(&self) -> f64 {
        let gyro = self.gyroscope.as_ref().map_or(f64::INFINITY, |g| g.hold_s);
        self.accelerometer.hold_s.min(gyro)
    }
}

/// A fixture plan without `[accelerometer]` poses: only the oscillating table's, which
/// calibrates the gyroscope alone (its 12 parameters and frequency response from `[dynamic]`).
/// Rate steps or chamber plateaus need the poses: the gyro offsets and the plateaus' soaks are
/// read there.
/// The `[magnetometer]` section's values.
fn validate_mag(plan: &Plan) -> Result<(), PlanError> {
    match plan.magnetometer.as_ref().and_then(|m| m.invalid()) {
        Some((key, value, why)) => Err(PlanError::Invalid { key, value, why }),
        None => Ok(()),
    }
}

fn validate_without_poses(plan: &Plan) -> Result<(), PlanError> {
    let bad = |key, value: String, why| Err(PlanError::Invalid { key, value, why });
    if plan.is_mag_only() {
        return Ok(());
    }
    if plan.dynamic.is_none() {
        return bad(
            "accelerometer.poses",
            "[]".into(),
            "at least one pose is needed (only a plan with a [dynamic] section may have none)",
        );
    }
    if plan.gyroscope.is_some() {
        return bad(
            "accelerometer.poses",
            "[] with [gyroscope] rate steps".into(),
            "a plan without poses takes the gyroscope from [dynamic] alone: add the poses or drop [gyroscope]",
        );
    }
    if plan.thermal.is_some() {
        return bad(
            "accelerometer.poses",
            "[] with [thermal]".into(),
            "a chamber plan repeats poses and rate steps at each plateau: add the poses or drop [thermal]",
        );
    }
    Ok(())
}

/// The `[free]` section: every duration positive and bounded, enough orientations, and no fixture
/// sections beside it (a free session has no poses to label nor a rate table).
fn validate_free(free: &FreePlan, plan: &Plan) -> Result<(), PlanError> {
    let bad = |key, value: String, why| Err(PlanError::Invalid { key, value, why });
    for (key, v) in [
        ("free.init_s", free.init_s),
        ("free.hold_s", free.hold_s),
        ("free.max_move_s", free.max_move_s),
    ] {
        if !(v.is_finite() && v > 0.0 && v <= MAX_HOLD_S) {
            return bad(
                key,
                v.to_string(),
                "must be more than 0 s and at most 86400 s",
            );
        }
    }
    if !(MIN_FREE_POSES..=MAX_POSES).contains(&free.poses) {
        return bad(
            "free.poses",
            free.poses.to_string(),
            "a free session needs 12 to 1000 orientations",
        );
    }
    if !plan.accelerometer.poses.is_empty() || plan.gyroscope.is_some() {
        return bad(
            "free",
            "with [accelerometer] poses or [gyroscope]".into(),
            "a free plan has no fixture poses nor rate steps: leave accelerometer.poses empty and drop [gyroscope]",
        );
    }
    Ok(())
}

/// WGS-84 normal gravity (Somigliana) at a latitude, with the free-air correction for height.
pub fn normal_gravity(latitude_deg: f64, height_m: f64) -> f64 {
    let s2 = latitude_deg.to_radians().sin().powi(2);
    let g0 = 9.780_325_335_9 * (1.0 + 0.001_931_852_652_41 * s2)
        / (1.0 - 0.006_694_379_990_13 * s2).sqrt();
    g0 - 3.086e-6 * height_m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn issue_example_parses() {
        let text = r#"
name = "bench A"
gravity_mps2 = 9.80665
[accelerometer]
poses = ["+x", "-x", "+y", "-y", "+z", "-z"]
hold_s = 600.0
[gyroscope]                      # optional section
mountings = ["+x", "+y", "+z"]
rates_dps = [-300.0, -200.0, -100.0, -50.0, 50.0, 100.0, 200.0, 300.0]
hold_s = 60.0
"#;
        let plan = Plan::from_toml(text).unwrap();
        assert_eq!(plan.accelerometer.poses.len(), 6);
        assert_eq!(plan.gyroscope.as_ref().unwrap().rates_dps[0], -300.0);
        assert_eq!(Plan::from_toml(&plan.to_toml()).unwrap(), plan);
        let mut seed = Plan::seed();
        seed.name = "bench A".into();
        assert_eq!(plan, seed);
    }

    #[test]
    fn gyro_section_is_optional_and_errors_name_the_key() {
        let text = "name='a'\n[accelerometer]\nposes=['+x']\nhold_s=-1\n";
        let err = Plan::from_toml(text).unwrap_err();
        assert!(err.to_string().contains("accelerometer.hold_s"), "{err}");
        let text = "name='a'\n[accelerometer]\nposes=['+x','+q']\nhold_s=1\n";
        assert!(Plan::from_toml(text)
            .unwrap_err()
            .to_string()
            .contains("+q"));
    }

    #[test]
    fn plans_are_bounded_and_the_refusal_is_short() {
        let rates: Vec<String> = (1..=10_000).map(|r| format!("{r}.0")).collect();
        let text = format!(
            "name='big'\n[accelerometer]\nposes=['+x']\nhold_s=1\n[gyroscope]\nmountings=['+z']\nrates_dps=[{}]\nhold_s=1\n",
            rates.join(",")
        );
        let err = Plan::from_toml(&text).unwrap_err().to_string();
        assert!(
            err.contains("gyroscope.rates_dps") && err.contains("10000"),
            "{err}"
        );
        assert!(err.len() < 300, "{}", err.len());
        let text = "name='a'\n[accelerometer]\nposes=['+x']\nhold_s=90000\n";
        let err = Plan::from_toml(text).unwrap_err().to_string();
        assert!(
            err.contains("accelerometer.hold_s") && err.contains("86400"),
            "{err}"
        );
        let text = "name='a'\n[accelerometer]\nposes=['+x','-x','+y','-y','+z','-z','+x','-x']\nhold_s=86000\n";
        let err = Plan::from_toml(text).unwrap_err().to_string();
        assert!(err.contains("7 days"), "{err}");
        let text = format!(
            "name='{}'\n[accelerometer]\nposes=['+x']\nhold_s=[{}]\n",
            "n",
            "1,".repeat(50_000)
        );
        let err = Plan::from_toml(&text).unwrap_err().to_string();
        assert!(err.len() < 1000, "{}", err.len());
    }

    #[test]
    fn free_plan_parses_alone_and_round_trips() {
        let text = "name = 'by hand'\ngravity_mps2 = 9.80665\n[free]\ninit_s = 30.0\nposes = 24\nhold_s = 2.0\nmax_move_s = 10.0\n";
        let plan = Plan::from_toml(text).unwrap();
        assert!(plan.is_free());
        assert_eq!(plan.free.as_ref().unwrap().poses, 24);
        assert!(plan.accelerometer.poses.is_empty() && plan.gyroscope.is_none());
        assert_eq!(Plan::from_toml(&plan.to_toml()).unwrap(), plan);
        let mut preset = Plan::free();
        preset.name = "by hand".into();
        assert_eq!(plan, preset);
        assert!(!Plan::seed().is_free() && !Plan::quick().to_toml().contains("[free]"));
    }

    #[test]
    fn free_plan_errors_name_the_key() {
        let err =
            Plan::from_toml("name='a'\n[free]\ninit_s=30\nposes=8\nhold_s=2\nmax_move_s=10\n")
                .unwrap_err()
                .to_string();
        assert!(err.contains("free.poses") && err.contains("12"), "{err}");
        let err =
            Plan::from_toml("name='a'\n[free]\ninit_s=30\nposes=20\nhold_s=0\nmax_move_s=10\n")
                .unwrap_err()
                .to_string();
        assert!(err.contains("free.hold_s"), "{err}");
        let text = "name='a'\n[accelerometer]\nposes=['+x']\nhold_s=1\n[free]\ninit_s=30\nposes=20\nhold_s=2\nmax_move_s=10\n";
        let err = Plan::from_toml(text).unwrap_err().to_string();
        assert!(err.contains("no fixture poses"), "{err}");
        // A six-pose plan still needs its poses.
        let err = Plan::from_toml("name='a'\n").unwrap_err().to_string();
        assert!(err.contains("accelerometer.poses"), "{err}");
    }

    #[test]
    fn normal_gravity_matches_known_values() {
        // WGS-84 normal gravity: 9.7803253359 at the equator, 9.8321849378 at the poles.
        assert!((normal_gravity(0.0, 0.0) - 9.780_325_335_9).abs() < 1e-9);
        assert!((normal_gravity(90.0, 0.0) - 9.832_184_937_8).abs() < 1e-8);
    }
}
