//! What a live capture keeps of its unit's samples: the stretch its tracker still looks at, and
//! the last two seconds (what a unit on a table shows it). Everything received is in the
//! capture's recording, and the fit reads it back from there: a capture's memory follows what
//! the tracker looks at, not the session's length (an hour's hold is not an hour in memory).

use crate::calib::core::samples::{Sample, Samples};
use crate::calib::plan::progress::{ProgressEvent, Tracker};
use crate::calib::plan::segments::Segment;

/// Samples dropped in chunks of at least this many, so the vector is not shifted at every check.
const CHUNK: usize = 4096;

/// The samples a capture still holds, from the `base`-th received on, and the segments its
/// tracker captured as indices into everything received (= into the recording).
#[derive(Default)]
pub struct Window {
    /// The samples held, the oldest first.
    pub samples: Samples,
    /// How many were received before the first held.
    base: usize,
    /// The captured segments, indices into everything received.
    pub segments: Vec<Segment>,
    /// Keep every sample (nothing is forgotten): a capture with no recording to read back.
    keep_all: bool,
}

impl Window {
    /// An empty window that forgets what its tracker no longer looks at.
    pub fn new() -> Window {
        Window::default()
    }

    /// An empty window that keeps every sample (a capture that may have no recording).
    pub fn keeping_all() -> Window {
        Window {
            keep_all: true,
            ..Window::default()
        }
    }

    /// Samples received so far (held or not).
    pub fn received(&self) -> usize {
        self.base + self.samples.len()
    }

    /// Take a batch of samples just received.
    pub fn push(&mut self, samples: &Samples) {
        self.samples.extend_from(samples);
    }

    /// The last `n` samples held (fewer when fewer are).
    pub fn tail(&self, n: usize) -> &[Sample] {
        &self.samples[self.samples.len().saturating_sub(n)..]
    }

    /// The tracker looks at what arrived: its events, its new captures kept as indices into
    /// everything received.
    pub fn update(&mut self, tracker: &mut Tracker) -> Vec<ProgressEvent> {
        let known = tracker.captured.len();
        let events = tracker.update(&self.samples);
        let base = self.base;
        let new = tracker.captured[known..].iter().map(|s| Segment {
            start: s.start + base,
            end: s.end + base,
            ..*s
        });
        self.segments.extend(new);
        events
    }

    /// The data stopped (a port lost and back): the tracker's hold under way is broken.
    pub fn interrupt(&mut self, tracker: &mut Tracker, rate_hz: Option<f64>) {
        tracker.interrupt(self.samples.len());
        self.forget(tracker, rate_hz);
    }

    /// Drop the samples the tracker no longer looks at (they are in the recording), but the
    /// last two seconds at `rate_hz`.
    pub fn forget(&mut self, tracker: &mut Tracker, rate_hz: Option<f64>) {
        if self.keep_all {
            return;
        }
        let keep = rate_hz.map_or(0, |r| (2.0 * r) as usize);
        let n = tracker
            .needed_from()
            .min(self.samples.len().saturating_sub(keep));
        if n >= CHUNK {
            self.samples.drop_front(n);
            tracker.forget(n);
            self.base += n;
            // The room a long stretch took is given back.
            let len = self.samples.len();
            if self.samples.rows.capacity() > 4 * len + (1 << 16) {
                self.samples.rows.shrink_to(2 * len);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::plan::segments::SegmentKind;
    use crate::calib::plan::Plan;
    use nalgebra::Vector3;

    /// A unit lying still with `up` (the gravity it reads, m/s²) from `t0` for `secs` at
    /// 1 kHz, a little noise so the detector sees a real hold.
    fn still(t0: f64, secs: f64, up: [f64; 3]) -> Samples {
        let n = (secs * 1000.0) as usize;
        (0..n)
            .map(|i| {
                let wiggle = 1e-3 * ((i * 7919 % 1000) as f64 / 1000.0 - 0.5);
                Sample {
                    t_s: t0 + i as f64 / 1000.0,
                    accel: Vector3::new(up[0] + wiggle, up[1] - wiggle, up[2] + wiggle),
                    gyro: Vector3::new(wiggle * 1e-2, -wiggle * 1e-2, wiggle * 1e-2),
                }
            })
            .collect::<Vec<Sample>>()
            .into()
    }

    /// A long hold's samples are not all held: after ten minutes lying still (one unbroken
    /// hold, captured at its start) the window holds well under a minute of them, while the
    /// capture's segment still points at the samples it was captured from (indices into
    /// everything received, as the recording holds them).
    #[test]
    fn a_long_hold_is_not_kept_whole_and_its_segment_indexes_the_recording() {
        // The quick plan: a pose is captured once held 20 s.
        let plan = Plan::quick();
        let mut tracker = Tracker::new(&plan);
        let mut w = Window::new();
        let g = plan.gravity();
        let mut all = Samples::new();
        let mut most = 0;
        for k in 0..600 {
            let batch = still(k as f64, 1.0, [0.0, 0.0, g]);
            all.extend_from(&batch);
            w.push(&batch);
            if k % 3 == 0 {
                w.update(&mut tracker);
                w.forget(&mut tracker, Some(1000.0));
            }
            most = most.max(w.samples.len());
        }
        assert_eq!(w.received(), all.len());
        assert!(most < 60_000, "held {most} samples of a 600 s hold");
        let seg = w
            .segments
            .iter()
            .find(|s| matches!(s.kind, SegmentKind::Pose { .. }))
            .expect("the hold captured as a pose");
        assert!(seg.end <= all.len() && seg.len() > 1000, "{seg:?}");
        // The segment's samples are the hold's: gravity along +z.
        let mean_z: f64 = all[seg.start..seg.end]
            .iter()
            .map(|s| s.accel.z)
            .sum::<f64>()
            / seg.len() as f64;
        assert!((mean_z - g).abs() < 1e-3, "{mean_z}");
        // Keeping all, nothing is forgotten.
        let mut t2 = Tracker::new(&plan);
        let mut keep = Window::keeping_all();
        keep.push(&all.range(0..20_000));
        keep.update(&mut t2);
        keep.forget(&mut t2, Some(1000.0));
        assert_eq!(keep.samples.len(), 20_000);
    }
}
