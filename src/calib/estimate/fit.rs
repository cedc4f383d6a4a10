//! One calibration run: coverage checks, the three estimators on the same segments, quality.

use crate::calib::core::axis::SignedAxis;
use crate::calib::core::model::Triad;
use crate::calib::core::samples::Sample;
use crate::calib::estimate::ft::{self, FtResult, FtSettings};
use crate::calib::estimate::handedness::{self, Handedness, Reversed};
pub use crate::calib::estimate::join::{InTurn, Join};
use crate::calib::estimate::ls::{self, Estimate, LsError, LsSettings, ModelScope, Observation};
use crate::calib::estimate::quality::{self, LimitBreak, Limits, SegmentResidual};
use crate::calib::estimate::rls::{self, RlsNoise, RlsResult, RlsSettings, Span};
use crate::calib::plan::coverage::{self, Coverage, Gap};
use crate::calib::plan::segments::{Segment, SegmentKind, SegmentStats};
use crate::calib::plan::Plan;

/// The estimator whose result goes into the top-level blocks of a calibration file.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Default,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Batch least squares on the segment means (method.md §4.1): the reference result, whose 1σ
    /// are tested for coverage.
    // `value(help = None)` on each variant: these docs are for the code, and `--method`'s help
    // keeps listing the bare names.
    #[value(help = None::<&str>)]
    #[default]
    Ls,
    /// Recursive least squares, sample by sample (method.md §4.2).
    #[value(help = None::<&str>)]
    Rls,
    /// The Fourier-transform method's refined variant (method.md §4.3).
    #[value(help = None::<&str>)]
    Ft,
}

impl Method {
    /// The method's name on the command line and in files: `ls`, `rls`, `ft`.
    pub fn name(self) -> &'static str {
        match self {
            Method::Ls => "ls",
            Method::Rls => "rls",
            Method::Ft => "ft",
        }
    }

    /// The three methods, in the order results show them.
    pub const ALL: [Method; 3] = [Method::Ls, Method::Rls, Method::Ft];
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| format!("unknown method '{s}': expected ls, rls or ft"))
    }
}

/// How [`fit`] runs: the coverage rule, each estimator's settings, the sanity limits, the noise
/// record and how the rate table's mountings are read.
#[derive(Clone, Debug, Default)]
pub struct FitSettings {
    /// Which gaps in the segments refuse the fit and which are only warned about.
    pub coverage: Coverage,
    /// Batch least squares: what it regresses on and how it estimates the noise.
    pub ls: LsSettings,
    /// Recursive least squares: prior, measurement noise, forgetting, trajectory length.
    pub rls: RlsSettings,
    /// The Fourier method: block averaging and which bins are used.
    pub ft: FtSettings,
    /// Sanity limits: a result outside them is rejected ([`FitReport::accepted`]), not refused.
    pub limits: Limits,
    /// A noise record (`fit --noise noise.json`): each segment mean's 1σ is its Allan deviation
    /// at the segment's length (`calib::uncertainty`).
    pub noise: Option<crate::calib::estimate::uncertainty::NoiseRecord>,
    /// Keep the plan's nominal axes for the rate steps instead of reading each mounting's from
    /// the accelerometer ([`crate::calib::estimate::mounting`]): a hand turn is not a mounting (the unit is held,
    /// so its axis during the turn is not the one it rests on).
    pub nominal_axes: bool,
}

/// Everything the three estimators say about one triad.
#[derive(Clone, Debug)]
pub struct TriadFit {
    /// The triad these results are of.
    pub triad: Triad,
    /// The batch least-squares estimate: the reference result, with the 1σ that are tested.
    pub ls: Estimate,
    /// The recursive least-squares result, with its convergence trajectory.
    pub rls: RlsResult,
    /// The Fourier method's result (both variants), with its spectrum.
    pub ft: FtResult,
    /// The segments this triad used (index into the fit's list), with their statistics.
    pub items: Vec<(usize, Segment, SegmentStats)>,
    /// Each used segment's residual figures under the LS calibration, in `items` order.
    pub residuals: Vec<SegmentResidual>,
    /// RMS residual of each corrected axis (x, y, z) over every sample of the used segments under
    /// the LS calibration, m/s² or rad/s.
    pub residual_rms: [f64; 3],
    /// What the operator should know about this triad's result, one sentence each (noise notes,
    /// rates not steady, a method off LS by over 3σ, segment means scattering beyond their
    /// noise); none of it rejects the result.
    pub warnings: Vec<String>,
    /// Broken sanity limits: a non-empty list rejects the result.
    pub rejections: Vec<LimitBreak>,
    /// Where the LS 1σ's noise model came from, and the readings' quantisation.
    pub noise: crate::calib::estimate::uncertainty::NoiseSummary,
}

impl TriadFit {
    /// The estimate of `method`: LS's, RLS's final one, or the Fourier method's refined variant.
    pub fn estimate(&self, method: Method) -> &Estimate {
        match method {
            Method::Ls => &self.ls,
            Method::Rls => &self.rls.estimate,
            Method::Ft => &self.ft.refined,
        }
    }

    /// Residuals per segment of one method's result.
    pub fn residuals_of(&self, est: &Estimate, plan: &Plan) -> Vec<SegmentResidual> {
        quality::segment_residuals(&est.cal, self.triad, plan, &self.items)
    }
}

/// What one calibration run gives: both triads' results, the segments, the run's warnings, the
/// handedness check (the long holds' Allan curves are in the `HoldCurves` it was given).
#[derive(Clone, Debug)]
pub struct FitReport {
    /// The accelerometer's results.
    pub accel: TriadFit,
    /// The gyroscope's results (its offset alone when the plan has no rate steps).
    pub gyro: TriadFit,
    /// The segments the fit was given, in order: what every `segment` index refers to.
    pub segments: Vec<Segment>,
    /// What the operator should know about the whole run, one sentence each (a kind held twice,
    /// motion during a hold, coverage warnings, the mountings read); none of it rejects the result.
    pub warnings: Vec<String>,
    /// Each move between segments, integrated, against the accelerometer's gravity direction.
    pub handedness: Handedness,
}

impl FitReport {
    /// Every reason not to trust the result; empty when it is accepted.
    pub fn rejections(&self) -> Vec<LimitBreak> {
        self.accel
            .rejections
            .iter()
            .chain(&self.gyro.rejections)
            .cloned()
            .collect()
    }

    /// Whether the result breaks no sanity limit ([`FitReport::rejections`] is empty).
    pub fn accepted(&self) -> bool {
        self.rejections().is_empty()
    }
}

/// Why [`fit`] gives no result at all (as opposed to a rejected one).
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// The segments cannot determine the result; each names what is missing.
    #[error("calibration refused:\n  {}", lines(.0))]
    Refused(Vec<Refusal>),
}

fn lines(r: &[Refusal]) -> String {
    r.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join("\n  ")
}

/// One reason the segments cannot give a calibration.
#[derive(Clone, Debug, PartialEq)]
pub enum Refusal {
    /// A segment's sample range lies outside the recording.
    BadSpan {
        /// The segment's index in the list given to the fit (from 0; the message counts from 1).
        segment: usize,
        /// What the segment is labelled.
        kind: SegmentKind,
        /// Its first sample.
        start: usize,
        /// One past its last sample.
        end: usize,
        /// How many samples the recording has.
        samples: usize,
    },
    /// A segment's gravity points away from its label.
    PoseMismatch {
        /// The segment's index in the list given to the fit (from 0; the message counts from 1).
        segment: usize,
        /// What the segment is labelled.
        kind: SegmentKind,
        /// The axis nearest to the segment's mean specific force (the axis that is up).
        read: SignedAxis,
        /// The angle between the mean specific force and `read`, degrees.
        angle_deg: f64,
        /// The angle between it and the labelled pose's axis, degrees (over the tolerance).
        off_deg: f64,
        /// The limit, [`Limits::pose_tolerance_deg`], degrees.
        tolerance_deg: f64,
    },
    /// The segments leave parameters undetermined or unchecked.
    Coverage(Gap),
    /// An estimator could not solve.
    Solver {
        /// The triad whose estimator failed.
        triad: Triad,
        /// The estimator's message (an [`LsError`]).
        error: String,
    },
    /// A gyroscope axis turns the other way from what the accelerometer saw.
    GyroReversed(Reversed),
    /// A chamber session's plateaus cannot give a thermal model.
    Thermal(crate::calib::plan::thermal::ThermalError),
    /// A rate segment's gyro reads a rate about its mounting axis far from its label.
    RateMismatch {
        /// The segment's index in the list given to the fit (from 0; the message counts from 1).
        segment: usize,
        /// What the segment is labelled (a rate step).
        kind: SegmentKind,
        /// The mean raw gyro reading about the mounting axis, °/s.
        read_dps: f64,
        /// The difference from the label allowed: 10 °/s plus 10 % of the labelled rate.
        tolerance_dps: f64,
    },
}

impl Refusal {
    /// Whether redoing rate-table steps (rather than poses) answers it.
    pub fn needs_rate_steps(&self) -> bool {
        match self {
            Refusal::Coverage(g) => g.needs_rate_steps(),
            Refusal::Solver { triad, .. } => *triad == Triad::Gyroscope,
            // The wiring or the protocol's axis signs, not the data: redo nothing before fixing.
            Refusal::GyroReversed(_) => false,
            Refusal::RateMismatch { .. } => true,
            Refusal::Thermal(_) => false,
            Refusal::BadSpan { kind, .. } | Refusal::PoseMismatch { kind, .. } => !kind.is_pose(),
        }
    }
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refusal::BadSpan {
                segment,
                kind,
                start,
                end,
                samples,
            } => write!(
                f,
                "segment {} ({}) spans samples {start}..{end} of {samples}",
                segment + 1,
                kind.label()
            ),
            Refusal::PoseMismatch {
                segment,
                kind,
                read,
                angle_deg,
                off_deg,
                tolerance_deg,
            } => {
                let expected = kind.up();
                let what = if *read == expected {
                    format!("is tilted {angle_deg:.1}°")
                } else {
                    format!("reads {read} up")
                };
                write!(
                    f,
                    "segment {} ({}) {what}, expected {expected} up ({off_deg:.1}° off, tolerance {tolerance_deg:.0}°)",
                    segment + 1,
                    kind.label()
                )
            }
            Refusal::Coverage(g) => write!(f, "{g}"),
            Refusal::Solver { triad, error } => write!(f, "{}: {error}", triad.name()),
            Refusal::GyroReversed(r) => write!(f, "{r}"),
            Refusal::Thermal(e) => write!(f, "{e}"),
            Refusal::RateMismatch {
                segment,
                kind,
                read_dps,
                tolerance_dps,
            } => {
                let SegmentKind::Rate { mounting, rate_dps } = *kind else {
                    return write!(f, "segment {} is not a rate step", segment + 1);
                };
                write!(
                    f,
                    "segment {} ({}) reads {read_dps:+.1} °/s about {mounting} (±{tolerance_dps:.0} °/s allowed)",
                    segment + 1,
                    kind.label()
                )?;
                if read_dps * rate_dps < 0.0 {
                    write!(f, ": it turned the other way — imucal's sections: --turn-deg 360 for counter-clockwise turns; a rate table: the sign of its rate; or the axis is mirrored")?;
                }
                Ok(())
            }
        }
    }
}

fn refuse(triad: Triad, e: LsError) -> FitError {
    FitError::Refused(vec![Refusal::Solver {
        triad,
        error: e.to_string(),
    }])
}

/// A segment whose gravity points far from its label is an error in the annotation, not data.
fn pose_checks(table: &Table, segments: &[Segment], limits: &Limits) -> Vec<Refusal> {
    let mut out = Vec::new();
    for (k, seg) in segments.iter().enumerate() {
        let st = table.get(k, Triad::Accelerometer);
        let expected = seg.kind.up();
        if let Some((read, angle)) = crate::calib::core::axis::SignedAxis::nearest(&st.mean) {
            let off = st.mean.angle(&expected.unit()).to_degrees();
            if off > limits.pose_tolerance_deg {
                out.push(Refusal::PoseMismatch {
                    segment: k,
                    kind: seg.kind,
                    read,
                    angle_deg: angle.to_degrees(),
                    off_deg: off,
                    tolerance_deg: limits.pose_tolerance_deg,
                });
            }
        }
    }
    out
}

/// A rate step's label must be what its gyro reads about the mounting axis, to within the raw
/// gyro's own errors (a few per cent of scale and a few °/s of offset): a segments file with two
/// labels swapped is an error in the annotation, not data (its fit once passed with k = 0.97).
fn rate_checks(table: &Table, segments: &[Segment]) -> Vec<Refusal> {
    let mut out = Vec::new();
    for (k, seg) in segments.iter().enumerate() {
        let SegmentKind::Rate { mounting, rate_dps } = seg.kind else {
            continue;
        };
        let st = table.get(k, Triad::Gyroscope);
        let read_dps = st.mean.dot(&mounting.unit()).to_degrees();
        let tolerance_dps = 10.0 + 0.1 * rate_dps.abs();
        if (read_dps - rate_dps).abs() > tolerance_dps {
            out.push(Refusal::RateMismatch {
                segment: k,
                kind: seg.kind,
                read_dps,
                tolerance_dps,
            });
        }
    }
    out
}

/// The checks of each segment's label against its data (gravity along the pose, the gyro's
/// rate about the mounting): for a caller that fits segments other than through [`fit`].
pub fn label_checks(samples: &[Sample], segments: &[Segment], limits: &Limits) -> Vec<Refusal> {
    let inside: Vec<Segment> = segments
        .iter()
        .map(|s| Segment {
            end: s.end.min(samples.len()),
            start: s.start.min(s.end).min(samples.len()),
            ..*s
        })
        .collect();
    let table = Table::of(samples, &inside);
    let mut out = pose_checks(&table, segments, limits);
    out.extend(rate_checks(&table, segments));
    out
}

/// Each segment's statistics on both triads, in `segments` order, from one pass over its
/// span: the label checks, the motion check and both triads' fits read them (they were five
/// passes over every sample of a session).
struct Table {
    stats: Vec<[SegmentStats; 2]>,
}

impl Table {
    /// The statistics of `segments`, whose spans must lie inside `samples`.
    fn of(samples: &[Sample], segments: &[Segment]) -> Table {
        Table {
            stats: segments
                .iter()
                .map(|s| SegmentStats::both(&samples[s.start..s.end]))
                .collect(),
        }
    }

    /// Segment `k`'s statistics on `triad`.
    fn get(&self, k: usize, triad: Triad) -> SegmentStats {
        self.stats[k][match triad {
            Triad::Accelerometer => 0,
            Triad::Gyroscope => 1,
        }]
    }
}

/// Within-segment spread far above the others: the unit moved during the hold.
fn motion_checks(table: &Table, segments: &[Segment]) -> Vec<String> {
    let spreads: Vec<f64> = (0..segments.len())
        .map(|k| table.get(k, Triad::Accelerometer).std().norm())
        .collect();
    let mut sorted = spreads.clone();
    sorted.sort_by(f64::total_cmp);
    let Some(&median) = sorted.get(sorted.len() / 2) else {
        return Vec::new();
    };
    spreads
        .iter()
        .enumerate()
        .filter(|(_, &s)| s > 5.0 * median && median > 0.0)
        .map(|(k, s)| {
            format!(
                "segment {} ({}): accelerometer spread {s:.4} m/s² is {:.1}× the median: motion during the hold",
                k + 1,
                segments[k].kind.label(),
                s / median
            )
        })
        .collect()
}

/// Calibrate both triads from `samples` (at `rate_hz`) cut into `segments` under `plan`: first
/// every check (spans, labels, handedness, coverage), then LS, RLS and FT on the same segments,
/// their 1σ and the quality figures. A refusal lists every problem the checks found.
pub fn fit(
    samples: &[Sample],
    rate_hz: f64,
    segments: &[Segment],
    plan: &Plan,
    settings: &FitSettings,
) -> Result<FitReport, FitError> {
    let holds = crate::calib::estimate::uncertainty::HoldCurves::default();
    fit_with(samples, rate_hz, segments, plan, settings, &holds, &InTurn)
}

/// [`fit`] with RLS run through `join` beside LS and FT (the same result either way: the
/// halves share nothing but their inputs), reading the long holds' Allan curves from `holds`
/// (those not there yet are computed into it). RLS is a pass over every sample of the
/// segments, a third of a large session's fit.
pub fn fit_with(
    samples: &[Sample],
    rate_hz: f64,
    segments: &[Segment],
    plan: &Plan,
    settings: &FitSettings,
    holds: &crate::calib::estimate::uncertainty::HoldCurves,
    join: &(impl Join + Sync),
) -> Result<FitReport, FitError> {
    let (mut warnings, handedness, table) = checks(samples, rate_hz, segments, plan, settings)?;
    let has_rates = segments.iter().any(|s| !s.kind.is_pose());
    let gyro_scope = if plan.gyroscope.is_some() && has_rates {
        ModelScope::Full
    } else {
        ModelScope::OffsetOnly
    };
    let acc = Prepared::new(
        &table,
        segments,
        plan,
        Triad::Accelerometer,
        ModelScope::Full,
        None,
    );
    let cx = Context {
        samples,
        rate_hz,
        plan,
        settings,
        holds,
    };
    let acc_job = acc.job(&settings.rls);
    let beside = join.side_by_side();
    // The accelerometer's filter starts as soon as its spans are known, beside the rest; the
    // gyroscope's references wait for the mountings' axes. Each filter is a pass of its own
    // where cores are free, both in one pass otherwise (the filters share nothing: the same
    // results either way).
    let (acc_rls, rest) = join.join(
        || beside.then(|| rls::run_many(samples, std::slice::from_ref(&acc_job), &settings.rls)),
        || the_rest(&cx, &table, segments, gyro_scope, acc, &acc_job, join),
    );
    let (mounting_warnings, filters, (accel, gyro)) = rest?;
    warnings.extend(mounting_warnings);
    let mut filters = acc_rls.into_iter().flatten().chain(filters);
    let (Some(acc_rls), Some(gyr_rls)) = (filters.next(), filters.next()) else {
        unreachable!("run_many returns one result per job")
    };
    let (accel, gyro) = (accel.with_rls(acc_rls), gyro.with_rls(gyr_rls));
    if gyro_scope == ModelScope::OffsetOnly {
        warnings.push("gyroscope: no rate steps, only the bias is estimated (scale 1, misalignment 0 assumed)".into());
    }
    Ok(FitReport {
        accel,
        gyro,
        segments: segments.to_vec(),
        warnings,
        handedness,
    })
}

/// The mountings' warnings, the filters still to join (the gyroscope's, or both in turn) and
/// both triads' LS and FT.
type Rest = (Vec<String>, Vec<RlsResult>, (LsFt, LsFt));

/// What follows the accelerometer's spans: the mountings' axes (their warnings), the gyroscope's
/// filter (both filters when the halves run in turn) beside both triads' LS and FT.
fn the_rest(
    cx: &Context,
    table: &Table,
    segments: &[Segment],
    gyro_scope: ModelScope,
    acc: Prepared,
    acc_job: &rls::Job,
    join: &(impl Join + Sync),
) -> Result<Rest, FitError> {
    let (samples, plan, settings) = (cx.samples, cx.plan, cx.settings);
    // Read before the gyroscope's references are set: the plain fit of the poses is enough to
    // point each mounting's axis (the full fit's 1σ are added to the gyroscope's below).
    let mountings = (gyro_scope == ModelScope::Full && !settings.nominal_axes)
        .then(|| {
            read_mountings(
                samples, cx.rate_hz, segments, plan, settings, &acc, cx.holds,
            )
        })
        .flatten();
    let gyr = Prepared::new(
        table,
        segments,
        plan,
        Triad::Gyroscope,
        gyro_scope,
        mountings.as_ref(),
    );
    let gyr_job = gyr.job(&settings.rls);
    let (filters, fits) = join.join(
        || match join.side_by_side() {
            true => rls::run_many(samples, std::slice::from_ref(&gyr_job), &settings.rls),
            false => rls::run_many(samples, &[acc_job.clone(), gyr_job.clone()], &settings.rls),
        },
        || -> Result<_, FitError> {
            let accel = fit_triad(cx, acc, None)?;
            let shared = mountings.as_ref().map(|m| {
                let kinds: Vec<SegmentKind> = gyr.items.iter().map(|(_, s, _)| s.kind).collect();
                crate::calib::estimate::mounting::shared_errors(
                    &kinds,
                    &gyr.obs,
                    m,
                    &accel.ls,
                    plan.gravity(),
                )
            });
            let read = mountings.as_ref().zip(shared.as_ref());
            Ok((accel, fit_triad(cx, gyr, read)?))
        },
    );
    let warnings = mountings.iter().flat_map(|m| m.warnings.iter().cloned());
    Ok((warnings.collect(), filters, fits?))
}

/// Every check before the fit: spans inside the recording, the poses' and rates' labels, the
/// gyroscope's handedness, the plan's coverage. A refusal names each problem; what passes
/// returns the warnings so far and the handedness verdict.
fn checks(
    samples: &[Sample],
    rate_hz: f64,
    segments: &[Segment],
    plan: &Plan,
    settings: &FitSettings,
) -> Result<(Vec<String>, handedness::Handedness, Table), FitError> {
    let bad: Vec<Refusal> = segments
        .iter()
        .enumerate()
        .filter(|(_, s)| s.end > samples.len() || s.start >= s.end)
        .map(|(k, s)| Refusal::BadSpan {
            segment: k,
            kind: s.kind,
            start: s.start,
            end: s.end,
            samples: samples.len(),
        })
        .collect();
    if !bad.is_empty() {
        return Err(FitError::Refused(bad));
    }
    let table = Table::of(samples, segments);
    let mut refusals = pose_checks(&table, segments, &settings.limits);
    refusals.extend(rate_checks(&table, segments));
    // Before the rate steps are trusted: they are labelled by the sign the gyro itself reads,
    // so only the moves can tell a reversed axis (k ≈ +1 there) from a right one.
    let handedness = handedness::check(samples, &handedness::windows_of(segments), rate_hz);
    refusals.extend(handedness.reversed().into_iter().map(Refusal::GyroReversed));
    let acc_cov = coverage::accelerometer(segments, plan, settings.coverage);
    let gyr_cov = coverage::gyroscope(segments, plan, settings.coverage);
    refusals.extend(acc_cov.refusals.iter().cloned().map(Refusal::Coverage));
    refusals.extend(gyr_cov.refusals.iter().cloned().map(Refusal::Coverage));
    if !refusals.is_empty() {
        return Err(FitError::Refused(refusals));
    }
    let mut warnings = coverage::repeated(segments);
    warnings.extend(motion_checks(&table, segments));
    warnings.extend(acc_cov.warnings.iter().map(|g| g.to_string()));
    warnings.extend(gyr_cov.warnings.iter().map(|g| g.to_string()));
    Ok((warnings, handedness, table))
}

/// Each rate-table mounting's axis read from the accelerometer's plain fit of the poses (enough
/// to point it; the full fit's 1σ reach the gyroscope through the shared errors), with the
/// error of that reading; `None` when the poses cannot be fitted.
fn read_mountings(
    samples: &[Sample],
    rate_hz: f64,
    segments: &[Segment],
    plan: &Plan,
    settings: &FitSettings,
    acc: &Prepared,
    holds: &crate::calib::estimate::uncertainty::HoldCurves,
) -> Option<crate::calib::estimate::mounting::Mountings> {
    let e = ls::fit(&acc.obs, ModelScope::Full, LsSettings::default()).ok()?;
    let m = crate::calib::estimate::mounting::read(samples, segments, &e.cal, plan.gravity());
    let record = settings.noise.as_ref().map(|r| r.of(Triad::Accelerometer));
    Some(with_mean_errors(
        m, samples, rate_hz, &acc.items, record, holds,
    ))
}

/// What every triad's fit reads.
struct Context<'a> {
    samples: &'a [Sample],
    rate_hz: f64,
    plan: &'a Plan,
    settings: &'a FitSettings,
    holds: &'a crate::calib::estimate::uncertainty::HoldCurves,
}

/// One triad's segments, statistics and references: computed once, used by every method.
struct Prepared {
    triad: Triad,
    scope: ModelScope,
    items: Vec<(usize, Segment, SegmentStats)>,
    obs: Vec<Observation>,
    spans: Vec<Span>,
}

impl Prepared {
    fn new(
        table: &Table,
        segments: &[Segment],
        plan: &Plan,
        triad: Triad,
        scope: ModelScope,
        mountings: Option<&crate::calib::estimate::mounting::Mountings>,
    ) -> Prepared {
        let reference = |s: &Segment| {
            crate::calib::estimate::mounting::reference(s, s.reference(triad, plan), mountings)
        };
        let items: Vec<(usize, Segment, SegmentStats)> = (0..segments.len())
            .filter(|&k| segments[k].used_for(triad))
            .map(|k| (k, segments[k], table.get(k, triad)))
            .collect();
        let obs = items
            .iter()
            .map(|(_, s, st)| Observation {
                stats: *st,
                reference: reference(s),
            })
            .collect();
        let mut spans: Vec<Span> = items
            .iter()
            .map(|(_, s, _)| Span {
                range: s.start..s.end,
                reference: reference(s),
            })
            .collect();
        spans.sort_by_key(|s| s.range.start);
        Prepared {
            triad,
            scope,
            items,
            obs,
            spans,
        }
    }

    fn job(&self, settings: &RlsSettings) -> rls::Job {
        let noise_var = match settings.noise {
            RlsNoise::FromData => rls::static_noise_var(&self.obs),
            RlsNoise::Fixed(v) => v,
        };
        rls::Job {
            triad: self.triad,
            spans: self.spans.clone(),
            noise_var,
            scope: self.scope,
        }
    }
}

/// Rate segments whose gyro spread is over 20× the median of the static poses': the rate was
/// not held constant. `None` when every rate segment is steady.
fn unsteady_rates(items: &[(usize, Segment, SegmentStats)]) -> Option<String> {
    let mut still: Vec<f64> = items
        .iter()
        .filter(|(_, s, _)| s.kind.is_pose())
        .map(|(_, _, st)| st.std().norm())
        .collect();
    still.sort_by(f64::total_cmp);
    let median = *still.get(still.len() / 2)?;
    let bad: Vec<String> = items
        .iter()
        .filter(|(_, s, st)| !s.kind.is_pose() && st.std().norm() > 20.0 * median)
        .map(|(k, s, _)| format!("segment {} ({})", k + 1, s.kind.label()))
        .collect();
    (!bad.is_empty() && median > 0.0).then(|| bad.join(", "))
}

/// A triad's LS and FT results and what follows from them, waiting for its RLS result.
struct LsFt {
    triad: Triad,
    scope: ModelScope,
    ls: Estimate,
    ft: FtResult,
    items: Vec<(usize, Segment, SegmentStats)>,
    n_obs: usize,
    residuals: Vec<SegmentResidual>,
    residual_rms: [f64; 3],
    notes: Vec<String>,
    rejections: Vec<LimitBreak>,
    noise: crate::calib::estimate::uncertainty::NoiseSummary,
    counts_std: Option<crate::calib::core::model::Params>,
}

impl LsFt {
    /// The triad's whole result once its RLS filter is done.
    fn with_rls(self, mut rls: RlsResult) -> TriadFit {
        // Poses that tilt (a hand, a fixture): RLS takes them as exact, as a count-weighted
        // LS does, so its 1σ are that fit's under LS's error model, not white-noise figures.
        if let Some(std) = &self.counts_std {
            rls.estimate.std = rls.estimate.std.zip_map(std, f64::max);
        }
        let mut warnings = self.notes;
        warnings.extend(method_warnings(
            self.triad,
            self.scope,
            &self.ls,
            [&rls.estimate, &self.ft.refined],
            &self.items,
            self.n_obs,
        ));
        TriadFit {
            triad: self.triad,
            ls: self.ls,
            rls,
            ft: self.ft,
            items: self.items,
            residuals: self.residuals,
            residual_rms: self.residual_rms,
            warnings,
            rejections: self.rejections,
            noise: self.noise,
        }
    }
}

fn fit_triad(
    cx: &Context,
    prepared: Prepared,
    mountings: Option<(
        &crate::calib::estimate::mounting::Mountings,
        &ls::SharedErrors,
    )>,
) -> Result<LsFt, FitError> {
    let Context {
        samples,
        rate_hz,
        plan,
        settings,
        holds,
    } = *cx;
    let Prepared {
        triad,
        scope,
        items,
        obs,
        spans,
    } = prepared;
    let context = crate::calib::estimate::uncertainty::LsContext {
        samples,
        rate_hz,
        triad,
        scope,
        settings: settings.ls,
        record: settings.noise.as_ref(),
        gravity: plan.gravity(),
        mountings,
        holds,
    };
    let outcome = crate::calib::estimate::uncertainty::fit_ls(&obs, &items, &context)
        .map_err(|e| refuse(triad, e))?;
    let ls = outcome.estimate;
    let noise = outcome.summary;
    let mut ft = ft::fit(samples, triad, &spans, scope, rate_hz, &settings.ft)
        .map_err(|e| refuse(triad, e))?;
    // Poses that tilt (a hand, a fixture): FT takes them as exact, as a count-weighted LS
    // does, so its 1σ are that fit's under LS's error model (RLS's likewise, in `with_rls`).
    if let Some(std) = &outcome.counts_std {
        ft.refined.std = ft.refined.std.zip_map(std, f64::max);
    }
    let residuals = quality::segment_residuals(&ls.cal, triad, plan, &items);
    let residual_rms = quality::overall_rms(&residuals);
    let rejections = quality::check_limits(&ls, triad, &settings.limits, plan.gravity());
    Ok(LsFt {
        triad,
        scope,
        ls,
        ft,
        n_obs: obs.len(),
        items,
        residuals,
        residual_rms,
        notes: outcome.notes.iter().map(|n| n.to_string()).collect(),
        rejections,
        noise,
        counts_std: outcome.counts_std,
    })
}

/// What a triad's result needs said: rates that were not steady (RLS and FT assume them), a
/// method that differs from LS by over 3σ (and why, where known), axes whose segment means
/// scatter beyond their noise.
fn method_warnings(
    triad: Triad,
    scope: ModelScope,
    ls: &ls::Estimate,
    others: [&ls::Estimate; 2],
    items: &[(usize, Segment, SegmentStats)],
    n_obs: usize,
) -> Vec<String> {
    let mut warnings = Vec::new();
    let unsteady = match triad {
        Triad::Gyroscope => unsteady_rates(items),
        Triad::Accelerometer => None,
    };
    let rls_why = match &unsteady {
        Some(_) => "",
        None => {
            " (RLS regresses sample by sample as the seed does, so reading noise pulls its scale \
             factors low by about σ²/|u|²; LS regresses on segment means and is free of that)"
        }
    };
    if let Some(list) = &unsteady {
        warnings.push(format!(
            "gyroscope: the rate is not steady in {list} (a hand turn, or a table still \
             spinning up): LS on segment means needs only each segment's mean rate, but RLS and FT \
             assume a constant one, so their gyroscope figures are not comparable"
        ));
    }
    for (name, other, why) in [("RLS", others[0], rls_why), ("FT", others[1], "")] {
        let agree = quality::agreement(ls, other);
        let (k, worst) = agree
            .iter()
            .enumerate()
            .fold((0, 0.0), |a, (k, &v)| if v > a.1 { (k, v) } else { a });
        if worst > 3.0 {
            let why = if k < 3 { why } else { "" };
            warnings.push(format!(
                "{}: {name} differs from LS by {worst:.1}σ on {}{why}",
                triad.name(),
                crate::calib::core::model::PARAM_NAMES[k]
            ));
        }
    }
    for (i, m) in ls.misfit.iter().enumerate() {
        let dof = n_obs.saturating_sub(if scope == ModelScope::Full { 4 } else { 1 });
        if dof > 0 && *m * dof as f64 > ls::chi2_q99(dof) {
            warnings.push(format!(
                "{}: the segment means of axis {} scatter {:.1}× more than the noise explains \
                 (pose or fixture errors, or a drifting bias); its 1σ figures are widened by {:.1}×",
                triad.name(),
                crate::calib::core::axis::AXIS_NAMES[i],
                m,
                m.sqrt()
            ));
        }
    }
    warnings
}

/// Set each axis's `MountingAxis::mean_var` from the accelerometer's noise model, as its fit
/// reads it (`record`, or a long hold among `poses`, or the segments' own scatter): the white
/// part of its steps' weighted mean (`Σ c_k² V_k`), and the drift between it and the poses' mean
/// (`−½ Σ a_i a_j D_ij` from the variogram `D`, `a` the steps' weights and `−1/P` on each pose).
fn with_mean_errors(
    mut mountings: crate::calib::estimate::mounting::Mountings,
    samples: &[Sample],
    rate_hz: f64,
    poses: &[(usize, Segment, SegmentStats)],
    record: Option<&crate::calib::estimate::uncertainty::AllanCurve>,
    holds: &crate::calib::estimate::uncertainty::HoldCurves,
) -> crate::calib::estimate::mounting::Mountings {
    let p = poses.len();
    if p == 0 {
        return mountings;
    }
    let mut items = poses.to_vec();
    let mut rows: Vec<Vec<(usize, f64)>> = Vec::new();
    for m in &mountings.axes {
        let mut row = Vec::new();
        for (s, c) in &m.weights {
            row.push((items.len(), *c));
            items.push((
                usize::MAX,
                *s,
                SegmentStats::of(&samples[s.start..s.end], Triad::Accelerometer),
            ));
        }
        rows.push(row);
    }
    let (errors, variogram, _) = crate::calib::estimate::uncertainty::segment_errors(
        samples,
        rate_hz,
        &items,
        Triad::Accelerometer,
        record,
        holds,
    );
    for (m, row) in mountings.axes.iter_mut().zip(&rows) {
        let mut a = vec![-1.0 / p as f64; p];
        a.resize(items.len(), 0.0);
        for &(i, c) in row {
            a[i] = c;
        }
        m.mean_var = nalgebra::Vector3::from_fn(|j, _| {
            let white: f64 = row
                .iter()
                .zip(&m.white)
                .map(|(&(i, _), w)| w * errors.get(i).map_or(0.0, |e| e.reading_var[j]))
                .sum();
            let drift = variogram.as_ref().map_or(0.0, |v| {
                let d = &v[j];
                let s: f64 = (0..a.len())
                    .flat_map(|x| (0..a.len()).map(move |y| (x, y)))
                    .filter(|&(x, y)| a[x] != 0.0 && a[y] != 0.0)
                    .map(|(x, y)| a[x] * a[y] * d[(x, y)])
                    .sum();
                (-0.5 * s).max(0.0)
            });
            white + drift
        });
    }
    mountings
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::ValueEnum;

    #[test]
    fn the_methods_docs_stay_out_of_the_command_lines_help() {
        for m in Method::ALL {
            let v = m.to_possible_value().unwrap();
            assert_eq!(v.get_name(), m.name());
            assert!(v.get_help().is_none(), "{}", m.name());
        }
    }
}
