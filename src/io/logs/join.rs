//! A log's readings, topic by topic, joined into one recording: one sample per reading of the
//! IMU topic (the accelerometer's when the gyroscope is apart), with the gyroscope's reading
//! nearest in time, and each magnetometer reading on the sample nearest it. No value is
//! interpolated: every number in the recording is one the log holds.

use crate::calib::core::samples::{check_time, Mag, Occurrences, Reading};
use crate::io::recording::Recording;
use nalgebra::Vector3;

/// One message of the IMU topic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row {
    /// Its time on the log's clock, ns.
    pub t_ns: i64,
    /// Specific force, m/s².
    pub accel: [f64; 3],
    /// Angular rate, rad/s, when the same message has it.
    pub gyro: Option<[f64; 3]>,
    /// Temperature, °C (NaN for none).
    pub temp_c: f32,
    /// Where it is in the log (a byte offset, or a message's number): for messages.
    pub at: u64,
}

/// One reading of a triad alone (a gyroscope apart, a magnetometer).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    /// Its time on the log's clock, ns.
    pub t_ns: i64,
    /// Its value (rad/s or µT).
    pub v: [f64; 3],
}

/// What a reader gathered from the chosen topics.
#[derive(Clone, Debug, Default)]
pub struct Streams {
    /// The IMU topic's messages, in log order.
    pub rows: Vec<Row>,
    /// The gyroscope's readings when apart from the accelerometer's.
    pub gyro: Vec<Point>,
    /// The magnetometer's readings.
    pub mag: Vec<Point>,
    /// How `at` is worded (`byte`, `message`).
    pub at_word: &'static str,
    /// Messages of the chosen topics that were skipped, and the first few reasons.
    pub skipped: usize,
    /// The first few of them.
    pub skipped_first: Vec<String>,
}

impl Streams {
    /// Count a message that could not be read.
    pub fn skip(&mut self, why: String) {
        self.skipped += 1;
        if self.skipped_first.len() < 3 {
            self.skipped_first.push(why);
        }
    }
}

/// The median step of sorted times, ns (0 for fewer than two).
fn median_step(sorted: &[i64]) -> i64 {
    let mut d: Vec<i64> = sorted
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|&d| d > 0)
        .collect();
    if d.is_empty() {
        return 0;
    }
    let mid = d.len() / 2;
    *d.select_nth_unstable(mid).1
}

/// The index in `sorted` (by `key`) nearest `t`.
fn nearest<T>(sorted: &[T], key: impl Fn(&T) -> i64, t: i64) -> Option<usize> {
    let i = sorted.partition_point(|p| key(p) < t);
    let before = i.checked_sub(1);
    let after = (i < sorted.len()).then_some(i);
    match (before, after) {
        (Some(b), Some(a)) => Some(if t - key(&sorted[b]) <= key(&sorted[a]) - t {
            b
        } else {
            a
        }),
        (b, a) => b.or(a),
    }
}

/// The recording of `s`, its time zero (ns) and what to tell the operator.
pub fn join(mut s: Streams, topic: &str) -> Result<(Recording, i64, Vec<String>), super::LogError> {
    let mut notes = Vec::new();
    drop_out_of_range(&mut s, &mut notes);
    if s.skipped > 0 {
        notes.push(format!(
            "warning: {} message(s) of {topic} could not be read and were skipped ({})",
            s.skipped,
            s.skipped_first.join("; ")
        ));
    }
    let Some(first) = s.rows.first() else {
        return Err(super::LogError::Empty {
            topic: topic.to_string(),
            why: if s.skipped > 0 {
                format!("{} message(s), none readable", s.skipped)
            } else {
                "it has no messages".into()
            },
        });
    };
    let t0 = first.t_ns;
    let mut row_times: Vec<i64> = s.rows.iter().map(|r| r.t_ns).collect();
    row_times.sort_unstable();
    let period = median_step(&row_times).max(1);
    if !s.gyro.is_empty() && s.rows.iter().any(|r| r.gyro.is_none()) {
        pair_gyro(&mut s, period, &mut notes);
    }
    let before = s.rows.len();
    s.rows.retain(|r| r.gyro.is_some());
    if s.rows.is_empty() {
        return Err(super::LogError::Empty {
            topic: topic.to_string(),
            why: "no accelerometer message has a gyroscope reading near it in time".into(),
        });
    }
    if s.rows.len() < before {
        notes.push(format!(
            "warning: {} accelerometer message(s) dropped: no gyroscope reading within {:.3} ms of them",
            before - s.rows.len(),
            2.0 * period as f64 * 1e-6
        ));
    }
    let mags = place_mag(&s, period, &mut notes);
    let mut rec = Recording {
        has_time: true,
        has_temperature: s.rows.iter().any(|r| r.temp_c.is_finite()),
        has_mag: !s.mag.is_empty(),
        ..Default::default()
    };
    rec.samples.reserve(s.rows.len());
    for (r, m) in s.rows.iter().zip(&mags) {
        let g = r.gyro.unwrap_or([f64::NAN; 3]);
        rec.samples.push(Reading {
            t_s: (r.t_ns - t0) as f64 * 1e-9,
            accel: Vector3::from(r.accel),
            gyro: Vector3::from(g),
            temp_c: r.temp_c,
            mag: m.map_or(Mag::NONE, |m| Mag::new(Vector3::from(m))),
        });
    }
    notes.extend(time_notes(&rec, &s));
    Ok((rec, t0, notes))
}

/// A time further from the clock's zero than this (73 years, ns) is a corrupt field: left out,
/// so that no difference of two times overflows.
const MAX_CLOCK_NS: i64 = 1 << 61;

/// Whether any axis is not finite or beyond `max`.
fn beyond(v: &[f64; 3], max: f64) -> bool {
    v.iter().any(|x| !x.is_finite() || x.abs() > max)
}

/// Readings that are not finite or beyond any sensor's range (a corrupt message, as the CSV
/// reader skips such a line), left out and said with the first one's place.
fn drop_out_of_range(s: &mut Streams, notes: &mut Vec<String>) {
    use crate::io::recording::{MAX_ACCEL_MPS2, MAX_GYRO_RADS};
    let max_mag = crate::io::magcols::MAX_MAG_UT;
    let bad_row = |r: &Row| {
        beyond(&r.accel, MAX_ACCEL_MPS2)
            || r.gyro.is_some_and(|g| beyond(&g, MAX_GYRO_RADS))
            || r.t_ns.abs() > MAX_CLOCK_NS
    };
    let first = s.rows.iter().find(|r| bad_row(r)).map(|r| r.at);
    let before = s.rows.len();
    s.rows.retain(|r| !bad_row(r));
    if let Some(at) = first {
        notes.push(format!(
            "warning: {} message(s) with a value not finite or beyond any sensor's range (|a| ≤ {MAX_ACCEL_MPS2:e} m/s², |ω| ≤ {MAX_GYRO_RADS:e} rad/s), or a time beyond any clock, left out, the first at {} {at}",
            before - s.rows.len(),
            s.at_word
        ));
    }
    let (g, m) = (s.gyro.len(), s.mag.len());
    s.gyro
        .retain(|p| !beyond(&p.v, MAX_GYRO_RADS) && p.t_ns.abs() <= MAX_CLOCK_NS);
    s.mag
        .retain(|p| !beyond(&p.v, max_mag) && p.t_ns.abs() <= MAX_CLOCK_NS);
    let dropped = g - s.gyro.len() + m - s.mag.len();
    if dropped > 0 {
        notes.push(format!("warning: {dropped} gyroscope or magnetometer reading(s) not finite or beyond any sensor's range left out"));
    }
}

/// The gyroscope reading nearest each accelerometer message, within two of its periods.
fn pair_gyro(s: &mut Streams, period: i64, notes: &mut Vec<String>) {
    let mut g = std::mem::take(&mut s.gyro);
    let unsorted = g.windows(2).any(|w| w[1].t_ns < w[0].t_ns);
    if unsorted {
        notes.push("warning: the gyroscope's readings are out of time order in the log: each is matched by its time".into());
        g.sort_by_key(|p| p.t_ns);
    }
    let gperiod = median_step(&g.iter().map(|p| p.t_ns).collect::<Vec<_>>());
    let tol = period.max(gperiod).saturating_mul(2);
    for r in &mut s.rows {
        r.gyro = nearest(&g, |p| p.t_ns, r.t_ns)
            .filter(|&k| (g[k].t_ns - r.t_ns).abs() <= tol)
            .map(|k| g[k].v);
    }
}

/// Each magnetometer reading on the sample nearest it in time (within the slower period), at
/// most one on a sample; the others none.
fn place_mag(s: &Streams, period: i64, notes: &mut Vec<String>) -> Vec<Option<[f64; 3]>> {
    let mut out = vec![None; s.rows.len()];
    if s.mag.is_empty() {
        return out;
    }
    let mut order: Vec<usize> = (0..s.rows.len()).collect();
    order.sort_by_key(|&k| s.rows[k].t_ns);
    let mtimes: Vec<i64> = s.mag.iter().map(|p| p.t_ns).collect();
    let tol = period.max(median_step(&mtimes));
    let (mut outside, mut doubled) = (0usize, 0usize);
    for p in &s.mag {
        let Some(k) = nearest(&order, |&k| s.rows[k].t_ns, p.t_ns) else {
            continue;
        };
        let k = order[k];
        if (s.rows[k].t_ns - p.t_ns).abs() > tol {
            outside += 1;
        } else if out[k].is_some() {
            doubled += 1;
        } else {
            out[k] = Some(p.v);
        }
    }
    if outside > 0 {
        notes.push(format!("warning: {outside} magnetometer reading(s) fall outside the IMU's samples (more than {:.3} ms from any): left out", tol as f64 * 1e-6));
    }
    if doubled > 0 {
        notes.push(format!("warning: {doubled} magnetometer reading(s) nearest a sample that already had one: left out (the magnetometer is faster than the IMU topic)"));
    }
    out
}

/// Backward steps, repeats, resets and gaps of the samples' times, each named by its place in
/// the log.
fn time_notes(rec: &Recording, s: &Streams) -> Vec<String> {
    let issues = check_time(&rec.samples);
    let at = |o: &Occurrences, what: &str| -> Option<String> {
        (o.count > 0).then(|| {
            let places: Vec<String> = o
                .first
                .iter()
                .map(|e| {
                    format!(
                        "sample {} at {:.6} s after {:.6} s ({} {})",
                        e.sample + 1,
                        e.t_s,
                        e.prev_s,
                        s.at_word,
                        s.rows.get(e.sample).map_or(0, |r| r.at)
                    )
                })
                .collect();
            let more = o.count - o.first.len();
            let more = if more > 0 {
                format!(", and {more} more")
            } else {
                String::new()
            };
            format!(
                "warning: log times: {} {what} ({}{more})",
                o.count,
                places.join(", ")
            )
        })
    };
    let mut out = Vec::new();
    out.extend(at(&issues.backwards, "backward step(s)"));
    out.extend(at(&issues.duplicates, "repeated time(s)"));
    out.extend(at(&issues.resets, "clock reset(s) (back by more than 1 s)"));
    if let Some(p) = issues.period_s {
        let what = format!(
            "gap(s) over {}× the median period of {p:.6} s",
            crate::calib::core::samples::GAP_FACTOR
        );
        out.extend(at(&issues.gaps, &what));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t_ns: i64, gyro: Option<[f64; 3]>) -> Row {
        Row {
            t_ns,
            // A reading a sensor can give (the reader leaves out values beyond any range).
            accel: [(t_ns / 1_000_000) as f64 * 1e-3, 0.0, 9.8],
            gyro,
            temp_c: f32::NAN,
            at: t_ns as u64,
        }
    }

    #[test]
    fn a_gyroscope_apart_is_paired_by_nearest_time_and_a_slow_mag_placed_once() {
        let ms = 1_000_000;
        let s = Streams {
            rows: (0..10)
                .map(|k| row(1000 * ms + k * 10 * ms, None))
                .collect(),
            gyro: (0..10)
                .map(|k| Point {
                    t_ns: 1000 * ms + k * 10 * ms + 3 * ms,
                    v: [k as f64, 0.0, 0.0],
                })
                .collect(),
            mag: (0..5)
                .map(|k| Point {
                    t_ns: 1000 * ms + k * 20 * ms + ms,
                    v: [k as f64, 1.0, 2.0],
                })
                .collect(),
            at_word: "byte",
            ..Default::default()
        };
        let (rec, t0, notes) = join(s, "imu").unwrap();
        assert_eq!(t0, 1000 * ms);
        assert_eq!(rec.samples.len(), 10);
        assert!((rec.samples[3].t_s - 0.03).abs() < 1e-12);
        for (k, smp) in rec.samples.iter().enumerate() {
            assert_eq!(smp.gyro.x, k as f64, "sample {k}");
        }
        let with: Vec<usize> = (0..10)
            .filter(|&k| rec.samples.mag(k).get().is_some())
            .collect();
        assert_eq!(with, vec![0, 2, 4, 6, 8]);
        assert!(notes.is_empty(), "{notes:?}");
    }

    #[test]
    fn times_out_of_order_are_named_by_their_place() {
        let ms = 1_000_000;
        let mut rows: Vec<Row> = (0..50).map(|k| row(k * ms, Some([0.0; 3]))).collect();
        rows.swap(20, 21);
        rows[40].t_ns += 100 * ms;
        let s = Streams {
            rows,
            at_word: "byte",
            ..Default::default()
        };
        let (_, _, notes) = join(s, "imu").unwrap();
        assert!(
            notes.iter().any(|n| n
                // The swap is one step back; the jump at 40 makes its successor a second.
                .contains("2 backward step(s) (sample 22 at 0.020000 s after 0.021000 s (byte 20")),
            "{notes:?}"
        );
        assert!(
            notes
                .iter()
                .any(|n| n.contains("gap(s)") && n.contains("sample 41")),
            "{notes:?}"
        );
    }
}
