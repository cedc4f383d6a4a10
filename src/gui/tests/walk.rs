//! The wizard walked by a new technician: the wheel over a plot, the free Results card,
//! the signs and words, and every disabled control saying why (egui_kittest: the harness steps
//! frames; nothing here waits on wall time but the simulated unit's samples).

use crate::calib::free::sim::{simulate_free, FreeSim};
use crate::calib::plan::Plan;
use crate::calib::sim::{Command, Truth};
use crate::gui::app::App;
use crate::gui::state::session::FitState;
use crate::gui::state::wizard::{Action, Step};
use crate::gui::tests::{click, harness, until};
use egui::accesskit::Role;
use egui_kittest::kittest::{by, NodeT, Queryable};
use egui_kittest::Harness;

/// Every label and value on the screen now.
fn texts(h: &Harness<'static, App>) -> Vec<String> {
    h.query_all(by().predicate(|_| true))
        .flat_map(|n| {
            let a = n.accesskit_node();
            [a.label(), a.value()]
        })
        .flatten()
        .collect()
}

/// A wheel turn of `dy` points over `at`, with or without Ctrl.
fn wheel(h: &mut Harness<'static, App>, at: egui::Pos2, dy: f32, ctrl: bool) {
    let modifiers = if ctrl {
        egui::Modifiers::CTRL
    } else {
        egui::Modifiers::NONE
    };
    h.hover_at(at);
    h.step();
    h.event(egui::Event::ModifiersChanged(modifiers));
    h.event(egui::Event::MouseWheel {
        unit: egui::MouseWheelUnit::Point,
        delta: egui::vec2(0.0, dy),
        phase: egui::TouchPhase::Move,
        source: egui::MouseWheelSource::Trackpad,
        modifiers,
    });
    for _ in 0..10 {
        h.step();
    }
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    h.step();
}

fn auto_bounds(h: &Harness<'static, App>, id: &str) -> bool {
    let ctx = h.ctx.clone();
    egui_plot::PlotMemory::load(&ctx, egui::Id::unique(id))
        .is_some_and(|m| m.auto_bounds.x && m.auto_bounds.y)
}

#[test]
fn the_wheel_over_a_plot_scrolls_the_page_and_ctrl_wheel_zooms_the_plot() {
    let mut h = harness(1.0);
    click(&mut h, "Connect");
    click(&mut h, "Start the poses");
    assert_eq!(h.state().step(), Step::Poses);
    until(&mut h, 20.0, "a few seconds of samples", |a| {
        a.session.samples.len() > 400
    });
    h.step();
    assert!(
        auto_bounds(&h, crate::gui::widgets::plots::ACCEL_PLOT),
        "no live plot"
    );
    let heading = "Accelerometer: hold the unit still in each pose";
    let top = h.get_by_label(heading).rect().top();
    // The accelerometer plot lies under the row of channel toggles and its reset button.
    let reset = h.get_all_by_label("Reset the view").next().unwrap().rect();
    let over_plot = egui::pos2(640.0, reset.bottom() + 70.0);
    wheel(&mut h, over_plot, -120.0, false);
    let moved = top - h.get_by_label(heading).rect().top();
    assert!(moved > 30.0, "the page scrolled by {moved} points");
    assert!(
        auto_bounds(&h, crate::gui::widgets::plots::ACCEL_PLOT),
        "the wheel moved the plot"
    );
    // Ctrl+wheel zooms the plot under the pointer; the reset brings its automatic view back.
    let reset = h.get_all_by_label("Reset the view").next().unwrap().rect();
    let over_plot = egui::pos2(640.0, reset.bottom() + 70.0);
    let top = h.get_by_label(heading).rect().top();
    wheel(&mut h, over_plot, -120.0, true);
    assert!(
        !auto_bounds(&h, crate::gui::widgets::plots::ACCEL_PLOT),
        "Ctrl+wheel did not zoom"
    );
    assert_eq!(
        h.get_by_label(heading).rect().top(),
        top,
        "Ctrl+wheel scrolled"
    );
    h.get_all_by_label("Reset the view").next().unwrap().click();
    h.step();
    h.step();
    assert!(
        auto_bounds(&h, crate::gui::widgets::plots::ACCEL_PLOT),
        "not reset"
    );
}

/// A free session's Results from a simulated session fitted offline (the live flow has its
/// own test in `tests_free.rs`).
fn free_results(h: &mut Harness<'static, App>) -> crate::calib::free::FreeReport {
    let sim = FreeSim::default();
    let session = simulate_free(&sim, Truth::random(7), 7);
    let mut plan = Plan::free();
    plan.free = Some(Box::new(sim.plan()));
    let outcome = crate::gui::state::free::fit_free(&session.samples, &plan).unwrap();
    let report = (**outcome.result.as_ref().unwrap()).clone();
    let app = h.state_mut();
    app.session.restart_capture(plan);
    app.session.push_samples(&session.samples);
    app.session.fit_started = true;
    app.session.fit = FitState::Free(crate::gui::state::free::FreeFit::Done(Box::new(outcome)));
    app.apply(Action::GoTo(Step::Results));
    h.step();
    h.step();
    report
}

#[test]
fn free_results_get_the_pass_card_with_both_figures_in_the_fixture_units() {
    let mut h = harness(1.0);
    let r = free_results(&mut h);
    assert!(r.rejections.is_empty(), "{:?}", r.rejections);
    h.get_by_label("PASS: both figures within their limits");
    // By hand from the report: the norm figure in mg, the move figure in mrad.
    let mg = r.figures.norm_rms_mps2 * 1e3 / crate::calib::plan::STANDARD_GRAVITY;
    let mrad = r.figures.move_rms_deg.to_radians() * 1e3;
    let shown = texts(&h);
    let norm = crate::gui::widgets::numbers::against(mg, 2.039, "mg");
    assert!(
        shown
            .iter()
            .any(|t| t.starts_with(&norm) && t.ends_with("(limit 2.0 mg)")),
        "{norm} not in {shown:?}"
    );
    let moved = crate::gui::widgets::numbers::against(mrad, 17.45, "mrad");
    assert!(
        shown
            .iter()
            .any(|t| t.starts_with(&moved) && t.ends_with("(limit 17 mrad)")),
        "{moved} not in {shown:?}"
    );
    // The parameters in ppm, mrad, mg and °/s, as fixture results give them.
    for unit in [" ppm", " mrad", " mg", " °/s"] {
        assert!(
            shown.iter().any(|t| t.contains(" ± ") && t.ends_with(unit)),
            "no parameter in{unit}"
        );
    }
    assert!(
        !shown.iter().any(|t| t.contains("m/s²")),
        "m/s² still shown"
    );
    h.get_by_label("Next: export");
}

#[test]
fn a_free_figure_over_its_limit_fails_the_card() {
    let mut h = harness(1.0);
    let r = free_results(&mut h);
    let tight = crate::gui::state::free::FreeLimits {
        norm_rms_mps2: r.figures.norm_rms_mps2 / 2.0,
        move_rms_deg: 10.0,
    };
    let f = crate::gui::state::free::figures(&r, &tight);
    assert!(!f[0].pass() && f[1].pass());
    let exact = crate::gui::state::free::FreeLimits {
        norm_rms_mps2: r.figures.norm_rms_mps2,
        move_rms_deg: r.figures.move_rms_deg,
    };
    assert!(crate::gui::state::free::figures(&r, &exact)
        .iter()
        .all(|f| f.pass()));
}

#[test]
fn the_rate_page_keeps_the_sign_and_a_pose_held_again_is_logged_once() {
    let mut h = harness(20.0);
    click(&mut h, "Connect");
    click(&mut h, "Start the poses");
    for p in crate::calib::core::axis::SignedAxis::ALL {
        click(&mut h, &format!("Place {p} up"));
        until(&mut h, 30.0, &format!("pose {p}"), |a| {
            a.session
                .tracker
                .captured
                .iter()
                .any(|c| c.kind == crate::calib::plan::segments::SegmentKind::Pose { pose: p })
        });
    }
    click(&mut h, "Next: gyroscope");
    assert_eq!(h.state().step(), Step::Rates);
    // The table turns a moment and stops: the unit lies still in its last pose again, a pose
    // captured already, and stays there.
    h.state().session.command(Command::Rate(100.0));
    until(&mut h, 20.0, "the table turning", |a| {
        a.session.table_turning()
    });
    h.state().session.command(Command::Rate(0.0));
    until(&mut h, 40.0, "the pose lying there held again", |a| {
        a.session.held_again.is_some()
    });
    for _ in 0..200 {
        crate::gui::tests::frame(&mut h);
    }
    let again = |a: &App| {
        a.session
            .log
            .iter()
            .filter(|l| l.contains("is held again"))
            .count()
    };
    assert_eq!(again(h.state()), 1, "{:#?}", h.state().session.log);
    // The table turns at −200 °/s (clockwise seen from above): the sign is said.
    h.state().session.command(Command::Rate(-200.0));
    until(&mut h, 20.0, "the table at its rate", |a| {
        a.session
            .recent_turn()
            .is_some_and(|(_, w)| (w + 200.0).abs() < 10.0)
    });
    h.step();
    let node = h.get_by_label_contains("The table still turns");
    let line = node
        .accesskit_node()
        .value()
        .or(node.accesskit_node().label())
        .unwrap_or_default();
    // About −200 °/s as the simulated gyro reads it (its scale error is in it), sign kept.
    let shown: f64 = line
        .split_once('(')
        .and_then(|(_, r)| {
            r.trim_start_matches("the gyro reads ")
                .split_once(" °/s about")
        })
        .and_then(|(v, _)| v.parse().ok())
        .unwrap_or(f64::NAN);
    assert!((shown + 200.0).abs() < 10.0, "{line}");
}

/// The texts of the tooltips shown now.
fn tooltips(h: &Harness<'static, App>) -> Vec<String> {
    h.query_all(by().role(Role::Tooltip))
        .flat_map(|t| {
            let mut all: Vec<String> = t
                .query_all(by().predicate(|_| true))
                .filter_map(|n| n.accesskit_node().label().or(n.accesskit_node().value()))
                .collect();
            all.extend(t.accesskit_node().label());
            all
        })
        .filter(|t| !t.trim().is_empty())
        .collect()
}

/// The disabled buttons now, each by its label and its place among those of that label.
fn disabled_buttons(h: &Harness<'static, App>) -> Vec<(String, egui::Rect)> {
    h.query_all(by().role(Role::Button))
        .filter(|n| n.accesskit_node().is_disabled())
        .map(|n| {
            let a = n.accesskit_node();
            (a.label().or(a.value()).unwrap_or_default(), n.rect())
        })
        .collect()
}

/// Hover every disabled button and check a tooltip says why; the number checked.
///
/// Each button is found again just before it is hovered: on a streaming page the simulated
/// unit, resting on +z, has its pose captured while the others are hovered, which enables
/// that pose's Redo and may grow a line above the rest. A button enabled meanwhile is no
/// longer a disabled control and is not counted.
fn disabled_say_why(h: &mut Harness<'static, App>, page: &str) -> usize {
    let names: Vec<String> = disabled_buttons(h).into_iter().map(|(n, _)| n).collect();
    let mut checked = 0;
    for (i, name) in names.iter().enumerate() {
        let nth = names[..i].iter().filter(|n| *n == name).count();
        let mut said = None;
        for _ in 0..3 {
            h.remove_cursor();
            for _ in 0..30 {
                h.step();
            }
            let Some((_, rect)) = disabled_buttons(h)
                .into_iter()
                .filter(|(n, _)| n == name)
                .nth(nth)
            else {
                said = None;
                break;
            };
            h.hover_at(rect.center());
            for _ in 0..60 {
                h.step();
            }
            said = Some(tooltips(h));
            if said.iter().flatten().any(|t| t != name) {
                break;
            }
        }
        let Some(said) = said else { continue };
        assert!(
            said.iter().any(|t| t != name),
            "{page}: the disabled '{name}' says nothing on hover ({said:?})"
        );
        checked += 1;
    }
    h.remove_cursor();
    h.step();
    checked
}

#[test]
fn every_disabled_control_says_why_on_hover() {
    let mut h = harness(20.0);
    h.step();
    // Connect, nothing connected: the tabs ahead, Back and Cancel.
    assert!(disabled_say_why(&mut h, "Connect") >= 5);
    click(&mut h, "Noise (optional)");
    assert_eq!(h.state().step(), Step::Noise);
    h.get_by_label_contains("connect a unit first");
    assert!(disabled_say_why(&mut h, "Noise") >= 1);
    click(&mut h, "1 Connect");
    click(&mut h, "Connect");
    click(&mut h, "Start the poses");
    h.step();
    // The poses: Redo of poses not captured, the way on.
    assert!(disabled_say_why(&mut h, "Poses") >= 6);
}
