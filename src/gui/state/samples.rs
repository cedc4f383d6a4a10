//! The session's samples: every one kept in the capture's recording on disk, a bounded stretch
//! of the latest in memory. Indices are the capture's own (the first sample is 0, as the
//! tracker's segments count them), whether or not the sample is still in memory. What needs
//! the whole capture (a fit, a verification, the raw file of an export) reads it back from the
//! recording ([`Samples::all`], [`Samples::whole_later`]), the same numbers as they came; the
//! live pages (plots, stillness, the tracker's feed) read the latest ([`Samples::held`]). With
//! no recording (none asked for, as in most UI tests) every sample stays in memory. No egui.

use crate::calib::core::samples::{self as core, Reading, Sample};
use crate::io::reader::Batch;
use crate::io::recorder::{Recorder, Watch};
use std::borrow::Cow;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The fewest samples kept in memory once a recording holds them all: 2^17, over two minutes
/// at 1 kHz, ten at 200 Hz (the plots' window, the detector's, the spectrum's 20 s). At most
/// twice as many are held between two trims.
pub const HELD: usize = 1 << 17;

/// The fewest kept in memory for each unit beside the shown one when several are calibrated
/// together: 2^15, half a minute at 1 kHz (what its card and the pose tiles read, its last
/// seconds, and the spectrum's 20 s were it shown). A unit clicked to be shown keeps [`HELD`]
/// from then on: its plots fill from the half minute it has.
pub const BESIDE: usize = 1 << 15;

/// At most this many samples go to the recorder in one batch.
const BATCH: usize = 2000;

/// How long a read-back waits for the recorder to write what is queued.
const FLUSH: Duration = Duration::from_secs(30);

/// Why the capture's samples could not be read back.
#[derive(Debug, thiserror::Error)]
pub enum SamplesError {
    /// The recording stopped short of the samples asked for.
    #[error("the recording {} holds {held} of the {wanted} samples ({why})", path.display())]
    Short {
        /// The recording.
        path: PathBuf,
        /// Samples in it.
        held: u64,
        /// Samples asked for.
        wanted: u64,
        /// Why it stopped.
        why: String,
    },
    /// The recording does not read.
    #[error("the recording {} does not read back: {reason}", path.display())]
    Unreadable {
        /// The recording.
        path: PathBuf,
        /// What the reader said.
        reason: String,
    },
}

/// The recording every sample of the capture goes to.
struct Spill {
    path: PathBuf,
    recorder: Option<Recorder>,
    watch: Watch,
    /// Samples queued to the recorder (from the capture's first).
    queued: usize,
    /// Why the recording stopped, once it has: the samples stay in memory from then on.
    failure: Option<String>,
}

/// The capture's samples (see the module's text).
pub struct Samples {
    /// The latest samples, with their temperatures and fields; `held[0]` is the capture's
    /// sample `from`.
    held: core::Samples,
    from: usize,
    first: Option<Sample>,
    spill: Option<Spill>,
    bound: usize,
}

impl Default for Samples {
    fn default() -> Self {
        Samples::new()
    }
}

/// What [`Samples::get`] takes: a sample's index or a range of them, the capture's own.
pub trait At {
    /// A sample or a slice of them.
    type Out: ?Sized;
    /// The samples at `self`, when they are in memory.
    fn at(self, s: &Samples) -> Option<&Self::Out>;
}

impl At for usize {
    type Out = Sample;
    fn at(self, s: &Samples) -> Option<&Sample> {
        s.held.get(self.checked_sub(s.from)?)
    }
}

impl At for std::ops::Range<usize> {
    type Out = [Sample];
    fn at(self, s: &Samples) -> Option<&[Sample]> {
        s.held_range(self.start, self.end)
    }
}

impl At for std::ops::RangeFrom<usize> {
    type Out = [Sample];
    fn at(self, s: &Samples) -> Option<&[Sample]> {
        s.held.get(self.start.checked_sub(s.from)?..)
    }
}

/// The whole capture, taken now and read on another thread ([`Whole::load`]).
pub enum Whole {
    /// Every sample was in memory: a copy.
    Memory(core::Samples),
    /// The first `n` samples of a recording, read back when loaded.
    Recording {
        /// The recording.
        path: PathBuf,
        /// How many of its samples.
        n: usize,
        /// What its writer has written.
        watch: Watch,
    },
}

impl Whole {
    /// The samples: the copy, or the recording read back once its writer has written them.
    pub fn load(self) -> Result<core::Samples, SamplesError> {
        match self {
            Whole::Memory(v) => Ok(v),
            Whole::Recording { path, n, watch } => read_back(&path, n, &watch),
        }
    }
}

/// A hold's samples for another thread: the part in memory, or the whole hold read back from
/// the recording there (the part when it does not read).
pub struct HoldCopy {
    part: Vec<Sample>,
    whole: Option<(Whole, std::ops::Range<usize>)>,
}

impl HoldCopy {
    /// A copy of `part`, or the hold `range` of `samples` to read back.
    pub fn of(samples: &Samples, range: Option<std::ops::Range<usize>>, part: &[Sample]) -> Self {
        HoldCopy {
            part: part.to_vec(),
            whole: range.map(|r| (samples.whole_later(), r)),
        }
    }

    /// The samples (on the thread that computes from them).
    pub fn load(self) -> Vec<Sample> {
        let Some((whole, r)) = self.whole else {
            return self.part;
        };
        match whole.load() {
            Ok(mut all) if r.end <= all.len() => {
                all.rows.truncate(r.end);
                all.rows.split_off(r.start)
            }
            _ => self.part,
        }
    }
}

fn read_back(path: &Path, n: usize, watch: &Watch) -> Result<core::Samples, SamplesError> {
    let w = watch.wait_for(n as u64, FLUSH);
    if w.samples < n as u64 {
        return Err(SamplesError::Short {
            path: path.to_path_buf(),
            held: w.samples,
            wanted: n as u64,
            why: w
                .failure
                .unwrap_or_else(|| "its writer is behind".to_string()),
        });
    }
    let mut rec =
        crate::io::recording::read_csv_file(path, None).map_err(|e| SamplesError::Unreadable {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
    if rec.samples.len() < n {
        return Err(SamplesError::Short {
            path: path.to_path_buf(),
            held: rec.samples.len() as u64,
            wanted: n as u64,
            why: "lines of it do not read".to_string(),
        });
    }
    rec.samples.truncate(n);
    Ok(rec.samples)
}

impl Samples {
    /// No samples, none recorded.
    pub fn new() -> Samples {
        Samples {
            held: core::Samples::new(),
            from: 0,
            first: None,
            spill: None,
            bound: HELD,
        }
    }

    /// Keep at least `bound` samples in memory (at most twice as many) once recorded: the
    /// tests' small bound.
    pub fn with_bound(mut self, bound: usize) -> Samples {
        self.bound = bound.max(1);
        self
    }

    /// Keep at least `bound` samples in memory from now on (the shown unit [`HELD`], a unit
    /// beside it [`BESIDE`]): a smaller bound lets the oldest go now, once recorded, and gives
    /// their room back.
    pub fn set_bound(&mut self, bound: usize) {
        self.bound = bound.max(1);
        self.trim();
        if self.held.capacity() > 2 * self.held.len().max(self.bound) {
            self.held.shrink_to(2 * self.held.len().max(self.bound));
        }
    }

    /// The fewest samples kept in memory once recorded (see [`Samples::set_bound`]).
    pub fn bound(&self) -> usize {
        self.bound
    }

    /// How many samples the capture has (recorded ones too).
    pub fn len(&self) -> usize {
        self.from + self.held.len()
    }

    /// Whether the capture has none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The capture's first sample.
    pub fn first(&self) -> Option<&Sample> {
        self.first.as_ref()
    }

    /// The latest sample.
    pub fn last(&self) -> Option<&Sample> {
        self.held.last()
    }

    /// Sample `i` of the capture, or samples `a..` or `a..b`, when they are still in memory.
    pub fn get<I: At>(&self, i: I) -> Option<&I::Out> {
        i.at(self)
    }

    /// The index of the first sample held in memory.
    pub fn held_from(&self) -> usize {
        self.from
    }

    /// The samples held in memory (the capture's latest, from [`Samples::held_from`]), with
    /// their temperatures and fields.
    pub fn held(&self) -> &core::Samples {
        &self.held
    }

    /// How many samples are in memory: what the session holds.
    pub fn held_len(&self) -> usize {
        self.held.len()
    }

    /// The samples from `i` on that are in memory (all of them from `i` when `i` is held).
    pub fn since(&self, i: usize) -> &[Sample] {
        &self.held[i.saturating_sub(self.from).min(self.held.len())..]
    }

    /// [`Samples::since`] with the temperatures and fields, copied.
    pub fn since_readings(&self, i: usize) -> core::Samples {
        let a = i.saturating_sub(self.from).min(self.held.len());
        self.held.range(a..self.held.len())
    }

    /// The latest `n` samples (fewer when fewer are held).
    pub fn tail(&self, n: usize) -> &[Sample] {
        &self.held[self.held.len() - n.min(self.held.len())..]
    }

    /// Samples `a..b` of the capture when they are all in memory.
    pub fn held_range(&self, a: usize, b: usize) -> Option<&[Sample]> {
        let (a, b) = (a.checked_sub(self.from)?, b.checked_sub(self.from)?);
        self.held.get(a..b)
    }

    /// Every sample, when all are in memory (no recording trimmed them yet).
    pub fn whole(&self) -> Option<&core::Samples> {
        (self.from == 0).then_some(&self.held)
    }

    /// Every sample: from memory, or read back from the recording.
    pub fn all(&self) -> Result<Cow<'_, core::Samples>, SamplesError> {
        match self.whole() {
            Some(all) => Ok(Cow::Borrowed(all)),
            None => self.whole_later().load().map(Cow::Owned),
        }
    }

    /// Samples `a..b`: from memory, or read back from the recording.
    pub fn range(&self, a: usize, b: usize) -> Result<Cow<'_, [Sample]>, SamplesError> {
        let b = b.min(self.len());
        let a = a.min(b);
        if let Some(part) = self.held_range(a, b) {
            return Ok(Cow::Borrowed(part));
        }
        let mut all = self.whole_later().load()?.rows;
        all.truncate(b);
        Ok(Cow::Owned(all.split_off(a)))
    }

    /// The whole capture as it is now, to read on another thread: a copy when it is all in
    /// memory, else the recording (read back there, never on the window's thread).
    pub fn whole_later(&self) -> Whole {
        match (&self.spill, self.from) {
            (Some(s), from) if from > 0 => Whole::Recording {
                path: s.path.clone(),
                n: self.len(),
                watch: s.watch.clone(),
            },
            _ => Whole::Memory(self.held.clone()),
        }
    }

    /// Append samples: to memory, and to the recording when there is one (then the oldest
    /// beyond the bound leave memory).
    pub fn extend_from_slice(&mut self, new: &core::Samples) {
        if self.first.is_none() {
            self.first = new.first().copied();
        }
        self.held.extend_from(new);
        self.feed();
        self.trim();
    }

    /// Append readings (as [`Samples::extend_from_slice`]).
    pub fn extend(&mut self, new: impl IntoIterator<Item = Reading>) {
        let new: core::Samples = new.into_iter().collect();
        self.extend_from_slice(&new);
    }

    /// Append one reading (as [`Samples::extend_from_slice`]).
    pub fn push(&mut self, s: Reading) {
        self.extend(std::iter::once(s));
    }

    /// Every sample gone (a new capture); a recording under way is closed, its file left
    /// (and not read back first: what it alone held is let go with the rest).
    pub fn clear(&mut self) {
        self.finish_recording();
        self.spill = None;
        self.held.clear();
        self.from = 0;
        self.first = None;
    }

    /// Record every sample of the capture, the ones so far and all to come, to a new file at
    /// `path` (never over one); the oldest then leave memory.
    pub fn record_to(&mut self, path: &Path) -> std::io::Result<()> {
        self.stop_recording();
        let recorder = Recorder::create_with_mag(path)?;
        self.spill = Some(Spill {
            path: path.to_path_buf(),
            watch: recorder.watch(),
            recorder: Some(recorder),
            queued: 0,
            failure: None,
        });
        self.feed();
        Ok(())
    }

    /// The recording under way, if any.
    pub fn recording(&self) -> Option<&Path> {
        self.spill.as_ref().map(|s| s.path.as_path())
    }

    /// Samples in the recording's file.
    pub fn written(&self) -> u64 {
        self.spill
            .as_ref()
            .and_then(|s| s.recorder.as_ref())
            .map_or(0, |r| r.written().samples)
    }

    /// Why the recording stopped, once it has (the samples stay in memory from then on).
    pub fn failure(&self) -> Option<&str> {
        self.spill.as_ref()?.failure.as_deref()
    }

    /// Write the recording's last lines and close it, its file staying where it is (still
    /// read back from); what comes after stays in memory.
    pub fn finish_recording(&mut self) {
        if let Some(r) = self.spill.as_mut().and_then(|s| s.recorder.take()) {
            let _ = r.finish();
        }
    }

    /// Close the recording (its last lines written and synced); the samples it alone held
    /// come back into memory first, since its file may go.
    pub fn stop_recording(&mut self) {
        if self.from > 0 {
            match self.whole_later().load() {
                Ok(mut all) => {
                    all.truncate(self.from);
                    all.append(&mut self.held);
                    self.held = all;
                    self.from = 0;
                }
                Err(_) => {
                    // Nothing more to do: what memory holds stays, the file stays.
                }
            }
        }
        if let Some(mut s) = self.spill.take() {
            if let Some(r) = s.recorder.take() {
                let _ = r.finish();
            }
        }
    }

    /// Queue what the recording does not have yet.
    fn feed(&mut self) {
        let Some(s) = &mut self.spill else { return };
        let Some(rec) = &mut s.recorder else { return };
        while s.failure.is_none() && s.queued < self.from + self.held.len() {
            let at = s.queued - self.from;
            let chunk = &self.held[at..self.held.len().min(at + BATCH)];
            let batch = Batch {
                samples: self.held.range(at..at + chunk.len()),
                device_time_s: vec![f64::NAN; chunk.len()],
                table_dps: Vec::new(),
            };
            if !rec.record(&batch) {
                s.failure = Some(
                    rec.failure()
                        .unwrap_or_else(|| "the disk does not keep up".into()),
                );
                return;
            }
            s.queued += chunk.len();
        }
        if s.failure.is_none() {
            s.failure = rec.failure();
        }
    }

    /// Let the oldest samples go once the recording has them and memory holds twice the bound.
    fn trim(&mut self) {
        let Some(s) = &self.spill else { return };
        if s.failure.is_some() || self.held.len() < 2 * self.bound {
            return;
        }
        let cut = (self.held.len() - self.bound).min(s.queued - self.from);
        self.held.drop_front(cut);
        self.from += cut;
    }
}

#[cfg(test)]
impl std::ops::Index<usize> for Samples {
    type Output = Sample;
    fn index(&self, i: usize) -> &Sample {
        &self.held[i - self.from]
    }
}

#[cfg(test)]
impl std::ops::Index<std::ops::Range<usize>> for Samples {
    type Output = [Sample];
    fn index(&self, r: std::ops::Range<usize>) -> &[Sample] {
        &self.held[r.start - self.from..r.end - self.from]
    }
}

#[cfg(test)]
impl std::ops::Index<std::ops::RangeTo<usize>> for Samples {
    type Output = [Sample];
    fn index(&self, r: std::ops::RangeTo<usize>) -> &[Sample] {
        &self.held[..r.end - self.from]
    }
}

#[cfg(test)]
impl std::ops::Index<std::ops::RangeFrom<usize>> for Samples {
    type Output = [Sample];
    fn index(&self, r: std::ops::RangeFrom<usize>) -> &[Sample] {
        &self.held[r.start - self.from..]
    }
}

#[cfg(test)]
impl std::ops::Index<std::ops::RangeFull> for Samples {
    type Output = [Sample];
    fn index(&self, _: std::ops::RangeFull) -> &[Sample] {
        &self.held
    }
}

/// The tests read the held samples as a slice (all of them, with no recording).
#[cfg(test)]
impl std::ops::Deref for Samples {
    type Target = [Sample];
    fn deref(&self) -> &[Sample] {
        &self.held
    }
}

impl From<core::Samples> for Samples {
    /// Samples held in memory, none recorded.
    fn from(v: core::Samples) -> Samples {
        Samples {
            first: v.first().copied(),
            held: v,
            ..Samples::new()
        }
    }
}

impl From<Vec<Sample>> for Samples {
    /// Samples (with neither temperature nor field) held in memory, none recorded.
    fn from(v: Vec<Sample>) -> Samples {
        Samples::from(core::Samples::from(v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::plan::Plan;
    use crate::calib::sim::{simulate_plan, SimConfig, Truth};

    fn capture() -> core::Samples {
        let config = SimConfig {
            mag: Some(crate::gui::state::free_mag::sim_mag()),
            ..SimConfig::default()
        };
        simulate_plan(&Plan::quick(), &config, Truth::random(5), 5, None)
    }

    #[test]
    fn a_recorded_capture_holds_a_bounded_tail_and_reads_back_every_number() {
        let dir = tempfile::tempdir().unwrap();
        let all = capture();
        let mut s = Samples::new().with_bound(1000);
        s.extend_from_slice(&all.range(0..500));
        s.record_to(&dir.path().join("r.csv")).unwrap();
        for a in (500..all.len()).step_by(37) {
            s.extend_from_slice(&all.range(a..(a + 37).min(all.len())));
            assert!(s.held_len() < 2000 + 37, "{} held", s.held_len());
        }
        assert_eq!(s.len(), all.len());
        assert!(s.whole().is_none(), "the oldest left memory");
        assert_eq!(s.last(), all.last());
        assert_eq!(s.first(), all.first());
        assert!(same(
            s.held().readings().rev().take(10),
            all.readings().rev().take(10)
        ));
        // Read back: every number as it came, the magnetometer and the temperature too.
        let back = s.all().unwrap();
        assert_eq!(back.len(), all.len());
        assert!(same(back.readings(), all.readings()));
        assert!(b_has_mag(&back));
        assert!(s.range(100, 200).unwrap().iter().eq(all[100..200].iter()));
        // Closing the recording brings the capture back whole into memory.
        s.stop_recording();
        assert_eq!(s.whole().map(|w| w.len()), Some(all.len()));
    }

    /// The same samples, bit for bit (a NaN temperature is the same NaN).
    fn same(
        a: impl ExactSizeIterator<Item = Reading>,
        b: impl ExactSizeIterator<Item = Reading>,
    ) -> bool {
        let bits = |s: &Reading| {
            let mut v: Vec<u64> = [
                s.t_s, s.accel.x, s.accel.y, s.accel.z, s.gyro.x, s.gyro.y, s.gyro.z,
            ]
            .iter()
            .map(|x| x.to_bits())
            .collect();
            v.push(u64::from(s.temp_c.to_bits()));
            let m = s.mag.axes().unwrap_or([f32::NAN; 3]);
            v.extend(m.iter().map(|x| u64::from(x.to_bits())));
            v
        };
        a.len() == b.len() && a.zip(b).all(|(x, y)| bits(&x) == bits(&y))
    }

    fn b_has_mag(v: &core::Samples) -> bool {
        v.has_mag()
    }

    #[test]
    fn a_lowered_bound_lets_the_oldest_go_now_and_gives_their_room_back() {
        let dir = tempfile::tempdir().unwrap();
        let all = capture();
        let mut s = Samples::new().with_bound(4000);
        s.record_to(&dir.path().join("r.csv")).unwrap();
        s.extend_from_slice(&all.range(0..7000));
        assert_eq!(s.held_len(), 7000, "under twice the bound: all held");
        s.set_bound(1000);
        assert_eq!((s.bound(), s.held_len()), (1000, 1000));
        assert!(s.held.capacity() <= 2000, "{} kept", s.held.capacity());
        assert!(same(s.held().readings(), all.range(6000..7000).readings()));
        for a in (7000..all.len()).step_by(37) {
            s.extend_from_slice(&all.range(a..(a + 37).min(all.len())));
            assert!(s.held_len() < 2000 + 37, "{} held", s.held_len());
        }
        // A raised bound keeps more from now on; nothing is lost either way.
        s.set_bound(3000);
        let before = s.held_len();
        s.extend_from_slice(&all.range(0..2500));
        assert_eq!(s.held_len(), before + 2500);
        let back = s.all().unwrap();
        assert!(same(back.range(0..all.len()).readings(), all.readings()));
    }

    #[test]
    fn unrecorded_samples_all_stay_in_memory() {
        let all = capture();
        let mut s = Samples::new().with_bound(100);
        s.extend_from_slice(&all);
        assert!(same(s.whole().unwrap().readings(), all.readings()));
        s.clear();
        assert!(s.is_empty() && s.first().is_none());
    }
}
