//! What a live page shows while a free session is captured: how many windows, how well their
//! directions determine the accelerometer's 9 parameters (the worst one named), and the norm
//! residual once a fit is possible.

use super::accel::{self, MeanReading, ACCEL_PARAM_NAMES};
use super::still::StillWindow;
use crate::calib::core::model::TriadCalibration;
use nalgebra::{Dyn, OMatrix, U9};

/// The state of a free capture so far.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveStatus {
    /// Still windows captured.
    pub windows: usize,
    /// Distinct orientations among them.
    pub orientations: usize,
    /// The worst-determined parameter and its relative 1σ (offsets over g); `None` while
    /// fewer than nine windows leave some parameter undetermined altogether.
    pub worst: Option<(&'static str, f64)>,
    /// Whether every parameter is determined well enough for a fit ([`accel::UNDETERMINED`]).
    pub determined: bool,
    /// RMS of `|T ū + c| − g` over the windows under the fit so far, m/s².
    pub norm_rms_mps2: Option<f64>,
}

/// The weighted Jacobian of the norm residuals at `cal`.
fn jacobian(means: &[MeanReading], cal: &TriadCalibration, g: f64) -> OMatrix<f64, Dyn, U9> {
    let cells = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];
    let mut j = OMatrix::<f64, Dyn, U9>::zeros(means.len());
    for (r, m) in means.iter().enumerate() {
        let t = cal.corrected_from_raw;
        let n = cal.apply(&m.mean).normalize();
        let var = (n.transpose() * t * m.cov * t.transpose() * n)[0];
        let w = 1.0 / (var.max(0.0) + (1e-9 * g).powi(2)).sqrt();
        for (k, &(i, c)) in cells.iter().enumerate() {
            j[(r, k)] = w * n[i] * m.mean[c];
        }
        for i in 0..3 {
            j[(r, 6 + i)] = w * n[i];
        }
    }
    j
}

/// The status of the windows captured so far (`g` the local gravity).
pub fn status(windows: &[StillWindow], g: f64) -> LiveStatus {
    let means: Vec<MeanReading> = windows.iter().map(MeanReading::of).collect();
    let dirs: Vec<_> = windows.iter().map(|w| w.accel.mean.normalize()).collect();
    let orientations = super::distinct_orientations(&dirs);
    let fitted = accel::fit(&means, g).ok();
    let at = fitted
        .as_ref()
        .map_or(TriadCalibration::identity(), |f| f.cal);
    let worst = if means.len() >= 9 {
        accel::covariance_of(&jacobian(&means, &at, g)).and_then(|(_, std)| accel::worst(&std, g))
    } else {
        None
    };
    let worst = worst.or((means.len() < 9).then_some((ACCEL_PARAM_NAMES[0], f64::INFINITY)));
    let determined = fitted.is_some() && worst.is_some_and(|(_, s)| s <= accel::UNDETERMINED);
    let norm_rms_mps2 = fitted.map(|f| {
        let s: f64 = f.norm_errors.iter().map(|e| e * e).sum();
        (s / f.norm_errors.len().max(1) as f64).sqrt()
    });
    LiveStatus {
        windows: windows.len(),
        orientations,
        worst: worst.filter(|(_, s)| s.is_finite()),
        determined,
        norm_rms_mps2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::free::sim::{simulate_free, FreeSim};
    use crate::calib::free::still::still_windows;
    use crate::calib::plan::Detection;
    use crate::calib::sim::Truth;

    #[test]
    fn more_windows_determine_more_and_a_fit_gives_a_residual() {
        let sim = FreeSim::default();
        let s = simulate_free(&sim, Truth::random(8), 8);
        let w = still_windows(&s.samples, 100.0, &sim.plan(), &Detection::default());
        let few = status(&w[..5], 9.80665);
        assert_eq!(few.windows, 5);
        assert!(few.worst.is_none() && !few.determined && few.norm_rms_mps2.is_none());
        let all = status(&w, 9.80665);
        assert!(all.determined, "{all:?}");
        let (_, sigma) = all.worst.unwrap();
        assert!(sigma < 1e-3, "{all:?}");
        // A 150 µg/√Hz unit: its windows' norms agree to a few mm/s².
        assert!(all.norm_rms_mps2.unwrap() < 0.005, "{all:?}");
        // Random orientations: a few fall within 10° of an earlier one.
        assert!(
            all.orientations >= 12 && all.orientations <= all.windows,
            "{all:?}"
        );
    }
}
