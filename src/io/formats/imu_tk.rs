//! imu_tk's recordings: one whitespace-separated `t x y z` file per triad, raw counts.
//!
//! Counts become SI as `(count − zero) / per_si`, per axis. The accelerometer's factors are given
//! or fitted: the still stretches of a multi-position session all read |g|, so an axis-aligned
//! ellipsoid through their means gives each axis's zero and counts per m/s². A gyroscope's counts
//! per rad/s cannot be read off a session without a known rate, so they must be given.

use crate::calib::core::samples::{Sample, Samples};
use crate::io::limits::{quote, strip_bom, too_long, Line, LineReader};
use crate::io::recording::{BadLine, Recording};
use nalgebra::{DMatrix, DVector, Vector3};
use std::io::BufRead;

/// The fewest still windows [`fit_scale`] fits an ellipsoid through.
pub const MIN_STILL_WINDOWS: usize = 12;

/// Why imu_tk's files could not be read, their counts scaled, or the two paired.
#[derive(Debug, thiserror::Error)]
pub enum ImuTkError {
    /// The file could not be read.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// The file has no bytes.
    #[error("the file is empty: no samples")]
    Empty,
    /// Not one line held four numbers.
    #[error("no usable lines ({skipped} skipped{})", first_skipped(.first))]
    NoUsableLines {
        /// Lines skipped (comments and blank lines are not counted).
        skipped: usize,
        /// The first of them, with why.
        first: Option<BadLine>,
    },
    /// Too few still windows to fit the accelerometer's counts per m/s².
    #[error("only {found} still windows found: too few orientations to fit the counts per m/s² (pass --accel-scale)")]
    TooFewWindows {
        /// Still windows found.
        found: usize,
        /// The fewest the fit takes ([`MIN_STILL_WINDOWS`]).
        needed: usize,
    },
    /// The least-squares solve of the ellipsoid failed (nalgebra's words).
    #[error("ellipsoid fit: {0}")]
    Solve(&'static str),
    /// The fitted quadric is no ellipsoid: the orientations do not span the three axes.
    #[error("the still orientations do not determine an ellipsoid: too few distinct poses (pass --accel-scale)")]
    NoEllipsoid,
    /// The two files hold different numbers of samples.
    #[error("the accelerometer file has {accel} samples and the gyroscope file {gyro}: they must pair line by line")]
    Lengths {
        /// Samples in the accelerometer's file.
        accel: usize,
        /// Samples in the gyroscope's file.
        gyro: usize,
    },
    /// A pair of samples whose timestamps disagree (by more than 1 ppm, or 1 µs near zero).
    #[error("timestamps differ: accelerometer line {accel_line} says {accel_t_s} s, gyroscope line {gyro_line} says {gyro_t_s} s")]
    Timestamps {
        /// The line in the accelerometer's file, 1-based.
        accel_line: usize,
        /// Its timestamp, s.
        accel_t_s: f64,
        /// The line in the gyroscope's file, 1-based.
        gyro_line: usize,
        /// Its timestamp, s.
        gyro_t_s: f64,
    },
}

/// `; line N: why` of the first skipped line, or nothing.
fn first_skipped(first: &Option<BadLine>) -> String {
    first.as_ref().map_or(String::new(), |b| {
        format!("; line {}: {}", b.line, b.reason)
    })
}

/// Counts to SI, per axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CountScale {
    /// The count at zero input, per axis ([`MID_SCALE`] when given, fitted by [`fit_scale`]).
    pub zero: [f64; 3],
    /// Counts per SI unit (per m/s² or per rad/s), per axis.
    pub per_si: [f64; 3],
}

impl CountScale {
    fn convert(self, c: &[f64; 3]) -> Vector3<f64> {
        Vector3::from_fn(|i, _| (c[i] - self.zero[i]) / self.per_si[i])
    }
}

/// Mid-scale of an unsigned 16-bit converter.
pub const MID_SCALE: f64 = 32768.0;

/// One triad's file: timestamps and counts. Bad lines are skipped and reported.
#[derive(Clone, Debug)]
pub struct CountFile {
    /// Each good line's timestamp, s, as written (the first is not subtracted).
    pub t_s: Vec<f64>,
    /// Each good line's counts, x y z.
    pub counts: Vec<[f64; 3]>,
    /// Each good line's number in the file, 1-based.
    pub lines: Vec<usize>,
    /// The first skipped lines (at most 20), with why.
    pub bad_lines: Vec<BadLine>,
    /// Lines skipped in all (comments and blank lines are not counted).
    pub skipped: usize,
}

/// Read one count file; a line that is not four numbers (or is over the line limit) is skipped.
pub fn read_counts<R: BufRead>(reader: R) -> Result<CountFile, ImuTkError> {
    let mut f = CountFile {
        t_s: Vec::new(),
        counts: Vec::new(),
        lines: Vec::new(),
        bad_lines: Vec::new(),
        skipped: 0,
    };
    let mut lines = LineReader::new(reader);
    let mut any = false;
    while let Some((line_no, line)) = lines.next_line()? {
        any = true;
        let reason = match line {
            Line::TooLong { start, len } => Some(too_long(start, len)),
            Line::Text(t) => {
                let text = String::from_utf8_lossy(t);
                let text = strip_bom(text.trim());
                if text.is_empty() || text.starts_with('#') {
                    continue;
                }
                let v: Result<Vec<f64>, _> =
                    text.split_whitespace().map(str::parse::<f64>).collect();
                match v {
                    Ok(v) if v.len() == 4 && v.iter().all(|x| x.is_finite()) => {
                        f.t_s.push(v[0]);
                        f.counts.push([v[1], v[2], v[3]]);
                        f.lines.push(line_no);
                        None
                    }
                    _ => Some(format!("expected four numbers t x y z: {}", quote(t))),
                }
            }
        };
        if let Some(reason) = reason {
            f.skipped += 1;
            if f.bad_lines.len() < 20 {
                f.bad_lines.push(BadLine {
                    line: line_no,
                    reason,
                });
            }
        }
    }
    if !any {
        return Err(ImuTkError::Empty);
    }
    if f.t_s.is_empty() {
        return Err(ImuTkError::NoUsableLines {
            skipped: f.skipped,
            first: f.bad_lines.first().cloned(),
        });
    }
    Ok(f)
}

/// Means of the still windows of a count stream: windows of `window` samples whose summed variance
/// is within 4× of the quietest tenth.
pub fn still_means(counts: &[[f64; 3]], window: usize) -> Vec<Vector3<f64>> {
    let stats: Vec<(Vector3<f64>, f64)> = counts
        .chunks_exact(window.max(2))
        .map(|w| {
            let n = w.len() as f64;
            let mean = w
                .iter()
                .fold(Vector3::zeros(), |a, c| a + Vector3::from(*c))
                / n;
            let var = w
                .iter()
                .map(|c| (Vector3::from(*c) - mean).norm_squared())
                .sum::<f64>()
                / n;
            (mean, var)
        })
        .collect();
    let mut vars: Vec<f64> = stats.iter().map(|s| s.1).collect();
    vars.sort_by(f64::total_cmp);
    let Some(&quiet) = vars.get(vars.len() / 10) else {
        return Vec::new();
    };
    let limit = 4.0 * quiet.max(1e-12);
    stats
        .into_iter()
        .filter(|s| s.1 <= limit)
        .map(|s| s.0)
        .collect()
}

/// The axis-aligned ellipsoid `Σ ((m_i − zero_i)/per_si_i)² = g²` through still means, by linear
/// least squares on `Σ A_i m_i² + B_i m_i = 1`. Needs orientations spread over all three axes.
pub fn fit_scale(means: &[Vector3<f64>], gravity: f64) -> Result<CountScale, ImuTkError> {
    if means.len() < MIN_STILL_WINDOWS {
        return Err(ImuTkError::TooFewWindows {
            found: means.len(),
            needed: MIN_STILL_WINDOWS,
        });
    }
    // Centre and scale the counts first: raw 16-bit counts squared span nine decades.
    let centre = means.iter().sum::<Vector3<f64>>() / means.len() as f64;
    let spread = means
        .iter()
        .map(|m| (m - centre).amax())
        .fold(0.0, f64::max)
        .max(1e-9);
    let a = DMatrix::from_fn(means.len(), 6, |r, c| {
        let m = (means[r][c % 3] - centre[c % 3]) / spread;
        if c < 3 {
            m * m
        } else {
            m
        }
    });
    let ones = DVector::from_element(means.len(), 1.0);
    let x = a
        .svd(true, true)
        .solve(&ones, 1e-12)
        .map_err(ImuTkError::Solve)?;
    // Σ A_i (m_i − z_i)² = 1 + Σ A_i z_i², z_i = −B_i / 2A_i (in scaled units).
    let z: [f64; 3] = std::array::from_fn(|i| -x[3 + i] / (2.0 * x[i]));
    let rhs = 1.0 + (0..3).map(|i| x[i] * z[i] * z[i]).sum::<f64>();
    if (0..3).any(|i| x[i] <= 0.0) || rhs <= 0.0 {
        return Err(ImuTkError::NoEllipsoid);
    }
    let zero = std::array::from_fn(|i| centre[i] + z[i] * spread);
    // (m − z)² / (per_si g)² sums to one: per_si = spread / (g √(A_i / rhs)).
    let per_si = std::array::from_fn(|i| spread / (gravity * (x[i] / rhs).sqrt()));
    Ok(CountScale { zero, per_si })
}

/// Pair the two files sample by sample into a recording. Their timestamps must agree.
pub fn join(
    acc: &CountFile,
    gyr: &CountFile,
    a: &CountScale,
    g: &CountScale,
) -> Result<Recording, ImuTkError> {
    if acc.t_s.len() != gyr.t_s.len() {
        return Err(ImuTkError::Lengths {
            accel: acc.t_s.len(),
            gyro: gyr.t_s.len(),
        });
    }
    let samples: Vec<Sample> = (0..acc.t_s.len())
        .map(|k| {
            let (ta, tg) = (acc.t_s[k], gyr.t_s[k]);
            if (ta - tg).abs() > 1e-6 * ta.abs().max(1.0) {
                return Err(ImuTkError::Timestamps {
                    accel_line: acc.lines[k],
                    accel_t_s: ta,
                    gyro_line: gyr.lines[k],
                    gyro_t_s: tg,
                });
            }
            Ok(Sample {
                t_s: ta - acc.t_s[0],
                accel: a.convert(&acc.counts[k]),
                gyro: g.convert(&gyr.counts[k]),
            })
        })
        .collect::<Result<_, ImuTkError>>()?;
    let mut bad_lines = acc.bad_lines.clone();
    bad_lines.extend(gyr.bad_lines.iter().cloned());
    let mut rec = Recording {
        samples: Samples::from(samples),
        has_time: true,
        has_temperature: false,
        bad_lines,
        skipped: acc.skipped + gyr.skipped,
        line_anchors: Vec::new(),
        table_dps: None,
        sha256: None,
        ..Default::default()
    };
    // Lines are the accelerometer file's.
    for (k, &line) in acc.lines.iter().enumerate() {
        rec.note_line(k, line);
    }
    Ok(rec)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refusals_carry_their_numbers_and_read_as_before() {
        let e = read_counts("# only a comment\n1 2 x 4\n".as_bytes()).unwrap_err();
        assert!(matches!(
            &e,
            ImuTkError::NoUsableLines { skipped: 1, first: Some(b) } if b.line == 2
        ));
        assert_eq!(
            e.to_string(),
            "no usable lines (1 skipped; line 2: expected four numbers t x y z: '1 2 x 4')"
        );
        assert!(matches!(read_counts(&b""[..]), Err(ImuTkError::Empty)));
        let e = fit_scale(&[Vector3::zeros(); 3], 9.81).unwrap_err();
        assert!(matches!(
            e,
            ImuTkError::TooFewWindows {
                found: 3,
                needed: 12
            }
        ));
    }
}
