//! Segment annotations as JSON, instead of automatic detection.
//!
//! ```json
//! {"segments": [
//!   {"kind": "pose", "pose": "+x", "start": 1200, "end": 5200},
//!   {"kind": "rate", "mounting": "+z", "rate_dps": -100, "start_s": 61.5, "end_s": 71.0}
//! ]}
//! ```
//! `start`/`end` are sample indices (end exclusive); `start_s`/`end_s` are times on the
//! recording's time axis. A bare array of segments is accepted too.

use crate::calib::core::samples::Sample;
use crate::calib::core::text::{clip, quote_str};
use crate::calib::plan::segments::{Segment, SegmentKind};
use crate::io::limits::strip_bom;
use serde::{Deserialize, Serialize};

const KEYS: [&str; 8] = [
    "kind", "pose", "mounting", "rate_dps", "start", "end", "start_s", "end_s",
];

#[derive(Debug, Serialize, Deserialize)]
struct Entry {
    #[serde(flatten)]
    kind: SegmentKind,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    start: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    end: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    start_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    end_s: Option<f64>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(untagged)]
enum File {
    Wrapped { segments: Vec<serde_json::Value> },
    Bare(Vec<serde_json::Value>),
}

/// Why a segments file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum SegFileError {
    /// Not JSON, or neither `{"segments": [...]}` nor a bare list (serde_json's words, clipped).
    #[error("segments file: {0}")]
    Json(String),
    /// An entry that is not a segment of this recording.
    #[error("segments file, entry {index}: {why}")]
    Entry {
        /// The entry's place in the list, 1-based.
        index: usize,
        /// What is wrong with it: an unknown key, a missing bound, samples outside the
        /// recording, or serde_json's words.
        why: String,
    },
    /// Two entries share samples: those samples would count twice (and shrink the 1σ).
    #[error("segments file: entries {} and {} overlap (samples {}..{} {} and {}..{} {}): each sample may be used once", .first.0, .second.0, .first.1.start, .first.1.end, .first.1.kind.label(), .second.1.start, .second.1.end, .second.1.kind.label())]
    Overlap {
        /// The earlier entry (1-based) and its segment.
        first: (usize, Segment),
        /// The entry overlapping it.
        second: (usize, Segment),
    },
}

/// The first two segments that share a sample, as `(index, segment)` with 0-based indices into
/// `segments`, or `None` when they are disjoint.
pub fn first_overlap(segments: &[Segment]) -> Option<((usize, Segment), (usize, Segment))> {
    let mut order: Vec<usize> = (0..segments.len()).collect();
    order.sort_by_key(|&k| (segments[k].start, segments[k].end));
    let mut reach: Option<usize> = None; // the entry reaching furthest so far
    for &k in &order {
        if let Some(r) = reach {
            if segments[k].start < segments[r].end {
                let (a, b) = if r < k { (r, k) } else { (k, r) };
                return Some(((a, segments[a]), (b, segments[b])));
            }
        }
        if reach.is_none_or(|r| segments[k].end > segments[r].end) {
            reach = Some(k);
        }
    }
    None
}

/// First sample at or after `t`.
fn index_at(samples: &[Sample], t: f64) -> usize {
    samples.partition_point(|s| s.t_s < t)
}

/// Segments from a file's text, each inside the recording, no two sharing a sample.
pub fn parse(text: &str, samples: &[Sample]) -> Result<Vec<Segment>, SegFileError> {
    let segments = parse_entries(strip_bom(text), samples)?;
    match first_overlap(&segments) {
        Some(((a, sa), (b, sb))) => Err(SegFileError::Overlap {
            first: (a + 1, sa),
            second: (b + 1, sb),
        }),
        None => Ok(segments),
    }
}

fn parse_entries(text: &str, samples: &[Sample]) -> Result<Vec<Segment>, SegFileError> {
    let file: File =
        serde_json::from_str(text).map_err(|e| SegFileError::Json(clip(&e.to_string())))?;
    let values = match file {
        File::Wrapped { segments } | File::Bare(segments) => segments,
    };
    values
        .into_iter()
        .enumerate()
        .map(|(k, v)| {
            let index = k + 1;
            // serde cannot deny unknown fields next to a flattened enum: check by hand, so a
            // misspelt "end_sec" is an error rather than a silently missing bound.
            if let Some(key) = v
                .as_object()
                .and_then(|o| o.keys().find(|k| !KEYS.contains(&k.as_str())))
            {
                return Err(SegFileError::Entry {
                    index,
                    why: format!("unknown key {} (keys: {})", quote_str(key), KEYS.join(", ")),
                });
            }
            let e: Entry = serde_json::from_value(v).map_err(|e| SegFileError::Entry {
                index,
                why: clip(&e.to_string()),
            })?;
            let start = e.start.or(e.start_s.map(|t| index_at(samples, t)));
            let end = e.end.or(e.end_s.map(|t| index_at(samples, t)));
            let (Some(start), Some(end)) = (start, end) else {
                return Err(SegFileError::Entry {
                    index,
                    why: "needs start and end (samples) or start_s and end_s (seconds)".into(),
                });
            };
            if start >= end || end > samples.len() {
                return Err(SegFileError::Entry {
                    index,
                    why: format!(
                        "samples {start}..{end} do not lie in the recording's {} samples",
                        samples.len()
                    ),
                });
            }
            Ok(Segment {
                kind: e.kind,
                start,
                end,
            })
        })
        .collect()
}

/// The segments as a file `parse` reads back, with times for a reader's benefit.
pub fn to_json(segments: &[Segment], samples: &[Sample]) -> String {
    let entries: Vec<Entry> = segments
        .iter()
        .map(|s| Entry {
            kind: s.kind,
            start: Some(s.start),
            end: Some(s.end),
            start_s: samples.get(s.start).map(|x| x.t_s),
            end_s: samples.get(s.end.saturating_sub(1)).map(|x| x.t_s),
        })
        .collect();
    let entries: Vec<serde_json::Value> = entries
        .iter()
        .filter_map(|e| serde_json::to_value(e).ok())
        .collect();
    serde_json::to_string_pretty(&File::Wrapped { segments: entries }).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn samples(n: usize) -> Vec<Sample> {
        (0..n)
            .map(|i| Sample {
                t_s: i as f64 * 0.01,
                accel: Vector3::zeros(),
                gyro: Vector3::zeros(),
            })
            .collect()
    }

    #[test]
    fn reads_indices_and_times() {
        let s = samples(1000);
        let text = r#"{"segments":[{"kind":"pose","pose":"-y","start":10,"end":20},
                      {"kind":"rate","mounting":"+z","rate_dps":-50,"start_s":1.0,"end_s":2.0}]}"#;
        let segs = parse(text, &s).unwrap();
        assert_eq!(segs[0].start, 10);
        assert_eq!((segs[1].start, segs[1].end), (100, 200));
        assert_eq!(parse(&to_json(&segs, &s), &s).unwrap(), segs);
    }

    #[test]
    fn errors_name_the_entry() {
        let s = samples(100);
        let err = parse(r#"[{"kind":"pose","pose":"+x","start":10,"end":500}]"#, &s).unwrap_err();
        assert!(
            err.to_string().contains("entry 1") && err.to_string().contains("100 samples"),
            "{err}"
        );
        let err = parse(r#"[{"kind":"pose","pose":"+x","start":1,"end":5},{"kind":"pose","pose":"up","start":1,"end":5}]"#, &s).unwrap_err();
        assert!(err.to_string().contains("entry 2"), "{err}");
    }

    #[test]
    fn the_same_segment_twice_is_refused_naming_both() {
        let s = samples(1000);
        let one = r#"{"kind":"pose","pose":"+x","start":10,"end":20}"#;
        let other = r#"{"kind":"pose","pose":"-x","start":30,"end":40}"#;
        let err = parse(&format!("[{one},{other},{one}]"), &s)
            .unwrap_err()
            .to_string();
        assert!(err.contains("entries 1 and 3 overlap"), "{err}");
        let near = r#"{"kind":"pose","pose":"-x","start":20,"end":30}"#;
        assert_eq!(parse(&format!("[{one},{near}]"), &s).unwrap().len(), 2);
    }
}
