//! Following a live capture: which planned poses and rate steps are held now, captured, or
//! rejected and why. Pure: samples in, events out; the headless `calibrate` and the wizard both
//! use it.

use super::detect::detect;
use super::plan::Plan;
use super::samples::{rate_from_time, Sample};
use super::segments::{Segment, SegmentKind};
use std::collections::BTreeSet;

#[derive(Clone, Debug, PartialEq)]
pub enum ProgressEvent {
    /// A planned pose or step is being held; `fraction` of its hold so far.
    Holding {
        kind: SegmentKind,
        fraction: f64,
        left_s: f64,
    },
    Captured {
        kind: SegmentKind,
        held_s: f64,
        again: bool,
    },
    Rejected {
        reason: String,
    },
    /// Steady, but not in a way the plan asks for (tilted, a rate not planned, …).
    NotUsable {
        reason: String,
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
        }
    }
}

#[derive(Clone, Debug)]
pub struct Tracker {
    plan: Plan,
    pub captured: Vec<Segment>,
    scan_from: usize,
    reported: BTreeSet<usize>,
    last_holding: Option<(usize, u32)>,
}

impl Tracker {
    pub fn new(plan: &Plan) -> Tracker {
        Tracker {
            plan: plan.clone(),
            captured: Vec::new(),
            scan_from: 0,
            reported: BTreeSet::new(),
            last_holding: None,
        }
    }

    /// Everything the plan asks for, as segment kinds.
    pub fn planned(&self) -> Vec<SegmentKind> {
        let mut out: Vec<SegmentKind> = self
            .plan
            .accelerometer
            .poses
            .iter()
            .map(|&pose| SegmentKind::Pose { pose })
            .collect();
        if let Some(g) = &self.plan.gyroscope {
            for &mounting in &g.mountings {
                out.extend(
                    g.rates_dps
                        .iter()
                        .map(|&rate_dps| SegmentKind::Rate { mounting, rate_dps }),
                );
            }
        }
        out
    }

    pub fn missing(&self) -> Vec<SegmentKind> {
        self.planned()
            .into_iter()
            .filter(|k| !self.captured.iter().any(|s| s.kind == *k))
            .collect()
    }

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
        let d = &self.plan.detection;
        // A run ending this close to the newest sample may still be growing.
        let guard = ((d.trim_s + d.window_s) * rate).ceil() as usize + 1;
        let settled = |end: usize| end + guard < window.len();
        let offset = self.scan_from;
        let mut next_scan = self.scan_from;
        for seg in det.segments.iter().filter(|s| settled(s.end)) {
            let seg = Segment {
                start: seg.start + offset,
                end: seg.end + offset,
                ..*seg
            };
            let again = self.captured.iter().any(|c| c.kind == seg.kind);
            let held_s = samples[seg.end - 1].t_s - samples[seg.start].t_s;
            self.captured.push(seg);
            events.push(ProgressEvent::Captured {
                kind: seg.kind,
                held_s,
                again,
            });
            next_scan = next_scan.max(seg.end);
        }
        for r in det.rejected.iter().filter(|r| settled(r.end)) {
            if self.reported.insert(r.start + offset) {
                events.push(ProgressEvent::Rejected {
                    reason: r.reason.clone(),
                });
            }
            next_scan = next_scan.max(r.end + offset);
        }
        if let Some(open) = &det.open {
            let start = open.start + offset;
            match &open.kind {
                Ok(kind) => {
                    let hold = match kind {
                        SegmentKind::Pose { .. } => self.plan.accelerometer.hold_s,
                        SegmentKind::Rate { .. } => {
                            self.plan.gyroscope.as_ref().map_or(1.0, |g| g.hold_s)
                        }
                    };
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
                        events.push(ProgressEvent::NotUsable {
                            reason: reason.clone(),
                        });
                    }
                }
            }
        }
        self.scan_from = next_scan;
        events
    }
}
