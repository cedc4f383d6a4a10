//! The command line: every subcommand's arguments (clap), their checks, and the dispatch to the
//! commands. Every way the process ends goes through [`main`], so the exit codes are those of
//! [`Exit`] — clap's own usage errors included (exit 1, not clap's 2, which means "refused").

use super::calibrate::{CalibrateArgs, Link};
use super::export::ExportFormat;
use super::fit::FitArgs;
use super::input::{self, Input, RecordingFormat, Units};
use super::job::Segments;
use super::noise::NoiseArgs;
use super::parse::{gravity, positive, rate_hz, speed, tilt_deg, turn_deg, wait_s};
use super::simpty::PtyArgs;
use super::simulate::SimulateArgs;
use super::verify::{Source, VerifyArgs};
use super::{Exit, Failure};
use crate::calib::estimate::fit::Method;
use crate::calib::plan::Plan;
use crate::io::calfile::Metadata;
use crate::io::decode::config::ConfigError;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// The wizard's entry point, handed in by the binary (the commands do not depend on the GUI).
pub type Gui = fn(GuiStart) -> Result<(), Failure>;

/// How the wizard starts.
#[derive(Clone, Debug)]
pub struct GuiStart {
    /// The simulated unit's speed over real time.
    pub speed: f64,
    /// The wizard drives itself on the simulated unit.
    pub autopilot: bool,
    /// A plan on the Plan page from the start (`--plan`): its spec and the plan, read and
    /// checked before the window opens.
    pub plan: Option<(String, Plan)>,
}

/// Parse the command line, run the command, say what went wrong once, and return the exit code.
pub fn main(gui: Gui) -> i32 {
    super::prepare_process();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return usage_error(e),
    };
    match dispatch(cli, gui) {
        Ok(()) => Exit::Ok.code(),
        Err(f) => {
            eprintln!("memscal: {}", f.message);
            f.code.code()
        }
    }
}

/// The command line `args` (without the program's name) run in this process, as `main` runs
/// it: the wizard's tests check what the wizard does against what the command line does.
#[cfg(test)]
pub(crate) fn run_in_process(args: &[&str]) -> Result<(), Failure> {
    let all = std::iter::once("memscal").chain(args.iter().copied());
    let cli = Cli::try_parse_from(all).map_err(|e| Failure::error(e.to_string()))?;
    dispatch(cli, |_| Ok(()))
}

/// `--help` and `--version` are answers (exit 0); anything else clap rejects is a bad argument.
fn usage_error(e: clap::Error) -> i32 {
    let _ = e.print();
    match e.kind() {
        clap::error::ErrorKind::DisplayHelp | clap::error::ErrorKind::DisplayVersion => {
            Exit::Ok.code()
        }
        _ => Exit::Error.code(),
    }
}

fn dispatch(cli: Cli, gui: Gui) -> Result<(), Failure> {
    let stdout = &mut std::io::stdout();
    match cli.command {
        None => gui(GuiStart {
            speed: 1.0,
            autopilot: false,
            plan: None,
        }),
        Some(Command::Gui(g)) => gui(GuiStart {
            speed: g.speed,
            autopilot: g.autopilot,
            plan: g
                .plan
                .map(|spec| super::load_plan(&spec).map(|p| (spec, p)))
                .transpose()?,
        }),
        Some(Command::Simulate(s)) if s.pty => super::simpty::run(&s.pty_args()),
        Some(Command::Simulate(s)) => {
            let args = s.file_args()?;
            super::simulate::run(&args).map(|n| println!("{}: {n} samples", args.out.display()))
        }
        Some(Command::Fit(f)) => super::fit::run(&f.args()?, stdout).map(|_| ()),
        Some(Command::Export(e)) => super::export::run(&e.calibration, e.format, &e.out),
        Some(Command::Apply(a)) => {
            let input = a.input.input()?;
            super::apply::run(&a.calibration, &input, &a.out, stdout).map(|_| ())
        }
        Some(Command::Verify(v)) => super::verify::run(&v.args()?, stdout).map(|_| ()),
        Some(Command::Calibrate(c)) => c.run(stdout),
        Some(Command::Noise(n)) => super::noise::run(&n.args()?, stdout).map(|_| ()),
        Some(Command::Report(r)) => super::report::run(&r.args(), stdout),
        Some(Command::History(h)) => super::history::run(&h.args()?, stdout),
        Some(Command::Device(d)) => d.run(stdout),
        Some(Command::Ports(p)) => super::ports::run(&p, stdout),
        Some(Command::Manpage { dir }) => super::package::manpages(command(), &dir),
        Some(Command::Completions { shell }) => super::package::completions(command(), shell),
        Some(Command::Import(i)) => super::import::run(&i, stdout),
    }
}

/// The whole command line as clap sees it (for the man pages and completions).
pub fn command() -> clap::Command {
    <Cli as clap::CommandFactory>::command()
}

#[derive(Parser)]
#[command(
    name = "memscal",
    version,
    about = "Calibration of MEMS inertial measurement units"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Open the wizard (the default with no subcommand).
    Gui(GuiCmd),
    /// Record a whole plan from the simulated IMU (a random unit, deterministic for a seed).
    Simulate(Box<SimulateCmd>),
    /// Calibrate a unit over a serial port: wait for every planned pose and rate step, fit, write.
    Calibrate(Box<CalibrateCmd>),
    /// Fit a recording and write a calibration file.
    Fit(Box<FitCmd>),
    /// Write a memscal calibration file in another format (C header, imucal JSON) or again.
    Export(ExportCmd),
    /// Apply a calibration (memscal or imucal JSON) to a recording: a corrected CSV, SI units.
    Apply(Box<ApplyCmd>),
    /// Check a calibration on a fresh capture of the plan (a recording, or live with --port).
    /// Exit 0 when every check passes, 5 when one fails.
    Verify(Box<VerifyCmd>),
    /// Noise figures of a long still recording: Allan deviation, white noise N, bias
    /// instability B, random walk K per axis; noise.json and Kalibr's imu.yaml.
    Noise(Box<NoiseCmd>),
    /// A unit's calibration certificate: one self-contained HTML page, printable on A4.
    Report(ReportCmd),
    /// A unit's calibrations from the history and what changed between them (or CSV).
    History(HistoryCmd),
    /// The calibration held in the unit itself: read it, write one into it.
    Device(Box<super::device_args::DeviceCmd>),
    /// Every serial port (USB ids, serial number, driver, /dev/serial/by-id/ name) and what
    /// stands in the way: the group to join, a program holding it, brltty, an FTDI latency.
    /// Exit 1 when a port cannot be used as it is.
    Ports(super::ports::PortsArgs),
    /// Write the man pages into DIR (for packaging).
    #[command(hide = true)]
    Manpage {
        /// The folder.
        dir: PathBuf,
    },
    /// Print the completion script for SHELL (bash, zsh, fish, elvish, powershell).
    #[command(hide = true)]
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// A flight log or a robot bag (PX4 ULog, ROS 2 MCAP or SQLite) as memscal's CSV, or
    /// `--list` what in it holds IMU or magnetometer data.
    Import(Box<super::import::ImportCmd>),
}

/// Where `fit`, `calibrate` and `verify` record what they write.
#[derive(clap::Args, Clone, Debug)]
struct HistoryFlags {
    /// Do not record this in the calibration history.
    #[arg(long, conflicts_with = "db")]
    no_history: bool,
    /// The history database: a SQLite file, or postgres://user@host:port/dbname [default:
    /// $MEMSCAL_DB, else history.sqlite in the user's data folder].
    #[arg(long)]
    db: Option<String>,
}

impl HistoryFlags {
    fn recording(&self) -> super::history::Recording {
        use super::history::Recording;
        match (&self.db, self.no_history) {
            (_, true) => Recording::Off,
            (Some(d), false) => Recording::To(d.clone()),
            (None, false) => Recording::Default,
        }
    }
}

#[derive(clap::Args)]
struct ReportCmd {
    /// The memscal calibration file (JSON).
    calibration: PathBuf,
    /// A verification result to include (`memscal verify --out`, or the wizard's .verify.json).
    #[arg(long)]
    verify: Option<PathBuf>,
    /// Tolerances for the in-sample checks (TOML); the defaults are in docs/formats.md.
    #[arg(long)]
    tolerance: Option<PathBuf>,
    /// The certificate to write (HTML).
    #[arg(long)]
    out: PathBuf,
    /// The calibration history: its writes of this calibration into a unit are shown.
    #[arg(long)]
    db: Option<String>,
}

impl ReportCmd {
    fn args(self) -> super::report::ReportArgs {
        super::report::ReportArgs {
            calibration: self.calibration,
            verify: self.verify,
            tolerance: self.tolerance,
            out: self.out,
            db: self.db,
        }
    }
}

#[derive(clap::Args)]
struct HistoryCmd {
    /// The unit's serial number (every unit with --since and no serial).
    serial: Option<String>,
    /// Only calibrations on or after this day (YYYY-MM-DD) or time (RFC 3339).
    #[arg(long, value_parser = since)]
    since: Option<String>,
    /// A header and one row per calibration: who, when, hashes, every parameter and its 1σ.
    #[arg(long)]
    csv: bool,
    /// The history database: a SQLite file or a postgres:// URL [default: $MEMSCAL_DB, else
    /// history.sqlite in the user's data folder].
    #[arg(long)]
    db: Option<String>,
}

impl HistoryCmd {
    fn args(self) -> Result<super::history::HistoryArgs, Failure> {
        Ok(super::history::HistoryArgs {
            serial: self.serial,
            since: self.since,
            csv: self.csv,
            db: self.db,
        })
    }
}

fn since(s: &str) -> Result<String, super::ValueError> {
    super::history::parse_since(s)
}

#[derive(clap::Args)]
struct NoiseCmd {
    #[command(flatten)]
    input: InputOpts,
    /// Write every figure, its 95 % interval and the curves here (JSON, docs/noise.schema.json).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write Kalibr's imu.yaml here (each triad's largest axis).
    #[arg(long)]
    kalibr: Option<PathBuf>,
    /// The IMU topic the Kalibr file names.
    #[arg(long, default_value = "/imu0")]
    rostopic: String,
}

impl NoiseCmd {
    fn args(self) -> Result<NoiseArgs, Failure> {
        Ok(NoiseArgs {
            input: self.input.input()?,
            out: self.out,
            kalibr: self.kalibr,
            rostopic: self.rostopic,
        })
    }
}

#[derive(clap::Args)]
struct GuiCmd {
    /// Run the simulated unit this many times faster than real time.
    #[arg(long, default_value_t = 1.0, value_parser = speed)]
    speed: f64,
    /// The wizard drives itself on the simulated unit (a demonstration).
    #[arg(long)]
    autopilot: bool,
    /// A preset (seed, quick, poses, free) or a plan TOML file on the Plan page from the start
    /// (the autopilot runs it).
    #[arg(long)]
    plan: Option<String>,
}

#[derive(clap::Args)]
struct SimulateCmd {
    /// A preset (seed, quick, poses, free, mag) or a plan TOML file.
    #[arg(long, default_value = "quick")]
    plan: String,
    /// Samples per second (at most 100 kHz).
    #[arg(long, default_value_t = 200.0, value_parser = rate_hz)]
    rate_hz: f64,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The recording to write (CSV).
    #[arg(long, required_unless_present = "pty")]
    out: Option<PathBuf>,
    /// Also write the true error model (JSON).
    #[arg(long)]
    truth: Option<PathBuf>,
    /// Take the poses in a random order.
    #[arg(long)]
    shuffle: bool,
    /// No noise and no quantisation.
    #[arg(long)]
    noise_free: bool,
    /// 1σ tilt of each placement, degrees (an imperfect fixture; 0 to 45).
    #[arg(long, default_value_t = 0.0, value_parser = tilt_deg)]
    tilt_deg: f64,
    /// Add a temperature column.
    #[arg(long)]
    temperature: bool,
    /// Add the Earth's rate (uses the plan's latitude, else 45°).
    #[arg(long)]
    earth_rate: bool,
    /// A temperature-chamber session: the plan at each plateau of its [thermal] section (else
    /// -10, 10, 25, 40, 60 °C), ramps between, a unit drifting with temperature.
    #[arg(long)]
    thermal: bool,
    /// The unit's parameters from this seed (default --seed): the same unit, a new session.
    #[arg(long)]
    unit_seed: Option<u64>,
    /// Add a magnetometer (mx,my,mz in µT): hard iron up to 30 µT, soft iron up to 8 %/4 %, the
    /// chip turned 2° against the accelerometer, 0.15 µT of noise, 48 µT at 62° of dip
    /// (`--plan free`; `--plan mag` always has it, alone).
    #[arg(long)]
    mag: bool,
    /// With a magnetometer: a magnet passes the unit once during the session.
    #[arg(long)]
    magnet: bool,
    /// Stream live on a new pseudo-terminal instead (prints its path; commands POSE, MOUNT,
    /// RATE, FACE, FLIP, SCRIPT, QUIT on the same line).
    #[arg(long)]
    pty: bool,
    /// With --pty: text, mavlink or witmotion.
    #[arg(long, default_value = "text")]
    protocol: String,
    /// With --pty: this many times real time.
    #[arg(long, default_value_t = 1.0, value_parser = speed)]
    speed: f64,
    /// With --pty: run the plan by itself from the start.
    #[arg(long)]
    auto: bool,
    /// With --pty: also make this symlink to the terminal (an existing file is never replaced;
    /// the link is removed when the simulator ends).
    #[arg(long)]
    link: Option<PathBuf>,
    /// With --pty: stop after this much simulated time, seconds.
    #[arg(long, value_parser = positive)]
    duration_s: Option<f64>,
    /// With --pty: stay silent this long after printing the path (time to connect), seconds.
    #[arg(long, default_value_t = 0.0, value_parser = wait_s)]
    start_after_s: f64,
    /// With --pty: also a simulated rate table on a second pseudo-terminal (its path on the
    /// second line), speaking Ideal Aerosmith's ASCII set and turning the unit.
    #[arg(long)]
    table: bool,
    /// With --pty: a symlink to the table's terminal (implies --table).
    #[arg(long)]
    table_link: Option<PathBuf>,
    /// With --pty: this many units on one fixture, each on its own terminal (paths printed in
    /// order) with the seed --seed + k - 1; POSE, MOUNT, RATE, FACE on any act on all. With
    /// several, --link P makes P1, P2, … and --truth T.json writes T1.json, T2.json, ….
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..=64))]
    units: u16,
    /// With --pty: unit UNIT fails at AT_S simulated seconds: UNIT:KIND:AT_S, KIND unplug (its
    /// terminal and link vanish), silent or garbage (e.g. 5:unplug:20). Repeatable, one per unit.
    #[arg(long)]
    fault: Vec<super::simpty::Fault>,
    /// With --pty --auto: start the plan's script again each time it ends (a soak or a bench).
    #[arg(long, requires = "auto")]
    repeat: bool,
    /// With --pty: the gyro has a delay and a low-pass per axis (seen by an oscillation; in
    /// --truth as gyroscope_dynamics).
    #[arg(long)]
    gyro_dynamics: bool,
    /// With --pty, text: a last column `table`, the table's rate at each sample's time (a
    /// bench's acquisition sampling the table with the unit); --columns …,table reads it.
    #[arg(long)]
    table_column: bool,
}

impl SimulateCmd {
    fn pty_args(&self) -> PtyArgs {
        PtyArgs {
            plan: self.plan.clone(),
            protocol: self.protocol.clone(),
            rate_hz: self.rate_hz,
            seed: self.seed,
            speed: self.speed,
            auto: self.auto,
            link: self.link.clone(),
            duration_s: self.duration_s,
            start_after_s: self.start_after_s,
            truth: self.truth.clone(),
            table: self.table,
            table_link: self.table_link.clone(),
            units: self.units as usize,
            faults: self.fault.clone(),
            repeat: self.repeat,
            gyro_dynamics: self.gyro_dynamics,
            table_column: self.table_column,
        }
    }

    fn file_args(&self) -> Result<SimulateArgs, Failure> {
        let out = self
            .out
            .clone()
            .ok_or_else(|| Failure::error("simulate: --out is needed (or --pty)"))?;
        Ok(SimulateArgs {
            plan: self.plan.clone(),
            rate_hz: self.rate_hz,
            seed: self.seed,
            out,
            truth: self.truth.clone(),
            shuffle: self.shuffle,
            noise_free: self.noise_free,
            tilt_deg: self.tilt_deg,
            temperature: self.temperature,
            earth_rate: self.earth_rate,
            thermal: self.thermal,
            unit_seed: self.unit_seed,
            mag: self.mag,
            magnet: self.magnet,
        })
    }
}

#[derive(clap::Args)]
struct CalibrateCmd {
    /// The port: /dev/ttyUSB0, /dev/serial/by-id/…, a pseudo-terminal. Repeat it for a batch of
    /// units on one fixture (each read on its own, written as <serial>.json in --out-dir).
    #[arg(long, required = true)]
    port: Vec<String>,
    #[command(flatten)]
    link: Link,
    #[command(flatten)]
    units: Units,
    /// A preset (seed, quick, poses, free) or a plan TOML file.
    #[arg(long, default_value = "seed")]
    plan: String,
    /// The calibration file to write (JSON); one --port only.
    #[arg(long, required_unless_present = "out_dir", conflicts_with = "out_dir")]
    out: Option<PathBuf>,
    /// A batch's folder: each unit's calibration as <serial>.json (an existing one is never
    /// replaced: the batch is refused before it starts).
    #[arg(long)]
    out_dir: Option<PathBuf>,
    /// A batch's recordings, each unit's as <serial>.csv [default: --out-dir].
    #[arg(long, requires = "out_dir", conflicts_with = "record")]
    record_dir: Option<PathBuf>,
    /// A batch: a unit still missing part of the plan this long after the last other unit
    /// ended is given up (named at the end, exit 8), seconds.
    #[arg(long, default_value_t = 60.0, value_parser = wait_s)]
    straggler_s: f64,
    #[arg(long, default_value = "ls")]
    method: Method,
    /// Accept an axis seen on one side only (its parameters then have no residual check).
    #[arg(long)]
    allow_partial: bool,
    /// The unit's serial. With several --port: once per port, in the order of the ports (a
    /// port without one: the unit's own from memscal firmware's MC INFO, else the port's name).
    #[arg(long)]
    serial: Vec<String>,
    #[arg(long, default_value = "")]
    operator: String,
    #[command(flatten)]
    about: AboutFlags,
    #[command(flatten)]
    history: HistoryFlags,
    #[command(flatten)]
    table: super::calibrate::TableFlags,
}

/// Where and with what a unit was calibrated (the certificate shows them).
#[derive(clap::Args, Clone, Debug)]
struct AboutFlags {
    /// Where the unit was calibrated: the lab, the line.
    #[arg(long, default_value = "")]
    site: String,
    /// The bench: fixture, rate table, the equipment used.
    #[arg(long, default_value = "")]
    bench: String,
    /// The unit is memscal's simulator (`memscal simulate`): the certificate says so.
    #[arg(long)]
    simulated: bool,
}

impl CalibrateCmd {
    /// One unit with `--out`, or a batch with `--out-dir`.
    fn run(self, out: &mut dyn std::io::Write) -> Result<(), Failure> {
        let metadata = Metadata {
            operator: self.operator.clone(),
            site: self.about.site.clone(),
            bench: self.about.bench.clone(),
            simulated: self.about.simulated,
            ..Default::default()
        };
        let Some(out_dir) = self.out_dir else {
            if self.port.len() > 1 || self.serial.len() > 1 {
                return Err(Failure::error(format!(
                    "{} --port with --out: one file is one unit's; give --out-dir DIR to write each unit's DIR/<serial>.json",
                    self.port.len()
                )));
            }
            self.link.check_ports(1)?;
            let args = CalibrateArgs {
                port: self.port.into_iter().next().unwrap_or_default(),
                link: self.link,
                units: self.units,
                plan: self.plan,
                out: self.out.unwrap_or_default(),
                method: self.method,
                allow_partial: self.allow_partial,
                metadata: Metadata {
                    unit_serial: self.serial.into_iter().next().unwrap_or_default(),
                    ..metadata
                },
                history: self.history.recording(),
                table: self.table,
            };
            return super::calibrate::run(&args, out);
        };
        if self.link.record.is_some() {
            return Err(Failure::error(
                "--record with --out-dir: each unit's recording goes to --record-dir (default: --out-dir) as <serial>.csv",
            ));
        }
        let args = super::calibrate::BatchArgs {
            ports: self.port,
            serials: self.serial,
            link: self.link,
            units: self.units,
            plan: self.plan,
            out_dir,
            record_dir: self.record_dir,
            method: self.method,
            allow_partial: self.allow_partial,
            metadata,
            history: self.history.recording(),
            straggler_s: self.straggler_s,
            table: self.table,
        };
        super::calibrate::run_batch(&args, out)
    }
}

#[derive(clap::Args)]
struct FitCmd {
    #[command(flatten)]
    input: InputOpts,
    /// A preset (seed, quick, poses, free, mag) or a plan TOML file [default: seed; imucal: poses, and
    /// with a section list the six poses and a turn about each axis].
    #[arg(long)]
    plan: Option<String>,
    /// `auto` to detect the segments, `parts` for the sections a pre-cut imucal file names,
    /// or a JSON file: memscal segments or imucal's section list.
    #[arg(long, default_value = "auto", value_parser = Segments::parse)]
    segments: Segments,
    /// The method whose result fills the file's top-level blocks.
    #[arg(long, default_value = "ls")]
    method: Method,
    /// Local gravity in m/s² (9.7 to 9.9), overriding the plan's.
    #[arg(long, value_parser = gravity, allow_negative_numbers = true)]
    gravity: Option<f64>,
    /// Accept an axis seen on one side only (its parameters then have no residual check).
    #[arg(long)]
    allow_partial: bool,
    /// The calibration file to write (JSON).
    #[arg(long)]
    out: PathBuf,
    /// Also write the segments used (JSON, readable by --segments).
    #[arg(long)]
    save_segments: Option<PathBuf>,
    /// A noise.json from `memscal noise` on a long still record of this unit: each segment
    /// mean's 1σ from its Allan curves (a drifting bias), and its figures copied into the file.
    #[arg(long)]
    noise: Option<PathBuf>,
    /// The local field in µT (the World Magnetic Model's, 1 to 1000): the corrected
    /// magnetometer norm is then this; without it the sensor's own mean scale is kept and the
    /// field it reads is reported.
    #[arg(long, value_parser = super::mag::field_ut)]
    field_ut: Option<f64>,
    #[arg(long, default_value = "")]
    serial: String,
    #[arg(long, default_value = "")]
    operator: String,
    #[arg(long, default_value = "")]
    notes: String,
    #[command(flatten)]
    about: AboutFlags,
    #[command(flatten)]
    history: HistoryFlags,
}

impl FitCmd {
    fn args(self) -> Result<FitArgs, Failure> {
        Ok(FitArgs {
            input: self.input.input()?,
            plan: self.plan,
            segments: self.segments,
            method: self.method,
            gravity: self.gravity,
            allow_partial: self.allow_partial,
            out: self.out,
            save_segments: self.save_segments,
            metadata: Metadata {
                unit_serial: self.serial,
                operator: self.operator,
                notes: self.notes,
                site: self.about.site,
                bench: self.about.bench,
                simulated: self.about.simulated,
                ..Default::default()
            },
            noise: self.noise,
            field_ut: self.field_ut,
            history: self.history.recording(),
        })
    }
}

#[derive(clap::Args)]
struct ExportCmd {
    /// The memscal calibration file (JSON).
    calibration: PathBuf,
    #[arg(long, value_enum)]
    format: ExportFormat,
    #[arg(long)]
    out: PathBuf,
}

#[derive(clap::Args)]
struct ApplyCmd {
    /// The calibration: memscal or imucal JSON.
    calibration: PathBuf,
    #[command(flatten)]
    input: InputOpts,
    #[arg(long)]
    out: PathBuf,
}

#[derive(clap::Args)]
struct VerifyCmd {
    /// The calibration: memscal or imucal JSON.
    calibration: PathBuf,
    #[command(flatten)]
    input: InputOpts,
    /// Capture live from this port instead of reading a recording.
    #[arg(long, conflicts_with = "recording")]
    port: Option<String>,
    #[command(flatten)]
    link: Link,
    /// A preset (seed, quick, poses) or a plan TOML file.
    #[arg(long, default_value = "quick")]
    plan: String,
    /// With a recording: `auto`, `parts` or a segments JSON file.
    #[arg(long, default_value = "auto", value_parser = Segments::parse)]
    segments: Segments,
    /// Local gravity in m/s² (9.7 to 9.9), overriding the plan's.
    #[arg(long, value_parser = gravity, allow_negative_numbers = true)]
    gravity: Option<f64>,
    /// Tolerances (TOML); the defaults are in docs/formats.md.
    #[arg(long)]
    tolerance: Option<PathBuf>,
    /// Also write the checks here (JSON, as the wizard's .verify.json; `memscal report --verify`).
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    history: HistoryFlags,
}

impl VerifyCmd {
    fn args(self) -> Result<VerifyArgs, Failure> {
        let units = self.input.units.clone();
        let input = self.input.input()?;
        let source = match self.port {
            Some(port) => Source::Port {
                port,
                link: self.link,
                units,
            },
            None => Source::Recording {
                input,
                segments: self.segments,
            },
        };
        Ok(VerifyArgs {
            calibration: self.calibration,
            source,
            plan: self.plan,
            gravity: self.gravity,
            tolerance: self.tolerance,
            out: self.out,
            history: self.history.recording(),
        })
    }
}

/// Where a recording comes from, for fit, apply and verify.
#[derive(clap::Args, Clone, Debug)]
struct InputOpts {
    /// The recording (memscal: CSV t_s,ax,ay,az,gx,gy,gz[,temp_c], SI units; imucal: session CSV).
    recording: Option<PathBuf>,
    /// The recording's format.
    #[arg(long, value_enum, default_value = "memscal")]
    format: RecordingFormat,
    /// imu_tk: the accelerometer's count file (t x y z).
    #[arg(long, requires = "gyro")]
    accel: Option<PathBuf>,
    /// imu_tk: the gyroscope's count file (t x y z).
    #[arg(long, requires = "accel")]
    gyro: Option<PathBuf>,
    /// Sample rate in Hz: for a recording without a time column (imucal: required), or to
    /// override a time column that cannot be trusted.
    #[arg(long, value_parser = rate_hz)]
    rate_hz: Option<f64>,
    #[command(flatten)]
    units: Units,
    /// imucal: the angle of each x_rot/y_rot/z_rot turn, degrees (imucal expects −360).
    #[arg(long, default_value_t = -360.0, allow_negative_numbers = true, value_parser = turn_deg)]
    turn_deg: f64,
    /// imu_tk: accelerometer counts per m/s², x,y,z (fitted from the still poses when absent).
    #[arg(long)]
    accel_scale: Option<String>,
    /// imu_tk: gyroscope counts per rad/s, x,y,z.
    #[arg(long)]
    gyro_scale: Option<String>,
    #[command(flatten)]
    log: super::import::LogOpts,
}

impl InputOpts {
    fn input(self) -> Result<Input, Failure> {
        let bad = |e: String| Failure::error(e);
        let scale = |s: Option<String>, flag: &str| {
            s.map(|s| input::parse_scale(&s).map_err(|e| bad(format!("{flag}: {e}"))))
                .transpose()
        };
        Ok(Input {
            format: self.format,
            recording: self.recording,
            accel_file: self.accel,
            gyro_file: self.gyro,
            rate_hz: self.rate_hz,
            accel_unit: self
                .units
                .accel_or("mps2")
                .parse()
                .map_err(|e: ConfigError| bad(e.to_string()))?,
            gyro_unit: self
                .units
                .gyro_or("dps")
                .parse()
                .map_err(|e: ConfigError| bad(e.to_string()))?,
            turn_deg: self.turn_deg,
            accel_scale: scale(self.accel_scale, "--accel-scale")?,
            gyro_scale: scale(self.gyro_scale, "--gyro-scale")?,
            gravity: crate::calib::plan::STANDARD_GRAVITY,
            gyro_scale_from_moves: false,
            mag_unit: self
                .units
                .mag_unit
                .as_deref()
                .unwrap_or("uT")
                .parse()
                .map_err(|e: ConfigError| bad(e.to_string()))?,
            log: self.log.choice(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn the_command_line_is_consistent() {
        Cli::command().debug_assert();
    }
}
