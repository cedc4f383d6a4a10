//! `memscal noise`: a long still recording in, the noise figures of each axis out (a table,
//! `noise.json`, Kalibr's `imu.yaml`).

use super::input::{self, Input};
use super::{write_file, Failure};
use crate::calib::core::samples::{duration_s, Sample};
use crate::calib::noise::allan::AllanPoint;
use crate::calib::noise::still_span::{self, StillSpan, Unsteady};
use crate::calib::noise::{ChannelNoise, Figure, NoFigure, Quantity, Sensor};
use crate::io::noisefile::{kalibr_yaml, NoiseFile, TriadNoise};
use std::io::Write;
use std::path::PathBuf;

/// What `memscal noise` was asked.
#[derive(Clone, Debug)]
pub struct NoiseArgs {
    /// The recording.
    pub input: Input,
    /// `noise.json` to write.
    pub out: Option<PathBuf>,
    /// Kalibr's `imu.yaml` to write.
    pub kalibr: Option<PathBuf>,
    /// The IMU topic the Kalibr file names.
    pub rostopic: String,
}

/// A ROS topic name: letters, digits, `_` and `/` (so the YAML needs no quoting).
fn check_topic(topic: &str) -> Result<(), Failure> {
    let ok = !topic.is_empty()
        && topic
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/');
    if ok {
        Ok(())
    } else {
        Err(Failure::error(format!(
            "--rostopic '{}': a ROS topic has only letters, digits, '_' and '/'",
            topic.escape_debug()
        )))
    }
}

/// Every output against every input and each other, before anything is read.
fn check_paths(args: &NoiseArgs) -> Result<(), Failure> {
    let ins = super::input_paths(&args.input);
    let mut outs = Vec::new();
    outs.extend(args.out.as_deref().map(|p| ("--out", p)));
    outs.extend(args.kalibr.as_deref().map(|p| ("--kalibr", p)));
    crate::io::files::check_distinct(&ins, &outs)?;
    Ok(())
}

/// One channel's curve and figures.
type Channel = (Vec<AllanPoint>, ChannelNoise);

/// Read the recording, compute the six curves in parallel, print the table, write the files.
pub fn run(args: &NoiseArgs, out: &mut dyn Write) -> Result<NoiseFile, Failure> {
    check_paths(args)?;
    check_topic(&args.rostopic)?;
    let loaded = input::load(&args.input)?;
    let rate = loaded
        .rate_hz(&args.input)
        .ok_or_else(|| Failure::error("cannot tell the sample rate: pass --rate-hz"))?;
    let all = &loaded.recording.samples;
    let name = &loaded.name;
    // The printout is for the operator; a closed stdout must not stop the command.
    let _ = writeln!(
        out,
        "{name}: {} samples at {rate:.2} Hz over {:.1} s",
        all.len(),
        duration_s(all, 0, all.len(), rate)
    );
    for n in &loaded.notes {
        let _ = writeln!(out, "{name}: {n}");
    }
    if let Some(s) = loaded.recording.skipped_summary() {
        let _ = writeln!(out, "warning: {name}: {s}");
    }
    let span = still_span::find(all, rate).ok_or_else(|| {
        Failure::error(format!(
            "{name}: no still span: the unit moves or turns throughout; record it still, untouched, for the whole recording"
        ))
    })?;
    let samples = &all[span.start..span.end];
    let duration = duration_s(all, span.start, span.end, rate);
    let mut recording = name.clone();
    if !span.whole {
        let (a, b) = (all[span.start].t_s, all[span.end - 1].t_s);
        for w in span_warnings(&span, rate) {
            let _ = writeln!(out, "warning: {name}: {w}");
        }
        let _ = writeln!(
            out,
            "{name}: the figures are from the longest still span without a gap, {a:.1}–{b:.1} s ({duration:.1} s, {} samples); a noise recording is one still span, untouched",
            samples.len()
        );
        recording = format!("{name}, still span {a:.3}–{b:.3} s");
    }
    let channels = all_channels(samples, rate)?;
    let triad = |k: usize| -> TriadNoise {
        let curves = std::array::from_fn(|i| channels[3 * k + i].0.clone());
        let figures = std::array::from_fn(|i| channels[3 * k + i].1.clone());
        TriadNoise::new(&curves, &figures)
    };
    let file = NoiseFile {
        format: "memscal-noise".into(),
        version: 1,
        recording,
        rate_hz: rate,
        duration_s: duration,
        accelerometer: triad(0),
        gyroscope: triad(1),
    };
    for (k, sensor) in [Sensor::Accelerometer, Sensor::Gyroscope]
        .into_iter()
        .enumerate()
    {
        let figures: Vec<&ChannelNoise> = channels[3 * k..3 * k + 3].iter().map(|c| &c.1).collect();
        let _ = write!(out, "{}", table(sensor, &figures));
    }
    // Everything is computed (and the Kalibr file known to be writable) before a file is written.
    let yaml = match &args.kalibr {
        Some(_) => Some(
            kalibr_yaml(&file, &args.rostopic)
                .map_err(|e| Failure::error(format!("--kalibr: {e}")))?,
        ),
        None => None,
    };
    if let Some(path) = &args.out {
        let text = file.to_json().map_err(|e| Failure::error(e.to_string()))?;
        write_file(path, &text)?;
        let _ = writeln!(out, "written: {}", path.display());
    }
    if let (Some(path), Some(yaml)) = (&args.kalibr, yaml) {
        write_file(path, &yaml)?;
        let _ = writeln!(out, "written: {} (Kalibr)", path.display());
    }
    Ok(file)
}

/// How many places of each kind a warning lists.
const LIST: usize = 5;

/// The sentences on where the unit moved or turned and where the time column jumps.
fn span_warnings(span: &StillSpan, rate: f64) -> Vec<String> {
    let list = |items: Vec<String>| -> String {
        let more = items.len().saturating_sub(LIST);
        let mut s = items.into_iter().take(LIST).collect::<Vec<_>>().join(", ");
        if more > 0 {
            s += &format!(", and {more} more");
        }
        s
    };
    let mut out = Vec::new();
    let moved: Vec<String> = span
        .unsteady
        .iter()
        .filter_map(|u| match u {
            Unsteady::Moved { from_s, to_s } => Some(format!("{from_s:.1}–{to_s:.1} s")),
            _ => None,
        })
        .collect();
    if !moved.is_empty() {
        out.push(format!("the unit moved at {}", list(moved)));
    }
    let turned: Vec<String> = span
        .unsteady
        .iter()
        .filter_map(|u| match u {
            Unsteady::Turned {
                from_s,
                to_s,
                rate_rads,
            } => Some(format!(
                "{from_s:.1}–{to_s:.1} s ({:.2} °/s)",
                rate_rads.to_degrees()
            )),
            _ => None,
        })
        .collect();
    if !turned.is_empty() {
        out.push(format!("the unit turned at {}", list(turned)));
    }
    let gaps: Vec<String> = span
        .gaps
        .iter()
        .map(|g| {
            let dt = g.to_s - g.from_s;
            if dt < 0.0 {
                format!("back by {:.3} s at {:.3} s", -dt, g.from_s)
            } else {
                format!("{:.3} s missing after {:.3} s", dt - 1.0 / rate, g.from_s)
            }
        })
        .collect();
    if !gaps.is_empty() {
        out.push(format!(
            "the time column jumps {} time(s): {} (an Allan curve needs even sampling)",
            span.gaps.len(),
            list(gaps)
        ));
    }
    out
}

use crate::calib::noise::CHANNELS as AXES;

/// The six channels (accelerometer x y z, gyroscope x y z), one thread each.
fn all_channels(samples: &[Sample], rate: f64) -> Result<Vec<Channel>, Failure> {
    let results: Vec<Result<Channel, Failure>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..6)
            .map(|ch| scope.spawn(move || one_channel(samples, rate, ch)))
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(Failure::error("a channel's computation panicked")))
            })
            .collect()
    });
    results.into_iter().collect()
}

fn one_channel(samples: &[Sample], rate: f64, ch: usize) -> Result<Channel, Failure> {
    crate::calib::noise::channel(samples, rate, ch)
        .map_err(|e| Failure::error(format!("{}: {e}", AXES[ch])))
}

/// Which figure of a channel a table row shows.
type FigureOf = fn(&ChannelNoise) -> Result<Figure, NoFigure>;

/// The table of one triad: each figure per axis, SI and datasheet units, interval and region.
fn table(sensor: Sensor, figures: &[&ChannelNoise]) -> String {
    let title = match sensor {
        Sensor::Accelerometer => "accelerometer",
        Sensor::Gyroscope => "gyroscope",
    };
    let mut s = format!("\n{title}\n");
    let rows: [(&str, Quantity, FigureOf); 3] = [
        ("N  (τ^−½ line at 1 s)", Quantity::NoiseDensity, |c| {
            c.white.clone()
        }),
        ("B  (minimum / 0.664)", Quantity::BiasInstability, |c| {
            Ok(c.bias_instability)
        }),
        ("K  (τ^+½ line at 3 s)", Quantity::RandomWalk, |c| {
            c.random_walk.clone()
        }),
    ];
    for (label, q, get) in rows {
        s += &format!("  {label}\n");
        for (axis, c) in ["x", "y", "z"].iter().zip(figures) {
            s += &format!("    {axis}  {}", row(sensor, q, &get(c)));
            if q == Quantity::BiasInstability && c.bias_at_longest {
                s += "  (still falling at the longest τ: an upper bound)";
            }
            s += "\n";
        }
    }
    s
}

fn row(sensor: Sensor, q: Quantity, f: &Result<Figure, NoFigure>) -> String {
    match f {
        Ok(f) => {
            let (ds, unit) = sensor.datasheet(q, f.value);
            let (lo, _) = sensor.datasheet(q, f.ci95[0]);
            let (hi, _) = sensor.datasheet(q, f.ci95[1]);
            format!(
                "{:.4e} {:<11} 95 % [{:.4e}, {:.4e}]   {ds:>9.4} {unit:<7} [{lo:.4}, {hi:.4}]   τ {}–{} s ({} points)",
                f.value,
                sensor.si_unit(q),
                f.ci95[0],
                f.ci95[1],
                short(f.tau_s[0]),
                short(f.tau_s[1]),
                f.points
            )
        }
        Err(e) => format!("none: {e}"),
    }
}

/// A cluster time in few digits.
fn short(t: f64) -> String {
    format!("{}", (t * 1e3).round() / 1e3)
}
