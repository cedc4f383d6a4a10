//! The magnetometer of a free session, no egui: the simulated unit's magnetometer,
//! the live coverage and MotionCal's four figures while the unit is turned ([`live`], on the
//! free capture's worker), and the fit of the session as `memscal fit --plan free` runs it
//! ([`fit_mag`]), with the clouds and the norm residual the Results page draws.

use crate::calib::core::samples::Samples;
use crate::calib::free::FreeReport;
use crate::calib::mag::figures::{
    self, MotionCalFigures, FIT_ERROR_MAX_PCT, GAPS_MAX_PCT, VARIANCE_MAX_PCT, WOBBLE_MAX_PCT,
};
use crate::calib::mag::{self, MagError, MagFit, MagSettings};
use crate::calib::plan::Plan;
use crate::calib::sim::mag::MagSim;
use nalgebra::{Matrix3, Unit, UnitQuaternion, Vector3};

/// The live fit runs on at most this many samples (taken evenly over the session), so that a
/// pass costs the same after ten minutes as after one: MotionCal keeps 650.
pub const LIVE_POINTS: usize = 800;
/// The live regions and figures are over at most this many samples (evenly over the session):
/// a pass's work stays bounded however long the session runs.
pub const LIVE_FIGURE_POINTS: usize = 20_000;
/// The live fit is not tried before the field's readings spread this far (µT, the smallest
/// standard deviation across any direction): a fit of readings on a point or a circle finds no
/// ellipsoid, after a long search that would hold the worker up.
pub const MIN_SPREAD_UT: f64 = 5.0;
/// The Results page draws at most this many points of each cloud.
pub const CLOUD_POINTS: usize = 1500;
/// The norm residual's trace has at most this many points.
pub const TRACE_POINTS: usize = 2000;

/// The wizard's simulated unit's magnetometer: 20 µT or so of hard iron, a few per cent of soft
/// iron, the chip turned 1.5° against the accelerometer, in a 50 µT field dipping 60°, with
/// 0.15 µT of noise per axis. The truth its tests check the exported calibration against.
pub fn sim_mag() -> MagSim {
    let soft = Matrix3::new(
        1.030, 0.020, -0.012, //
        0.020, 0.965, 0.015, //
        -0.012, 0.015, 1.010,
    );
    let axis = Unit::new_normalize(Vector3::new(0.3, -0.5, 0.8));
    let turn = UnitQuaternion::from_axis_angle(&axis, 1.5f64.to_radians());
    MagSim {
        field_ut: 50.0,
        dip_deg: 60.0,
        noise_ut: 0.15,
        distortion: soft * turn.to_rotation_matrix().into_inner(),
        hard_iron: Vector3::new(18.0, -22.0, 14.0),
        ..MagSim::default()
    }
}

/// The field the fit is told, as `memscal fit` takes it: the plan's `[magnetometer] field_ut`.
pub fn settings(plan: &Plan) -> MagSettings {
    MagSettings {
        field_ut: plan.magnetometer.as_ref().and_then(|m| m.field_ut),
    }
}

/// Whether any sample has a field.
pub fn has_mag(samples: &Samples) -> bool {
    samples.has_mag()
}

/// One of MotionCal's figures against its threshold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Judged {
    /// Its name.
    pub name: &'static str,
    /// The figure, %.
    pub value: f64,
    /// MotionCal's threshold, %: the figure passes below it.
    pub limit: f64,
}

impl Judged {
    /// Below its threshold (a figure that is not a number is not).
    pub fn pass(&self) -> bool {
        self.value.is_finite() && self.value < self.limit
    }
}

/// The four figures against their thresholds, in MotionCal's order.
pub fn judged(f: &MotionCalFigures) -> [Judged; 4] {
    [
        ("gaps", f.gaps_pct, GAPS_MAX_PCT),
        ("magnitude variance", f.variance_pct, VARIANCE_MAX_PCT),
        ("wobble", f.wobble_pct, WOBBLE_MAX_PCT),
        ("fit error", f.fit_error_pct, FIT_ERROR_MAX_PCT),
    ]
    .map(|(name, value, limit)| Judged { name, value, limit })
}

/// The magnetometer followed live: which of MotionCal's 100 regions of the sphere the field
/// has pointed into, and the four figures of a fit so far.
#[derive(Clone, Debug, PartialEq)]
pub struct MagLive {
    /// Samples with a field so far.
    pub samples: usize,
    /// Samples in each region ([`figures::region`]) of the field's direction, of at most
    /// [`LIVE_FIGURE_POINTS`] taken evenly: corrected by the live fit when there is one, raw
    /// before.
    pub regions: Vec<usize>,
    /// Whether `regions` are of the corrected field.
    pub corrected: bool,
    /// The field's direction now (the last sample's, as `regions`), unit length.
    pub now: Option<Vector3<f64>>,
    /// The four figures of the live fit over the samples of `regions`, once there is one.
    pub figures: Option<MotionCalFigures>,
    /// The field the live fit reads, µT.
    pub field_ut: Option<f64>,
    /// Why there is no live fit yet.
    pub why: Option<String>,
}

/// The finite fields of `samples`.
fn fields(samples: &Samples) -> Vec<Vector3<f64>> {
    samples
        .mags(0..samples.len())
        .filter_map(|m| m.get())
        .filter(|m| m.iter().all(|v| v.is_finite()))
        .collect()
}

/// Every `k`-th sample with a field, at most `n` of them.
fn evenly(samples: &Samples, n: usize) -> Samples {
    let with: Vec<usize> = (0..samples.len())
        .filter(|&k| samples.mag(k).is_some())
        .collect();
    let step = with.len().div_ceil(n.max(1)).max(1);
    samples.pick(with.into_iter().step_by(step))
}

/// The smallest standard deviation of the points across any direction, µT.
fn spread(points: &[Vector3<f64>]) -> f64 {
    let n = points.len().max(1) as f64;
    let mean = points.iter().sum::<Vector3<f64>>() / n;
    let cov = points
        .iter()
        .map(|p| (p - mean) * (p - mean).transpose())
        .sum::<Matrix3<f64>>()
        / n;
    cov.symmetric_eigenvalues().min().max(0.0).sqrt()
}

fn count_regions(directions: impl Iterator<Item = Vector3<f64>>) -> Vec<usize> {
    let mut count = vec![0usize; figures::REGIONS];
    for d in directions {
        if let Some(u) = d.try_normalize(1e-12) {
            count[figures::region(&u)] += 1;
        }
    }
    count
}

/// The live state of the magnetometer from the samples so far (`None` without a field). The
/// fit runs on [`LIVE_POINTS`] samples at most, the regions and figures on
/// [`LIVE_FIGURE_POINTS`]: bounded work, whatever the session's length.
pub fn live(samples: &Samples, plan: &Plan) -> Option<MagLive> {
    let count = samples
        .mags(0..samples.len())
        .filter(|m| m.is_some())
        .count();
    if count == 0 {
        return None;
    }
    let raw = fields(&evenly(samples, LIVE_FIGURE_POINTS));
    let sub = evenly(samples, LIVE_POINTS);
    let fit = (spread(&fields(&sub)) >= MIN_SPREAD_UT)
        .then(|| mag::fit(&sub, &[], &settings(plan)).ok())
        .flatten()
        .filter(|f| f.field_ut.is_finite() && f.field_ut > 0.0);
    let Some(fit) = fit else {
        let why = if count < mag::MIN_SAMPLES {
            format!("{count} samples with a field so far")
        } else {
            "the field has not turned through enough attitudes for a fit yet".into()
        };
        return Some(MagLive {
            samples: count,
            regions: count_regions(raw.iter().copied()),
            corrected: false,
            now: raw.last().and_then(|m| m.try_normalize(1e-12)),
            figures: None,
            field_ut: None,
            why: Some(why),
        });
    };
    let corrected: Vec<Vector3<f64>> = raw.iter().map(|x| fit.apply(x)).collect();
    Some(MagLive {
        samples: count,
        regions: count_regions(corrected.iter().copied()),
        corrected: true,
        now: corrected.last().and_then(|m| m.try_normalize(1e-12)),
        figures: Some(figures::figures(&corrected, fit.field_ut)),
        field_ut: Some(fit.field_ut),
        why: None,
    })
}

/// The magnetometer's fit of a free session and what the Results page draws of it.
pub struct MagOutcome {
    /// The fit, aligned to the accelerometer by the still windows, or why there is none: a
    /// refusal refuses the calibration, as `memscal fit` does.
    pub fit: Result<MagFit, MagError>,
    /// Raw readings, µT, at most [`CLOUD_POINTS`] of them, evenly over the session.
    pub raw: Vec<Vector3<f64>>,
    /// The same readings corrected (empty without a fit), µT.
    pub corrected: Vec<Vector3<f64>>,
    /// `[t, |corrected| − field]`, s from the first sample and µT, at most [`TRACE_POINTS`].
    pub residual: Vec<[f64; 2]>,
}

/// The magnetometer of a free session, when its samples have a field: the fit of `memscal fit
/// --plan free` (the still windows of `report` through its accelerometer calibration).
pub fn fit_mag(samples: &Samples, report: &FreeReport, plan: &Plan) -> Option<MagOutcome> {
    if !has_mag(samples) {
        return None;
    }
    let windows = mag::windows::from_still(&report.windows, &report.accel.cal);
    // Checked on heading as `memscal fit --plan free` is: declined when it turns the field
    // worse than the raw readings (docs/estimators.md).
    let fit = mag::fit_checked(samples, &windows, &settings(plan), &report.gyro.cal);
    let cloud = evenly(samples, CLOUD_POINTS);
    let raw: Vec<Vector3<f64>> = fields(&cloud);
    let (corrected, residual) = match &fit {
        Ok(f) => {
            let t0 = samples.first().map_or(0.0, |s| s.t_s);
            let residual = evenly(samples, TRACE_POINTS)
                .readings()
                .filter_map(|s| {
                    s.mag
                        .get()
                        .map(|m| [s.t_s - t0, f.apply(&m).norm() - f.field_ut])
                })
                .collect();
            (raw.iter().map(|x| f.apply(x)).collect(), residual)
        }
        Err(_) => (Vec::new(), Vec::new()),
    };
    Some(MagOutcome {
        fit,
        raw,
        corrected,
        residual,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::free::sim::{simulate_free, FreeSim};
    use crate::calib::free::still::still_windows;
    use crate::calib::sim::Truth;

    fn session(poses: usize) -> (Samples, Plan) {
        session_with(poses, sim_mag())
    }

    fn session_with(poses: usize, mag: MagSim) -> (Samples, Plan) {
        let mut sim = FreeSim {
            poses,
            ..FreeSim::default()
        };
        sim.config.rate_hz = 100.0;
        sim.config.mag = Some(mag);
        let s = simulate_free(&sim, Truth::random(3), 3);
        let mut plan = Plan::free();
        plan.free = Some(Box::new(sim.plan()));
        (s.samples, plan)
    }

    #[test]
    fn the_live_figures_pass_on_a_covered_session_and_gaps_fall_as_it_grows() {
        let (samples, plan) = session(40);
        let whole = live(&samples, &plan).expect("a field");
        let f = whole.figures.expect("a live fit");
        assert!(judged(&f).iter().all(Judged::pass), "{f:?}");
        assert!(whole.corrected && whole.samples == samples.len());
        let binned = whole.regions.iter().sum::<usize>();
        assert!(
            binned <= LIVE_FIGURE_POINTS && binned * 2 > LIVE_FIGURE_POINTS,
            "{binned}"
        );
        let field = whole.field_ut.unwrap_or(f64::NAN);
        assert!((30.0..70.0).contains(&field), "{field}");
        // A sixth of the session covers less of the sphere.
        let part = live(&samples.range(0..samples.len() / 6), &plan).expect("a field");
        let gaps = part.figures.map_or(100.0, |f| f.gaps_pct);
        assert!(gaps > f.gaps_pct + 10.0, "{gaps} vs {}", f.gaps_pct);
        // No field: nothing to say.
        let bare = Samples::from(samples.rows.clone());
        assert!(live(&bare, &plan).is_none());
    }

    #[test]
    fn a_magnet_passing_is_named_with_its_time_and_the_fit_finds_the_truth() {
        let mut m = sim_mag();
        m.magnets.push(crate::calib::sim::mag::Magnet {
            start_s: 35.0,
            duration_s: 1.5,
            peak_ut: Vector3::new(18.0, -12.0, 20.0),
        });
        let (samples, plan) = session_with(24, m.clone());
        let free = plan.free.as_deref().expect("a free plan");
        let windows = still_windows(&samples, 100.0, free, &plan.detection);
        let report = crate::calib::free::fit(
            &samples,
            100.0,
            &windows,
            free,
            plan.gravity(),
            &crate::calib::estimate::quality::Limits::default(),
        )
        .expect("a free fit");
        let out = fit_mag(&samples, &report, &plan).expect("a field");
        let fit = out.fit.expect("a fit");
        let span = fit.outliers.first().expect("the magnet's span");
        assert!((34.9..36.5).contains(&span.start_s), "{span:?}");
        assert!(
            fit.warnings
                .iter()
                .any(|w| w.contains("magnet or a tool passing")
                    && w.contains(&format!("{:.2}", span.start_s))),
            "{:?}",
            fit.warnings
        );
        let db = (fit.hard_iron - m.hard_iron).amax();
        assert!(db < 0.3, "hard iron off by {db} µT");
        assert_eq!(out.corrected.len(), out.raw.len());
        assert!(out.raw.len() <= CLOUD_POINTS && out.residual.len() <= TRACE_POINTS);
        // The field the corrected cloud lies on, away from the magnet.
        let off = out
            .residual
            .iter()
            .filter(|[t, _]| !(30.0..40.0).contains(t))
            .map(|[_, r]| r.abs())
            .fold(0.0, f64::max);
        assert!(off < 1.5, "{off} µT");
    }
}
