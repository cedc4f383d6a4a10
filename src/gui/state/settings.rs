//! What the wizard keeps between runs, typed. Every field has a default and a value that no
//! longer parses falls back to it, so settings written by an older version still load.

use crate::calib::estimate::fit::Method;
use crate::calib::plan::{FreePlan, Plan};
use crate::gui::state::errors::PlanFormError;
use crate::io::protocol::Protocol;
use serde::{Deserialize, Deserializer, Serialize};

/// The value if it reads as a `T`, else `T`'s default (an old or hand-edited setting).
fn lenient<'de, D, T>(d: D) -> Result<T, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de> + Default,
{
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Or<T> {
        Value(T),
        Other(serde::de::IgnoredAny),
    }
    Ok(match Or::<T>::deserialize(d)? {
        Or::Value(t) => t,
        Or::Other(_) => T::default(),
    })
}

/// The serial protocol a unit speaks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ProtocolChoice {
    /// Comma-separated text lines.
    #[default]
    Text,
    /// MAVLink HIGHRES_IMU.
    Mavlink,
    /// WitMotion binary frames.
    Witmotion,
}

impl ProtocolChoice {
    /// Every protocol, in menu order.
    pub const ALL: [ProtocolChoice; 3] = [Self::Text, Self::Mavlink, Self::Witmotion];

    /// The protocol's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Text => "text",
            Self::Mavlink => "mavlink",
            Self::Witmotion => "witmotion",
        }
    }

    /// The menu's words.
    pub fn label(self) -> &'static str {
        match self {
            Self::Text => "Text lines (t, ax, ay, az, gx, gy, gz)",
            Self::Mavlink => "MAVLink (HIGHRES_IMU)",
            Self::Witmotion => "WitMotion binary",
        }
    }
}

/// The unit a text-protocol accelerometer sends.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AccelChoice {
    #[default]
    /// m/s².
    Mps2,
    /// Units of g (the plan's local gravity).
    G,
    /// mg.
    Mg,
    /// Raw counts, with [`Settings::accel_counts_per_g`].
    Counts,
}

impl AccelChoice {
    /// Every choice, in menu order.
    pub const ALL: [AccelChoice; 4] = [Self::Mps2, Self::G, Self::Mg, Self::Counts];

    /// The menu's words.
    pub fn label(self) -> &'static str {
        match self {
            Self::Mps2 => "m/s²",
            Self::G => "g",
            Self::Mg => "mg (thousandths of g)",
            Self::Counts => "raw counts",
        }
    }
}

/// The unit a text-protocol gyroscope sends.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GyroChoice {
    #[default]
    /// rad/s.
    Rads,
    /// °/s.
    Dps,
    /// m°/s (millidegrees per second).
    Mdps,
    /// Raw counts, with [`Settings::gyro_counts_per_dps`].
    Counts,
}

impl GyroChoice {
    /// Every choice, in menu order.
    pub const ALL: [GyroChoice; 4] = [Self::Rads, Self::Dps, Self::Mdps, Self::Counts];

    /// The menu's words.
    pub fn label(self) -> &'static str {
        match self {
            Self::Rads => "rad/s",
            Self::Dps => "°/s",
            Self::Mdps => "m°/s (thousandths of °/s)",
            Self::Counts => "raw counts",
        }
    }
}

/// A plan to start from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// The paper's plan: 10 min per pose, 1 min per rate step.
    #[serde(rename = "seed")]
    Full,
    /// 20 s per pose, 10 s per rate step.
    #[default]
    Quick,
    /// The six poses by hand, no rate table.
    Poses,
    /// Loaded from a file or changed by hand.
    Custom,
    /// By hand, no fixture and no rate table (plan kind `free`).
    Free,
}

impl Preset {
    /// The presets offered as buttons.
    pub const OFFERED: [Preset; 4] = [Self::Full, Self::Quick, Self::Poses, Self::Free];

    /// The preset's plan (the quick one for a custom plan, whose values are in the fields).
    pub fn plan(self) -> Plan {
        match self {
            Self::Full => Plan::seed(),
            Self::Quick | Self::Custom => Plan::quick(),
            Self::Poses => Plan::poses(),
            Self::Free => Plan::free(),
        }
    }

    /// The preset a plan's name says, or custom.
    pub fn of(plan: &Plan) -> Preset {
        match plan.name.as_str() {
            // No preset has an oscillating table, whatever the file calls itself.
            _ if plan.dynamic.is_some() => Self::Custom,
            "seed" => Self::Full,
            "quick" => Self::Quick,
            "poses" => Self::Poses,
            // Any plan with a [free] section: its values go into the free fields.
            _ if plan.is_free() => Self::Free,
            _ => Self::Custom,
        }
    }

    /// What it is, in words, with its total hold time.
    pub fn label(self) -> String {
        let what = match self {
            Self::Full => "Full: 10 min per pose, 1 min per rate step",
            Self::Quick => "Quick: 20 s per pose, 10 s per rate step",
            Self::Poses => "Poses only: 5 s per pose, no rate table",
            Self::Custom => "Custom",
            Self::Free => "By hand (no fixture, no rate table): a still start, then 24 faces",
        };
        format!("{what} — {}", duration_text(hold_time_s(&self.plan())))
    }
}

/// The plan's total hold time, seconds (handling between holds not counted).
pub fn hold_time_s(plan: &Plan) -> f64 {
    let poses = plan.accelerometer.poses.len() as f64 * plan.accelerometer.hold_s;
    let rates = plan.gyroscope.as_ref().map_or(0.0, |g| {
        (g.mountings.len() * g.rates_dps.len()) as f64 * g.hold_s
    });
    let free = plan
        .free
        .as_ref()
        .map_or(0.0, |f| f.init_s + f.poses as f64 * f.hold_s);
    let oscillations = plan.dynamic.as_ref().map_or(0.0, |d| d.duration_s());
    poses + rates + free + oscillations
}

/// "1 h 24 min", "6 min", "30 s".
pub fn duration_text(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match s {
        0..=119 => format!("{s} s"),
        120..=3599 => format!("{} min", (s + 30) / 60),
        _ => format!("{} h {} min", s / 3600, (s % 3600 + 30) / 60),
    }
}

/// What is kept between runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    /// Connect to the built-in simulated unit rather than a serial port.
    pub use_sim: bool,
    /// The serial port's path (`/dev/ttyUSB0`, `COM3`).
    pub port: String,
    /// Its baud rate.
    pub baud: u32,
    #[serde(deserialize_with = "lenient")]
    /// How the port's bytes are decoded.
    pub protocol: ProtocolChoice,
    /// The text protocol's column map (empty: the standard order).
    pub columns: String,
    #[serde(deserialize_with = "lenient")]
    /// The unit of the text protocol's accelerometer columns.
    pub accel_unit: AccelChoice,
    /// Counts per g when the accelerometer gives raw counts.
    pub accel_counts_per_g: f64,
    #[serde(deserialize_with = "lenient")]
    /// The unit of the text protocol's gyroscope columns.
    pub gyro_unit: GyroChoice,
    /// Counts per °/s when the gyroscope gives raw counts.
    pub gyro_counts_per_dps: f64,
    /// The unit's serial number: every file, record and certificate names it.
    pub unit_serial: String,
    /// Who calibrates (in the file and the history).
    pub operator: String,
    /// Free notes for the file and the history.
    pub notes: String,
    #[serde(deserialize_with = "lenient")]
    /// The plan preset chosen on the Plan page.
    pub preset: Preset,
    /// Hold per pose, s.
    pub pose_hold_s: f64,
    /// Hold per rate step, s.
    pub rate_hold_s: f64,
    /// The rate steps, °/s, as typed.
    pub rates_dps: String,
    /// Local gravity, m/s² (the plan's reference for the norm of the specific force).
    pub gravity: f64,
    /// Latitude for the gravity model and the Earth's rate, degrees.
    pub latitude_deg: f64,
    /// Height above sea level for the gravity model, m.
    pub height_m: f64,
    /// Whether the rate steps' reference includes the Earth's rotation.
    pub earth_rate: bool,
    /// The plan file last loaded or saved (empty: a preset).
    pub plan_path: String,
    /// Where Export writes the files.
    pub export_dir: String,
    /// The files' name typed on Export (empty: the serial, the date and, when that is taken,
    /// the time). Not kept between runs: a name is for one export.
    #[serde(skip)]
    pub export_name: String,
    #[serde(deserialize_with = "lenient")]
    /// The estimator whose result is exported (LS, RLS or FT).
    pub method: Method,
    /// The tolerance file the verification and the certificate judge by (empty: the defaults).
    pub tolerance_path: String,
    /// The calibration file last verified.
    pub verify_path: String,
    /// The live plots' view.
    pub plots: PlotSettings,
    /// The gyroscope's full-scale range, °/s: rate errors are also given in ppm of it.
    pub gyro_full_scale_dps: f64,
    /// Where the unit is calibrated (the certificate shows it).
    pub site: String,
    /// The bench: fixture, rate table, equipment.
    pub bench: String,
    /// Record every calibration and verification in the history.
    pub record_history: bool,
    /// The history database: a SQLite file or a postgres:// URL; empty for the default.
    pub history_db: String,
    /// Temperature-chamber plateaus, °C, as typed (empty: no chamber).
    pub plateaus_c: String,
    /// A free plan's still start, seconds.
    pub free_init_s: f64,
    /// A free plan's faces after the still start.
    pub free_poses: usize,
    /// The simulated unit's sample rate, Hz (an oscillating table at 80 Hz needs 640 Hz).
    pub sim_rate_hz: f64,
    /// The oscillating table's part of the plan, as loaded (none: no oscillations).
    pub dynamic: Option<Box<crate::calib::plan::DynamicPlan>>,
    #[serde(deserialize_with = "lenient")]
    /// The rate table chosen on Connect: whether, which kind, its port, baud and limits.
    pub table: crate::gui::state::table::TableChoice,
}

impl Default for Settings {
    fn default() -> Self {
        let q = Plan::quick();
        Settings {
            use_sim: true,
            port: String::new(),
            baud: 115_200,
            protocol: ProtocolChoice::Text,
            columns: String::new(),
            accel_unit: AccelChoice::Mps2,
            accel_counts_per_g: 1000.0,
            gyro_unit: GyroChoice::Rads,
            gyro_counts_per_dps: 100.0,
            unit_serial: "SN-0001".into(),
            operator: String::new(),
            notes: String::new(),
            preset: Preset::Quick,
            pose_hold_s: q.accelerometer.hold_s,
            rate_hold_s: q.gyroscope.as_ref().map_or(10.0, |g| g.hold_s),
            rates_dps: "-300 -200 -100 -50 50 100 200 300".into(),
            gravity: q.gravity(),
            latitude_deg: 45.0,
            height_m: 0.0,
            earth_rate: false,
            plan_path: "plan.toml".into(),
            export_dir: default_export_dir(),
            export_name: String::new(),
            method: Method::Ls,
            tolerance_path: String::new(),
            verify_path: String::new(),
            plots: PlotSettings::default(),
            gyro_full_scale_dps: 2000.0,
            site: String::new(),
            bench: String::new(),
            record_history: true,
            history_db: String::new(),
            plateaus_c: String::new(),
            free_init_s: FreePlan::default().init_s,
            free_poses: FreePlan::default().poses,
            sim_rate_hz: 200.0,
            dynamic: None,
            table: Default::default(),
        }
    }
}

/// Where Export writes until the technician chooses a folder (kept in the settings then): a
/// `memscal` folder in the user's documents, never wherever the program was started.
pub fn default_export_dir() -> String {
    dirs::document_dir()
        .or_else(dirs::home_dir)
        .map(|d| d.join("memscal").display().to_string())
        .unwrap_or_else(|| ".".into())
}

impl Settings {
    /// The decoder the connection settings describe.
    pub fn protocol(&self) -> Result<Protocol, crate::io::decode::config::ConfigError> {
        let accel = match self.accel_unit {
            AccelChoice::Mps2 => "mps2".to_string(),
            AccelChoice::G => "g".into(),
            AccelChoice::Mg => "mg".into(),
            AccelChoice::Counts => format!("counts:{}", self.accel_counts_per_g),
        };
        let gyro = match self.gyro_unit {
            GyroChoice::Rads => "rads".to_string(),
            GyroChoice::Dps => "dps".into(),
            GyroChoice::Mdps => "mdps".into(),
            GyroChoice::Counts => format!("counts:{}", self.gyro_counts_per_dps),
        };
        Protocol::configured(self.protocol.name(), Some(&self.columns), &accel, &gyro, 0)
    }

    /// Put a preset's hold times into the fields.
    pub fn choose_preset(&mut self, preset: Preset) {
        self.preset = preset;
        let p = preset.plan();
        self.pose_hold_s = p.accelerometer.hold_s;
        if let Some(g) = &p.gyroscope {
            self.rate_hold_s = g.hold_s;
        }
        if let Some(f) = &p.free {
            (self.free_init_s, self.free_poses) = (f.init_s, f.poses);
        }
    }

    /// Put a loaded plan's values into the fields.
    pub fn apply_plan(&mut self, plan: &Plan) {
        self.preset = Preset::of(plan);
        self.dynamic = plan.dynamic.clone();
        self.pose_hold_s = plan.accelerometer.hold_s;
        self.gravity = plan.gravity();
        self.earth_rate = plan.earth_rate;
        if let Some(lat) = plan.latitude_deg {
            self.latitude_deg = lat;
        }
        if let Some(f) = &plan.free {
            (self.free_init_s, self.free_poses) = (f.init_s, f.poses);
        }
        self.plateaus_c = plan.thermal.as_ref().map_or(String::new(), |t| {
            let v: Vec<String> = t.temperatures_c.iter().map(|c| c.to_string()).collect();
            v.join(" ")
        });
        if let Some(g) = &plan.gyroscope {
            self.rate_hold_s = g.hold_s;
            self.rates_dps = g
                .rates_dps
                .iter()
                .map(|r| r.to_string())
                .collect::<Vec<_>>()
                .join(" ");
        }
    }

    /// The plan as the fields set it, or what is wrong with them.
    pub fn plan(&self) -> Result<Plan, PlanFormError> {
        let mut plan = self.preset.plan();
        plan.accelerometer.hold_s = self.pose_hold_s;
        plan.gravity_mps2 = Some(self.gravity);
        plan.latitude_deg = Some(self.latitude_deg);
        plan.height_m = Some(self.height_m);
        plan.earth_rate = self.earth_rate;
        if let Some(f) = &mut plan.free {
            // On a free plan the pose hold is each still window's.
            f.hold_s = self.pose_hold_s;
            f.init_s = self.free_init_s;
            f.poses = self.free_poses;
        }
        if let Some(g) = &mut plan.gyroscope {
            g.hold_s = self.rate_hold_s;
            g.rates_dps = self
                .rates_dps
                .split([' ', ','])
                .filter(|t| !t.is_empty())
                .map(|t| {
                    t.parse::<f64>()
                        .map_err(|_| PlanFormError::Rate(t.to_string()))
                })
                .collect::<Result<_, _>>()?;
        }
        let plateaus: Vec<f64> = self
            .plateaus_c
            .split([' ', ','])
            .filter(|t| !t.is_empty())
            .map(|t| {
                t.parse::<f64>()
                    .map_err(|_| PlanFormError::Plateau(t.to_string()))
            })
            .collect::<Result<_, _>>()?;
        if !plateaus.is_empty() {
            let tp = crate::calib::thermal::ThermalPlan::new(plateaus);
            plan.thermal = Some(Box::new(tp));
        }
        plan.dynamic = self.dynamic.clone();
        plan.validate()?;
        let fs = self.gyro_full_scale_dps;
        let rates = plan
            .gyroscope
            .as_ref()
            .map_or(&[][..], |g| &g.rates_dps[..]);
        if let Some(r) = rates.iter().find(|r| fs > 0.0 && r.abs() >= fs) {
            return Err(PlanFormError::OverRange {
                rate: *r,
                full_scale: fs,
            });
        }
        Ok(plan)
    }
}

/// The live plots' view: kept with the settings so that it survives a restart.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct PlotSettings {
    /// The time span shown, s.
    pub window_s: f64,
    /// Whether the plots stand still while the stream goes on.
    pub paused: bool,
    /// Which channels are drawn: ax, ay, az, gx, gy, gz.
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn old_string_settings_still_load_and_a_bad_value_falls_back() {
        // As version 0.x wrote them: strings for the protocol, units, preset and method.
        let old = r#"{"use_sim": false, "port": "/dev/ttyUSB0", "protocol": "mavlink",
            "accel_unit": "g", "gyro_unit": "dps", "preset": "seed", "method": "rls"}"#;
        let s: Settings = serde_json::from_str(old).unwrap();
        assert_eq!(s.protocol, ProtocolChoice::Mavlink);
        assert_eq!(s.accel_unit, AccelChoice::G);
        assert_eq!(s.gyro_unit, GyroChoice::Dps);
        assert_eq!(s.preset, Preset::Full);
        assert_eq!(s.method, Method::Rls);
        assert_eq!(s.port, "/dev/ttyUSB0");
        let bad: Settings =
            serde_json::from_str(r#"{"method": "kalman", "preset": "huge"}"#).unwrap();
        assert_eq!(bad.method, Method::Ls);
        assert_eq!(bad.preset, Preset::Quick);
    }

    #[test]
    fn preset_labels_say_the_total_time() {
        assert_eq!(
            Preset::Full.label(),
            "Full: 10 min per pose, 1 min per rate step — 1 h 24 min"
        );
        assert_eq!(
            Preset::Quick.label(),
            "Quick: 20 s per pose, 10 s per rate step — 6 min"
        );
    }

    #[test]
    fn a_loaded_free_plan_keeps_its_values() {
        let text = "name = 'bench by hand'\n[free]\ninit_s = 45.0\nposes = 40\nhold_s = 3.0\nmax_move_s = 10.0\n";
        let loaded = Plan::from_toml(text).unwrap();
        let mut s = Settings::default();
        s.apply_plan(&loaded);
        assert_eq!(s.preset, Preset::Free);
        let free = s.plan().unwrap().free.unwrap();
        assert_eq!((free.init_s, free.poses, free.hold_s), (45.0, 40, 3.0));
    }

    #[test]
    fn a_rate_beyond_the_gyroscope_s_full_scale_is_refused_on_the_plan() {
        let mut s = Settings {
            rates_dps: "-300 30025 300".into(),
            ..Settings::default()
        };
        let e = s.plan().unwrap_err();
        assert!(
            matches!(e, PlanFormError::OverRange { rate, full_scale } if rate == 30025.0 && full_scale == 2000.0),
            "{e}"
        );
        assert!(e.to_string().contains("30025 °/s is beyond"), "{e}");
        s.rates_dps = "-300 1999 300".into();
        assert!(s.plan().is_ok());
        // A smaller gyroscope: the same plan is refused.
        s.gyro_full_scale_dps = 250.0;
        assert!(matches!(s.plan(), Err(PlanFormError::OverRange { rate, .. }) if rate == -300.0));
    }

    #[test]
    fn a_plan_not_named_seed_is_custom_not_quick() {
        let mut s = Settings::default();
        let mut p = Plan::quick();
        p.name = "bench 3".into();
        s.apply_plan(&p);
        assert_eq!(s.preset, Preset::Custom);
    }
}
