//! What the estimators say, in a technician's words: the axis-sign (handedness) check and a
//! move the gyroscope fit left out. The estimator's own line, with its internal names, is what
//! the pages put behind a hover.

use crate::calib::estimate::handedness::{Handedness, MIN_DECIDING_MOVES};
use crate::calib::free::gyro::Dropped;

/// The axes' names joined as a technician reads them: "x", "x and y", "x, y and z".
fn axes(names: &[char]) -> String {
    match names {
        [] => String::new(),
        [a] => a.to_string(),
        [rest @ .., last] => {
            let head: Vec<String> = rest.iter().map(char::to_string).collect();
            format!("{} and {last}", head.join(", "))
        }
    }
}

/// The handedness check in words: which gyroscope axes turn the way the accelerometer saw the
/// unit turn, which were not checked (too few moves turned about them) and which turn the wrong
/// way (with what to do).
pub fn handedness(h: &Handedness) -> String {
    if h.moves.is_empty() {
        return "Axis signs not checked: no move between two holds to check them by".into();
    }
    let names = ['x', 'y', 'z'];
    let wrong = h.reversed();
    if !wrong.is_empty() {
        let said: Vec<String> = wrong
            .iter()
            .map(|r| {
                format!(
                    "gyroscope {} turns the wrong way in {} of {} moves",
                    r.axis, r.reversed, r.of
                )
            })
            .collect();
        return format!(
            "Axis signs: {}, against what the accelerometer saw: its sign is wired or configured reversed; fix it, then calibrate again",
            said.join("; ")
        );
    }
    let checked: Vec<char> = (0..3)
        .filter(|&k| h.votes[k].of >= MIN_DECIDING_MOVES)
        .map(|k| names[k])
        .collect();
    let open: Vec<char> = (0..3)
        .filter(|&k| h.votes[k].of < MIN_DECIDING_MOVES)
        .map(|k| names[k])
        .collect();
    let moves = h.moves.len();
    let of = if moves == 1 { "1 move" } else { "moves" };
    match (checked.is_empty(), open.is_empty()) {
        (_, true) => format!(
            "Axis signs: every gyroscope axis turns the way the accelerometer saw the unit turn ({moves} {} checked)",
            if moves == 1 { "move" } else { "moves" }
        ),
        (true, false) => format!(
            "Axis signs not checked: the {of} between holds did not turn the unit far enough about any axis (tip it over each axis between two holds, {MIN_DECIDING_MOVES} times at least, to check them)"
        ),
        (false, false) => format!(
            "Axis signs: gyroscope {} {} the way the accelerometer saw the unit turn; {} not checked (fewer than {MIN_DECIDING_MOVES} moves turned the unit about {}: tip it over {} between two holds to check)",
            axes(&checked),
            if checked.len() == 1 { "turns" } else { "turn" },
            axes(&open),
            if open.len() == 1 { "it" } else { "them" },
            if open.len() == 1 { "that axis" } else { "those axes" },
        ),
    }
}

/// What the handedness check does, and the estimator's own line, for a hover.
pub fn handedness_detail(h: &Handedness) -> String {
    format!(
        "Each move between two holds, integrated by the gyroscope, against the turn of gravity the accelerometer saw: an axis wired reversed turns the wrong way. An axis needs {MIN_DECIDING_MOVES} moves that turn about it to be checked.\n{}",
        crate::gui::plain(&h.to_string())
    )
}

/// A move the gyroscope fit did not use, in words: after which hold, when, why and what to do.
pub fn dropped(d: &Dropped) -> String {
    match *d {
        Dropped::TooLong {
            from,
            start_s,
            end_s,
            seconds,
            max_s,
            ..
        } => format!(
            "The move after hold {from} ({start_s:.1}–{end_s:.1} s) took {seconds:.1} s, longer than the plan's {max_s:.1} s: the gyroscope is calibrated without it (turn from one face to the next within {max_s:.0} s)"
        ),
        Dropped::Clipped {
            from,
            start_s,
            end_s,
            axis,
            samples,
            ..
        } => format!(
            "The move after hold {from} ({start_s:.1}–{end_s:.1} s) was too fast: gyroscope {axis} saturated ({samples} samples at its full scale), so the gyroscope is calibrated without it; turn more slowly"
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_are_joined_as_read() {
        assert_eq!(axes(&['x']), "x");
        assert_eq!(axes(&['x', 'z']), "x and z");
        assert_eq!(axes(&['x', 'y', 'z']), "x, y and z");
    }
}
