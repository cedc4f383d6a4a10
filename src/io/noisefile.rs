//! The files `memscal noise` writes: `noise.json` (every figure, its interval and region, and
//! the curves) and Kalibr's `imu.yaml`.

use crate::calib::noise::allan::AllanPoint;
use crate::calib::noise::{ChannelNoise, Figure, NoFigure};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use thiserror::Error;

/// `noise.json`: both triads' figures, SI units, continuous-time (two-sided) densities as
/// Kalibr reads them (a discrete sample's σ = noise_density·√rate).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct NoiseFile {
    /// Always `memscal-noise`.
    pub format: String,
    /// Always 1.
    pub version: u32,
    /// The recording the figures come from.
    pub recording: String,
    /// Its sample rate, Hz.
    pub rate_hz: f64,
    /// Its length, seconds.
    pub duration_s: f64,
    /// Accelerometer: m/s²/√Hz, m/s², m/s³/√Hz.
    pub accelerometer: TriadNoise,
    /// Gyroscope: rad/s/√Hz, rad/s, rad/s²/√Hz.
    pub gyroscope: TriadNoise,
}

/// One triad's figures, each an array over the axes x, y, z.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct TriadNoise {
    /// White-noise density N (σ at τ = 1 s on the τ^−½ line); null without a white region.
    pub noise_density: [Option<f64>; 3],
    /// Its 95 % interval.
    pub noise_density_95: [Option<[f64; 2]>; 3],
    /// Cluster times N was read from, seconds: [first, last].
    pub noise_density_tau_s: [Option<[f64; 2]>; 3],
    /// Rate random walk K (σ at τ = 3 s on the τ^+½ line); null when the record is too short.
    pub random_walk: [Option<f64>; 3],
    /// Its 95 % interval.
    pub random_walk_95: [Option<[f64; 2]>; 3],
    /// Cluster times K was read from, seconds: [first, last].
    pub random_walk_tau_s: [Option<[f64; 2]>; 3],
    /// Why K is missing, per axis (null where it was read).
    pub random_walk_missing: [Option<String>; 3],
    /// Where K is missing: its one-sided 95 % upper bound, from the curve's last point.
    #[serde(default)]
    pub random_walk_upper_95: [Option<f64>; 3],
    /// Where K was read from the curve's last points, which rise but where the walk does not
    /// yet dominate (its interval is then wide).
    #[serde(default)]
    pub random_walk_from_tail: [bool; 3],
    /// Bias instability B: the curve's minimum / 0.664.
    pub bias_instability: [f64; 3],
    /// Its 95 % interval.
    pub bias_instability_95: [[f64; 2]; 3],
    /// The cluster time of the minimum, seconds.
    pub bias_instability_tau_s: [f64; 3],
    /// The overlapping Allan deviation of each axis.
    pub allan: AllanCurves,
}

/// The curves: one cluster-time list, a deviation list per axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct AllanCurves {
    /// Cluster times, seconds.
    pub tau_s: Vec<f64>,
    /// Overlapping Allan deviation, [x…], [y…], [z…].
    pub adev: [Vec<f64>; 3],
    /// 95 % interval of each point.
    pub adev_95: [Vec<[f64; 2]>; 3],
    /// Equivalent degrees of freedom of each point.
    pub edf: [Vec<f64>; 3],
}

fn value(f: &Result<Figure, NoFigure>) -> Option<f64> {
    f.as_ref().ok().map(|f| f.value)
}

fn ci(f: &Result<Figure, NoFigure>) -> Option<[f64; 2]> {
    f.as_ref().ok().map(|f| f.ci95)
}

fn taus(f: &Result<Figure, NoFigure>) -> Option<[f64; 2]> {
    f.as_ref().ok().map(|f| f.tau_s)
}

impl TriadNoise {
    /// A triad's block from its three curves and their figures.
    pub fn new(curves: &[Vec<AllanPoint>; 3], figures: &[ChannelNoise; 3]) -> TriadNoise {
        let per =
            |f: &dyn Fn(&ChannelNoise) -> Option<f64>| std::array::from_fn(|i| f(&figures[i]));
        let per2 =
            |f: &dyn Fn(&ChannelNoise) -> Option<[f64; 2]>| std::array::from_fn(|i| f(&figures[i]));
        TriadNoise {
            noise_density: per(&|c| value(&c.white)),
            noise_density_95: per2(&|c| ci(&c.white)),
            noise_density_tau_s: per2(&|c| taus(&c.white)),
            random_walk: per(&|c| value(&c.random_walk)),
            random_walk_95: per2(&|c| ci(&c.random_walk)),
            random_walk_tau_s: per2(&|c| taus(&c.random_walk)),
            random_walk_missing: std::array::from_fn(|i| {
                figures[i].random_walk.as_ref().err().map(|e| e.to_string())
            }),
            random_walk_upper_95: std::array::from_fn(|i| match &figures[i].random_walk {
                Err(NoFigure::TooShortForRandomWalk { upper_95, .. }) => Some(*upper_95),
                _ => None,
            }),
            random_walk_from_tail: std::array::from_fn(|i| figures[i].random_walk_from_tail),
            bias_instability: std::array::from_fn(|i| figures[i].bias_instability.value),
            bias_instability_95: std::array::from_fn(|i| figures[i].bias_instability.ci95),
            bias_instability_tau_s: std::array::from_fn(|i| figures[i].bias_instability.tau_s[0]),
            allan: AllanCurves {
                tau_s: curves[0].iter().map(|p| p.tau_s).collect(),
                adev: std::array::from_fn(|i| curves[i].iter().map(|p| p.adev).collect()),
                adev_95: std::array::from_fn(|i| curves[i].iter().map(|p| p.ci95).collect()),
                edf: std::array::from_fn(|i| curves[i].iter().map(|p| p.edf).collect()),
            },
        }
    }
}

impl NoiseFile {
    /// Pretty JSON, as written.
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        serde_json::to_string_pretty(self).map(|s| s + "\n")
    }
}

/// The JSON Schema of `noise.json` (the golden copy is `docs/noise.schema.json`).
pub fn schema() -> String {
    let schema = schemars::schema_for!(NoiseFile);
    // Built from our own types: serialising it cannot fail.
    serde_json::to_string_pretty(&schema).unwrap_or_default() + "\n"
}

/// Why a Kalibr file cannot be written.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum KalibrError {
    /// A triad has no axis with the figure Kalibr needs.
    #[error("{triad}: no axis has a {what}, which Kalibr needs ({why})")]
    Missing {
        /// `accelerometer` or `gyroscope`.
        triad: &'static str,
        /// The figure.
        what: &'static str,
        /// The first axis's reason.
        why: String,
    },
}

/// The largest of the axes that have the figure, or `None`.
fn largest(v: &[Option<f64>; 3]) -> Option<f64> {
    v.iter().flatten().copied().reduce(f64::max)
}

fn axes(v: &[Option<f64>; 3]) -> String {
    v.iter()
        .map(|x| x.map_or("none".to_string(), |x| format!("{x:.6e}")))
        .collect::<Vec<_>>()
        .join(" ")
}

/// How an axis's K was found, when not from a region where the walk dominates.
fn walk_note(t: &TriadNoise, i: usize) -> Option<String> {
    let span =
        |v: Option<[f64; 2]>| v.map_or(String::new(), |[a, b]| format!(" (τ {a:.4}–{b:.4} s)"));
    if t.random_walk_from_tail[i] {
        let ci = t.random_walk_95[i]
            .map_or(String::new(), |[a, b]| format!(", 95 % [{a:.6e}, {b:.6e}]"));
        return Some(format!(
            "random walk read from the curve's last points{}, which rise but are not yet the walk's alone: a wide interval{ci}",
            span(t.random_walk_tau_s[i])
        ));
    }
    match (t.random_walk[i], t.random_walk_upper_95[i]) {
        (None, Some(b)) => Some(format!(
            "the curve does not rise at its longest cluster times: random walk {b:.6e} is its 95 % upper bound, not a measurement (record longer to read it)"
        )),
        (None, None) => Some("no random walk and no bound: the larger of the other axes".into()),
        _ => None,
    }
}

/// Kalibr's `imu.yaml`: one value per triad, the largest axis (Kalibr models the three axes
/// alike, and the largest is the safe side), the three axes in a comment.
pub fn kalibr_yaml(file: &NoiseFile, rostopic: &str) -> Result<String, KalibrError> {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# memscal noise: {} ({:.0} s at {:.3} Hz). Continuous-time densities (Kalibr's\n\
         # convention: a sample's σ = noise_density·√update_rate), the largest of the three axes.",
        file.recording, file.duration_s, file.rate_hz
    );
    for (triad, t, units) in [
        (
            "accelerometer",
            &file.accelerometer,
            ["m/s^2/sqrt(Hz)", "m/s^3/sqrt(Hz)"],
        ),
        (
            "gyroscope",
            &file.gyroscope,
            ["rad/s/sqrt(Hz)", "rad/s^2/sqrt(Hz)"],
        ),
    ] {
        let missing = |what: &'static str, why: Option<&String>| KalibrError::Missing {
            triad,
            what,
            why: why
                .cloned()
                .unwrap_or_else(|| "no white-noise region".into()),
        };
        let n = largest(&t.noise_density).ok_or_else(|| missing("noise density", None))?;
        // An axis without K stands in with its upper bound: Kalibr needs a figure, and the
        // bound is the safe side of what the record says.
        let walk: [Option<f64>; 3] =
            std::array::from_fn(|i| t.random_walk[i].or(t.random_walk_upper_95[i]));
        let k = largest(&walk)
            .ok_or_else(|| missing("random walk", t.random_walk_missing[0].as_ref()))?;
        let _ = writeln!(
            out,
            "# {triad} x y z: noise density {}",
            axes(&t.noise_density)
        );
        let _ = writeln!(out, "# {triad} x y z: random walk {}", axes(&walk));
        for (i, axis) in ["x", "y", "z"].iter().enumerate() {
            if let Some(note) = walk_note(t, i) {
                let _ = writeln!(out, "# {triad} {axis}: {note}");
            }
        }
        let _ = writeln!(out, "{triad}_noise_density: {n:.6e}  # [{}]", units[0]);
        let _ = writeln!(out, "{triad}_random_walk: {k:.6e}  # [{}]", units[1]);
    }
    let _ = writeln!(out, "rostopic: {rostopic}");
    let _ = writeln!(out, "update_rate: {:.6}  # [Hz]", file.rate_hz);
    Ok(out)
}

/// Why a `noise.json` cannot be read.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum NoiseFileError {
    /// Not JSON, or not this shape; the path names the key.
    #[error("{at}: {what}")]
    Shape {
        /// Where in the document, as `gyroscope.allan.tau_s` (clipped).
        at: String,
        /// serde_json's words for what is wrong there (clipped).
        what: String,
    },
    /// Another file's `format`, or a version this memscal does not read.
    #[error("format '{format}' version {version}: expected memscal-noise version 1")]
    Format {
        /// The file's `format` (clipped).
        format: String,
        /// Its `version`.
        version: u32,
    },
    /// A curve whose lists do not match its cluster times.
    #[error("{triad}.allan: {axes} deviation lists for {taus} cluster times")]
    Curve {
        /// `accelerometer` or `gyroscope`.
        triad: &'static str,
        /// Cluster times in `tau_s`.
        taus: usize,
        /// The length of each axis's deviation list, listed.
        axes: String,
    },
}

impl NoiseFile {
    /// Read a file `memscal noise --out` wrote.
    pub fn from_json(text: &str) -> Result<NoiseFile, NoiseFileError> {
        let text = crate::io::limits::strip_bom(text);
        let mut de = serde_json::Deserializer::from_str(text);
        let file: NoiseFile =
            serde_path_to_error::deserialize(&mut de).map_err(|e| NoiseFileError::Shape {
                at: crate::calib::core::text::clip(&e.path().to_string()),
                what: crate::calib::core::text::clip(&e.inner().to_string()),
            })?;
        if file.format != "memscal-noise" || file.version != 1 {
            return Err(NoiseFileError::Format {
                format: crate::calib::core::text::clip(&file.format),
                version: file.version,
            });
        }
        for (triad, t) in [
            ("accelerometer", &file.accelerometer),
            ("gyroscope", &file.gyroscope),
        ] {
            let n = t.allan.tau_s.len();
            if t.allan.adev.iter().any(|a| a.len() != n) {
                return Err(NoiseFileError::Curve {
                    triad,
                    taus: n,
                    axes: t
                        .allan
                        .adev
                        .iter()
                        .map(|a| a.len().to_string())
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            }
        }
        Ok(file)
    }

    /// The curves the fit reads each segment mean's noise from (`calib::uncertainty`).
    pub fn record(&self) -> crate::calib::estimate::uncertainty::NoiseRecord {
        crate::calib::estimate::uncertainty::NoiseRecord {
            accelerometer: self.accelerometer.curve(),
            gyroscope: self.gyroscope.curve(),
        }
    }
}

impl TriadNoise {
    /// This triad's Allan curves.
    pub fn curve(&self) -> crate::calib::estimate::uncertainty::AllanCurve {
        crate::calib::estimate::uncertainty::AllanCurve {
            tau_s: self.allan.tau_s.clone(),
            adev: self.allan.adev.clone(),
        }
    }
}
