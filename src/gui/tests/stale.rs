//! What a page shows stays true after the state under it changed: a preset is never shown
//! chosen for a plan it is not, a noise hold's length survives another capture starting, and
//! Disconnect asks about a noise hold as it asks about the captures.

use crate::calib::plan::DynamicPlan;
use crate::gui::state::settings::{Preset, Settings};
use crate::gui::state::wizard::Step;
use crate::gui::tests::*;
use egui_kittest::kittest::{NodeT, Queryable};

#[test]
fn no_preset_is_chosen_while_the_plan_has_an_oscillating_table() {
    let st = Settings {
        preset: Preset::Custom,
        dynamic: Some(Box::new(DynamicPlan::example())),
        ..Settings::default()
    };
    let mut h = harness_with(st, 20.0);
    click(&mut h, "Connect");
    assert_eq!(h.state().step(), Step::Plan);
    let quick = Preset::Quick.label();
    assert!(h.get_by_label(&quick).accesskit_node().is_disabled());
    h.get_by_label(&quick).click();
    frame(&mut h);
    frame(&mut h);
    assert_eq!(h.state().settings.preset, Preset::Custom);
    assert!(h.state().settings.dynamic.is_some());
    // Dropping the table offers the presets again, and choosing one is that preset's plan.
    click(&mut h, "Drop the oscillating table");
    assert!(!h.get_by_label(&quick).accesskit_node().is_disabled());
    click(&mut h, &quick);
    assert_eq!(h.state().settings.preset, Preset::Quick);
    let plan = h.state().settings.plan().unwrap();
    assert!(plan.dynamic.is_none());
    // A file that calls itself "quick" but has an oscillating table is a custom plan.
    let mut named = plan.clone();
    named.dynamic = Some(Box::new(DynamicPlan::example()));
    assert_eq!(Preset::of(&named), Preset::Custom);
}

/// Connect, hold still on the Noise page for `min` simulated minutes until it ends by itself.
fn noise_hold(h: &mut egui_kittest::Harness<'static, crate::gui::app::App>, min: f64) {
    click(h, "Connect");
    click(h, "Noise first: a long still hold");
    assert_eq!(h.state().step(), Step::Noise);
    h.state_mut().forms.noise.target_min = min;
    click(h, "Start the hold");
    until(h, 60.0, "the hold to end at its length", |a| {
        !a.forms.noise.is_holding() && a.forms.noise.result.is_some()
    });
}

#[test]
fn a_noise_hold_keeps_its_length_and_curves_when_the_poses_start() {
    let mut h = harness(60.0);
    noise_hold(&mut h, 1.0);
    h.step();
    h.get_by_label_contains("hold complete: 1 min 00 s");
    let held = h.state().forms.noise.result.as_ref().unwrap().samples;
    // The poses start: the session's samples are the new capture's from now on.
    click(&mut h, "2 Plan");
    click(&mut h, "Start the poses");
    assert_eq!(h.state().step(), Step::Poses);
    // Fewer samples than where the hold began, then more: the page tells the hold's length
    // throughout, and never takes the poses' samples for the hold's.
    click(&mut h, "Noise (optional)");
    assert_eq!(h.state().step(), Step::Noise);
    h.get_by_label_contains("hold complete: 1 min 00 s");
    assert!(h
        .query_by_label_contains("hold stopped after 0 s")
        .is_none());
    until(
        &mut h,
        60.0,
        "the poses' samples past where the hold began",
        |a| a.session.samples.len() > held * 3 / 2,
    );
    for _ in 0..20 {
        frame(&mut h);
    }
    h.get_by_label_contains("hold complete: 1 min 00 s");
    // The curves are still the hold's, never recomputed from the poses' samples.
    assert_eq!(h.state().forms.noise.result.as_ref().unwrap().samples, held);
}

#[test]
fn disconnect_asks_about_a_noise_hold_whose_files_are_not_written() {
    let mut h = harness(60.0);
    noise_hold(&mut h, 1.0);
    click(&mut h, "Disconnect");
    h.get_by_label_contains("and the noise hold (1 min 00 s, its files not written)");
    click(&mut h, "Discard and disconnect");
    assert!(h.state().forms.noise.unsaved_hold_s().is_none());
    assert!(h.state().forms.noise.result.is_none(), "discarded with it");
    // Written, there is nothing to ask about.
    let dir = tempfile::tempdir().unwrap();
    h.state_mut().settings.export_dir = dir.path().display().to_string();
    click(&mut h, "Connect");
    click(&mut h, "Noise (optional)");
    h.state_mut().forms.noise.target_min = 1.0;
    click(&mut h, "Start the hold");
    until(&mut h, 60.0, "the second hold", |a| {
        !a.forms.noise.is_holding() && a.forms.noise.result.is_some()
    });
    click(&mut h, "Write noise.json and Kalibr's imu.yaml");
    assert!(h.state().forms.noise.written.is_some());
    click(&mut h, "Disconnect");
    assert!(h.query_by_label_contains("the noise hold").is_none());
}
