//! `memscal simulate`: a recording of a whole plan from the virtual IMU, and its truth.

use super::{load_plan, write_file, Failure};
use crate::calib::core::model::{TriadCalibration, PARAM_NAMES};
use crate::calib::sim::dynamic::{simulate_plan_dynamic, GyroDynamics};
use crate::calib::sim::thermal::{self as thermal_sim, Chamber, ChamberSpec, ThermalTruth};
use crate::calib::sim::{plan_script, Session, SimConfig, SimImu, Truth};
use crate::io::recording::CsvWriter;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// `memscal simulate`'s arguments (to a file; `--pty` streams live instead, [`PtyArgs`](super::simpty::PtyArgs)).
#[derive(Clone, Debug)]
pub struct SimulateArgs {
    /// The plan to record: a preset (`seed`, `quick`, `poses`, `free`) or a TOML file.
    pub plan: String,
    /// Samples per second.
    pub rate_hz: f64,
    /// The seed of the unit and of the session's noise: the same seed, the same recording.
    pub seed: u64,
    /// The recording to write (CSV).
    pub out: PathBuf,
    /// Also write the true error model here (JSON).
    pub truth: Option<PathBuf>,
    /// Shuffle the order of the poses.
    pub shuffle: bool,
    /// No noise and no quantisation: the samples are the model's exact readings.
    pub noise_free: bool,
    /// 1σ tilt of each placement, degrees: an imperfect fixture.
    pub tilt_deg: f64,
    /// Add a `temp_c` column.
    pub temperature: bool,
    /// Add the Earth's rotation to the gyroscope (the plan's latitude, else 45°).
    pub earth_rate: bool,
    /// A chamber session (also when the plan has a `[thermal]` section): the plan at each
    /// plateau, ramps between, a unit drifting with temperature.
    pub thermal: bool,
    /// The unit's parameters from this seed (default `seed`): the same unit in a new session.
    pub unit_seed: Option<u64>,
    /// Add a magnetometer ([`crate::calib::sim::mag::MagSim::random`]).
    pub mag: bool,
    /// A magnet passes the unit once.
    pub magnet: bool,
}

#[derive(Serialize)]
struct TruthTriad {
    correction_matrix: [[f64; 3]; 3],
    offset: [f64; 3],
    bias: [f64; 3],
    params: BTreeMap<String, f64>,
}

impl TruthTriad {
    fn new(c: &TriadCalibration) -> TruthTriad {
        TruthTriad {
            correction_matrix: std::array::from_fn(|i| {
                std::array::from_fn(|j| c.corrected_from_raw[(i, j)])
            }),
            offset: c.offset.into(),
            bias: c.bias().map(Into::into).unwrap_or([f64::NAN; 3]),
            params: PARAM_NAMES
                .iter()
                .zip(c.params().iter())
                .map(|(n, v)| (n.to_string(), *v))
                .collect(),
        }
    }
}

#[derive(Serialize)]
struct TruthFile<'a> {
    format: &'static str,
    seed: u64,
    accelerometer: TruthTriad,
    gyroscope: TruthTriad,
    simulator: &'a SimConfig,
    /// The drift with temperature and the chamber, in a chamber session.
    #[serde(skip_serializing_if = "Option::is_none")]
    thermal: Option<(ThermalTruth, ChamberSpec)>,
    /// Each raw gyro channel's delay (s), natural frequency (Hz) and damping.
    #[serde(skip_serializing_if = "Option::is_none")]
    gyroscope_dynamics: Option<&'a GyroDynamics>,
    /// The magnetometer's true correction into the body (the accelerometer's true) frame.
    #[serde(skip_serializing_if = "Option::is_none")]
    magnetometer: Option<super::simmag::MagTruthFile>,
}

/// Returns the number of samples written.
pub fn run(args: &SimulateArgs) -> Result<usize, Failure> {
    let ins: Vec<_> = super::plan_path(&args.plan).into_iter().collect();
    let mut outs = vec![("--out", args.out.as_path())];
    outs.extend(args.truth.as_deref().map(|p| ("--truth", p)));
    crate::io::files::check_distinct(&ins, &outs)?;
    let plan = load_plan(&args.plan)?;
    check_size(&plan, args.rate_hz)?;
    let mut config = if args.noise_free {
        SimConfig::noise_free(args.rate_hz)
    } else {
        SimConfig {
            rate_hz: args.rate_hz,
            ..SimConfig::default()
        }
    };
    config.gravity = plan.gravity();
    config.tilt_deg = args.tilt_deg;
    config.temperature = args.temperature;
    config.earth_rate = args.earth_rate;
    if let Some(lat) = plan.latitude_deg {
        config.latitude_deg = lat;
    }
    let unit_seed = args.unit_seed.unwrap_or(args.seed);
    let truth = Truth::random(unit_seed);
    let ask = super::simmag::MagAsk {
        mag: args.mag,
        magnet: args.magnet,
        noise_free: args.noise_free,
    };
    super::simmag::configure(&mut config, &plan, ask, unit_seed);
    if plan.is_mag_only() {
        let with = (config.clone(), truth, args.seed);
        let n = super::simmag::simulate_mag_only(&plan, with, &args.out, MAX_SAMPLES)?;
        if let Some(path) = &args.truth {
            write_truth(path, unit_seed, &truth, &config, None)?;
        }
        return Ok(n);
    }
    if plan.dynamic.is_some() {
        return run_dynamic(args, &plan, &config, truth);
    }
    if let Some(free) = &plan.free {
        let n = simulate_free(&args.out, free, config.clone(), truth, args)?;
        if let Some(path) = &args.truth {
            write_truth(path, args.seed, &truth, &config, None)?;
        }
        return Ok(n);
    }
    let order = args.shuffle.then_some(args.seed);
    let chamber = args.thermal || plan.thermal.is_some();
    if chamber && !args.noise_free {
        config.accel.bias_walk = thermal_sim::CHAMBER_ACCEL_WALK;
        config.gyro.bias_walk = thermal_sim::CHAMBER_GYRO_WALK;
    }
    let imu = SimImu::new(config.clone(), truth, args.seed);
    let (imu, steps, drift) = if chamber {
        let drift = ThermalTruth::random(unit_seed);
        let spec = ChamberSpec::default();
        let imu = imu.with_thermal(Chamber::new(spec, thermal_sim::ROOM_C), drift);
        let plateaus = thermal_sim::plateaus_of(&plan);
        let steps = thermal_sim::chamber_script(&plan, &plateaus, thermal_sim::SOAK_S, order);
        (imu, steps, Some((drift, spec)))
    } else {
        (imu, plan_script(&plan, order), None)
    };
    let session = Session::new(imu, steps);
    let mut n = 0;
    crate::io::files::write_with(&args.out, |f| {
        let mut w = CsvWriter::new(f, args.temperature || chamber)?;
        for s in session {
            w.write(&s)?;
            n += 1;
        }
        w.flush()
    })
    .map_err(|e| Failure::writing(&args.out, e))?;
    if let Some(path) = &args.truth {
        write_truth(path, unit_seed, &truth, &config, drift)?;
    }
    Ok(n)
}

/// A plan with `[dynamic]`: the poses and rate steps, then the oscillating table, in memory,
/// written with the `table_dps` column (the table's rate; 0 off the table).
fn run_dynamic(
    args: &SimulateArgs,
    plan: &crate::calib::plan::Plan,
    config: &SimConfig,
    truth: Truth,
) -> Result<usize, Failure> {
    let dynamics = GyroDynamics::random(args.seed);
    let rec = simulate_plan_dynamic(plan, config, truth, &dynamics, args.seed);
    crate::io::files::write_with(&args.out, |f| {
        let mut w = CsvWriter::with_table(f, args.temperature)?;
        for (s, t) in rec.samples.readings().zip(&rec.table_dps) {
            w.write_with_table(&s, *t)?;
        }
        w.flush()
    })
    .map_err(|e| Failure::writing(&args.out, e))?;
    if let Some(path) = &args.truth {
        write_truth_with(path, args.seed, &truth, config, None, Some(&dynamics))?;
    }
    Ok(rec.samples.len())
}

/// The simulated unit's true error model, for comparison with a fit.
pub fn write_truth(
    path: &std::path::Path,
    seed: u64,
    truth: &Truth,
    config: &SimConfig,
    thermal: Option<(ThermalTruth, ChamberSpec)>,
) -> Result<(), Failure> {
    write_truth_with(path, seed, truth, config, thermal, None)
}

/// The truth file, with the gyro's dynamics when the recording has an oscillating table.
pub(super) fn write_truth_with(
    path: &std::path::Path,
    seed: u64,
    truth: &Truth,
    config: &SimConfig,
    thermal: Option<(ThermalTruth, ChamberSpec)>,
    dynamics: Option<&GyroDynamics>,
) -> Result<(), Failure> {
    let t = TruthFile {
        format: "memscal-truth",
        seed,
        accelerometer: TruthTriad::new(&truth.accel),
        gyroscope: TruthTriad::new(&truth.gyro),
        simulator: config,
        thermal,
        gyroscope_dynamics: dynamics,
        magnetometer: config.mag.as_ref().map(super::simmag::MagTruthFile::new),
    };
    let text = serde_json::to_string_pretty(&t).map_err(|e| Failure::error(e.to_string()))?;
    write_file(path, &text)
}

/// The most samples one simulated recording may hold: about 12 GB of CSV.
pub const MAX_SAMPLES: f64 = 1e8;

/// At least 10 Hz (the detector needs a few samples per second), and no recording larger than
/// [`MAX_SAMPLES`]: `--rate-hz 1e9` once began writing some 50 TB.
fn check_size(plan: &crate::calib::plan::Plan, rate_hz: f64) -> Result<(), Failure> {
    if !(rate_hz.is_finite() && rate_hz >= 10.0) {
        return Err(Failure::error(format!(
            "--rate-hz {rate_hz}: needs at least 10 Hz"
        )));
    }
    // Each step's hold plus a generous allowance for the move and settling before it.
    let plateaus = plan.thermal.as_ref().map_or(1, |t| t.temperatures_c.len()) as f64;
    let mut seconds: f64 = plateaus
        * plan_script(plan, None)
            .iter()
            .map(|s| s.hold_s + 5.0)
            .sum::<f64>();
    if let Some(d) = &plan.dynamic {
        let rests =
            (d.frequencies_hz.len() as f64 + 1.0) * crate::calib::sim::dynamic::STILL_S + 5.0;
        seconds += d.duration_s() + d.mountings.len() as f64 * rests;
    }
    let n = seconds * rate_hz;
    if n > MAX_SAMPLES {
        return Err(Failure::error(format!(
            "--rate-hz {rate_hz}: plan '{}' would be {:.2e} samples (~{:.0} GB), over the {:.0e} a recording may hold; lower the rate or shorten the plan",
            plan.name,
            n,
            n * 120e-9,
            MAX_SAMPLES
        )));
    }
    Ok(())
}

/// `memscal simulate --plan free`: a free session of the simulated unit `truth`, written as a
/// memscal recording; returns the number of samples.
pub(super) fn simulate_free(
    path: &std::path::Path,
    free: &crate::calib::plan::FreePlan,
    config: crate::calib::sim::SimConfig,
    truth: crate::calib::sim::Truth,
    args: &SimulateArgs,
) -> Result<usize, Failure> {
    use crate::calib::free::sim::{simulate_free, FreeSim};
    let sim = FreeSim::for_plan(free, config);
    // Holds are at most 2× hold_s, moves at most 1.3× move_s: bounded before anything is made.
    let seconds = free.init_s + free.poses as f64 * (2.0 * free.hold_s + 1.3 * sim.move_s + 1.0);
    let n = seconds * args.rate_hz;
    if n > MAX_SAMPLES {
        return Err(Failure::error(format!(
            "--rate-hz {}: the free plan would be {n:.2e} samples, over the {:.0e} a recording may hold",
            args.rate_hz,
            MAX_SAMPLES
        )));
    }
    let session = simulate_free(&sim, truth, args.seed);
    crate::io::files::write_with(path, |f| {
        let mut w = if sim.config.mag.is_some() {
            crate::io::recording::CsvWriter::with_mag(f, args.temperature)?
        } else {
            crate::io::recording::CsvWriter::new(f, args.temperature)?
        };
        for s in session.samples.readings() {
            w.write(&s)?;
        }
        w.flush()
    })
    .map_err(|e| Failure::writing(path, e))?;
    Ok(session.samples.len())
}
