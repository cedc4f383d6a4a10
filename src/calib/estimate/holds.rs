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

/// Each axis's Allan curve of one hold, `None` when the hold is too short for one.
type Axes = Option<[Vec<allan::AllanPoint>; 3]>;

/// The Allan curves of the long holds a fit read, each computed once.
///
/// A session's long first hold is read by the accelerometer's and the gyroscope's fits, by
/// the mountings' errors and by the calibration file's noise block: each curve is a pass over
/// the whole hold per cluster time (a fifth of a seed-plan fit when it was done four times).
/// Shared between threads: a caller may compute a curve on one while the fit runs on another,
/// and a reader that asks for a curve being computed waits for it instead of computing it
/// again.
#[derive(Debug, Default)]
pub struct HoldCurves {
    done: std::sync::Mutex<Vec<(Key, std::sync::Arc<std::sync::OnceLock<Axes>>)>>,
}

/// Which curves: the triad and the hold's span.
type Key = (Triad, usize, usize);

impl HoldCurves {
    /// The curves of `samples[start..end]` on `triad`'s axes, computed the first time asked.
    pub fn get(
        &self,
        samples: &[Sample],
        rate_hz: f64,
        triad: Triad,
        (start, end): (usize, usize),
    ) -> Axes {
        let key = (triad, start, end);
        let cell = {
            // A poisoned list only means a curve panicked elsewhere: the list is still whole.
            let mut done = self.done.lock().unwrap_or_else(|e| e.into_inner());
            match done.iter().find(|(k, _)| *k == key) {
                Some((_, c)) => c.clone(),
                None => {
                    let c = std::sync::Arc::new(std::sync::OnceLock::new());
                    done.push((key, c.clone()));
                    c
                }
            }
        };
        cell.get_or_init(|| {
            let hold = samples.get(start..end)?;
            // Each axis read where it lies: a copy of it was a third of a curve's memory.
            let curve = |j: usize| {
                let y = hold.iter().map(|s| s.reading(triad)[j]);
                allan::allan_deviation_of(y, rate_hz).ok()
            };
            match (curve(0), curve(1), curve(2)) {
                (Some(x), Some(y), Some(z)) => Some([x, y, z]),
                _ => None,
            }
        })
        .clone()
    }

    /// Every curve computed so far, in the order first asked for.
    pub fn curves(&self) -> Vec<HoldCurve> {
        let done = self.done.lock().unwrap_or_else(|e| e.into_inner());
        done.iter()
            .filter_map(|((triad, start, end), c)| {
                Some(HoldCurve {
                    triad: *triad,
                    start: *start,
                    end: *end,
                    axes: c.get()?.clone(),
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn noisy(n: usize) -> Vec<Sample> {
        // A deterministic, uneven sequence (no generator needed for a noise-like signal).
        (0..n)
            .map(|k| {
                let x = (k as f64 * 0.618_033_988_7).fract() - 0.5;
                let y = ((k * k) as f64 * 0.414_213_562_3).fract() - 0.5;
                Sample {
                    t_s: k as f64 / 100.0,
                    accel: Vector3::new(x, y, 9.8 + x * y),
                    gyro: Vector3::new(y, x, x - y),
                }
            })
            .collect()
    }

    #[test]
    fn curves_asked_from_two_threads_at_once_are_computed_once_and_are_allans() {
        let samples = noisy(20_000);
        let holds = HoldCurves::default();
        let span = (1_000, 19_000);
        let (a, b) = std::thread::scope(|s| {
            let one = s.spawn(|| holds.get(&samples, 100.0, Triad::Gyroscope, span));
            let two = holds.get(&samples, 100.0, Triad::Gyroscope, span);
            (one.join().unwrap(), two)
        });
        let direct: Vec<f64> = samples[span.0..span.1].iter().map(|s| s.gyro.y).collect();
        let want = allan::allan_deviation(&direct, 100.0).unwrap();
        let (a, b) = (a.unwrap(), b.unwrap());
        assert_eq!(a[1], want);
        assert_eq!(a, b);
        // One entry for the hold, whichever thread computed it.
        let curves = holds.curves();
        assert_eq!(curves.len(), 1);
        assert_eq!(
            (curves[0].triad, curves[0].start, curves[0].end),
            (Triad::Gyroscope, 1_000, 19_000)
        );
        // Another triad or span is another curve.
        let acc = holds
            .get(&samples, 100.0, Triad::Accelerometer, span)
            .unwrap();
        assert_ne!(acc[0], a[0]);
        assert_eq!(holds.curves().len(), 2);
        assert!(holds
            .get(&samples, 100.0, Triad::Gyroscope, (0, 30_000))
            .is_none());
    }
}
