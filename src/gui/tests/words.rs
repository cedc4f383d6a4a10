//! The hand-held Results page and the Plan page in a technician's words: no estimator's
//! internal names ("window 5", "move 27 (windows 27→28)", "χ²/dof", "Li & Griffiths", "|W (raw −
//! b)| − field", "integrated against gravity … undecided"), the formulas behind a hover; and a
//! plan file's TOML error with its caret under the column it names.

use crate::calib::free::gyro::Dropped;
use crate::calib::free::sim::{simulate_free, FreeSim};
use crate::calib::plan::Plan;
use crate::calib::sim::Truth;
use crate::gui::app::App;
use crate::gui::state::free::FreeFit;
use crate::gui::state::free_mag::sim_mag;
use crate::gui::state::session::FitState;
use crate::gui::state::settings::Settings;
use crate::gui::state::wizard::Step;
use crate::gui::tests::{harness_of, until};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use std::sync::{Arc, Mutex};

/// A simulated hand-held session with a magnetometer, fitted, on Results; one of its moves
/// left out as too long, as the estimator leaves one out (its line among the warnings too).
fn free_results() -> Harness<'static, App> {
    let mut sim = FreeSim {
        poses: 24,
        ..FreeSim::default()
    };
    sim.config.rate_hz = 100.0;
    sim.config.mag = Some(sim_mag());
    let free = simulate_free(&sim, Truth::random(5), 5);
    let samples = free.samples.clone();
    let mut plan = Plan::free();
    plan.free = Some(Box::new(sim.plan()));
    let mut app = App::new(Settings::default(), 1.0);
    app.session.plan = plan;
    app.session.samples = samples.into();
    app.session.capture_started = true;
    app.session.start_free_fit();
    app.show_page(Step::Results);
    let mut h = harness_of(app, 1.0, 900.0);
    until(&mut h, 60.0, "the free fit", |a| {
        matches!(&a.session.fit, FitState::Free(FreeFit::Done(_)))
    });
    if let FitState::Free(FreeFit::Done(o)) = &mut h.state_mut().session.fit {
        if let Ok(r) = &mut o.result {
            let d = Dropped::TooLong {
                number: 27,
                from: 27,
                to: 28,
                start_s: 312.4,
                end_s: 325.0,
                seconds: 12.6,
                max_s: 10.0,
            };
            r.warnings.push(d.to_string());
            r.dropped.push(d);
        }
    }
    h.step();
    h.step();
    h
}

#[test]
fn hand_held_results_speak_a_technicians_words() {
    let h = free_results();
    h.get_by_label_contains("PASS: both figures within their limits");
    // The estimator's names are nowhere on the page.
    for internal in [
        "handedness:",
        "integrated against gravity",
        "undecided",
        "(windows 27",
        "window 5",
        "χ²/dof",
        "Li & Griffiths",
        "|W (raw − b)| − field",
        "still windows",
        "windows)",
    ] {
        let n = h.query_all_by_label_contains(internal).count();
        assert_eq!(n, 0, "{internal:?} on the page {n} time(s)");
    }
    // Said instead: the axis signs, the move after which hold and why, the dip and residual.
    let signs = h.get_by_label_contains("Axis signs");
    assert!(!format!("{signs:?}").contains("wrong way"), "{signs:?}");
    h.get_by_label_contains(
        "The move after hold 27 (312.4–325.0 s) took 12.6 s, longer than the plan's 10.0 s",
    );
    h.get_by_label_contains("The field's dip over the");
    h.get_by_label_contains("(the first, direct ellipsoid fit:");
    h.get_by_label_contains("Corrected field strength against the fitted field");
    h.get_by_label_contains("Dip per hold about the fitted");
}

/// The x of the glyph at `column` (from 1) of the row holding `text`, in the laid-out error.
fn glyph_x(galley: &egui::Galley, text: &str, column: usize) -> Option<f32> {
    galley.rows.iter().find_map(|row| {
        let s: String = row.glyphs.iter().map(|g| g.chr).collect();
        s.contains(text)
            .then(|| row.glyphs.get(column - 1).map(|g| g.pos.x))
            .flatten()
    })
}

#[test]
fn a_plan_files_toml_error_has_its_caret_under_the_column() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let path = dir.path().join("bad.toml");
    // Line 2: a value that is not a number, the error at its column.
    std::fs::write(&path, "[accelerometer]\nhold_s = wide\n").expect("the plan written");
    let mut app = App::new(Settings::default(), 1.0);
    app.settings.plan_path = path.display().to_string();
    let mut h = harness_of(app, 1.0, 900.0);
    crate::gui::tests::click(&mut h, "Connect");
    crate::gui::tests::click(&mut h, "Load plan");
    let Some(e) = h.state().forms.plan.error.as_ref().map(|e| e.to_string()) else {
        panic!("the bad plan loaded")
    };
    assert!(e.contains("line 2"), "{e}");
    h.get_by_label_contains("hold_s = wide");
    // The line and the caret as the page lays them out: the caret under the `w` of `wide`.
    let laid = Arc::new(Mutex::new(None));
    let out = laid.clone();
    let err = h.state_mut().forms.plan.error.take();
    let mut page = Harness::new_ui(move |ui| {
        if let Some(err) = &err {
            let text = crate::gui::pages::plan_step::error_text(err);
            let galley = egui::WidgetText::from(text).into_galley(
                ui,
                Some(egui::TextWrapMode::Extend),
                f32::INFINITY,
                egui::TextStyle::Body,
            );
            if let Ok(mut o) = out.lock() {
                *o = Some(galley);
            }
        }
    });
    page.run();
    let galley = laid.lock().ok().and_then(|g| g.clone()).expect("laid out");
    let caret_row = galley
        .rows
        .iter()
        .find(|r| r.glyphs.iter().any(|g| g.chr == '^'))
        .expect("a caret");
    let caret = caret_row
        .glyphs
        .iter()
        .find(|g| g.chr == '^')
        .map_or(f32::NAN, |g| g.pos.x);
    let line: String = e
        .lines()
        .find(|l| l.contains("hold_s = wide"))
        .unwrap_or_default()
        .to_string();
    let column = line
        .find("wide")
        .map_or(0, |i| line[..i].chars().count() + 1);
    let under = glyph_x(&galley, "hold_s = wide", column).unwrap_or(f32::NAN);
    assert!(
        (caret - under).abs() < 0.5,
        "caret at x {caret}, the `w` at x {under}: {e}"
    );
}
