//! Tests of `calib::dynamic` (apart, to keep the module under 1,000 lines).

use super::detect::up_crossings;
use super::*;

#[test]
fn the_issue_plan_parses_and_plans_without_it_are_unchanged() {
    let text = r#"
name = "table"
[accelerometer]
poses = ["+x", "-x", "+y", "-y", "+z", "-z"]
hold_s = 5.0
[dynamic]
mountings = ["+x", "+y", "+z"]
frequencies_hz = [0.5, 1, 2, 5, 10, 20, 40, 80]
amplitude_dps = 100.0
hold_s = 8.0
"#;
    let plan = Plan::from_toml(text).unwrap();
    assert_eq!(plan.dynamic, Some(Box::new(DynamicPlan::example())));
    assert_eq!(Plan::from_toml(&plan.to_toml()).unwrap(), plan);
    assert!(!Plan::quick().to_toml().contains("dynamic"));
    let bad = text.replace("amplitude_dps = 100.0", "amplitude_dps = -1");
    let err = Plan::from_toml(&bad).unwrap_err().to_string();
    assert!(err.contains("dynamic.amplitude_dps"), "{err}");
}

#[test]
fn crossings_are_interpolated_and_ignore_noise_near_zero() {
    let t: Vec<f64> = (0..1000).map(|k| k as f64 / 100.0).collect();
    let x: Vec<f64> = t
        .iter()
        .enumerate()
        .map(|(k, t)| (2.0 * std::f64::consts::PI * 0.5 * t).sin() + 0.01 * ((k % 3) as f64 - 1.0))
        .collect();
    let c = up_crossings(&t, &x, 0.1);
    // Upward crossings at 2, 4, 6, 8 s (the one at 0 has no low side before it).
    assert_eq!(c.len(), 4, "{c:?}");
    for (k, z) in c.iter().enumerate() {
        assert!((z - 2.0 * (k + 1) as f64).abs() < 0.01, "{c:?}");
    }
}
