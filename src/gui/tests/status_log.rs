//! The status log at 1280×740 (the window on a 1280×800 screen): its lines are one row each,
//! a long one cut with "…" rather than wrapped, so the four rows shown are four whole lines and
//! the top one is never cut in half.

use crate::gui::tests::{frame, harness_sized};
use egui_kittest::kittest::Queryable;

#[test]
fn the_status_logs_top_line_is_whole_with_long_lines_below_it() {
    let mut h = harness_sized(Default::default(), 1.0, 740.0);
    let long = "the unit's port answered, then went quiet; plug it back in, or choose another \
                port on the Connect page, and the capture goes on where it stood when it stopped";
    for k in 0..12 {
        let line = if k % 2 == 0 {
            format!("line {k}: {long}")
        } else {
            format!("line {k}: short")
        };
        h.state_mut().session.say(line);
    }
    frame(&mut h);
    frame(&mut h);
    let log = h.state().session.log.clone();
    let n = log.len();
    let rect = |k: usize| h.get_by_label(&log[k]).rect();
    let last = rect(n - 1);
    let row = last.height();
    let gap = h.ctx.global_style().spacing.item_spacing.y;
    // The last four are shown, each one row; the top one starts where the log's window does.
    let top = last.bottom() - (4.0 * (row + gap) - gap);
    for k in n - 4..n {
        let r = rect(k);
        assert!(r.height() <= row + 0.5, "line {k} wraps: {r:?}");
        assert!(
            r.top() >= top - 0.5,
            "line {k} cut at the top: {r:?}, the log from {top}"
        );
    }
    assert!(last.bottom() <= 740.0, "{last:?}");
}
