//! The live segment tracker on its own thread: detection over a long hold takes milliseconds,
//! which the UI thread should not spend. The worker keeps its own copy of the samples, fed with
//! each frame's new ones (index for index the same as the app's), and answers with a snapshot of
//! the tracker and its events four times a second.

use crate::calib::core::samples::Sample;
use crate::calib::plan::progress::{ProgressEvent, Tracker};
use crate::calib::plan::segments::SegmentKind;
use crate::calib::plan::Plan;
use crossbeam_channel::{Receiver, RecvTimeoutError, Sender};
use std::time::{Duration, Instant};

const PERIOD: Duration = Duration::from_millis(250);

enum Message {
    Samples(Vec<Sample>),
    /// A new capture: the samples are cleared too.
    Reset(Box<Plan>),
    Interrupt(usize),
    Redo(SegmentKind),
    /// Captures a redo threw away, brought back.
    Restore(Vec<crate::calib::plan::segments::Segment>),
    /// A captured kind may be captured once more.
    AllowAgain(SegmentKind),
    /// Whether a capture step is shown (the tracker follows only then).
    Active(bool),
    /// Look at everything sent now, whatever the time since the last look, then say so.
    Sync(Sender<()>),
}

/// What the worker found, as of the `edits`-th edit from the app.
pub struct Snapshot {
    /// The tracker as the worker left it: the captures, the hold under way.
    pub tracker: Tracker,
    /// What happened since the last snapshot (captured, rejected, held again).
    pub events: Vec<ProgressEvent>,
    /// How many of the app's edits it has seen ([`TrackerWorker::edits`]).
    pub edits: u64,
}

/// The live segment tracker on its own thread: samples and edits in, snapshots out.
pub struct TrackerWorker {
    // Bounded and large: one message per frame, and a sample batch must never be dropped (the
    // indices would no longer match), so a full channel makes the UI wait rather than lose data.
    tx: Sender<(u64, Message)>,
    /// The worker's snapshots, latest last.
    pub snapshots: Receiver<Snapshot>,
    edits: u64,
}

impl TrackerWorker {
    /// Start the worker on `plan`.
    pub fn spawn(plan: &Plan) -> std::io::Result<TrackerWorker> {
        let (tx, rx) = crossbeam_channel::bounded(4096);
        let (snap_tx, snapshots) = crossbeam_channel::bounded(64);
        let plan = plan.clone();
        std::thread::Builder::new()
            .name("segment tracker".into())
            .spawn(move || run(plan, rx, snap_tx))?;
        Ok(TrackerWorker {
            tx,
            snapshots,
            edits: 0,
        })
    }

    /// The number of edits sent so far: a snapshot from before the latest is stale.
    pub fn edits(&self) -> u64 {
        self.edits
    }

    fn send(&mut self, m: Message, edit: bool) {
        if edit {
            self.edits += 1;
        }
        // The worker only ends when this handle drops: a send cannot fail before.
        let _ = self.tx.send((self.edits, m));
    }

    /// Send the newly drained samples.
    pub fn samples(&mut self, new: &[Sample]) {
        if !new.is_empty() {
            self.send(Message::Samples(new.to_vec()), false);
        }
    }

    /// Start again on `plan`, with no captures.
    pub fn reset(&mut self, plan: &Plan) {
        self.send(Message::Reset(Box::new(plan.clone())), true);
    }

    /// The port was lost after `samples_so_far` samples: the hold under way is broken.
    pub fn interrupt(&mut self, samples_so_far: usize) {
        self.send(Message::Interrupt(samples_so_far), true);
    }

    /// Forget the captures of `kind`, so it is held again.
    pub fn redo(&mut self, kind: SegmentKind) {
        self.send(Message::Redo(kind), true);
    }

    /// Bring back captures a redo discarded.
    pub fn restore(&mut self, segments: Vec<crate::calib::plan::segments::Segment>) {
        self.send(Message::Restore(segments), true);
    }

    /// Let a captured kind be captured once more.
    pub fn allow_again(&mut self, kind: SegmentKind) {
        self.send(Message::AllowAgain(kind), true);
    }

    /// Whether a capture step is shown: the tracker follows only then.
    pub fn active(&mut self, on: bool) {
        self.send(Message::Active(on), false);
    }

    /// Wait until the worker has looked at everything sent so far and put its snapshot in
    /// [`TrackerWorker::snapshots`] (at most `limit`; false when it did not answer in time). The
    /// UI tests step frames with it, so that what the tracker saw never depends on the
    /// machine's speed.
    pub fn sync(&mut self, limit: Duration) -> bool {
        let (ack, done) = crossbeam_channel::bounded(1);
        self.send(Message::Sync(ack), false);
        done.recv_timeout(limit).is_ok()
    }
}

/// The wizard's tracker: it asks before a second capture of the same pose or step.
fn asking(plan: &Plan) -> Tracker {
    let mut t = Tracker::new(plan);
    t.ask_again = true;
    t
}

/// The worker's copy of the capture: its latest samples (the first `dropped` forgotten once the
/// tracker no longer looks at them; the capture's recording keeps them), and the captures with
/// the capture's own indices, in the tracker's order.
struct Copy {
    samples: Vec<Sample>,
    dropped: usize,
    captured: Vec<crate::calib::plan::segments::Segment>,
    /// At least this many samples stay (twice as many between two trims).
    keep: usize,
}

impl Default for Copy {
    fn default() -> Self {
        Copy {
            samples: Vec::new(),
            dropped: 0,
            captured: Vec::new(),
            keep: KEEP,
        }
    }
}

/// At least this many samples stay in the worker's copy (twice as many between two trims):
/// 2^14, 16 s at 1 kHz. The tracker itself says what it still looks at
/// ([`Tracker::needed_from`]: the hold or move under way, at most its last 20 s once it has
/// been captured), and that stays whatever this floor; the plots and the fit read the
/// session's own samples, not this copy.
const KEEP: usize = 1 << 14;

impl Copy {
    /// The capture's index `at` in the copy.
    fn local(&self, at: usize) -> usize {
        at.saturating_sub(self.dropped).min(self.samples.len())
    }

    /// After an update: the new captures, in the capture's indices; then the samples the
    /// tracker no longer looks at go.
    fn follow(&mut self, tracker: &mut Tracker) {
        let shift = |mut seg: crate::calib::plan::segments::Segment, by: usize| {
            seg.start += by;
            seg.end += by;
            seg
        };
        let new: Vec<_> = tracker.captured[self.captured.len().min(tracker.captured.len())..]
            .iter()
            .map(|s| shift(*s, self.dropped))
            .collect();
        self.captured.extend(new);
        if self.samples.len() < 2 * self.keep {
            return;
        }
        let n = tracker.needed_from().min(self.samples.len() - self.keep);
        if n == 0 {
            return;
        }
        tracker.forget(n);
        self.samples.drain(..n);
        self.dropped += n;
        // The room a long stretch took (a hold the tracker looked at whole) is given back.
        let len = self.samples.len();
        if self.samples.capacity() > 4 * len.max(self.keep) {
            self.samples.shrink_to(2 * len.max(self.keep));
        }
    }

    /// No capture step is shown: nothing is held until one is (a hold starts there anew), so
    /// the samples beyond the latest go.
    fn idle(&mut self, tracker: &mut Tracker) {
        if self.samples.len() >= 2 * self.keep {
            tracker.interrupt(self.samples.len() - self.keep);
            self.follow(tracker);
        }
    }

    /// The tracker as the app sees it: the captures in the capture's own indices.
    fn snapshot(&self, tracker: &Tracker) -> Tracker {
        let mut t = tracker.clone();
        t.captured = self.captured.clone();
        t
    }
}

fn run(plan: Plan, rx: Receiver<(u64, Message)>, tx: Sender<Snapshot>) {
    let mut tracker = asking(&plan);
    let mut samples = Copy::default();
    let mut active = false;
    let mut edits = 0;
    let mut changed = false;
    let mut last = Instant::now();
    loop {
        let mut sync = None;
        match rx.recv_timeout(PERIOD.saturating_sub(last.elapsed())) {
            Ok((n, Message::Sync(ack))) => {
                edits = n;
                sync = Some(ack);
            }
            Ok((n, m)) => {
                edits = n;
                changed = true;
                apply(&mut tracker, &mut samples, &mut active, m);
                if !active {
                    samples.idle(&mut tracker);
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => return,
        }
        if last.elapsed() >= PERIOD || sync.is_some() {
            last = Instant::now();
            if active && changed {
                changed = false;
                let events = tracker.update(&samples.samples);
                samples.follow(&mut tracker);
                let snap = Snapshot {
                    tracker: samples.snapshot(&tracker),
                    events,
                    edits,
                };
                if tx.send(snap).is_err() {
                    return;
                }
            }
        }
        if let Some(ack) = sync {
            let _ = ack.send(());
        }
    }
}

/// One message from the app, carried out on the worker's copy.
fn apply(tracker: &mut Tracker, samples: &mut Copy, active: &mut bool, m: Message) {
    match m {
        Message::Samples(s) => samples.samples.extend_from_slice(&s),
        Message::Reset(p) => {
            *tracker = asking(&p);
            *samples = Copy::default();
        }
        Message::Interrupt(at) => {
            tracker.interrupt(samples.local(at));
        }
        Message::Redo(kind) => {
            tracker.captured.retain(|s| s.kind != kind);
            samples.captured.retain(|s| s.kind != kind);
        }
        Message::Restore(segs) => {
            let local = segs.iter().map(|s| {
                let mut l = *s;
                l.start = samples.local(s.start);
                l.end = samples.local(s.end);
                l
            });
            tracker.captured.extend(local);
            samples.captured.extend(segs);
        }
        Message::AllowAgain(kind) => tracker.allow_again(kind),
        Message::Active(on) => {
            // Back on a capture step: a hold starts now, not while the technician was on
            // another page (a pose left lying during the Plan step must not be captured the
            // moment the poses open).
            if on && !*active {
                tracker.interrupt(samples.samples.len());
            }
            *active = on;
        }
        Message::Sync(ack) => {
            let _ = ack.send(());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::sim::{simulate_plan, SimConfig, Truth};

    fn wait(w: &TrackerWorker, done: impl Fn(&Snapshot) -> bool) -> Snapshot {
        let end = Instant::now() + Duration::from_secs(30);
        loop {
            let s = w
                .snapshots
                .recv_timeout(Duration::from_secs(5))
                .expect("a snapshot");
            if done(&s) {
                return s;
            }
            assert!(Instant::now() < end, "the worker never got there");
        }
    }

    #[test]
    fn the_worker_captures_the_whole_plan_from_batches_and_honours_a_redo() {
        let plan = Plan::quick();
        let config = SimConfig {
            rate_hz: 100.0,
            ..SimConfig::default()
        };
        let samples = simulate_plan(&plan, &config, Truth::random(4), 4, None);
        let mut w = TrackerWorker::spawn(&plan).unwrap();
        w.active(true);
        for chunk in samples.chunks(997) {
            w.samples(chunk);
        }
        let planned = Tracker::new(&plan).planned();
        let s = wait(&w, |s| s.tracker.missing().is_empty());
        assert_eq!(s.tracker.captured.len(), planned.len());
        // Every captured segment lies inside the samples sent, index for index.
        assert!(s.tracker.captured.iter().all(|c| c.end <= samples.len()));
        let kind = planned[0];
        w.redo(kind);
        w.samples(&samples[..1]); // something new, so the worker looks again
        let s = wait(&w, |s| s.edits == w.edits());
        assert!(!s.tracker.captured.iter().any(|c| c.kind == kind));
    }

    #[test]
    fn the_workers_copy_forgets_old_samples_and_keeps_the_captures_indices() {
        let plan = Plan::quick();
        let samples = simulate_plan(&plan, &SimConfig::default(), Truth::random(4), 4, None);
        // The tracker on the whole capture, as the worker was before it forgot.
        let mut whole = asking(&plan);
        let mut copy = Copy {
            keep: 2000,
            ..Copy::default()
        };
        let mut t = asking(&plan);
        let mut most = 0;
        for k in (997..samples.len() + 997).step_by(997) {
            let k = k.min(samples.len());
            whole.update(&samples[..k]);
            copy.samples
                .extend_from_slice(&samples[copy.dropped + copy.samples.len()..k]);
            t.update(&copy.samples);
            copy.follow(&mut t);
            most = most.max(copy.samples.len());
        }
        assert!(copy.dropped > 0 && most < samples.len() / 4, "{most} kept");
        assert!(!whole.captured.is_empty());
        assert_eq!(copy.snapshot(&t).captured, whole.captured);
        // Off the capture steps (the Noise page's long hold) the copy stays bounded too.
        let before = copy.captured.clone();
        for chunk in samples.chunks(997) {
            copy.samples.extend_from_slice(chunk);
            copy.idle(&mut t);
            assert!(copy.samples.len() < 2 * 2000 + 997);
        }
        assert_eq!(copy.snapshot(&t).captured, before);
    }
}
