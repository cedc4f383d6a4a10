//! `memscal simulate --pty`: the simulated unit on a pseudo-terminal, so the real serial path can
//! be exercised with no hardware.
//!
//! It prints the terminal's path and streams there in real time (× `--speed`), in the chosen
//! protocol, with the simulator's clock as the device time. It reads commands on the same
//! terminal, one per line: `POSE <axis>` (put the unit down with that axis up), `MOUNT <axis>`
//! (mount it on the rate table), `RATE <deg/s>` (set the table), `FACE` (turn it by hand to a
//! random new face, a free plan's move), `FLIP` (a flip fast enough to clip the gyroscope),
//! `SCRIPT` (run the plan by itself), `QUIT`. `--auto` runs the plan's script from the start (a
//! free plan's: the still start, then one face after another). Lines beginning `MC` are memscal's
//! firmware command set (`io::device::memscal_cmd`, docs/device.md): the unit answers them and
//! streams its readings corrected by the calibration written to it (none at first: raw).
//!
//! With `--table` a second pseudo-terminal is the simulated rate table (its path printed on
//! the second line, `--table-link` a stable name for it): it speaks Ideal Aerosmith's ASCII set
//! (`io::table::sim`, docs/table.md) and turns the simulated unit — `JOG`, `STO`, `SGO` there are
//! `RATE` and the oscillation here.

use super::{load_plan, Failure};
use crate::calib::core::axis::SignedAxis;
use crate::calib::plan::Plan;
use crate::calib::sim::{plan_script, Command, Session, SimConfig, SimImu, Truth};
use crate::io::protocol::{encode, Protocol};
use serialport::{SerialPort, TTYPort};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// `memscal simulate --pty`'s arguments.
#[derive(Clone, Debug)]
pub struct PtyArgs {
    /// The plan whose poses and rate steps the unit can be put through: a preset or a TOML file.
    pub plan: String,
    /// What the unit speaks: `text`, `mavlink` or `witmotion`.
    pub protocol: String,
    /// Samples per second of simulated time.
    pub rate_hz: f64,
    /// The simulated unit's seed: the same seed, the same unit and noise.
    pub seed: u64,
    /// Simulated seconds per wall-clock second (`--speed`).
    pub speed: f64,
    /// Run the plan's script from the start (`--auto`) instead of waiting for commands.
    pub auto: bool,
    /// Also make this symlink to the terminal (a stable name across runs).
    pub link: Option<PathBuf>,
    /// Stop after this much simulated time.
    pub duration_s: Option<f64>,
    /// Stay silent this long (wall time) after printing the path, as a unit still booting: time
    /// for a client to open the terminal before anything is sent.
    pub start_after_s: f64,
    /// Also write the true error model (JSON) here, to check a calibration against.
    pub truth: Option<PathBuf>,
    /// Also open the simulated rate table on a pseudo-terminal of its own (`--table`).
    pub table: bool,
    /// A symlink to the table's terminal (`--table-link`).
    pub table_link: Option<PathBuf>,
}

/// Why a line from the terminal is no command (printed, and the line ignored).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CommandError {
    /// `POSE` or `MOUNT` with no signed axis after it (the axis parser's words).
    #[error("{0}")]
    Axis(String),
    /// `RATE` with no number of °/s after it.
    #[error("RATE needs a rate in °/s, not '{0}'")]
    Rate(String),
    /// A verb that is none of the commands.
    #[error("unknown command '{0}' (POSE, MOUNT, RATE, FACE, FLIP, SCRIPT, QUIT)")]
    Unknown(String),
}

/// A text command from the terminal (`None` for a blank line), or why it is not one.
pub fn parse_command(line: &str) -> Result<Option<Control>, CommandError> {
    let mut words = line.split_whitespace();
    let Some(verb) = words.next() else {
        return Ok(None);
    };
    let arg = words.next().unwrap_or("");
    let axis = |a: &str| a.parse::<SignedAxis>().map_err(CommandError::Axis);
    Ok(Some(match verb.to_ascii_uppercase().as_str() {
        "POSE" => Control::Sim(Command::Pose(axis(arg)?)),
        "MOUNT" => Control::Sim(Command::Mount(axis(arg)?)),
        "RATE" => Control::Sim(Command::Rate(
            arg.parse()
                .map_err(|_| CommandError::Rate(arg.to_string()))?,
        )),
        "FACE" => Control::Sim(Command::FreeMove { clip_gyro: false }),
        "FLIP" => Control::Sim(Command::FreeMove { clip_gyro: true }),
        "SCRIPT" => Control::Script,
        "QUIT" => Control::Quit,
        _ => return Err(CommandError::Unknown(verb.to_string())),
    }))
}

/// What a line from the terminal asks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Control {
    /// A command for the simulated unit (a pose, a mounting, a rate, a move).
    Sim(Command),
    /// Run the plan by itself from here (`SCRIPT`).
    Script,
    /// End the session (`QUIT`).
    Quit,
}

enum Source {
    Manual(Box<SimImu>),
    Script(Box<Session>),
}

impl Source {
    fn next(&mut self) -> crate::calib::core::samples::Sample {
        match self {
            Source::Manual(imu) => imu.next_sample(),
            Source::Script(s) => match s.next() {
                Some(x) => x,
                None => s.imu_mut().next_sample(),
            },
        }
    }

    fn imu(&mut self) -> &mut SimImu {
        match self {
            Source::Manual(imu) => imu,
            Source::Script(s) => s.imu_mut(),
        }
    }
}

/// Stream the simulated unit on a new pseudo-terminal until `QUIT`, `--duration-s`, or a
/// SIGINT/SIGTERM/SIGHUP; the `--link` made for it is removed in every one of those cases.
pub fn run(args: &PtyArgs) -> Result<(), Failure> {
    let ins: Vec<_> = super::plan_path(&args.plan).into_iter().collect();
    let mut outs = Vec::new();
    outs.extend(args.truth.as_deref().map(|p| ("--truth", p)));
    outs.extend(args.link.as_deref().map(|p| ("--link", p)));
    outs.extend(args.table_link.as_deref().map(|p| ("--table-link", p)));
    crate::io::files::check_distinct(&ins, &outs)?;
    let plan = load_plan(&args.plan)?;
    let protocol =
        Protocol::from_name(&args.protocol).map_err(|e| Failure::error(e.to_string()))?;
    if !(args.speed > 0.0 && args.speed.is_finite()) {
        return Err(Failure::error(format!(
            "--speed {}: must be positive",
            args.speed
        )));
    }
    let (mut master, slave) =
        TTYPort::pair().map_err(|e| Failure::error(format!("creating a pseudo-terminal: {e}")))?;
    let path = slave.name().unwrap_or_default();
    // SIGINT/SIGTERM/SIGHUP end the stream, not the process, so the link is removed: held
    // before the link is made, and a second signal waits for the removal too.
    let _signals = crate::io::files::Interruptible::unforced();
    let mut table = if args.table || args.table_link.is_some() {
        let (m, s) = TTYPort::pair()
            .map_err(|e| Failure::error(format!("creating the table's pseudo-terminal: {e}")))?;
        Some(TablePty::new(m, s)?)
    } else {
        None
    };
    let _table_link = match (&args.table_link, &table) {
        (Some(link), Some(t)) => Some(PtyLink::make(link, &t.path)?),
        _ => None,
    };
    let _link = match &args.link {
        Some(link) => Some(PtyLink::make(link, &path)?),
        None => None,
    };
    println!("{path}");
    if let Some(t) = &table {
        println!("{}", t.path);
    }
    let _ = std::io::stdout().flush();
    master
        .set_timeout(Duration::from_millis(1))
        .map_err(|e| Failure::error(e.to_string()))?;
    let mut config = SimConfig {
        rate_hz: args.rate_hz,
        ..SimConfig::default()
    };
    config.gravity = plan.gravity();
    let truth = Truth::random(args.seed);
    if let Some(p) = &args.truth {
        super::simulate::write_truth(p, args.seed, &truth, &config, None)?;
    }
    let imu = SimImu::new(config, truth, args.seed);
    let mut source = if args.auto {
        script(imu, &plan)
    } else {
        Source::Manual(Box::new(imu))
    };
    wait_before_sending(args.start_after_s);
    stream(
        &mut master,
        &mut source,
        &protocol,
        &plan,
        args,
        table.as_mut(),
    )?;
    drop(slave);
    Ok(())
}

/// The simulated rate table's terminal and its state.
struct TablePty {
    master: TTYPort,
    _slave: TTYPort,
    path: String,
    table: crate::io::table::sim::SimTable,
    line: Vec<u8>,
}

impl TablePty {
    fn new(mut master: TTYPort, slave: TTYPort) -> Result<TablePty, Failure> {
        master
            .set_timeout(Duration::from_millis(1))
            .map_err(|e| Failure::error(e.to_string()))?;
        Ok(TablePty {
            path: slave.name().unwrap_or_default(),
            master,
            _slave: slave,
            table: Default::default(),
            line: Vec::new(),
        })
    }

    /// Answer every whole command line the table's terminal holds, turning the unit.
    fn serve(&mut self, imu: &mut SimImu) {
        self.table.advance(imu);
        let mut buf = [0u8; 256];
        if let Ok(n) = self.master.read(&mut buf) {
            self.line.extend_from_slice(&buf[..n]);
        }
        while let Some(i) = self.line.iter().position(|&b| b == b'\n' || b == b'\r') {
            let text = String::from_utf8_lossy(&self.line[..i]).into_owned();
            self.line.drain(..=i);
            if text.trim().is_empty() {
                continue;
            }
            let reply = self.table.handle(&text, imu);
            let _ = self.master.write_all(reply.as_bytes());
        }
    }
}

fn script(imu: SimImu, plan: &Plan) -> Source {
    let steps = match plan.free.as_deref() {
        Some(free) => crate::calib::free::sim::free_script(free),
        None => plan_script(plan, None),
    };
    Source::Script(Box::new(Session::new(imu, steps)))
}

fn stream(
    master: &mut TTYPort,
    source: &mut Source,
    protocol: &Protocol,
    plan: &Plan,
    args: &PtyArgs,
    mut table: Option<&mut TablePty>,
) -> Result<(), Failure> {
    let start = Instant::now();
    let mut unit = crate::io::device::memscal_cmd::Unit::new(&format!("SIM-{}", args.seed));
    let mut sent: u64 = 0;
    let mut line = Vec::new();
    let mut buf = [0u8; 256];
    let rate = args.rate_hz * args.speed;
    while !crate::io::files::interrupted() {
        let due = (start.elapsed().as_secs_f64() * rate) as u64;
        let mut out = Vec::new();
        while sent < due {
            let s = source.next();
            if args.duration_s.is_some_and(|d| s.t_s >= d) {
                return Ok(());
            }
            out.extend(encode(protocol, sent, &unit.output(&s)));
            sent += 1;
        }
        // Nobody reading: the terminal's buffer fills and the bytes are dropped, as a device would.
        let _ = master.write_all(&out);
        if let Some(t) = table.as_deref_mut() {
            t.serve(source.imu());
        }
        if let Ok(n) = master.read(&mut buf) {
            line.extend_from_slice(&buf[..n]);
        }
        while let Some(i) = line.iter().position(|&b| b == b'\n' || b == b'\r') {
            let text = String::from_utf8_lossy(&line[..i]).into_owned();
            line.drain(..=i);
            if let Some(reply) = unit.handle(text.trim()) {
                let _ = master.write_all(format!("{reply}\n").as_bytes());
                continue;
            }
            match parse_command(&text) {
                Ok(Some(Control::Sim(c))) => source.imu().command(c),
                Ok(Some(Control::Script)) => {
                    let imu = source.imu().clone();
                    *source = script(imu, plan);
                }
                Ok(Some(Control::Quit)) => return Ok(()),
                Ok(None) => {}
                Err(e) => eprintln!("memscal simulate: {e}"),
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    Ok(())
}

/// `--start-after-s`: silent this long after the path is printed (a unit still booting), so a
/// client can open the terminal before the plan starts; a stop signal cuts it short.
fn wait_before_sending(seconds: f64) {
    let end = Instant::now() + Duration::from_secs_f64(seconds.max(0.0));
    while Instant::now() < end && !crate::io::files::interrupted() {
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The `--link` symlink to the terminal, removed when the simulator ends (if it still points
/// there), so a later run cannot be connected to another simulator's terminal by a stale name.
struct PtyLink {
    link: PathBuf,
    target: PathBuf,
}

impl PtyLink {
    /// Only a symlink to a terminal (or to nothing) is replaced; anything else is refused and
    /// left as it is.
    fn make(link: &Path, target: &str) -> Result<PtyLink, Failure> {
        let shown = link.display();
        if let Ok(meta) = std::fs::symlink_metadata(link) {
            if !meta.file_type().is_symlink() {
                return Err(Failure::error(format!(
                    "--link {shown}: exists and is not a link: nothing removed (choose another name)"
                )));
            }
            let old = std::fs::read_link(link).unwrap_or_default();
            let stale = old.starts_with("/dev/pts") || !link.exists();
            if !stale {
                return Err(Failure::error(format!(
                    "--link {shown}: is a link to {}, not to a terminal: not replaced",
                    old.display()
                )));
            }
            std::fs::remove_file(link)
                .map_err(|e| Failure::error(format!("--link {shown}: {e}")))?;
        }
        std::os::unix::fs::symlink(target, link)
            .map_err(|e| Failure::error(format!("--link {shown}: {e}")))?;
        Ok(PtyLink {
            link: link.to_path_buf(),
            target: PathBuf::from(target),
        })
    }
}

impl Drop for PtyLink {
    fn drop(&mut self) {
        if std::fs::read_link(&self.link).is_ok_and(|t| t == self.target) {
            let _ = std::fs::remove_file(&self.link);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_and_why_a_line_is_none() {
        assert_eq!(parse_command("  "), Ok(None));
        assert_eq!(parse_command("quit"), Ok(Some(Control::Quit)));
        let e = parse_command("RATE fast").unwrap_err();
        assert_eq!(e, CommandError::Rate("fast".into()));
        // The words a user reads.
        assert_eq!(e.to_string(), "RATE needs a rate in °/s, not 'fast'");
        assert!(matches!(
            parse_command("POSE w"),
            Err(CommandError::Axis(_))
        ));
        assert_eq!(
            parse_command("JUMP 3"),
            Err(CommandError::Unknown("JUMP".into()))
        );
    }
}
