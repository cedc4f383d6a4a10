//! Following a live capture: which planned poses and rate steps are held now, captured, or
//! rejected and why. Pure: samples in, events out; the headless `calibrate` and the wizard both
//! use it.

use crate::calib::core::samples::{rate_from_time, Sample};
use crate::calib::plan::detect::{detect, OpenHold, Unusable};
use crate::calib::plan::segments::{Segment, SegmentKind};
use crate::calib::plan::Plan;
use std::collections::BTreeSet;

/// What [`Tracker::update`] reports about a live capture: a hold's progress, a capture, a
/// rejection, a hold that cannot be used, or a kind held a second time.
#[derive(Clone, Debug, PartialEq)]
pub enum ProgressEvent {
    /// A planned pose or step is being held; `fraction` of its hold so far.
    Holding {
        /// The pose or rate step held.
        kind: SegmentKind,
        /// Share of the planned hold held so far, 0 … 1.
        fraction: f64,
        /// Time still to hold, s.
        left_s: f64,
    },
    /// A planned pose or step held long enough: it is in [`Tracker::captured`] now.
    Captured {
        /// What was captured.
        kind: SegmentKind,
        /// How long it was held, s.
        held_s: f64,
        /// Whether this kind was captured before (both captures are kept).
        again: bool,
    },
    /// A steady interval that ended without being usable (reported once).
    Rejected {
        /// Why it is not used.
        reason: Unusable,
    },
    /// Steady, but not in a way the plan asks for (tilted, a rate not planned, …).
    NotUsable {
        /// Why it cannot be used.
        reason: Unusable,
    },
    /// A pose or step already captured is held again; with [`Tracker::ask_again`] it is not
    /// captured a second time unless [`Tracker::allow_again`] says so.
    HeldAgain {
        /// The kind held again.
        kind: SegmentKind,
    },
}

impl std::fmt::Display for ProgressEvent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ProgressEvent::Holding {
                kind,
                fraction,
                left_s,
            } => {
                write!(
                    f,
                    "{} detected, holding {:.0} % ({left_s:.0} s left)",
                    kind.label(),
                    fraction * 100.0
                )
            }
            ProgressEvent::Captured {
                kind,
                held_s,
                again,
            } => {
                write!(
                    f,
                    "{} captured ({held_s:.1} s){}",
                    kind.label(),
                    if *again {
                        ", held again: both are kept"
                    } else {
                        ""
                    }
                )
            }
            ProgressEvent::Rejected { reason } => write!(f, "rejected: {reason}"),
            ProgressEvent::NotUsable { reason } => write!(f, "not usable: {reason}"),
            ProgressEvent::HeldAgain { kind } => {
                write!(
                    f,
                    "{} is held again, and it is captured already",
                    kind.label()
                )
            }
        }
    }
}

/// How much of a run that has nothing more to give is still looked at, s
/// ([`Tracker::update`]).
const LOOKED_AT_S: f64 = 20.0;

/// Follows a live capture against a plan: fed the growing recording ([`Tracker::update`]), it
/// reports holds, captures and rejections; what it captured is the fit's segments.
#[derive(Clone, Debug)]
pub struct Tracker {
    plan: Plan,
    /// The segments captured so far, in capture order, as sample indices into the whole capture.
    pub captured: Vec<Segment>,
    scan_from: usize,
    reported: BTreeSet<usize>,
    last_holding: Option<(usize, u32)>,
    /// A hold was captured (or a run found unusable) while still under way, and looked at
    /// from this sample on: the still run that goes on from there is the same one, not a
    /// second one.
    continuation: Option<usize>,
    /// The detector's stillness limits at the last update: variance summed over the axes,
    /// accelerometer (m/s²)² and gyroscope (rad/s)² (for a meter against them).
    pub thresholds: Option<(f64, f64)>,
    /// Ask before capturing a kind a second time (the wizard); otherwise both are kept (the
    /// headless capture, which cannot ask).
    pub ask_again: bool,
    /// Kinds the operator agreed to capture again, until they are.
    allowed_again: Vec<SegmentKind>,
}

impl Tracker {
    /// A tracker of `plan` with nothing captured and [`Tracker::ask_again`] off.
    pub fn new(plan: &Plan) -> Tracker {
        Tracker {
            plan: plan.clone(),
            captured: Vec::new(),
            scan_from: 0,
            reported: BTreeSet::new(),
            last_holding: None,
            continuation: None,
            thresholds: None,
            ask_again: false,
            allowed_again: Vec::new(),
        }
    }

    /// The operator agreed that `kind`, captured already, is captured once more.
    pub fn allow_again(&mut self, kind: SegmentKind) {
        if !self.allowed_again.contains(&kind) {
            self.allowed_again.push(kind);
        }
    }

    /// Whether a hold of `kind` must wait for the operator's word before it is captured.
    fn waits_for_word(&self, kind: SegmentKind) -> bool {
        self.ask_again
            && self.captured.iter().any(|c| c.kind == kind)
            && !self.allowed_again.contains(&kind)
    }

    /// Record a capture of `kind`, returning whether it was captured before.
    fn record(&mut self, seg: Segment) -> bool {
        let again = self.captured.iter().any(|c| c.kind == seg.kind);
        self.allowed_again.retain(|k| *k != seg.kind);
        self.captured.push(seg);
        again
    }

    /// Everything the plan asks for, as segment kinds.
    pub fn planned(&self) -> Vec<SegmentKind> {
        crate::calib::plan::segments::planned(&self.plan)
    }

    /// What the plan asks for and is not captured yet, in plan order.
    pub fn missing(&self) -> Vec<SegmentKind> {
        self.planned()
            .into_iter()
            .filter(|k| !self.captured.iter().any(|s| s.kind == *k))
            .collect()
    }

    /// The data stopped (a port lost): a hold under way is broken and must start again; what
    /// was captured stays. Returns the hold that was under way, if any.
    pub fn interrupt(&mut self, samples_so_far: usize) -> Option<String> {
        let broken = self
            .last_holding
            .take()
            .map(|_| "the hold under way".to_string());
        self.scan_from = samples_so_far;
        self.continuation = None;
        broken
    }

    /// The first sample [`Tracker::update`] still looks at: a capture that keeps its samples
    /// elsewhere (a recording) may drop those before it ([`Tracker::forget`]).
    pub fn needed_from(&self) -> usize {
        self.scan_from
    }

    /// The capture dropped its first `n` samples (at most [`Tracker::needed_from`]): every
    /// index the tracker holds moves down by `n`, so [`Tracker::update`] is then given the
    /// shortened capture. [`Tracker::captured`] moves too (indices of dropped samples become
    /// 0): a caller that forgets keeps its own copy of the segments first.
    pub fn forget(&mut self, n: usize) {
        let n = n.min(self.scan_from);
        self.scan_from -= n;
        self.continuation = self.continuation.map(|c| c.saturating_sub(n));
        self.reported = self
            .reported
            .iter()
            .filter(|&&r| r >= n)
            .map(|r| r - n)
            .collect();
        self.last_holding = self.last_holding.map(|(s, b)| (s.saturating_sub(n), b));
        for c in &mut self.captured {
            c.start = c.start.saturating_sub(n);
            c.end = c.end.saturating_sub(n);
        }
    }

    /// Whether every planned pose and rate step is captured.
    pub fn complete(&self) -> bool {
        self.missing().is_empty()
    }

    /// Look at what arrived since the last capture. `samples` is the whole capture so far.
    pub fn update(&mut self, samples: &[Sample]) -> Vec<ProgressEvent> {
        let mut events = Vec::new();
        let window = &samples[self.scan_from.min(samples.len())..];
        let Some(rate) = rate_from_time(window).filter(|_| window.len() > 16) else {
            return events;
        };
        let det = detect(window, rate, &self.plan);
        self.thresholds = Some((det.accel_threshold, det.gyro_threshold));
        let d = &self.plan.detection;
        // A run ending this close to the newest sample may still be growing.
        let guard = ((d.trim_s + d.window_s) * rate).ceil() as usize + 1;
        if window.len() <= guard {
            // Too little since the last capture to tell a pause from a move.
            return events;
        }
        let settled = |end: usize| end + guard < window.len();
        let offset = self.scan_from;
        let mut next_scan = self.scan_from;
        // What starts at the very beginning of the window continues a hold already captured.
        let continuation = self.continuation;
        // A run that continues the captured hold starts right at the window's start (plus the
        // detector's trim); one that starts later began after a move or a new table rate.
        let trim = (d.trim_s * rate).round() as usize;
        let continues = |start: usize| continuation.is_some_and(|c| start + offset <= c + trim + 1);
        for seg in det.segments.iter().filter(|s| settled(s.end)) {
            if continues(seg.start) {
                next_scan = next_scan.max(seg.end + offset);
                continue;
            }
            let seg = Segment {
                start: seg.start + offset,
                end: seg.end + offset,
                ..*seg
            };
            next_scan = next_scan.max(seg.end);
            if self.waits_for_word(seg.kind) {
                if self.reported.insert(seg.start) {
                    events.push(ProgressEvent::HeldAgain { kind: seg.kind });
                }
                continue;
            }
            let held_s = samples[seg.end - 1].t_s - samples[seg.start].t_s;
            let again = self.record(seg);
            events.push(ProgressEvent::Captured {
                kind: seg.kind,
                held_s,
                again,
            });
        }
        for r in det.rejected.iter().filter(|r| settled(r.end)) {
            if !continues(r.start) && self.reported.insert(r.start + offset) {
                events.push(ProgressEvent::Rejected { reason: r.reason });
            }
            next_scan = next_scan.max(r.end + offset);
        }
        if let Some(open) = det.open.as_ref().filter(|o| !continues(o.start)) {
            if self.on_open(open, offset, samples.len(), &mut events) {
                return events;
            }
        }
        self.scan_from = next_scan;
        if let Some(open) = &det.open {
            self.look_at_the_end_only(open, continues(open.start), guard, rate, samples.len());
        }
        events
    }

    /// A still run that goes on after its capture, or a steady run the plan cannot use (said
    /// once), has nothing more to give until it ends: only its last stretch is looked at again,
    /// the run taken up as the same one ([`Tracker::continuation`]), so an hour's hold keeps a
    /// bounded window, not the hour ([`Tracker::needed_from`]).
    fn look_at_the_end_only(
        &mut self,
        open: &OpenHold,
        continued: bool,
        guard: usize,
        rate: f64,
        len: usize,
    ) {
        let tail = guard.max((LOOKED_AT_S * rate) as usize);
        if (continued || open.kind.is_err()) && open.held_s > 2.0 * LOOKED_AT_S {
            let from = len.saturating_sub(tail).max(self.scan_from);
            self.scan_from = from;
            self.continuation = Some(from);
        }
    }

    /// The run still under way at the end of the data (`len` samples so far, the window from
    /// `offset`): held again, held long enough (captured now, while the unit is still: true), its
    /// progress, or why it cannot be used.
    fn on_open(
        &mut self,
        open: &OpenHold,
        offset: usize,
        len: usize,
        events: &mut Vec<ProgressEvent>,
    ) -> bool {
        let start = open.start + offset;
        match &open.kind {
            Ok(kind) if self.waits_for_word(*kind) => {
                if self.reported.insert(start) {
                    events.push(ProgressEvent::HeldAgain { kind: *kind });
                }
            }
            Ok(kind) => {
                let hold = match kind {
                    SegmentKind::Pose { .. } => self.plan.accelerometer.hold_s,
                    SegmentKind::Rate { .. } => {
                        self.plan.gyroscope.as_ref().map_or(1.0, |g| g.hold_s)
                    }
                };
                if open.held_s >= hold {
                    // Held for the whole planned time: captured now, while the unit is
                    // still, so the operator can move on at once.
                    let seg = Segment {
                        kind: *kind,
                        start,
                        end: len,
                    };
                    let again = self.record(seg);
                    events.push(ProgressEvent::Captured {
                        kind: *kind,
                        held_s: open.held_s,
                        again,
                    });
                    self.scan_from = len;
                    self.continuation = Some(len);
                    return true;
                }
                let fraction = (open.held_s / hold).min(1.0);
                let bucket = (fraction * 10.0) as u32;
                if self.last_holding != Some((start, bucket)) {
                    self.last_holding = Some((start, bucket));
                    events.push(ProgressEvent::Holding {
                        kind: *kind,
                        fraction,
                        left_s: (hold - open.held_s).max(0.0),
                    });
                }
            }
            Err(reason) => {
                if open.held_s > 2.0 && self.reported.insert(start) {
                    events.push(ProgressEvent::NotUsable { reason: *reason });
                }
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::sim::{Command, SimConfig, SimImu, Truth};

    /// Feed a live unit's samples in chunks as the wizard would, moving it on command.
    #[test]
    fn a_full_hold_is_captured_while_still_and_only_once() {
        let plan = Plan::quick();
        let mut imu = SimImu::new(SimConfig::default(), Truth::random(3), 3);
        let mut t = Tracker::new(&plan);
        let mut samples = Vec::new();
        let mut events = Vec::new();
        imu.command(Command::Pose("+x".parse().unwrap()));
        // 60 s still in +x, in chunks of a quarter second.
        for _ in 0..(60 * 4) {
            samples.extend((0..50).map(|_| imu.next_sample().sample()));
            events.extend(t.update(&samples).into_iter().map(|e| e.to_string()));
        }
        let caps: Vec<&String> = events.iter().filter(|e| e.contains("captured")).collect();
        assert_eq!(caps.len(), 1, "{events:#?}");
        assert!(caps[0].starts_with("pose +x captured"));
        // Move on: the next pose is captured too, and +x is not taken again.
        imu.command(Command::Pose("-x".parse().unwrap()));
        for _ in 0..(30 * 4) {
            samples.extend((0..50).map(|_| imu.next_sample().sample()));
            events.extend(t.update(&samples).into_iter().map(|e| e.to_string()));
        }
        let caps: Vec<&String> = events.iter().filter(|e| e.contains("captured")).collect();
        assert_eq!(caps.len(), 2, "{events:#?}");
        assert!(caps[1].starts_with("pose -x captured"));
    }
}

#[cfg(test)]
mod interrupted {
    use super::*;
    use crate::calib::sim::{Command, SimConfig, SimImu, Truth};

    /// A hold cut by an unplug starts again from the data after it, not from before the gap.
    #[test]
    fn an_interrupted_hold_starts_again() {
        let plan = Plan::quick();
        let mut imu = SimImu::new(SimConfig::default(), Truth::random(5), 5);
        imu.command(Command::Pose("+y".parse().unwrap()));
        let mut t = Tracker::new(&plan);
        let mut samples: Vec<Sample> = Vec::new();
        // 15 s of a 20 s hold, then the port is lost for 30 s (the device keeps its clock).
        samples.extend((0..(18 * 200)).map(|_| imu.next_sample().sample()));
        t.update(&samples);
        assert!(t.interrupt(samples.len()).is_some());
        for _ in 0..(30 * 200) {
            imu.next_sample().sample();
        }
        // Back: 10 s more of the same pose is not enough on its own.
        samples.extend((0..(10 * 200)).map(|_| imu.next_sample().sample()));
        let ev = t.update(&samples);
        assert!(t.captured.is_empty(), "{ev:?}");
        samples.extend((0..(12 * 200)).map(|_| imu.next_sample().sample()));
        t.update(&samples);
        assert_eq!(t.captured.len(), 1);
        assert!(
            t.captured[0].start >= 18 * 200,
            "the capture lies after the gap"
        );
    }
}

#[cfg(test)]
mod rate_steps {
    use super::*;
    use crate::calib::sim::{Command, SimConfig, SimImu, Truth};

    /// The next rate is set as soon as the previous step is captured, as the wizard does.
    #[test]
    fn each_rate_step_is_captured_in_turn() {
        let plan = Plan::quick();
        let mut imu = SimImu::new(SimConfig::default(), Truth::random(4), 4);
        let mut t = Tracker::new(&plan);
        let mut samples = Vec::new();
        let mut log = Vec::new();
        imu.command(Command::Mount("+z".parse().unwrap()));
        for rate in [-300.0, -200.0, -100.0, -50.0, 50.0, 100.0] {
            imu.command(Command::Rate(rate));
            let kind = SegmentKind::Rate {
                mounting: "+z".parse().unwrap(),
                rate_dps: rate,
            };
            let mut got = false;
            for _ in 0..(60 * 4) {
                samples.extend((0..50).map(|_| imu.next_sample().sample()));
                for e in t.update(&samples) {
                    log.push(e.to_string());
                    if matches!(e, ProgressEvent::Captured { kind: k, .. } if k == kind) {
                        got = true;
                    }
                }
                if got {
                    break;
                }
            }
            assert!(got, "{rate}: {log:#?}");
        }
    }
}

#[cfg(test)]
mod live_fit {
    use super::*;
    use crate::calib::core::axis::SignedAxis;
    use crate::calib::estimate::fit::{fit, FitSettings};
    use crate::calib::sim::{Command, SimConfig, SimImu, Truth};

    #[test]
    fn poses_captured_live_fit_without_misfit() {
        let mut plan = Plan::quick();
        plan.gyroscope = None;
        let mut imu = SimImu::new(SimConfig::default(), Truth::random(1), 1);
        let mut t = Tracker::new(&plan);
        let mut samples = Vec::new();
        // As the wizard at 25× real time: 50 s at rest first, updates every 6.25 s of data.
        samples.extend((0..10_000).map(|_| imu.next_sample().sample()));
        t.update(&samples);
        for pose in SignedAxis::ALL {
            let kind = SegmentKind::Pose { pose };
            if t.captured.iter().any(|s| s.kind == kind) {
                continue;
            }
            imu.command(Command::Pose(pose));
            for _ in 0..(60 * 8) {
                samples.extend((0..1250).map(|_| imu.next_sample().sample()));
                t.update(&samples);
                if t.captured.iter().any(|s| s.kind == kind) {
                    break;
                }
            }
        }
        let report = fit(&samples, 200.0, &t.captured, &plan, &FitSettings::default()).unwrap();
        let segs: Vec<(usize, usize)> = t.captured.iter().map(|s| (s.start, s.end)).collect();
        assert!(
            report.accel.ls.misfit.amax() < 5.0,
            "misfit {:?}, segments {segs:?}, warnings {:?}",
            report.accel.ls.misfit,
            report.accel.warnings
        );
    }
}

#[cfg(test)]
mod held_again {
    use super::*;
    use crate::calib::sim::{Command, SimConfig, SimImu, Truth};

    fn hold(
        imu: &mut SimImu,
        t: &mut Tracker,
        samples: &mut Vec<Sample>,
        secs: usize,
    ) -> Vec<ProgressEvent> {
        let mut events = Vec::new();
        for _ in 0..(secs * 4) {
            samples.extend((0..50).map(|_| imu.next_sample().sample()));
            events.extend(t.update(samples));
        }
        events
    }

    /// Asked to, the tracker does not capture a finished pose a second time until allowed.
    #[test]
    fn a_pose_held_again_waits_for_the_word() {
        let plan = Plan::quick();
        let mut imu = SimImu::new(SimConfig::default(), Truth::random(6), 6);
        let mut t = Tracker::new(&plan);
        t.ask_again = true;
        let mut samples = Vec::new();
        let x: crate::calib::core::axis::SignedAxis = "+x".parse().unwrap();
        let kind = SegmentKind::Pose { pose: x };
        imu.command(Command::Pose(x));
        hold(&mut imu, &mut t, &mut samples, 40);
        imu.command(Command::Pose("-y".parse().unwrap()));
        hold(&mut imu, &mut t, &mut samples, 40);
        imu.command(Command::Pose(x));
        let ev = hold(&mut imu, &mut t, &mut samples, 60);
        let count = |t: &Tracker| t.captured.iter().filter(|c| c.kind == kind).count();
        assert_eq!(count(&t), 1, "{ev:?}");
        assert!(ev.contains(&ProgressEvent::HeldAgain { kind }), "{ev:?}");
        t.allow_again(kind);
        hold(&mut imu, &mut t, &mut samples, 5);
        assert_eq!(count(&t), 2);
    }
}

#[cfg(test)]
mod forgetting {
    use super::*;
    use crate::calib::sim::{Command, SimConfig, SimImu, Truth};

    /// A tracker that forgets what it no longer looks at sees the same holds at the same
    /// samples as one given the whole capture, while holding a bounded part of it.
    #[test]
    fn forgetting_the_samples_behind_changes_nothing_it_finds() {
        let plan = Plan::quick();
        let mut imu = SimImu::new(SimConfig::default(), Truth::random(6), 6);
        let (mut whole, mut short) = (Tracker::new(&plan), Tracker::new(&plan));
        let (mut all, mut kept): (Vec<Sample>, Vec<Sample>) = (Vec::new(), Vec::new());
        let (mut base, mut found, mut known) = (0usize, Vec::new(), 0usize);
        let (mut ev_whole, mut ev_short, mut most) = (Vec::new(), Vec::new(), 0usize);
        for (k, up) in ["+x", "-x", "+y", "-y", "+z"].iter().enumerate() {
            imu.command(Command::Pose(up.parse().unwrap()));
            // Each pose held for 25 s (its 20 s hold) or, for the third, 100 s.
            let secs = if k == 2 { 100 } else { 25 };
            for _ in 0..(secs * 4) {
                let chunk: Vec<Sample> = (0..50).map(|_| imu.next_sample().sample()).collect();
                all.extend_from_slice(&chunk);
                kept.extend_from_slice(&chunk);
                ev_whole.extend(whole.update(&all));
                ev_short.extend(short.update(&kept));
                for s in &short.captured[known..] {
                    found.push((s.kind, s.start + base, s.end + base));
                }
                known = short.captured.len();
                let drop = short.needed_from();
                kept.drain(..drop);
                short.forget(drop);
                base += drop;
                most = most.max(kept.len());
            }
        }
        let want: Vec<_> = whole
            .captured
            .iter()
            .map(|s| (s.kind, s.start, s.end))
            .collect();
        assert_eq!(found, want);
        assert_eq!(ev_short, ev_whole);
        assert!(want.len() >= 5, "{want:?}");
        // Never more than the longest hold and the move after it (125 s at 200 Hz), not the
        // whole capture (200 s).
        assert!(most <= 125 * 200, "kept {most} of {}", all.len());
    }
}
