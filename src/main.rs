//! memscal: parse the command line and dispatch. The work lives in the library.

use clap::{Parser, Subcommand};
use memscal::calib::fit::Method;
use memscal::cmd::{
    self,
    calibrate::{CalibrateArgs, Link},
    exit,
    export::ExportFormat,
    fit::FitArgs,
    input::{self, Input, RecordingFormat, Units},
    simpty::PtyArgs,
    simulate::SimulateArgs,
    verify::{Source, VerifyArgs},
};
use memscal::io::calfile::Metadata;
use std::path::PathBuf;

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
    Gui {
        /// Run the simulated unit this many times faster than real time.
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
        /// The wizard drives itself on the simulated unit (a demonstration).
        #[arg(long)]
        autopilot: bool,
    },
    /// Record a whole plan from the simulated IMU (a random unit, deterministic for a seed).
    Simulate {
        /// A preset (seed, quick) or a plan TOML file.
        #[arg(long, default_value = "quick")]
        plan: String,
        #[arg(long, default_value_t = 200.0)]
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
        /// 1σ tilt of each placement, degrees (an imperfect fixture).
        #[arg(long, default_value_t = 0.0)]
        tilt_deg: f64,
        /// Add a temperature column.
        #[arg(long)]
        temperature: bool,
        /// Add the Earth's rate (uses the plan's latitude, else 45°).
        #[arg(long)]
        earth_rate: bool,
        /// Stream live on a new pseudo-terminal instead (prints its path; commands POSE, MOUNT,
        /// RATE, SCRIPT, QUIT on the same line).
        #[arg(long)]
        pty: bool,
        /// With --pty: text, mavlink or witmotion.
        #[arg(long, default_value = "text")]
        protocol: String,
        /// With --pty: this many times real time.
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
        /// With --pty: run the plan by itself from the start.
        #[arg(long)]
        auto: bool,
        /// With --pty: also make this symlink to the terminal.
        #[arg(long)]
        link: Option<PathBuf>,
        /// With --pty: stop after this much simulated time, seconds.
        #[arg(long)]
        duration_s: Option<f64>,
        /// With --pty: stay silent this long after printing the path (time to connect), seconds.
        #[arg(long, default_value_t = 0.0)]
        start_after_s: f64,
    },
    /// Calibrate a unit over a serial port: wait for every planned pose and rate step, fit, write.
    Calibrate {
        /// The port: /dev/ttyUSB0, /dev/serial/by-id/…, a pseudo-terminal.
        #[arg(long)]
        port: String,
        #[command(flatten)]
        link: Link,
        #[command(flatten)]
        units: Units,
        #[arg(long, default_value = "seed")]
        plan: String,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value = "ls")]
        method: Method,
        #[arg(long)]
        allow_partial: bool,
        #[arg(long, default_value = "")]
        serial: String,
        #[arg(long, default_value = "")]
        operator: String,
    },
    /// Fit a recording and write a calibration file.
    Fit {
        #[command(flatten)]
        input: InputOpts,
        /// A preset (seed, quick, poses) or a plan TOML file [default: seed; imucal: poses, and
        /// with a section list the six poses and a turn about each axis].
        #[arg(long)]
        plan: Option<String>,
        /// `auto` to detect the segments, `parts` for the sections a pre-cut imucal file names,
        /// or a JSON file: memscal segments or imucal's section list.
        #[arg(long, default_value = "auto")]
        segments: String,
        /// The method whose result fills the file's top-level blocks.
        #[arg(long, default_value = "ls")]
        method: Method,
        /// Local gravity in m/s², overriding the plan's.
        #[arg(long)]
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
        #[arg(long, default_value = "")]
        serial: String,
        #[arg(long, default_value = "")]
        operator: String,
        #[arg(long, default_value = "")]
        notes: String,
    },
    /// Write a memscal calibration file in another format (C header, imucal JSON) or again.
    Export {
        /// The memscal calibration file (JSON).
        calibration: PathBuf,
        #[arg(long, value_enum)]
        format: ExportFormat,
        #[arg(long)]
        out: PathBuf,
    },
    /// Apply a calibration (memscal or imucal JSON) to a recording: a corrected CSV, SI units.
    Apply {
        /// The calibration: memscal or imucal JSON.
        calibration: PathBuf,
        #[command(flatten)]
        input: InputOpts,
        #[arg(long)]
        out: PathBuf,
    },
    /// Check a calibration on a fresh capture of the plan (a recording, or live with --port).
    /// Exit 0 when every check passes, 5 when one fails.
    Verify {
        /// The calibration: memscal or imucal JSON.
        calibration: PathBuf,
        #[command(flatten)]
        input: InputOpts,
        /// Capture live from this port instead of reading a recording.
        #[arg(long, conflicts_with = "recording")]
        port: Option<String>,
        #[command(flatten)]
        link: Link,
        #[arg(long, default_value = "quick")]
        plan: String,
        /// With a recording: `auto`, `parts` or a segments JSON file.
        #[arg(long, default_value = "auto")]
        segments: String,
        #[arg(long)]
        gravity: Option<f64>,
        /// Tolerances (TOML); the defaults are in docs/formats.md.
        #[arg(long)]
        tolerance: Option<PathBuf>,
    },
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
    /// Sample rate, for a recording without a time column (imucal: required).
    #[arg(long)]
    rate_hz: Option<f64>,
    #[command(flatten)]
    units: Units,
    /// imucal: the angle of each x_rot/y_rot/z_rot turn, degrees (imucal expects −360).
    #[arg(long, default_value_t = -360.0, allow_negative_numbers = true)]
    turn_deg: f64,
    /// imu_tk: accelerometer counts per m/s², x,y,z (fitted from the still poses when absent).
    #[arg(long)]
    accel_scale: Option<String>,
    /// imu_tk: gyroscope counts per rad/s, x,y,z.
    #[arg(long)]
    gyro_scale: Option<String>,
}

impl InputOpts {
    fn input(self) -> Result<Input, cmd::Failure> {
        let bad = |e: String| cmd::Failure::error(e);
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
            accel_unit: self.units.accel_or("mps2").parse().map_err(bad)?,
            gyro_unit: self.units.gyro_or("dps").parse().map_err(bad)?,
            turn_deg: self.turn_deg,
            accel_scale: scale(self.accel_scale, "--accel-scale")?,
            gyro_scale: scale(self.gyro_scale, "--gyro-scale")?,
            gravity: memscal::calib::plan::STANDARD_GRAVITY,
        })
    }
}

fn gui(speed: f64, autopilot: bool) -> Result<(), cmd::Failure> {
    memscal::gui::run(speed, autopilot)
        .map_err(|e| cmd::Failure::error(format!("the window could not open: {e}")))
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        None => gui(1.0, false),
        Some(Command::Gui { speed, autopilot }) => gui(speed, autopilot),
        Some(Command::Simulate {
            pty: true,
            plan,
            rate_hz,
            seed,
            truth,
            protocol,
            speed,
            auto,
            link,
            duration_s,
            start_after_s,
            ..
        }) => {
            let args = PtyArgs {
                plan,
                protocol,
                rate_hz,
                seed,
                speed,
                auto,
                link,
                duration_s,
                start_after_s,
                truth,
            };
            cmd::simpty::run(&args)
        }
        Some(Command::Simulate {
            plan,
            rate_hz,
            seed,
            out,
            truth,
            shuffle,
            noise_free,
            tilt_deg,
            temperature,
            earth_rate,
            ..
        }) => {
            let out = out.unwrap_or_default();
            let args = SimulateArgs {
                plan,
                rate_hz,
                seed,
                out,
                truth,
                shuffle,
                noise_free,
                tilt_deg,
                temperature,
                earth_rate,
            };
            cmd::simulate::run(&args).map(|n| println!("{}: {n} samples", args.out.display()))
        }
        Some(Command::Fit {
            input,
            plan,
            segments,
            method,
            gravity,
            allow_partial,
            out,
            save_segments,
            serial,
            operator,
            notes,
        }) => input.input().and_then(|input| {
            let metadata = Metadata {
                unit_serial: serial,
                operator,
                notes,
                ..Default::default()
            };
            let args = FitArgs {
                input,
                plan,
                segments,
                method,
                gravity,
                allow_partial,
                out,
                save_segments,
                metadata,
            };
            cmd::fit::run(&args, &mut std::io::stdout()).map(|_| ())
        }),
        Some(Command::Export {
            calibration,
            format,
            out,
        }) => cmd::export::run(&calibration, format, &out),
        Some(Command::Apply {
            calibration,
            input,
            out,
        }) => input.input().and_then(|i| {
            cmd::apply::run(&calibration, &i, &out, &mut std::io::stdout()).map(|_| ())
        }),
        Some(Command::Verify {
            calibration,
            input,
            port,
            link,
            plan,
            segments,
            gravity,
            tolerance,
        }) => {
            let input_units = input.units.clone();
            input.input().and_then(|input| {
                let source = match port {
                    Some(port) => Source::Port {
                        port,
                        link,
                        units: input_units,
                    },
                    None => Source::Recording { input, segments },
                };
                let args = VerifyArgs {
                    calibration,
                    source,
                    plan,
                    gravity,
                    tolerance,
                };
                cmd::verify::run(&args, &mut std::io::stdout()).map(|_| ())
            })
        }
        Some(Command::Calibrate {
            port,
            link,
            units,
            plan,
            out,
            method,
            allow_partial,
            serial,
            operator,
        }) => {
            let metadata = Metadata {
                unit_serial: serial,
                operator,
                ..Default::default()
            };
            let args = CalibrateArgs {
                port,
                link,
                units,
                plan,
                out,
                method,
                allow_partial,
                metadata,
            };
            cmd::calibrate::run(&args, &mut std::io::stdout())
        }
    };
    if let Err(f) = result {
        eprintln!("memscal: {}", f.message);
        std::process::exit(f.code);
    }
    std::process::exit(exit::OK);
}
