//! Digits and lengths said once: the Noise page's N to the digits its 95 % interval supports
//! (the interval's half-width's first digit, the rule the capture pages' live N follows), and
//! an oscillation's length said in the same cycles and seconds on the page, in the simulated
//! table's command and in what is captured.

use crate::calib::plan::{AccelPlan, DynamicPlan, Plan};
use crate::calib::sim::{SimConfig, SimImu, Truth};
use crate::gui::state::dynamic::{cycles_for, instructions};
use crate::gui::state::wizard::Step;
use crate::gui::tests::{click, harness, until};
use egui_kittest::kittest::{NodeT, Queryable};

/// The decimals of a number as written ("108.0" → 1).
fn decimals(s: &str) -> usize {
    s.split_once('.').map_or(0, |(_, d)| d.len())
}

#[test]
fn the_noise_pages_n_has_the_digits_its_interval_supports() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let c = SimConfig {
        rate_hz: 100.0,
        ..SimConfig::default()
    };
    let samples = SimImu::new(c, Truth::random(4), 4).still(600.0);
    let rec = dir.path().join("still.csv");
    crate::io::files::write_with(&rec, |f| {
        let mut w = crate::io::recording::CsvWriter::new(f, false)?;
        for s in samples.readings() {
            w.write(&s)?;
        }
        w.flush()
    })
    .expect("the recording written");
    let mut h = harness(1.0);
    click(&mut h, "Noise (optional)");
    assert_eq!(h.state().step(), Step::Noise);
    h.state_mut().forms.noise.recording_path = rec.display().to_string();
    click(&mut h, "Characterise it");
    until(&mut h, 60.0, "the recording's curves", |a| {
        a.forms.noise.result.is_some()
    });
    h.step();
    // Every N on the page: "v µg/√Hz [lo, hi]" with the decimals of the half-width's first
    // digit, worked out here from the numbers shown.
    let cells: Vec<String> = h
        .get_all_by_label_contains("µg/√Hz [")
        .filter_map(|n| n.accesskit_node().label().or(n.accesskit_node().value()))
        .collect();
    assert_eq!(cells.len(), 3, "{cells:?}");
    for cell in &cells {
        let (v, rest) = cell.split_once(' ').unwrap_or_default();
        let inner = rest
            .split_once('[')
            .and_then(|(_, r)| r.split_once(']'))
            .map_or("", |(i, _)| i);
        let (lo, hi) = inner.split_once(", ").unwrap_or_default();
        let (l, u): (f64, f64) = (
            lo.parse().unwrap_or(f64::NAN),
            hi.parse().unwrap_or(f64::NAN),
        );
        let want = (-((u - l) / 2.0).log10().floor()).max(0.0) as usize;
        for shown in [v, lo, hi] {
            assert_eq!(decimals(shown), want, "{cell}: {shown}");
        }
    }
}

#[test]
fn an_oscillation_is_said_in_the_cycles_the_table_is_commanded() {
    let mut plan = Plan::poses();
    plan.accelerometer = AccelPlan {
        poses: vec!["+z"
            .parse()
            .unwrap_or(crate::calib::core::axis::SignedAxis::ALL[0])],
        hold_s: 1.0,
    };
    let d = DynamicPlan {
        frequencies_hz: vec![1.25, 10.0],
        amplitude_dps: 100.0,
        hold_s: 4.0,
        ..DynamicPlan::example()
    };
    plan.dynamic = Some(Box::new(d.clone()));
    let lines = instructions(&plan);
    for f in [1.25, 10.0] {
        // The simulated table is commanded this many cycles: the page says them, and their time.
        let n = cycles_for(&plan, &d, f);
        let want = format!(
            "at {f} Hz for {n} cycles ({:.1} s; 4 s of whole cycles kept",
            f64::from(n) / f
        );
        assert!(
            lines.iter().any(|l| l.contains(&want)),
            "{want:?} in {lines:?}"
        );
    }
    assert!(
        lines.iter().all(|l| !l.contains("for 4 s")),
        "a length in seconds alone: {lines:?}"
    );
}
