//! Recordings in any format we read, for `fit`, `apply` and `verify`.

use super::Failure;
use crate::calib::core::samples::Mag;
use crate::calib::core::samples::{rate_from_time, retime};
use crate::calib::plan::segments::Segment;
use crate::io::decode::units::{AccelUnit, GyroUnit};
use crate::io::formats::{imu_tk, imucal};
use crate::io::recording::{read_csv_file, Recording, RecordingError};
use std::path::{Path, PathBuf};

/// The format of the recording a command reads (`--format`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum RecordingFormat {
    /// memscal's CSV: `t_s,ax,ay,az,gx,gy,gz[,temp_c]`, SI units.
    #[default]
    Memscal,
    /// imucal's session CSV: acc_x…gyr_z by name, no time column (needs --rate-hz).
    Imucal,
    /// imu_tk's count files, one per triad: --accel FILE --gyro FILE.
    #[value(name = "imu_tk", alias = "imu-tk")]
    ImuTk,
}

/// Units of the numbers read, for the text protocol and imucal sessions; each source has its
/// own default.
#[derive(Clone, Debug, Default, clap::Args)]
pub struct Units {
    /// Accelerometer: mps2, g, mg or `counts:<counts per g>` [default: mps2; MAVLink RAW_IMU: mg].
    #[arg(long)]
    pub accel_unit: Option<String>,
    /// Gyroscope: rads, mrads, dps, mdps or counts:<counts per deg/s> [default: rads on a port
    /// (MAVLink RAW_IMU: mrads), dps in an imucal session].
    #[arg(long)]
    pub gyro_unit: Option<String>,
    /// Magnetometer (the text protocol's mx,my,mz columns): uT, mG, G or nT [default: uT].
    #[arg(long)]
    pub mag_unit: Option<String>,
}

impl Units {
    /// `--accel-unit` as given, else the source's own default (`mps2` on a port, `mg` for
    /// MAVLink RAW_IMU).
    pub fn accel_or<'a>(&'a self, default: &'a str) -> &'a str {
        self.accel_unit.as_deref().unwrap_or(default)
    }

    /// `--gyro-unit` as given, else the source's own default.
    pub fn gyro_or<'a>(&'a self, default: &'a str) -> &'a str {
        self.gyro_unit.as_deref().unwrap_or(default)
    }
}

/// Where the samples come from and how to read them.
#[derive(Clone, Debug)]
pub struct Input {
    /// How the recording is laid out (`--format`).
    pub format: RecordingFormat,
    /// The recording: memscal's CSV or an imucal session (`None` for imu_tk, whose files are
    /// `accel_file` and `gyro_file`).
    pub recording: Option<PathBuf>,
    /// imu_tk: the accelerometer's count file (`--accel`).
    pub accel_file: Option<PathBuf>,
    /// imu_tk: the gyroscope's count file (`--gyro`).
    pub gyro_file: Option<PathBuf>,
    /// `--rate-hz`: the sample rate, Hz, for a file without a usable time column (an imucal session
    /// has none); `None` reads it from the time column.
    pub rate_hz: Option<f64>,
    /// imucal sessions: the unit of the accelerometer columns (`--accel-unit`, m/s² by default).
    pub accel_unit: AccelUnit,
    /// imucal sessions: the unit of the gyroscope columns (`--gyro-unit`, °/s by default, as in
    /// imucal's example session).
    pub gyro_unit: GyroUnit,
    /// imucal sections `x_rot y_rot z_rot`: the angle of each turn, degrees (imucal's −360).
    pub turn_deg: f64,
    /// imu_tk: counts per SI unit, per axis; the accelerometer's fitted when absent.
    pub accel_scale: Option<[f64; 3]>,
    /// imu_tk: gyroscope counts per rad/s, per axis (`--gyro-scale`); it cannot be fitted from a
    /// session, so it must be given (or, in a free session, found from the moves).
    pub gyro_scale: Option<[f64; 3]>,
    /// For a fitted accelerometer scale.
    pub gravity: f64,
    /// imu_tk without `--gyro-scale` in a free session: the gyroscope stays in counts, its scale
    /// is found from the moves.
    pub gyro_scale_from_moves: bool,
    /// The unit of a memscal recording's `mx,my,mz` (`--mag-unit`; µT by default).
    pub mag_unit: crate::io::decode::units::MagUnit,
    /// What to read when the recording is a flight log or a bag (`--topic`, `--mag-topic`,
    /// `--instance`, `--log-format`; docs/logs.md).
    pub log: crate::io::logs::Choice,
}

impl Default for Input {
    fn default() -> Self {
        Input {
            format: RecordingFormat::Memscal,
            recording: None,
            accel_file: None,
            gyro_file: None,
            rate_hz: None,
            accel_unit: AccelUnit::Mps2,
            gyro_unit: GyroUnit::Dps,
            turn_deg: -360.0,
            accel_scale: None,
            gyro_scale: None,
            gravity: crate::calib::plan::STANDARD_GRAVITY,
            gyro_scale_from_moves: false,
            mag_unit: crate::io::decode::units::MagUnit::MicroTesla,
            log: crate::io::logs::Choice::default(),
        }
    }
}

/// A recording, the sections it names itself (imucal's `part` column), and lines to tell the
/// operator (what was assumed or fitted).
pub struct Loaded {
    /// The samples, with what was skipped and the line of each.
    pub recording: Recording,
    /// The sections the file names itself (imucal's `part` column); empty for the others.
    pub sections: Vec<Segment>,
    /// The recording as messages name it: its path (the accelerometer's file for imu_tk).
    pub name: String,
    /// What to tell the operator: what was assumed, fitted or found odd in the time column.
    pub notes: Vec<String>,
}

impl Loaded {
    /// The sample rate: the time column's (memscal recordings, imu_tk's files) when it increases,
    /// else `--rate-hz`; an imucal session has only `--rate-hz`.
    pub fn rate_hz(&self, input: &Input) -> Option<f64> {
        match input.format {
            RecordingFormat::Memscal | RecordingFormat::ImuTk => {
                self.recording.rate_hz(input.rate_hz)
            }
            RecordingFormat::Imucal => input.rate_hz,
        }
    }

    /// [`Loaded::rate_hz`], or an error saying why there is none.
    pub fn rate_or_error(&self, input: &Input) -> Result<f64, Failure> {
        self.rate_hz(input).ok_or_else(|| {
            let why = if self.recording.has_time {
                self.why_no_rate()
            } else {
                "it has no time column".to_string()
            };
            Failure::error(format!(
                "{}: {why}: pass --rate-hz to time the samples by their order",
                self.name
            ))
        })
    }

    /// Why a time column gives no rate, in the file's own terms: rows repeated (which line
    /// first), steps backwards, or too few samples.
    fn why_no_rate(&self) -> String {
        let rec = &self.recording;
        let t: Vec<f64> = rec.samples.iter().map(|s| s.t_s).collect();
        let steps = t.len().saturating_sub(1);
        if steps == 0 {
            return "it has too few samples to tell a sample rate".to_string();
        }
        let zero = t.windows(2).filter(|w| w[1] == w[0]).count();
        let back = t.windows(2).filter(|w| w[1] < w[0]).count();
        let first_repeat = t.windows(2).position(|w| w[1] == w[0]);
        match first_repeat {
            Some(k) if zero >= back => format!(
                "its time column repeats: line {} has the time of line {} (t = {} s), and {zero} of its {steps} steps are zero (rows written twice?), so it gives no sample rate",
                rec.line_of(k + 1),
                rec.line_of(k),
                crate::calib::core::text::seconds(t[k])
            ),
            _ => format!(
                "its time column does not increase ({back} of its {steps} steps backwards, {zero} zero), so it gives no sample rate"
            ),
        }
    }
}

/// Check a time column: warnings by line number, and with `--rate-hz` a column that gives no
/// rate (all duplicated, running backwards) is replaced by the samples' order at that rate.
fn check_time(rec: &mut Recording, rate_hz: Option<f64>, notes: &mut Vec<String>) {
    if !rec.has_time {
        return;
    }
    notes.extend(
        rec.time_warnings()
            .into_iter()
            .map(|w| format!("warning: {w}")),
    );
    if rate_from_time(&rec.samples).is_none() {
        if let Some(r) = rate_hz.filter(|r| r.is_finite() && *r > 0.0) {
            retime(&mut rec.samples, r);
            notes.push(format!(
                "warning: the time column does not increase: the samples are timed by their order at --rate-hz {r}"
            ));
        }
    }
}

/// A recording that is not a regular file, read once as it streams, hashed as it is read; a
/// mag-only one known by the first line in the reader's buffer.
fn read_stream(path: &Path, rate_hz: Option<f64>) -> Result<Recording, RecordingError> {
    use std::io::BufRead;
    let mut src = std::io::BufReader::with_capacity(1 << 20, crate::io::files::open_input(path)?);
    let head = src.fill_buf()?;
    let first = head.split(|&b| b == b'\n').next().unwrap_or_default();
    if crate::io::magrec::is_mag_only_header(&String::from_utf8_lossy(first)) {
        return crate::io::magrec::read_mag_csv(src, rate_hz);
    }
    crate::io::recording::read_csv_hashed(src, rate_hz)
}

fn open(path: &Path) -> Result<std::io::BufReader<std::fs::File>, Failure> {
    std::fs::File::open(path)
        .map(std::io::BufReader::new)
        .map_err(|e| Failure::error(format!("{}: {e}", path.display())))
}

fn need<'a>(p: &'a Option<PathBuf>, what: &str) -> Result<&'a PathBuf, Failure> {
    p.as_ref()
        .ok_or_else(|| Failure::error(format!("{what} is required")))
}

/// Parse `415,413,415` (counts per SI unit, x y z).
pub fn parse_scale(s: &str) -> Result<[f64; 3], super::ValueError> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| super::ValueError::ScaleNotNumbers(s.to_string()))?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite() && *c > 0.0) => Ok([*x, *y, *z]),
        _ => Err(super::ValueError::ScaleNotThree(s.to_string())),
    }
}

/// Read the input in its format (memscal's CSV in parallel when large), convert to SI, and
/// check its time column; a file that cannot be read is [`Exit::Error`](super::Exit::Error) (1)
/// naming it.
pub fn load(input: &Input) -> Result<Loaded, Failure> {
    match input.format {
        RecordingFormat::Memscal => {
            let path = need(&input.recording, "the recording")?;
            // A flight log or a bag, known by its first bytes (docs/logs.md).
            if let Some((recording, notes)) = super::import::read_log(path, &input.log)? {
                let name = path.display().to_string();
                return Ok(Loaded {
                    recording,
                    sections: Vec::new(),
                    name,
                    notes,
                });
            }
            // A mag-only recording: `t_s,mx,my,mz`, no accelerometer or gyroscope.
            // A pipe (or /dev/stdin) can be read once only: its first line is looked at in
            // the reader's buffer, not by opening it a second time.
            let regular = std::fs::metadata(path).is_ok_and(|m| m.is_file());
            let read = if !regular {
                read_stream(path, input.rate_hz)
            } else if crate::io::magrec::is_mag_only_file(path) {
                crate::io::magrec::read_mag_csv(open(path)?, input.rate_hz)
            } else {
                read_csv_file(path, input.rate_hz)
            };
            let mut recording = read.map_err(|e| match e {
                RecordingError::EmptyFile => Failure::error(format!(
                    "{} is empty: no header and no samples",
                    path.display()
                )),
                e => Failure::error(format!("{}: {e}", path.display())),
            })?;
            let mut notes = Vec::new();
            let k = input.mag_unit.to_ut();
            if k != 1.0 {
                // `--mag-unit`: the file's mx,my,mz in another unit than µT.
                for i in 0..recording.samples.len() {
                    let m = recording.samples.mag(i).get().map(|m| m * k);
                    recording.samples.set_mag(i, Mag::from(m));
                }
            }
            check_time(&mut recording, input.rate_hz, &mut notes);
            Ok(Loaded {
                recording,
                sections: Vec::new(),
                name: path.display().to_string(),
                notes,
            })
        }
        RecordingFormat::Imucal => load_imucal(input),
        RecordingFormat::ImuTk => load_imu_tk(input),
    }
}

fn load_imucal(input: &Input) -> Result<Loaded, Failure> {
    let path = need(&input.recording, "the recording")?;
    let rate = input.rate_hz.ok_or_else(|| {
        Failure::error("--format imucal: the file keeps no sample rate: pass --rate-hz (imucal's example: 102.4)")
    })?;
    let units = imucal::SessionUnits {
        accel: input.accel_unit,
        gyro: input.gyro_unit,
    };
    let (mut recording, sections) = imucal::read_session(open(path)?, rate, units, input.turn_deg)
        .map_err(|e| Failure::error(format!("{}: {e}", path.display())))?;
    // The time is the sample index column (or the row order) over the rate: check it alike.
    let mut notes = Vec::new();
    check_time(&mut recording, input.rate_hz, &mut notes);
    Ok(Loaded {
        recording,
        sections,
        name: path.display().to_string(),
        notes,
    })
}

fn load_imu_tk(input: &Input) -> Result<Loaded, Failure> {
    let acc_path = need(&input.accel_file, "--format imu_tk: --accel FILE")?;
    let gyr_path = need(&input.gyro_file, "--format imu_tk: --gyro FILE")?;
    let read = |p: &Path| {
        imu_tk::read_counts(open(p)?).map_err(|e| Failure::error(format!("{}: {e}", p.display())))
    };
    let (acc, gyr) = (read(acc_path)?, read(gyr_path)?);
    let mut notes = Vec::new();
    let zero = [imu_tk::MID_SCALE; 3];
    let a = match input.accel_scale {
        Some(per_si) => imu_tk::CountScale { zero, per_si },
        None => {
            let window = estimate_window(&acc.t_s);
            let means = imu_tk::still_means(&acc.counts, window);
            let s = imu_tk::fit_scale(&means, input.gravity)
                .map_err(|e| Failure::error(format!("{}: {e}", acc_path.display())))?;
            notes.push(format!(
                "accelerometer counts fitted on {} still windows: zero {:.1} {:.1} {:.1}, {:.2} {:.2} {:.2} counts per m/s²",
                means.len(), s.zero[0], s.zero[1], s.zero[2], s.per_si[0], s.per_si[1], s.per_si[2]
            ));
            s
        }
    };
    let per_si = match (input.gyro_scale, input.gyro_scale_from_moves) {
        (Some(s), _) => s,
        (None, true) => [1.0; 3],
        (None, false) => return Err(Failure::error("--format imu_tk: pass --gyro-scale (counts per rad/s, x,y,z): a gyroscope's scale cannot be read off a session without a known rate (or fit it from the moves: --plan free)")),
    };
    let g = imu_tk::CountScale { zero, per_si };
    let mut recording = imu_tk::join(&acc, &gyr, &a, &g)?;
    check_time(&mut recording, input.rate_hz, &mut notes);
    Ok(Loaded {
        recording,
        sections: Vec::new(),
        name: acc_path.display().to_string(),
        notes,
    })
}

/// Samples in half a second, from the timestamps (at least 10).
fn estimate_window(t: &[f64]) -> usize {
    let span = t.last().copied().unwrap_or(0.0) - t.first().copied().unwrap_or(0.0);
    let rate = (t.len().saturating_sub(1)) as f64 / span.max(1e-9);
    ((rate * 0.5) as usize).max(10)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scale_is_three_positive_numbers() {
        assert_eq!(parse_scale("415, 413,415"), Ok([415.0, 413.0, 415.0]));
        let e = parse_scale("415,x,415").unwrap_err();
        assert_eq!(
            e,
            crate::cmd::ValueError::ScaleNotNumbers("415,x,415".into())
        );
        // The words a user reads (after the option's name).
        assert_eq!(
            e.to_string(),
            "scale '415,x,415': expected three numbers x,y,z"
        );
        assert!(matches!(
            parse_scale("1,2"),
            Err(crate::cmd::ValueError::ScaleNotThree(_))
        ));
        assert!(parse_scale("1,-2,3").is_err());
    }
}
