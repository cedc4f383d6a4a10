//! The hand-held page's magnetometer sphere says one thing: its colour, its count and the
//! verdict over MotionCal's figures come from the same rule (MotionCal's gaps figure against its
//! 15 % limit), so a sphere whose figures all pass is not left saying "82 of 100 regions".

use crate::calib::free::sim::{simulate_free, FreeSim};
use crate::calib::mag::figures::MotionCalFigures;
use crate::calib::plan::Plan;
use crate::calib::sim::Truth;
use crate::gui::pages::free_mag::{live_panel, Coverage};
use crate::gui::state::free_mag::{live, sim_mag, MagLive};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;

/// A live state with `full` regions of five samples, `one` regions of one sample, the rest
/// empty, and the four figures given.
fn state(full: usize, one: usize, figures: MotionCalFigures) -> MagLive {
    let regions = (0..100)
        .map(|k| match k {
            k if k < full => 5,
            k if k < full + one => 1,
            _ => 0,
        })
        .collect();
    MagLive {
        samples: 5 * full + one,
        regions,
        corrected: true,
        now: None,
        figures: Some(figures),
        field_ut: Some(50.0),
        why: None,
    }
}

fn page(live: MagLive) -> Harness<'static> {
    let mut h = Harness::builder()
        .with_size([1280.0, 800.0])
        .build_ui(move |ui| live_panel(ui, &live));
    h.run();
    h
}

#[test]
fn a_sphere_whose_figures_pass_is_said_covered_and_one_that_fails_is_not() {
    // 82 regions with three samples or more and 18 with one: MotionCal's gaps, by hand,
    // 18 × 0.2 = 3.6 %, within its 15 %; the sphere 96 % covered.
    let passing = MotionCalFigures {
        gaps_pct: 3.6,
        variance_pct: 1.0,
        wobble_pct: 1.0,
        fit_error_pct: 1.0,
    };
    let h = page(state(82, 18, passing));
    h.get_by_label_contains("All four figures within MotionCal's limits");
    let said = h.get_by_label_contains("Sphere 96 % covered");
    let text = format!("{said:?}");
    assert!(text.contains("covered enough"), "{text}");
    assert!(text.contains("82 of 100 regions"), "{text}");
    assert!(h.query_by_label_contains("not yet: turn").is_none());
    // 70 regions covered and 30 empty: gaps 30 %, over the limit, on the sphere as in the grid.
    let failing = MotionCalFigures {
        gaps_pct: 30.0,
        ..passing
    };
    let h = page(state(70, 0, failing));
    h.get_by_label_contains("1 of 4 figures not yet within MotionCal's limits");
    let said = h.get_by_label_contains("Sphere 70 % covered");
    assert!(format!("{said:?}").contains("not yet: turn"), "{said:?}");
    assert!(h.query_by_label_contains("covered enough").is_none());
}

#[test]
fn the_spheres_count_is_the_live_figures_gaps_on_a_simulated_session() {
    let mut sim = FreeSim {
        poses: 40,
        ..FreeSim::default()
    };
    sim.config.rate_hz = 100.0;
    sim.config.mag = Some(sim_mag());
    let s = simulate_free(&sim, Truth::random(3), 3);
    let mut plan = Plan::free();
    plan.free = Some(Box::new(sim.plan()));
    for part in [s.samples.len() / 5, s.samples.len()] {
        let samples = s.samples.range(0..part);
        let Some(l) = live(&samples, &plan) else {
            panic!("a field in {part} samples");
        };
        let Some(f) = l.figures else {
            continue;
        };
        let cover = Coverage::of(&l.regions);
        assert!(
            (cover.gaps_pct - f.gaps_pct).abs() < 1e-9,
            "sphere {} vs figures {}",
            cover.gaps_pct,
            f.gaps_pct
        );
        assert_eq!(cover.enough(), f.gaps_pct < 15.0);
    }
}
