//! The handedness check on real hand-held sessions: each gyroscope axis as wired agrees with the
//! accelerometer over every move, and one axis mirrored in the data is named.

use memscal::calib::core::samples::Sample;
use memscal::calib::estimate::handedness::{check, Window, MIN_DECIDING_MOVES};
use nalgebra::Vector3;

const DATA: &str = "../shared/data";

/// imu_tk's Xsens session in SI units from its nominal sensitivities (README of the data).
fn imu_tk() -> Vec<Sample> {
    let read = |name: &str| -> Vec<[f64; 4]> {
        std::fs::read_to_string(format!("{DATA}/imu_tk/{name}"))
            .unwrap()
            .lines()
            .filter_map(|l| {
                let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
                (v.len() == 4).then(|| [v[0], v[1], v[2], v[3]])
            })
            .collect()
    };
    let (acc, gyr) = (read("xsens_acc.mat"), read("xsens_gyro.mat"));
    let si = |r: &[f64; 4], per: [f64; 3]| Vector3::from_fn(|k, _| (r[k + 1] - 32768.0) / per[k]);
    acc.iter()
        .zip(&gyr)
        .map(|(a, g)| Sample {
            t_s: a[0],
            accel: si(a, [415.0, 413.0, 415.0]),
            gyro: si(g, [4778.0, 4758.0, 4766.0]),
        })
        .collect()
}

/// Still windows found independently of memscal's detector: at least a second in which the
/// gyro, less its median over the first 40 s (the unit lies still there), stays under
/// 0.03 rad/s (1.7 °/s) within a quarter second either side.
fn still_windows(samples: &[Sample], rate_hz: f64) -> Vec<Window> {
    let half = (0.25 * rate_hz) as usize;
    let first = &samples[..(40.0 * rate_hz) as usize];
    let bias = Vector3::from_fn(|k, _| {
        let mut v: Vec<f64> = first.iter().map(|s| s.gyro[k]).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    });
    let quiet: Vec<bool> = (0..samples.len())
        .map(|i| {
            let lo = i.saturating_sub(half);
            let hi = (i + half).min(samples.len());
            samples[lo..hi]
                .iter()
                .all(|s| (s.gyro - bias).norm() < 0.03)
        })
        .collect();
    let mut out = Vec::new();
    let mut start = None;
    for (i, &q) in quiet.iter().chain([false].iter()).enumerate() {
        match (q, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                if (i - s) as f64 >= rate_hz {
                    out.push(Window {
                        start: s,
                        end: i,
                        still: true,
                    });
                }
                start = None;
            }
            _ => {}
        }
    }
    out
}

fn median_error(h: &memscal::calib::estimate::handedness::Handedness) -> f64 {
    let mut e: Vec<f64> = h.moves.iter().map(|m| m.error_deg).collect();
    e.sort_by(f64::total_cmp);
    e[e.len() / 2]
}

fn mirrored(samples: &[Sample], axis: usize) -> Vec<Sample> {
    samples
        .iter()
        .map(|s| {
            let mut s = *s;
            s.gyro[axis] = -s.gyro[axis];
            s
        })
        .collect()
}

#[test]
fn imu_tk_session_as_wired_agrees_and_a_mirrored_axis_is_named() {
    let samples = imu_tk();
    let windows = still_windows(&samples, 100.0);
    assert!(windows.len() >= 25, "{} still windows", windows.len());
    let h = check(&samples, &windows, 100.0);
    assert!(h.moves.len() >= 20, "{} moves", h.moves.len());
    assert!(h.reversed().is_empty(), "{:?}", h.votes);
    // With nominal sensitivities only (raw counts, no calibration) a move is predicted to about
    // 12° (median); a mirrored axis makes it several times worse.
    let wired = median_error(&h);
    assert!(wired < 15.0, "median move error {wired:.1}°");
    for k in 0..3 {
        let h = check(&mirrored(&samples, k), &windows, 100.0);
        assert!(
            median_error(&h) > 3.0 * wired,
            "axis {k}: {:.1}°",
            median_error(&h)
        );
        let r = h.reversed();
        assert_eq!(r.len(), 1, "axis {k}: {:?}", h.votes);
        assert_eq!(r[0].axis, ['x', 'y', 'z'][k]);
        assert!(r[0].of >= 5, "{:?}", r[0]);
    }
}

/// imucal's example session, its six poses from its own section list (102.4 Hz).
#[test]
fn imucal_session_poses_agree_and_a_mirrored_axis_is_named() {
    let text =
        std::fs::read_to_string(format!("{DATA}/imucal/example_ferraris_session.csv")).unwrap();
    let samples: Vec<Sample> = text
        .lines()
        .skip(1)
        .enumerate()
        .map(|(i, l)| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            Sample {
                t_s: i as f64 / 102.4,
                accel: Vector3::new(v[4], v[5], v[6]),
                gyro: Vector3::new(v[1], v[2], v[3]).map(f64::to_radians),
            }
        })
        .collect();
    let list: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(format!("{DATA}/imucal/example_ferraris_session_list.json"))
            .unwrap(),
    )
    .unwrap();
    let windows: Vec<Window> = ["x_p", "x_a", "y_p", "y_a", "z_p", "z_a"]
        .iter()
        .map(|k| Window {
            start: list[k]["start"].as_u64().unwrap() as usize,
            end: list[k]["end"].as_u64().unwrap() as usize,
            still: true,
        })
        .collect();
    let h = check(&samples, &windows, 102.4);
    assert_eq!(h.moves.len(), 5, "{:#?}", h.moves);
    assert!(h.reversed().is_empty(), "{:?}", h.votes);
    // x_p→x_a, y_p→y_a and z_p→z_a are half turns, which every sign predicts alike; the two
    // quarter turns between them decide one axis each, too few for a verdict on either.
    let decided: usize = h.votes.iter().map(|v| v.of).sum();
    assert!(decided >= 2, "{:?}", h.votes);
    for k in 0..3 {
        let h2 = check(&mirrored(&samples, k), &windows, 102.4);
        let named: Vec<char> = h2.reversed().iter().map(|r| r.axis).collect();
        // One move is no verdict: an axis is named only where two moves decide it.
        if h.votes[k].of >= MIN_DECIDING_MOVES {
            assert_eq!(named, [['x', 'y', 'z'][k]], "axis {k}: {:?}", h2.votes);
        } else {
            assert!(
                named.is_empty(),
                "axis {k} is decided by {} move(s): {:?}",
                h.votes[k].of,
                h2.votes
            );
        }
    }
}

/// A unit whose gyroscope x is wired reversed (the recording's gx negated): before the check,
/// the rate steps labelled it by its own sign and it fitted with k_x ≈ +1.
#[test]
fn fit_refuses_a_reversed_gyro_axis_naming_it() {
    use crate::bin::{memscal, p, text};
    let dir = tempfile::tempdir().unwrap();
    let (rec, flipped, cal) = (
        p(&dir, "rec.csv"),
        p(&dir, "flipped.csv"),
        p(&dir, "cal.json"),
    );
    let o = memscal(&[
        "simulate",
        "--plan",
        "quick",
        "--tilt-deg",
        "1",
        "--out",
        &rec,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = memscal(&["fit", &rec, "--plan", "quick", "--out", &cal]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("x as wired"), "{}", text(&o));
    let body: String = std::fs::read_to_string(&rec)
        .unwrap()
        .lines()
        .enumerate()
        .map(|(i, l)| {
            let mut f: Vec<String> = l.split(',').map(str::to_string).collect();
            if i > 0 {
                f[4] = format!("{}", -f[4].parse::<f64>().unwrap());
            }
            f.join(",") + "\n"
        })
        .collect();
    std::fs::write(&flipped, body).unwrap();
    std::fs::remove_file(&cal).unwrap();
    let o = memscal(&["fit", &flipped, "--plan", "quick", "--out", &cal]);
    let said = text(&o);
    assert_eq!(o.status.code(), Some(2), "{said}");
    assert!(said.contains("gyroscope x reads reversed"), "{said}");
    assert!(!said.contains("gyroscope y reads reversed"), "{said}");
    assert!(!std::path::Path::new(&cal).exists());
}

/// imucal's pre-cut session was turned counter-clockwise; with imucal's default −360° every
/// turn reads the other way, and the refusal says what to change.
#[test]
fn turns_made_the_other_way_are_named_with_the_fix() {
    use crate::bin::{memscal, p, text};
    let dir = tempfile::tempdir().unwrap();
    let out = p(&dir, "cal.json");
    let session = format!("{DATA}/imucal/annotated_session.csv");
    let o = memscal(&[
        "fit",
        &session,
        "--format",
        "imucal",
        "--rate-hz",
        "204.8",
        "--segments",
        "parts",
        "--accel-unit",
        "counts:2048",
        "--gyro-unit",
        "counts:16.4",
        "--gravity",
        "9.81",
        "--out",
        &out,
    ]);
    let said = text(&o);
    assert_eq!(o.status.code(), Some(2), "{said}");
    for axis in ["+x", "+y", "+z"] {
        let line = said
            .lines()
            .find(|l| l.contains(&format!("(rate {axis} -")) && l.contains("reads +"))
            .unwrap_or("");
        assert!(
            line.contains("turned the other way") && line.contains("--turn-deg 360"),
            "{said}"
        );
    }
}
