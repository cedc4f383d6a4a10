//! The long holds' Allan curves, each computed once per fit and shared by its readers (the
//! triads' LS fits, the mountings' errors, the calibration file's noise block).

use crate::calib::core::model::Triad;
use crate::calib::core::samples::Sample;
use crate::calib::noise::allan;

/// One still hold's Allan curves, one per axis of a triad.
#[derive(Clone, Debug, PartialEq)]
pub struct HoldCurve {
    /// The triad read.
    pub triad: Triad,
    /// The hold's first sample.
    pub start: usize,
    /// One past its last.
    pub end: usize,
    /// Each axis's curve (`None`: the hold is too short for one).
    pub axes: Option<[Vec<allan::AllanPoint>; 3]>,
}

/// The Allan curves of the long holds a fit read, each computed once.
///
/// A session's long first hold is read by the accelerometer's and the gyroscope's fits, by
/// the mountings' errors and by the calibration file's noise block: each curve is a pass over
/// the whole hold per cluster time (a fifth of a seed-plan fit when it was done four times).
#[derive(Debug, Default)]
pub struct HoldCurves {
    done: std::cell::RefCell<Vec<HoldCurve>>,
}

impl HoldCurves {
    /// The curves of `samples[start..end]` on `triad`'s axes, computed the first time asked.
    pub fn get(
        &self,
        samples: &[Sample],
        rate_hz: f64,
        triad: Triad,
        (start, end): (usize, usize),
    ) -> Option<[Vec<allan::AllanPoint>; 3]> {
        let known = |c: &&HoldCurve| c.triad == triad && c.start == start && c.end == end;
        if let Some(c) = self.done.borrow().iter().find(known) {
            return c.axes.clone();
        }
        let hold = samples.get(start..end)?;
        let curve = |j: usize| {
            let y: Vec<f64> = hold.iter().map(|s| s.reading(triad)[j]).collect();
            allan::allan_deviation(&y, rate_hz).ok()
        };
        let axes = match (curve(0), curve(1), curve(2)) {
            (Some(x), Some(y), Some(z)) => Some([x, y, z]),
            _ => None,
        };
        self.done.borrow_mut().push(HoldCurve {
            triad,
            start,
            end,
            axes: axes.clone(),
        });
        axes
    }

    /// Every curve computed.
    pub fn into_curves(self) -> Vec<HoldCurve> {
        self.done.into_inner()
    }
}
