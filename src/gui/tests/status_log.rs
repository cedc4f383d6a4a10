//! The status log at 1280×740 (the window on a 1280×800 screen): its lines are one row each,
//! a long one cut with "…" rather than wrapped, so the four rows shown are four whole lines and
//! the top one is never cut in half. The truth: the log's own visible window, each line held
//! whole inside it.

use crate::gui::tests::{frame, harness_sized};
use crate::gui::widgets::status_log::{LINES, VIEW};
use egui_kittest::kittest::Queryable;

#[test]
fn the_status_logs_top_line_is_whole_with_long_lines_below_it() {
    let mut h = harness_sized(Default::default(), 1.0, 740.0);
    // Longer than the window is wide: wrapped, it would take two or three rows.
    let long = "the unit's port answered, then went quiet; plug it back in, or choose another \
                port on the Connect page, and the capture goes on where it stood when it stopped; \
                the samples so far are kept in the capture's recording and nothing is lost, and \
                the status log says when the unit is back";
    for k in 0..12 {
        let line = if k % 2 == 0 {
            format!("line {k}: {long}")
        } else {
            format!("line {k}: short")
        };
        h.state_mut().session.say(line);
    }
    for _ in 0..4 {
        frame(&mut h);
    }
    let view = h
        .ctx
        .data(|d| d.get_temp::<egui::Rect>(egui::Id::unique(VIEW)))
        .expect("the status log drawn");
    let log = h.state().session.log.clone();
    let n = log.len();
    let rect = |k: usize| h.get_by_label(&log[k]).rect();
    let row = rect(n - 1).height();
    // The latest four are shown, each one row, each whole inside the log's window.
    for k in n - LINES..n {
        let r = rect(k);
        assert!(r.height() <= row + 0.5, "line {k} wraps: {r:?}");
        assert!(
            r.top() >= view.top() - 0.5 && r.bottom() <= view.bottom() + 0.5,
            "line {k} at {r:?} is cut by the log's window {view:?}"
        );
    }
    // The one above them is out of the window, not half in it.
    let above = rect(n - LINES - 1);
    assert!(
        above.bottom() <= view.top() + 0.5,
        "line {} at {above:?} shows in part in the log's window {view:?}",
        n - LINES - 1
    );
    assert!(view.bottom() <= 740.0, "{view:?}");
}
