//! The free capture followed live, on its own thread: the still windows found in the stream so
//! far (`calib::free::still`), how well they determine the accelerometer
//! (`calib::free::live::status`), the hold under way, and where the gyroscope clipped. Over a
//! long session a pass takes milliseconds, which the UI thread should not spend: the worker
//! keeps its own copy of the samples, fed with each frame's new ones, and answers with a
//! [`Live`] at most five times a second.

use crate::calib::core::samples::{duration_s, rate_from_time, Sample, Samples};
use crate::calib::free::gyro::clip_runs;
use crate::calib::free::live::{status, LiveStatus};
use crate::calib::free::still::still_windows;
use crate::calib::free::DISTINCT_DEG;
use crate::calib::plan::{FreePlan, Plan};
use crossbeam_channel::{Receiver, RecvTimeoutError, Sender};
use nalgebra::Vector3;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const PERIOD: Duration = Duration::from_millis(200);
/// The magnetometer's live fit runs at most this often (its answer kept in between).
const MAG_PERIOD: Duration = Duration::from_secs(1);

/// Seconds averaged for the live direction dot.
const NOW_S: f64 = 0.1;

/// One still window captured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowDot {
    /// Where the still accelerometer points (up, in the sensor frame), unit length.
    pub direction: Vector3<f64>,
    /// When it started, seconds of the stream.
    pub start_s: f64,
    /// How long it was held.
    pub held_s: f64,
    /// At least [`DISTINCT_DEG`] from every window before it.
    pub distinct: bool,
}

/// The still hold under way (the unit lies still now).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HoldNow {
    /// Held so far, seconds.
    pub held_s: f64,
    /// Already long enough to count as a window.
    pub counted: bool,
    /// The earlier window it is within [`DISTINCT_DEG`] of (numbered from 1), if any.
    pub same_as: Option<usize>,
}

/// A stretch where a gyroscope channel sat at its full-scale value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clip {
    /// 0, 1, 2 for x, y, z.
    pub axis: usize,
    /// When it started, seconds into the capture.
    pub t_s: f64,
    /// How many samples.
    pub samples: usize,
}

/// What the free page shows.
#[derive(Clone, Debug, PartialEq)]
pub struct Live {
    /// Samples seen.
    pub samples: usize,
    /// Seconds of stream.
    pub duration_s: f64,
    /// Every still window, in time order (the still start first).
    pub windows: Vec<WindowDot>,
    /// How well they determine the accelerometer.
    pub status: LiveStatus,
    /// The hold under way, if the unit is still now.
    pub hold: Option<HoldNow>,
    /// The unit has been still since the first sample.
    pub still_since_start: bool,
    /// How long the still start was held (the first window, when it begins with the capture).
    pub start_held_s: f64,
    /// Where the gyroscope clipped.
    pub clips: Vec<Clip>,
    /// Where the accelerometer points now (the last tenth of a second), unit length.
    pub now: Option<Vector3<f64>>,
    /// The magnetometer's coverage and live figures, when the samples have a field.
    pub mag: Option<crate::gui::state::free_mag::MagLive>,
}

/// The index of the first earlier direction within [`DISTINCT_DEG`] of `d`.
fn seen_before(earlier: &[WindowDot], d: &Vector3<f64>) -> Option<usize> {
    earlier
        .iter()
        .position(|w| w.direction.angle(d).to_degrees() < DISTINCT_DEG)
}

fn dots(samples: &[Sample], rate: f64, free: &FreePlan, plan: &Plan) -> Vec<WindowDot> {
    let windows = still_windows(samples, rate, free, &plan.detection);
    let mut out: Vec<WindowDot> = Vec::with_capacity(windows.len());
    for w in &windows {
        let direction = w.accel.mean.normalize();
        let distinct = seen_before(&out, &direction).is_none();
        out.push(WindowDot {
            direction,
            start_s: samples[w.start].t_s,
            held_s: duration_s(samples, w.start, w.end, rate),
            distinct,
        });
    }
    out
}

/// The still run that reaches the end of the stream, if any: the detector with no minimum
/// hold, so that a hold shows from its first quarter second.
fn hold_now(
    samples: &[Sample],
    rate: f64,
    plan: &Plan,
    free: &FreePlan,
    dots: &[WindowDot],
) -> (Option<HoldNow>, bool) {
    let any = FreePlan {
        hold_s: 0.0,
        ..free.clone()
    };
    let runs = still_windows(samples, rate, &any, &plan.detection);
    let Some(last) = runs.last() else {
        return (None, false);
    };
    // The run under way ends a trim (at most a quarter second) before the last sample.
    let slack = ((0.25 + plan.detection.window_s / 4.0) * rate) as usize + 2;
    let from_start = runs.len() == 1 && samples[last.start].t_s - samples[0].t_s < 1.0;
    if last.end + slack < samples.len() {
        return (None, false);
    }
    let held_s = duration_s(samples, last.start, last.end, rate);
    let counted = dots
        .last()
        .is_some_and(|d| d.start_s >= samples[last.start].t_s);
    let earlier = if counted {
        &dots[..dots.len() - 1]
    } else {
        dots
    };
    let hold = HoldNow {
        held_s,
        counted,
        same_as: seen_before(earlier, &last.accel.mean.normalize()).map(|i| i + 1),
    };
    (Some(hold), from_start)
}

fn clips(samples: &[Sample]) -> Vec<Clip> {
    clip_runs(samples)
        .into_iter()
        .map(|r| Clip {
            axis: r.axis,
            t_s: samples[r.start].t_s - samples[0].t_s,
            samples: r.end - r.start,
        })
        .collect()
}

/// The live state of a free capture of `plan` from `samples` (`None` for a plan that is not
/// free, or too few samples to tell the rate), the magnetometer's included.
pub fn analyse(samples: &Samples, plan: &Plan) -> Option<Live> {
    let mut live = analyse_motion(samples, plan)?;
    live.mag = crate::gui::state::free_mag::live(samples, plan);
    Some(live)
}

/// [`analyse`] without the magnetometer.
fn analyse_motion(samples: &[Sample], plan: &Plan) -> Option<Live> {
    let free = plan.free.as_deref()?;
    let rate = rate_from_time(samples)?;
    let windows = dots(samples, rate, free, plan);
    let found = still_windows(samples, rate, free, &plan.detection);
    let st = status(&found, plan.gravity());
    let (hold, still_since_start) = hold_now(samples, rate, plan, free, &windows);
    // The detector trims at most a quarter second off the start of a run.
    let start_held_s = windows
        .first()
        .filter(|w| w.start_s - samples[0].t_s < 0.5)
        .map_or(0.0, |w| w.held_s);
    let n = ((NOW_S * rate) as usize).clamp(1, samples.len());
    let tail = &samples[samples.len() - n..];
    let mean = tail.iter().map(|s| s.accel).sum::<Vector3<f64>>() / n as f64;
    Some(Live {
        samples: samples.len(),
        duration_s: duration_s(samples, 0, samples.len(), rate),
        windows,
        status: st,
        hold,
        still_since_start,
        start_held_s,
        clips: clips(samples),
        now: mean.try_normalize(1e-9),
        mag: None,
    })
}

enum Message {
    Samples(Samples),
    /// A new capture on this plan: the samples are cleared too.
    Reset(Box<Plan>),
    /// Analyse everything sent now, whatever the time since the last answer, then say so.
    Sync(Sender<()>),
}

/// The worker's latest answer, taken by the page: only the newest matters.
type Slot = Arc<Mutex<Option<Live>>>;

/// The worker's handle: feed it samples, read its latest [`Live`].
pub struct FreeWorker {
    tx: Sender<Message>,
    answer: Slot,
}

impl FreeWorker {
    /// Start the worker on `plan`.
    pub fn spawn(plan: &Plan) -> std::io::Result<FreeWorker> {
        // Unbounded: a sample batch must never be dropped (the copy would have holes).
        let (tx, rx) = crossbeam_channel::unbounded();
        let answer: Slot = Arc::default();
        let (plan, slot) = (plan.clone(), answer.clone());
        std::thread::Builder::new()
            .name("free capture".into())
            .spawn(move || run(plan, rx, slot))?;
        Ok(FreeWorker { tx, answer })
    }

    /// New samples of the capture.
    pub fn samples(&self, new: Samples) {
        if !new.is_empty() {
            // The worker only ends when this handle drops: a send cannot fail before.
            let _ = self.tx.send(Message::Samples(new));
        }
    }

    /// A new capture on `plan`.
    pub fn reset(&self, plan: &Plan) {
        let _ = self.tx.send(Message::Reset(Box::new(plan.clone())));
    }

    /// Wait until the worker has analysed everything sent so far (at most `limit`; false when it
    /// did not answer in time): the UI tests step frames with it.
    pub fn sync(&self, limit: Duration) -> bool {
        let (ack, done) = crossbeam_channel::bounded(1);
        let _ = self.tx.send(Message::Sync(ack));
        done.recv_timeout(limit).is_ok()
    }

    /// The newest answer since the last call, if any.
    pub fn latest(&self) -> Option<Live> {
        self.answer.lock().ok().and_then(|mut a| a.take())
    }
}

fn run(mut plan: Plan, rx: Receiver<Message>, slot: Slot) {
    let mut samples = Samples::new();
    let mut changed = false;
    let mut last = Instant::now();
    // The magnetometer's last answer and when it was made.
    let mut mag: Option<(Instant, Option<crate::gui::state::free_mag::MagLive>)> = None;
    loop {
        let mut sync = None;
        match rx.recv_timeout(PERIOD) {
            Ok(Message::Samples(mut s)) => {
                samples.append(&mut s);
                changed = true;
            }
            Ok(Message::Reset(p)) => {
                plan = *p;
                samples.clear();
                mag = None;
                // An answer about the capture before is no news.
                if let Ok(mut a) = slot.lock() {
                    *a = None;
                }
                changed = true;
            }
            Ok(Message::Sync(ack)) => sync = Some(ack),
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => return,
        }
        if changed && (last.elapsed() >= PERIOD || sync.is_some()) {
            last = Instant::now();
            changed = false;
            if let Some(mut live) = analyse_motion(&samples, &plan) {
                if sync.is_some() || mag.as_ref().is_none_or(|(t, _)| t.elapsed() >= MAG_PERIOD) {
                    mag = Some((
                        Instant::now(),
                        crate::gui::state::free_mag::live(&samples, &plan),
                    ));
                }
                live.mag = mag.as_ref().and_then(|(_, m)| m.clone());
                // An answer the page has not read yet is stale: replaced.
                if let Ok(mut a) = slot.lock() {
                    *a = Some(live);
                }
            }
        }
        if let Some(ack) = sync {
            let _ = ack.send(());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::free::sim::{simulate_free, FreeSim};
    use crate::calib::sim::Truth;

    fn plan(sim: &FreeSim) -> Plan {
        let mut plan = Plan::free();
        plan.free = Some(Box::new(sim.plan()));
        plan
    }

    #[test]
    fn a_session_cut_short_shows_its_windows_and_the_hold_under_way() {
        let sim = FreeSim {
            poses: 14,
            ..FreeSim::default()
        };
        let s = simulate_free(&sim, Truth::random(4), 4);
        let plan = plan(&sim);
        // Cut in the middle of the sixth orientation's hold, 1.2 s into it.
        let (start, _) = s.holds[6];
        let cut = start + 120;
        let live = analyse(&s.samples.range(0..cut), &plan).unwrap();
        assert_eq!(live.windows.len(), 6, "{:?}", live.windows);
        assert_eq!(live.status.windows, 6);
        let hold = live.hold.expect("still now");
        assert!(
            hold.held_s > 0.3 && hold.held_s < 1.2,
            "{hold:?} (a quarter second trimmed at each end at most)"
        );
        assert!(!hold.counted && !live.still_since_start);
        assert!(live.clips.is_empty());
        // In the middle of a move: no hold.
        let (_, end) = s.holds[6];
        let moving = analyse(&s.samples.range(0..end + 100), &plan).unwrap();
        assert!(moving.hold.is_none(), "{:?}", moving.hold);
        // The still start alone.
        let first = analyse(&s.samples.range(0..500), &plan).unwrap();
        assert!(first.still_since_start && first.hold.is_some());
        // Its whole still start, less the trims.
        let held = live.start_held_s;
        assert!((held - sim.init_s).abs() < 0.6, "{held}");
    }

    #[test]
    fn a_clipped_flip_is_named_by_its_channel() {
        let mut sim = FreeSim {
            poses: 12,
            fast_move: Some(3),
            ..FreeSim::default()
        };
        sim.config.gyro.full_scale = 250f64.to_radians();
        let s = simulate_free(&sim, Truth::random(5), 5);
        let live = analyse(&s.samples, &plan(&sim)).unwrap();
        assert!(!live.clips.is_empty());
        // The flip is the move into the fourth orientation: after hold 3, before hold 4.
        let at = |i: usize| s.samples[i].t_s - s.samples[0].t_s;
        let (t0, t1) = (at(s.holds[3].1), at(s.holds[4].0));
        for c in &live.clips {
            assert!(c.t_s >= t0 && c.t_s <= t1, "{c:?} outside {t0}–{t1}");
        }
    }
}
