//! memscal: parse the command line and dispatch. The work lives in the library.

use clap::{Parser, Subcommand};
use memscal::calib::fit::Method;
use memscal::cmd::{
    self, calibrate::CalibrateArgs, exit, fit::FitArgs, simpty::PtyArgs, simulate::SimulateArgs,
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
        #[arg(long, default_value_t = 115_200)]
        baud: u32,
        /// text, mavlink or witmotion.
        #[arg(long, default_value = "text")]
        protocol: String,
        /// Text: the column map, e.g. gx,gy,gz,ax,ay,az,t (`_` skips a column).
        #[arg(long)]
        columns: Option<String>,
        /// Text: mps2, g, mg or counts:<counts per g>.
        #[arg(long, default_value = "mps2")]
        accel_unit: String,
        /// Text: rads, dps, mdps or counts:<counts per deg/s>.
        #[arg(long, default_value = "rads")]
        gyro_unit: String,
        /// MAVLink: which IMU (0, 1, 2).
        #[arg(long, default_value_t = 0)]
        imu: u8,
        #[arg(long, default_value = "seed")]
        plan: String,
        #[arg(long)]
        out: PathBuf,
        /// Keep everything received in this recording (CSV, synced every second).
        #[arg(long)]
        record: Option<PathBuf>,
        #[arg(long, default_value_t = 3600.0)]
        timeout_s: f64,
        /// How long a lost port may stay away, seconds.
        #[arg(long, default_value_t = 30.0)]
        reconnect_s: f64,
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
        /// The recording (CSV, header t_s,ax,ay,az,gx,gy,gz[,temp_c], SI units).
        recording: PathBuf,
        /// A preset (seed, quick) or a plan TOML file.
        #[arg(long, default_value = "seed")]
        plan: String,
        /// `auto` to detect the segments, or a JSON file of segments.
        #[arg(long, default_value = "auto")]
        segments: String,
        /// The method whose result fills the file's top-level blocks.
        #[arg(long, default_value = "ls")]
        method: Method,
        /// Local gravity in m/s², overriding the plan's.
        #[arg(long)]
        gravity: Option<f64>,
        /// Sample rate, for a recording without a time column.
        #[arg(long)]
        rate_hz: Option<f64>,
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
            recording,
            plan,
            segments,
            method,
            gravity,
            rate_hz,
            allow_partial,
            out,
            save_segments,
            serial,
            operator,
            notes,
        }) => {
            let metadata = Metadata {
                unit_serial: serial,
                operator,
                notes,
                ..Default::default()
            };
            let args = FitArgs {
                recording,
                plan,
                segments,
                method,
                gravity,
                rate_hz,
                allow_partial,
                out,
                save_segments,
                metadata,
            };
            cmd::fit::run(&args, &mut std::io::stdout()).map(|_| ())
        }
        Some(Command::Calibrate {
            port,
            baud,
            protocol,
            columns,
            accel_unit,
            gyro_unit,
            imu,
            plan,
            out,
            record,
            timeout_s,
            reconnect_s,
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
                baud,
                protocol,
                columns,
                accel_unit,
                gyro_unit,
                imu,
                plan,
                out,
                record,
                timeout_s,
                reconnect_s,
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
