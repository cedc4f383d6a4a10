//! Tests of `calib::thermal` (apart, to keep each file under 1,000 lines).

use super::*;
use crate::calib::core::axis::SignedAxis;
use crate::calib::core::samples::{Mag, Reading, Samples};
use crate::calib::plan::segments::SegmentKind;
use nalgebra::{Matrix3, Vector3};

#[test]
fn orders_follow_the_plateau_count() {
    assert_eq!(
        Orders::determined(1),
        Orders {
            offset: 0,
            scale: 0,
            misalignment: 0
        }
    );
    assert_eq!(
        Orders::determined(2),
        Orders {
            offset: 1,
            scale: 1,
            misalignment: 0
        }
    );
    assert_eq!(
        Orders::determined(3),
        Orders {
            offset: 2,
            scale: 1,
            misalignment: 1
        }
    );
    assert_eq!(
        Orders::determined(5),
        Orders {
            offset: 3,
            scale: 1,
            misalignment: 1
        }
    );
}

#[test]
fn an_order_beyond_the_plateaus_is_refused_by_name() {
    let mut tp = ThermalPlan::new(vec![0.0, 50.0]);
    tp.offset_order = Some(3);
    let e = choose_orders(&tp, &[0.0, 50.0]).unwrap_err();
    assert_eq!(e.len(), 1);
    let text = e[0].to_string();
    assert!(
        text.contains("thermal.offset_order = 3") && text.contains("at most order 1"),
        "{text}"
    );
    assert!(text.contains("0 °C, 50 °C"), "{text}");
}

#[test]
fn plateaus_too_close_are_refused() {
    let tp = ThermalPlan::new(vec![20.0, 24.0]);
    let e = tp.validate().unwrap_err().to_string();
    assert!(
        e.contains("thermal.temperatures_c") && e.contains("20 and 24"),
        "{e}"
    );
    assert!(ThermalPlan::new(vec![-10.0, 10.0, 25.0, 40.0, 60.0])
        .validate()
        .is_ok());
    assert_eq!(ThermalPlan::new(vec![-10.0, 10.0, 40.0]).reference(), 10.0);
}

/// A simulated unit's true thermal model (correction form, reference 25 °C).
fn truth() -> ThermalTriad {
    ThermalTriad {
        orders: Orders::determined(5),
        full: true,
        t0: Matrix3::new(1.01, 0.002, -0.003, 0.001, 0.99, 0.004, -0.002, 0.003, 1.02),
        t1: Matrix3::new(1e-4, 2e-6, 0.0, -3e-6, -5e-5, 1e-6, 4e-6, 0.0, 8e-5),
        offset: [
            Vector3::new(0.1, -0.2, 0.05),
            Vector3::new(0.01, 0.003, -0.007),
            Vector3::new(1e-4, -2e-4, 5e-5),
            Vector3::new(3e-6, 1e-6, -4e-6),
        ],
        std_t0: Matrix3::zeros(),
        std_t1: Matrix3::zeros(),
        std_offset: [Vector3::zeros(); 4],
        misfit: Vector3::zeros(),
    }
}

/// The six poses' exact segment means of `truth` at each of the plateaus `dts` (°C from
/// the reference).
fn exact_obs(truth: &ThermalTriad, dts: &[f64]) -> Vec<ThermalObs> {
    let mut obs = Vec::new();
    for (p, &dt) in dts.iter().enumerate() {
        let cal = truth.at(dt);
        for pose in SignedAxis::ALL {
            let r = pose.unit() * 9.8;
            let u = cal.invert(&r).unwrap();
            obs.push(ThermalObs {
                kind: SegmentKind::Pose { pose },
                plateau: Some(p),
                n: 10,
                temp_c: 25.0 + dt,
                u,
                u_dt: u * dt,
                dt_pow: [1.0, dt, dt * dt, dt * dt * dt],
                scatter: Matrix3::identity() * 1e-6,
                reference: r,
                span_s: (0.0, 0.0),
            });
        }
    }
    obs
}

/// The orders the plateaus are said to determine are exactly those they do: against a
/// simulated unit whose offsets are polynomials of that order, the stated orders recover
/// it exactly, and an offset order one higher is not determined (the solve is singular) —
/// and is refused by name before any solve.
#[test]
fn the_stated_orders_are_what_the_plateaus_determine() {
    let all = [-35.0, -15.0, 0.0, 15.0, 35.0];
    for plateaus in 1..=4 {
        let dts = &all[..plateaus];
        let orders = Orders::determined(plateaus);
        let mut unit = truth();
        unit.orders = orders;
        for k in orders.offset + 1..4 {
            unit.offset[k] = Vector3::zeros();
        }
        if orders.scale == 0 {
            unit.t1 = Matrix3::zeros();
        } else if orders.misalignment == 0 {
            unit.t1 = Matrix3::from_diagonal(&unit.t1.diagonal());
        }
        let obs = exact_obs(&unit, dts);
        let m = fit_triad(&obs, Triad::Accelerometer, orders, true, None).unwrap();
        let err = (m.t0 - unit.t0).amax().max((m.t1 - unit.t1).amax());
        let off = (0..4)
            .map(|k| (m.offset[k] - unit.offset[k]).amax())
            .fold(0.0, f64::max);
        assert!(
            err < 1e-9 && off < 1e-8,
            "{plateaus} plateaus: {err:e} {off:e}"
        );
        let higher = Orders {
            offset: orders.offset + 1,
            ..orders
        };
        if higher.offset <= MAX_OFFSET_ORDER {
            let e = fit_triad(&obs, Triad::Accelerometer, higher, true, None).unwrap_err();
            assert!(
                matches!(e, ThermalError::Singular { .. }),
                "{plateaus}: {e}"
            );
        }
        let captured: Vec<f64> = dts.iter().map(|d| 25.0 + d).collect();
        let tp = ThermalPlan {
            offset_order: Some(higher.offset),
            ..ThermalPlan::new(captured.clone())
        };
        let refused = choose_orders(&tp, &captured).unwrap_err();
        assert!(
            matches!(refused[..], [ThermalError::OrderTooHigh { curve: Curve::Offset, asked, max, .. }] if asked == higher.offset && max == orders.offset),
            "{refused:?}"
        );
    }
}

/// A pose the unit was already lying in while the chamber settled: its ramp part goes to
/// the ramp windows, its plateau part to the plateau (not the whole pose to the ramp, which
/// left the plateau without it).
#[test]
fn a_pose_that_began_on_the_ramp_keeps_its_plateau_part() {
    let tp = ThermalPlan::new(vec![10.0, 25.0]);
    let rate = 50.0;
    // 10 s rising from 20 to 25 °C, then 20 s at 25 °C, in one pose.
    let samples: Samples = (0..1500)
        .map(|k| Reading {
            t_s: k as f64 / rate,
            accel: Vector3::new(0.0, 0.0, 9.8),
            gyro: Vector3::zeros(),
            temp_c: (20.0 + k as f32 / 100.0).min(25.0),
            mag: Mag::NONE,
        })
        .collect();
    let seg = Segment {
        kind: SegmentKind::Pose {
            pose: SignedAxis::new(2, true),
        },
        start: 0,
        end: 1500,
    };
    let a = assign(&samples, &[seg], &tp, rate).unwrap();
    let held = a.plateaus[1].segments[0].1;
    assert_eq!((held.start, held.end), (400, 1500));
    assert!(a.plateaus[0].segments.is_empty());
    assert_eq!(a.ramp.len(), 4, "{:?}", a.ramp);
    assert!(a.ramp.iter().all(|w| w.end <= 400));
    assert_eq!(a.trimmed, [(0, seg.kind, 400)]);
    // Left lying from the 10 °C plateau through the ramp to 25 °C: one part to each.
    let through: Samples = (0..2500)
        .map(|k| Reading {
            temp_c: (10.0 + (k as f32 - 1000.0).max(0.0) / 33.3).min(25.0),
            ..samples.reading(0)
        })
        .collect();
    let seg = Segment { end: 2500, ..seg };
    let a = assign(&through, &[seg], &tp, rate).unwrap();
    let ends: Vec<(usize, usize)> = a
        .plateaus
        .iter()
        .map(|p| (p.segments[0].1.start, p.segments[0].1.end))
        .collect();
    assert_eq!(ends[0].0, 0);
    assert!(
        ends[0].1 >= 1000 && ends[1].1 == 2500 && ends[1].0 < 2000,
        "{ends:?}"
    );
}

/// Noise-free observations of a known model are fitted exactly, by hand-built means.
#[test]
fn a_known_model_is_recovered_exactly_from_its_means() {
    let truth = truth();
    let obs = exact_obs(&truth, &[-35.0, -15.0, 0.0, 15.0, 35.0]);
    let m = fit_triad(
        &obs,
        Triad::Accelerometer,
        Orders::determined(5),
        true,
        None,
    )
    .unwrap();
    assert!((m.t0 - truth.t0).amax() < 1e-10, "{}", m.t0 - truth.t0);
    assert!((m.t1 - truth.t1).amax() < 1e-12);
    for k in 0..4 {
        assert!(
            (m.offset[k] - truth.offset[k]).amax() < 1e-9 / 10f64.powi(k as i32),
            "{k}"
        );
    }
}
