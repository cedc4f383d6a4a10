//! Samples as the engine sees them: SI units, one timestamp, both triads.

use crate::calib::core::model::Triad;
use nalgebra::Vector3;

/// One instant of both triads, on the sensor's own axes in SI units: raw as a decoder gives
/// it, or corrected by [`Correction::apply`](crate::calib::core::correction::Correction::apply).
/// What the estimators read; the temperature and the field, when a source has them, are the
/// columns of [`Samples`] beside it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Seconds since the start of the recording (device time when it has one).
    pub t_s: f64,
    /// Specific force, m/s².
    pub accel: Vector3<f64>,
    /// Angular rate, rad/s.
    pub gyro: Vector3<f64>,
}

/// One reading as a stream gives it (a device, the live wizard, the simulator, a decoder): a
/// [`Sample`] with the temperature and the field of that instant. A [`Samples`] keeps them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reading {
    /// Seconds since the start of the recording (device time when it has one).
    pub t_s: f64,
    /// Specific force, m/s².
    pub accel: Vector3<f64>,
    /// Angular rate, rad/s.
    pub gyro: Vector3<f64>,
    /// Temperature in °C, NaN when the device sends none. Single precision: a sensor's
    /// thermometer resolves 1/256 °C at best, f32 a millionth of that at 100 °C.
    pub temp_c: f32,
    /// The magnetic field in µT on the magnetometer's own axes, none when the device has
    /// none (µT rather than tesla, as every magnetometer tool gives it).
    pub mag: Mag,
}

impl Reading {
    /// `s` with neither a temperature nor a field.
    pub fn of(s: Sample) -> Reading {
        Reading {
            t_s: s.t_s,
            accel: s.accel,
            gyro: s.gyro,
            temp_c: f32::NAN,
            mag: Mag::NONE,
        }
    }

    /// `s` with the temperature `temp_c` (°C, NaN for none) and the field `mag`.
    pub fn with(s: Sample, temp_c: f32, mag: Mag) -> Reading {
        Reading {
            temp_c,
            mag,
            ..Reading::of(s)
        }
    }

    /// The time and the two triads.
    pub fn sample(&self) -> Sample {
        Sample {
            t_s: self.t_s,
            accel: self.accel,
            gyro: self.gyro,
        }
    }
}

/// The samples of a recording or a capture, in order: the rows (time and both triads, 56 bytes
/// each) and, only when the source has them, the temperature and the field as columns of the
/// same length. A column opens the first time a reading has a value for it, the rows before it
/// filled with NaN / [`Mag::NONE`]; a source with neither costs nothing for them.
///
/// It reads as the slice of its rows (`&samples[a..b]`, `samples.iter()`, `samples.len()`),
/// which is all the estimators need.
#[derive(Clone, Debug, Default)]
pub struct Samples {
    /// Time and both triads, one per sample (a column, when present, has as many).
    pub rows: Vec<Sample>,
    /// The temperature of each row, °C (NaN where none), when any reading had one.
    pub temp_c: Option<Vec<f32>>,
    /// The field of each row, when any reading had one.
    pub mag: Option<Vec<Mag>>,
}

impl Samples {
    /// No samples.
    pub const fn new() -> Samples {
        Samples {
            rows: Vec::new(),
            temp_c: None,
            mag: None,
        }
    }

    /// No samples, with room for `n` rows.
    pub fn with_capacity(n: usize) -> Samples {
        Samples {
            rows: Vec::with_capacity(n),
            ..Samples::default()
        }
    }

    /// Add a reading, opening its temperature's or field's column if it is the first to have
    /// one.
    pub fn push(&mut self, r: Reading) {
        let k = self.rows.len();
        push_column(
            &mut self.temp_c,
            k,
            r.temp_c,
            r.temp_c.is_finite(),
            f32::NAN,
        );
        push_column(&mut self.mag, k, r.mag, r.mag.is_some(), Mag::NONE);
        self.rows.push(r.sample());
    }

    /// Add a sample with neither a temperature nor a field.
    pub fn push_sample(&mut self, s: Sample) {
        self.push(Reading::of(s));
    }

    /// The rows, as the estimators read them.
    pub fn rows(&self) -> &[Sample] {
        &self.rows
    }

    /// The temperature of sample `k`, °C, NaN when it has none.
    pub fn temp(&self, k: usize) -> f32 {
        self.temp_c
            .as_ref()
            .and_then(|c| c.get(k).copied())
            .unwrap_or(f32::NAN)
    }

    /// The field of sample `k`, [`Mag::NONE`] when it has none.
    pub fn mag(&self, k: usize) -> Mag {
        self.mag
            .as_ref()
            .and_then(|c| c.get(k).copied())
            .unwrap_or(Mag::NONE)
    }

    /// The temperatures of samples `r`, °C: NaN where none, all NaN without the column. Empty
    /// where `r` reaches past the samples.
    pub fn temps(&self, r: std::ops::Range<usize>) -> impl Iterator<Item = f32> + '_ {
        let r = if r.end <= self.rows.len() { r } else { 0..0 };
        r.map(|k| self.temp(k))
    }

    /// The fields of samples `r` ([`Mag::NONE`] where none). Empty where `r` reaches past the
    /// samples.
    pub fn mags(&self, r: std::ops::Range<usize>) -> impl Iterator<Item = Mag> + '_ {
        let r = if r.end <= self.rows.len() { r } else { 0..0 };
        r.map(|k| self.mag(k))
    }

    /// Sample `k` with its temperature and field.
    pub fn reading(&self, k: usize) -> Reading {
        Reading::with(self.rows[k], self.temp(k), self.mag(k))
    }

    /// Every sample with its temperature and field, in order.
    pub fn readings(&self) -> impl DoubleEndedIterator<Item = Reading> + ExactSizeIterator + '_ {
        (0..self.rows.len()).map(|k| self.reading(k))
    }

    /// Whether any sample has a temperature.
    pub fn has_temp(&self) -> bool {
        self.temp_c
            .as_ref()
            .is_some_and(|c| c.iter().any(|t| t.is_finite()))
    }

    /// Whether any sample has a field.
    pub fn has_mag(&self) -> bool {
        self.mag
            .as_ref()
            .is_some_and(|c| c.iter().any(Mag::is_some))
    }

    /// Set the field of sample `k` (opening the column when `m` is the first).
    pub fn set_mag(&mut self, k: usize, m: Mag) {
        let n = self.rows.len();
        if m.is_some() || self.mag.is_some() {
            self.mag.get_or_insert_with(|| vec![Mag::NONE; n])[k] = m;
        }
    }

    /// Each row through `f`, the columns kept (a correction of every sample).
    pub fn map(&self, f: impl FnMut(&Sample) -> Sample) -> Samples {
        Samples {
            rows: self.rows.iter().map(f).collect(),
            temp_c: self.temp_c.clone(),
            mag: self.mag.clone(),
        }
    }

    /// Samples `a..b` with their columns, copied.
    pub fn range(&self, r: std::ops::Range<usize>) -> Samples {
        Samples {
            rows: self.rows[r.clone()].to_vec(),
            temp_c: self.temp_c.as_ref().map(|c| c[r.clone()].to_vec()),
            mag: self.mag.as_ref().map(|c| c[r].to_vec()),
        }
    }

    /// The samples at the indices `ks`, with their columns, copied.
    pub fn pick(&self, ks: impl IntoIterator<Item = usize>) -> Samples {
        ks.into_iter().map(|k| self.reading(k)).collect()
    }

    /// Move every sample of `other` to the end of these, columns and all.
    pub fn append(&mut self, other: &mut Samples) {
        self.extend_from(other);
        *other = Samples::default();
    }

    /// Copy every sample of `other` to the end of these, columns and all (no copy of `other`
    /// first: the live paths call it for every batch).
    pub fn extend_from(&mut self, other: &Samples) {
        let (n, m) = (self.rows.len(), other.rows.len());
        extend_column(&mut self.temp_c, other.temp_c.as_deref(), n, m, f32::NAN);
        extend_column(&mut self.mag, other.mag.as_deref(), n, m, Mag::NONE);
        self.rows.extend_from_slice(&other.rows);
    }

    /// Keep the first `n` samples.
    pub fn truncate(&mut self, n: usize) {
        self.rows.truncate(n);
        if let Some(c) = &mut self.temp_c {
            c.truncate(n);
        }
        if let Some(c) = &mut self.mag {
            c.truncate(n);
        }
    }

    /// Drop the first `n` samples (all of them when there are fewer).
    pub fn drop_front(&mut self, n: usize) {
        let n = n.min(self.rows.len());
        self.rows.drain(..n);
        if let Some(c) = &mut self.temp_c {
            c.drain(..n);
        }
        if let Some(c) = &mut self.mag {
            c.drain(..n);
        }
    }

    /// No samples, the rows' room kept.
    pub fn clear(&mut self) {
        self.rows.clear();
        self.temp_c = None;
        self.mag = None;
    }

    /// Room for `n` more rows.
    pub fn reserve(&mut self, n: usize) {
        self.rows.reserve(n);
    }

    /// How many rows there is room for without growing.
    pub fn capacity(&self) -> usize {
        self.rows.capacity()
    }

    /// Give back the room beyond `n` rows (the columns' too).
    pub fn shrink_to(&mut self, n: usize) {
        self.rows.shrink_to(n);
        if let Some(c) = &mut self.temp_c {
            c.shrink_to(n);
        }
        if let Some(c) = &mut self.mag {
            c.shrink_to(n);
        }
    }
}

/// Push `v` onto a column at row `k`, opening it (filled with `none`) when `has` and closed.
fn push_column<T: Copy>(col: &mut Option<Vec<T>>, k: usize, v: T, has: bool, none: T) {
    match col {
        Some(c) => c.push(v),
        None if has => {
            let mut c = vec![none; k];
            c.push(v);
            *col = Some(c);
        }
        None => {}
    }
}

/// `b`'s column (of `m` rows) after `a`'s (of `n`), either filled with `none` when absent.
fn extend_column<T: Copy>(a: &mut Option<Vec<T>>, b: Option<&[T]>, n: usize, m: usize, none: T) {
    match (a.as_mut(), b) {
        (Some(a), Some(b)) => a.extend_from_slice(b),
        (Some(a), None) => a.resize(n + m, none),
        (None, Some(b)) => {
            let mut c = vec![none; n];
            c.extend_from_slice(b);
            *a = Some(c);
        }
        (None, None) => {}
    }
}

impl PartialEq for Samples {
    /// The same rows with the same temperatures and fields, a missing temperature equal to a
    /// missing one (NaN) and an absent column equal to one of nothing but missing values.
    fn eq(&self, other: &Samples) -> bool {
        self.rows == other.rows
            && (0..self.rows.len()).all(|k| {
                let (a, b) = (self.temp(k), other.temp(k));
                (a == b || (a.is_nan() && b.is_nan())) && self.mag(k) == other.mag(k)
            })
    }
}

impl std::ops::Deref for Samples {
    type Target = [Sample];
    fn deref(&self) -> &[Sample] {
        &self.rows
    }
}

impl std::ops::DerefMut for Samples {
    fn deref_mut(&mut self) -> &mut [Sample] {
        &mut self.rows
    }
}

impl<'a> IntoIterator for &'a Samples {
    type Item = &'a Sample;
    type IntoIter = std::slice::Iter<'a, Sample>;
    fn into_iter(self) -> Self::IntoIter {
        self.rows.iter()
    }
}

impl<'a> IntoIterator for &'a mut Samples {
    type Item = &'a mut Sample;
    type IntoIter = std::slice::IterMut<'a, Sample>;
    fn into_iter(self) -> Self::IntoIter {
        self.rows.iter_mut()
    }
}

impl From<Vec<Sample>> for Samples {
    /// Rows with neither a temperature nor a field.
    fn from(rows: Vec<Sample>) -> Samples {
        Samples {
            rows,
            ..Samples::default()
        }
    }
}

impl From<Vec<Reading>> for Samples {
    fn from(v: Vec<Reading>) -> Samples {
        v.into_iter().collect()
    }
}

impl FromIterator<Reading> for Samples {
    fn from_iter<I: IntoIterator<Item = Reading>>(iter: I) -> Samples {
        let mut s = Samples::new();
        s.extend(iter);
        s
    }
}

impl Extend<Reading> for Samples {
    fn extend<I: IntoIterator<Item = Reading>>(&mut self, iter: I) {
        let iter = iter.into_iter();
        self.rows.reserve(iter.size_hint().0);
        iter.for_each(|r| self.push(r));
    }
}

/// A magnetometer reading in µT, or none, in 12 bytes: three `f32`, NaN for none.
///
/// Why not `Option<Vector3<f64>>`: 32 bytes a reading rather than 12 in a
/// [`Samples`]' column and a [`Reading`]. Single precision holds any magnetometer's reading (their finest step, 0.006 µT, is 4 000 times f32's at 100 µT).
#[derive(Clone, Copy, Debug)]
pub struct Mag([f32; 3]);

impl Mag {
    /// No magnetometer reading.
    pub const NONE: Mag = Mag([f32::NAN; 3]);

    /// A reading of `v` µT (rounded to single precision; a non-finite axis makes it none).
    pub fn new(v: Vector3<f64>) -> Mag {
        let m = Mag([v.x as f32, v.y as f32, v.z as f32]);
        if m.0.iter().all(|x| x.is_finite()) {
            m
        } else {
            Mag::NONE
        }
    }

    /// The reading in µT, `None` when there is none.
    pub fn get(&self) -> Option<Vector3<f64>> {
        let [x, y, z] = self.0;
        x.is_finite()
            .then(|| Vector3::new(f64::from(x), f64::from(y), f64::from(z)))
    }

    /// Whether there is a reading.
    pub fn is_some(&self) -> bool {
        self.0[0].is_finite()
    }

    /// Whether there is none.
    pub fn is_none(&self) -> bool {
        !self.is_some()
    }

    /// The three axes as stored (NaN for none), for writing them at their own precision.
    pub fn axes(&self) -> Option<[f32; 3]> {
        self.is_some().then_some(self.0)
    }
}

impl From<Option<Vector3<f64>>> for Mag {
    fn from(v: Option<Vector3<f64>>) -> Mag {
        v.map_or(Mag::NONE, Mag::new)
    }
}

impl PartialEq for Mag {
    /// Two readings alike, or both none (NaN is not equal to itself, a missing field is).
    fn eq(&self, other: &Mag) -> bool {
        self.axes() == other.axes()
    }
}

// A long fit's memory is mostly its samples: 56 bytes each (time and six channels in f64), so
// that a 1 kHz seed session (5.09 M samples) is 272 MiB of them; 72 with the temperature and
// the field on every row, which is why they are columns of `Samples`.
const _: () = assert!(std::mem::size_of::<Sample>() == 56);
const _: () = assert!(std::mem::size_of::<Reading>() == 72);

impl From<Sample> for Reading {
    /// The sample with neither a temperature nor a field.
    fn from(s: Sample) -> Reading {
        Reading::of(s)
    }
}

impl Sample {
    /// This sample's reading of `triad`: [`Sample::accel`] (m/s²) or [`Sample::gyro`] (rad/s).
    pub fn reading(&self, triad: Triad) -> Vector3<f64> {
        match triad {
            Triad::Accelerometer => self.accel,
            Triad::Gyroscope => self.gyro,
        }
    }
}

/// Duration of `samples[start..end]`, from the time column: the span of the timestamps plus one
/// sample period, so that `n` samples at rate `f` last `n / f`.
pub fn duration_s(samples: &[Sample], start: usize, end: usize, rate_hz: f64) -> f64 {
    if end <= start {
        return 0.0;
    }
    let span = samples[end - 1].t_s - samples[start].t_s;
    span + 1.0 / rate_hz
}

/// Sample rate from the time column: the median interval, robust to gaps and jitter.
/// `None` for fewer than two samples or a column that does not increase.
pub fn rate_from_time(samples: &[Sample]) -> Option<f64> {
    if samples.len() < 2 {
        return None;
    }
    // A strided subset keeps this cheap on millions of samples.
    let stride = (samples.len() / 20_000).max(1);
    let mut dts: Vec<f64> = samples
        .windows(2)
        .step_by(stride)
        .map(|w| w[1].t_s - w[0].t_s)
        .filter(|dt| dt.is_finite())
        .collect();
    if dts.is_empty() {
        return None;
    }
    dts.sort_by(f64::total_cmp);
    let median = dts[dts.len() / 2];
    (median > 0.0).then(|| 1.0 / median)
}

/// A gap is a step longer than this many median periods.
pub const GAP_FACTOR: f64 = 10.0;
/// A step back by more than this, seconds, is a clock reset rather than jitter.
pub const RESET_S: f64 = 1.0;
/// How many occurrences of each finding are kept with their place.
const KEEP_OCCURRENCES: usize = 5;

/// One step of the time column: sample `sample` at `t_s`, after `prev_s`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeStep {
    /// Index of the later sample.
    pub sample: usize,
    /// Its time, seconds.
    pub t_s: f64,
    /// The time of the sample before it, seconds.
    pub prev_s: f64,
}

/// How often a finding occurs, and its first few places.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Occurrences {
    /// All of them.
    pub count: usize,
    /// The first few.
    pub first: Vec<TimeStep>,
}

impl Occurrences {
    fn add(&mut self, step: TimeStep) {
        self.count += 1;
        if self.first.len() < KEEP_OCCURRENCES {
            self.first.push(step);
        }
    }
}

/// What is wrong with a time column.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TimeIssues {
    /// The median period, seconds, when the column increases.
    pub period_s: Option<f64>,
    /// Steps back by up to [`RESET_S`].
    pub backwards: Occurrences,
    /// Steps of exactly zero.
    pub duplicates: Occurrences,
    /// Steps back by more than [`RESET_S`].
    pub resets: Occurrences,
    /// Steps over [`GAP_FACTOR`] median periods.
    pub gaps: Occurrences,
}

impl TimeIssues {
    /// Whether nothing was found.
    pub fn is_clean(&self) -> bool {
        self.backwards.count + self.duplicates.count + self.resets.count + self.gaps.count == 0
    }
}

/// Every backward step, duplicate, reset and gap of the time column, in one pass.
pub fn check_time(samples: &[Sample]) -> TimeIssues {
    let period_s = rate_from_time(samples).map(|r| 1.0 / r);
    let gap = period_s.map_or(f64::INFINITY, |p| GAP_FACTOR * p);
    let mut out = TimeIssues {
        period_s,
        ..Default::default()
    };
    for (k, w) in samples.windows(2).enumerate() {
        let step = TimeStep {
            sample: k + 1,
            t_s: w[1].t_s,
            prev_s: w[0].t_s,
        };
        let dt = w[1].t_s - w[0].t_s;
        if dt < -RESET_S {
            out.resets.add(step);
        } else if dt < 0.0 {
            out.backwards.add(step);
        } else if dt == 0.0 {
            out.duplicates.add(step);
        } else if dt > gap {
            out.gaps.add(step);
        }
    }
    out
}

/// The samples re-timed by their order at `rate_hz`: sample `n` at `n / rate`.
pub fn retime(samples: &mut [Sample], rate_hz: f64) {
    for (n, s) in samples.iter_mut().enumerate() {
        s.t_s = n as f64 / rate_hz;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(times: &[f64]) -> Vec<Sample> {
        times
            .iter()
            .map(|&t_s| Sample {
                t_s,
                accel: Vector3::zeros(),
                gyro: Vector3::zeros(),
            })
            .collect()
    }

    #[test]
    fn finds_backward_steps_duplicates_resets_and_gaps() {
        let mut t: Vec<f64> = (0..100).map(|k| k as f64 * 0.01).collect();
        t[10] = t[9]; // duplicate at 10
        t[20] = t[19] - 0.005; // back at 20
        for v in t.iter_mut().skip(70) {
            *v += 7200.0; // a two-hour gap at 70
        }
        for (k, v) in t.iter_mut().enumerate().skip(90) {
            *v = (k - 90) as f64 * 0.01; // the clock restarts at 90
        }
        let issues = check_time(&at(&t));
        assert_eq!(issues.duplicates.count, 1);
        assert_eq!(issues.duplicates.first[0].sample, 10);
        assert_eq!(issues.backwards.count, 1);
        assert_eq!(issues.backwards.first[0].sample, 20);
        assert_eq!(issues.gaps.count, 1);
        assert_eq!(issues.gaps.first[0].sample, 70);
        assert_eq!(issues.resets.count, 1);
        assert_eq!(issues.resets.first[0].sample, 90);
        assert!((issues.period_s.unwrap() - 0.01).abs() < 1e-9);
    }

    #[test]
    fn a_clean_column_is_clean_and_retime_is_exact() {
        let mut s = at(&[5.0, 5.0, 5.0]);
        assert!(rate_from_time(&s).is_none());
        retime(&mut s, 100.0);
        assert_eq!(s[2].t_s, 0.02);
        assert!(check_time(&s).is_clean());
    }
}
