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
//! With `--units N` the fixture holds N units, each on a pseudo-terminal of its own (one path
//! per line, in order; `--link P` makes `P1` … `PN`): unit k has the seed `--seed + k − 1`, so its
//! own error model, noise and serial (`MC INFO` answers `SIM-<seed>`). A command on any of the
//! terminals acts on all of them, as one cube carries every unit bolted to it. `--fault` makes
//! one unit fail half-way (unplugged, silent, or streaming garbage), for the tests of a batch.
//!
//! With `--table` a further pseudo-terminal is the simulated rate table (its path printed on
//! the line after the units', `--table-link` a stable name for it): it speaks Ideal Aerosmith's ASCII set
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
    /// How many units on the fixture (`--units`), each on its own terminal.
    pub units: usize,
    /// What goes wrong with which unit, and when (`--fault`).
    pub faults: Vec<Fault>,
    /// With `--auto`: the plan's script again each time it ends (`--repeat`), for long benches.
    pub repeat: bool,
    /// The gyro's dynamics (a delay and a low-pass per axis, seen by an oscillation; in the
    /// truth file): `--gyro-dynamics`.
    pub gyro_dynamics: bool,
    /// The text stream's last column `table`: the table's rate at each sample's time, as a
    /// bench's acquisition samples the table's encoder with the unit (`--table-column`).
    pub table_column: bool,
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
    /// `OSC` without its frequency (Hz), amplitude (°/s) and whole cycles.
    #[error("OSC needs a frequency in Hz, an amplitude in °/s and whole cycles, e.g. OSC 5 100 30, not '{0}'")]
    Oscillate(String),
    /// A verb that is none of the commands.
    #[error("unknown command '{0}' (POSE, MOUNT, RATE, OSC, FACE, FLIP, SCRIPT, QUIT)")]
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
        "OSC" => Control::Sim(oscillate(line)?),
        "FACE" => Control::Sim(Command::FreeMove { clip_gyro: false }),
        "FLIP" => Control::Sim(Command::FreeMove { clip_gyro: true }),
        "SCRIPT" => Control::Script,
        "QUIT" => Control::Quit,
        _ => return Err(CommandError::Unknown(verb.to_string())),
    }))
}

/// `OSC <Hz> <°/s> <cycles>`: the table oscillates the unit (what the simulated table's `SGO`
/// does, for a pretend table outside this process).
fn oscillate(line: &str) -> Result<Command, CommandError> {
    let bad = || CommandError::Oscillate(line.trim().to_string());
    let w: Vec<&str> = line.split_whitespace().skip(1).collect();
    let [f, a, n] = w.as_slice() else {
        return Err(bad());
    };
    let (f, a): (f64, f64) = (f.parse().map_err(|_| bad())?, a.parse().map_err(|_| bad())?);
    let n: u32 = n.parse().map_err(|_| bad())?;
    if !(f > 0.0 && f.is_finite() && a > 0.0 && a.is_finite()) {
        return Err(bad());
    }
    Ok(Command::Oscillate {
        freq_hz: f,
        amplitude_dps: a,
        cycles: n,
    })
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
    fn next(&mut self) -> crate::calib::core::samples::Reading {
        match self {
            Source::Manual(imu) => imu.next_sample(),
            Source::Script(s) => match s.next() {
                Some(x) => x,
                None => s.imu_mut().next_sample(),
            },
        }
    }

    /// [`Source::next`], the plan's script started again when it has ended and `again` names it.
    fn next_again(&mut self, again: Option<&Plan>) -> crate::calib::core::samples::Reading {
        if let (Source::Script(s), Some(plan)) = (&mut *self, again) {
            match s.next() {
                Some(x) => return x,
                None => {
                    let imu = s.imu_mut().clone();
                    *self = script(imu, plan);
                }
            }
        }
        self.next()
    }

    fn imu(&mut self) -> &mut SimImu {
        match self {
            Source::Manual(imu) => imu,
            Source::Script(s) => s.imu_mut(),
        }
    }
}

/// Stream the simulated unit (or `--units` of them on one fixture) on new pseudo-terminals until
/// `QUIT`, `--duration-s`, or a SIGINT/SIGTERM/SIGHUP; every `--link` made is removed in every one
/// of those cases.
pub fn run(args: &PtyArgs) -> Result<(), Failure> {
    let ins: Vec<_> = super::plan_path(&args.plan).into_iter().collect();
    let (links, truths) = (
        numbered(&args.link, args.units),
        numbered(&args.truth, args.units),
    );
    let mut outs = Vec::new();
    outs.extend(truths.iter().map(|p| ("--truth", p.as_path())));
    outs.extend(links.iter().map(|p| ("--link", p.as_path())));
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
    check_faults(args)?;
    // SIGINT/SIGTERM/SIGHUP end the stream, not the process, so the links are removed: held
    // before a link is made, and a second signal waits for the removal too.
    let _signals = crate::io::files::Interruptible::unforced();
    let mut units = Vec::with_capacity(args.units);
    for k in 0..args.units {
        units.push(SimUnit::open(args, &plan, k, links.get(k), truths.get(k))?);
    }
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
    for u in &units {
        println!("{}", u.path);
    }
    if let Some(t) = &table {
        println!("{}", t.path);
    }
    let _ = std::io::stdout().flush();
    wait_before_sending(args.start_after_s);
    stream(&mut units, &protocol, &plan, args, table.as_mut());
    Ok(())
}

/// `path` itself for one unit; for several, one per unit with its number (from 1) before the
/// extension: `imu` → `imu1`, `imu2`; `truth.json` → `truth1.json`, `truth2.json`.
pub fn numbered(path: &Option<PathBuf>, units: usize) -> Vec<PathBuf> {
    let Some(p) = path else {
        return Vec::new();
    };
    if units <= 1 {
        return vec![p.clone()];
    }
    (1..=units)
        .map(|k| {
            let stem = p
                .file_stem()
                .map(|s| s.to_string_lossy())
                .unwrap_or_default();
            let name = match p.extension() {
                Some(e) => format!("{stem}{k}.{}", e.to_string_lossy()),
                None => format!("{stem}{k}"),
            };
            p.with_file_name(name)
        })
        .collect()
}

/// The terminal's writes never wait: a unit nobody reads any more (given up by a batch) would
/// otherwise hold the whole fixture up once its buffer is full; its bytes are dropped instead,
/// as a device's are.
fn never_block(master: &TTYPort) -> Result<(), Failure> {
    use std::os::fd::AsRawFd;
    let fd = master.as_raw_fd();
    // SAFETY: fcntl on a descriptor this process owns, open for the lifetime of `master`.
    let ok = unsafe {
        let flags = libc::fcntl(fd, libc::F_GETFL);
        flags >= 0 && libc::fcntl(fd, libc::F_SETFL, flags | libc::O_NONBLOCK) >= 0
    };
    if ok {
        Ok(())
    } else {
        let e = std::io::Error::last_os_error();
        Err(Failure::error(format!(
            "setting a pseudo-terminal non-blocking: {e}"
        )))
    }
}

/// Every `--fault` names a unit of the fixture, at most one fault each.
fn check_faults(args: &PtyArgs) -> Result<(), Failure> {
    if args.units == 0 {
        return Err(Failure::error("--units 0: at least one unit"));
    }
    for (i, f) in args.faults.iter().enumerate() {
        if f.unit == 0 || f.unit > args.units {
            return Err(Failure::error(format!(
                "--fault {f}: the fixture has units 1 to {}",
                args.units
            )));
        }
        if args.faults[..i].iter().any(|g| g.unit == f.unit) {
            return Err(Failure::error(format!(
                "--fault {f}: unit {} has a fault already (one each)",
                f.unit
            )));
        }
    }
    Ok(())
}

/// What goes wrong with one unit of the fixture, for tests: `UNIT:KIND:AT_S` (`--fault`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fault {
    /// The unit, from 1, in the order of the terminals printed.
    pub unit: usize,
    /// What happens to it.
    pub kind: FaultKind,
    /// When, in simulated seconds from the start of the stream.
    pub at_s: f64,
}

/// How a unit of the fixture fails ([`Fault`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultKind {
    /// Unplugged: its terminal and its `--link` vanish (a USB unit pulled out).
    Unplug,
    /// Falls silent: the terminal stays, nothing more comes (a hung unit).
    Silent,
    /// Streams bytes that decode to nothing (a wrong baud rate, a broken wire).
    Garbage,
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let kind = match self.kind {
            FaultKind::Unplug => "unplug",
            FaultKind::Silent => "silent",
            FaultKind::Garbage => "garbage",
        };
        write!(f, "{}:{kind}:{}", self.unit, self.at_s)
    }
}

impl std::str::FromStr for Fault {
    type Err = String;
    fn from_str(s: &str) -> Result<Fault, String> {
        let bad = || {
            format!(
                "'{s}': expected UNIT:KIND:AT_S, KIND unplug, silent or garbage (e.g. 5:unplug:20)"
            )
        };
        let mut w = s.split(':');
        let (Some(u), Some(k), Some(t), None) = (w.next(), w.next(), w.next(), w.next()) else {
            return Err(bad());
        };
        let kind = match k.to_ascii_lowercase().as_str() {
            "unplug" => FaultKind::Unplug,
            "silent" => FaultKind::Silent,
            "garbage" => FaultKind::Garbage,
            _ => return Err(bad()),
        };
        let unit = u.parse().map_err(|_| bad())?;
        let at_s: f64 = t.parse().map_err(|_| bad())?;
        if !(at_s.is_finite() && at_s >= 0.0) {
            return Err(bad());
        }
        Ok(Fault { unit, kind, at_s })
    }
}

/// One unit of the fixture: its terminal, its own error model and noise, its firmware.
struct SimUnit {
    /// `None` once unplugged.
    master: Option<TTYPort>,
    slave: Option<TTYPort>,
    path: String,
    source: Source,
    firmware: crate::io::device::memscal_cmd::Unit,
    sent: u64,
    line: Vec<u8>,
    fault: Option<Fault>,
    /// The fault has struck.
    struck: bool,
    link: Option<PtyLink>,
    garbage: u64,
    /// The plan whose script starts again when it ends (`--repeat`).
    again: Option<Plan>,
    /// Stream the table's rate as the text's last column (`--table-column`).
    table_column: bool,
}

impl SimUnit {
    /// Unit `k` (from 0): seed `--seed + k`, its own terminal, link and truth.
    fn open(
        args: &PtyArgs,
        plan: &Plan,
        k: usize,
        link: Option<&PathBuf>,
        truth: Option<&PathBuf>,
    ) -> Result<SimUnit, Failure> {
        let (mut master, slave) = TTYPort::pair()
            .map_err(|e| Failure::error(format!("creating a pseudo-terminal: {e}")))?;
        let path = slave.name().unwrap_or_default();
        let link = match link {
            Some(l) => Some(PtyLink::make(l, &path)?),
            None => None,
        };
        master
            .set_timeout(Duration::from_millis(1))
            .map_err(|e| Failure::error(e.to_string()))?;
        never_block(&master)?;
        let seed = args.seed.wrapping_add(k as u64);
        let mut config = SimConfig {
            rate_hz: args.rate_hz,
            ..SimConfig::default()
        };
        config.gravity = plan.gravity();
        let truth_model = Truth::random(seed);
        let dynamics = args
            .gyro_dynamics
            .then(|| crate::calib::sim::dynamic::GyroDynamics::random(seed));
        if let Some(p) = truth {
            super::simulate::write_truth_with(
                p,
                seed,
                &truth_model,
                &config,
                None,
                dynamics.as_ref(),
            )?;
        }
        let mut imu = SimImu::new(config, truth_model, seed);
        if let Some(d) = dynamics {
            imu = imu.with_dynamics(d);
        }
        let source = if args.auto {
            script(imu, plan)
        } else {
            Source::Manual(Box::new(imu))
        };
        Ok(SimUnit {
            master: Some(master),
            slave: Some(slave),
            path,
            source,
            firmware: crate::io::device::memscal_cmd::Unit::new(&format!("SIM-{seed}")),
            sent: 0,
            line: Vec::new(),
            fault: args.faults.iter().find(|f| f.unit == k + 1).copied(),
            struck: false,
            link,
            garbage: seed,
            again: (args.auto && args.repeat).then(|| plan.clone()),
            table_column: args.table_column && matches!(args.protocol.as_str(), "text"),
        })
    }

    /// Send the samples up to the `due`-th; `true` once `--duration-s` is reached.
    fn send(&mut self, due: u64, protocol: &Protocol, duration_s: Option<f64>) -> bool {
        let mut out = Vec::new();
        while self.sent < due {
            let s = self.source.next_again(self.again.as_ref());
            if duration_s.is_some_and(|d| s.t_s >= d) {
                return true;
            }
            if let Some(f) = self.fault.filter(|f| !self.struck && s.t_s >= f.at_s) {
                self.strike(f.kind);
            }
            let mut bytes = encode(protocol, self.sent, &self.firmware.output_reading(&s));
            if self.table_column && bytes.last() == Some(&b'\n') {
                // The table's rate at the sample's time, as the line's last column.
                bytes.pop();
                let table = self.source.imu().table_dps_at(s.t_s);
                bytes.extend(format!(",{}\n", ryu::Buffer::new().format(table)).as_bytes());
            }
            match (self.struck, self.fault.map(|f| f.kind)) {
                (false, _) => out.extend(bytes),
                (true, Some(FaultKind::Garbage)) => out.extend(self.noise(bytes.len())),
                _ => {}
            }
            self.sent += 1;
        }
        // Nobody reading: the terminal's buffer fills and the bytes are dropped, as a device would.
        if let Some(m) = &mut self.master {
            let _ = m.write_all(&out);
        }
        false
    }

    /// The fault strikes: an unplugged unit's terminal and link are gone.
    fn strike(&mut self, kind: FaultKind) {
        self.struck = true;
        if kind == FaultKind::Unplug {
            self.link.take();
            self.master.take();
            self.slave.take();
        }
    }

    /// `n` bytes with no line end and no frame start in them (a pseudo-random stream).
    fn noise(&mut self, n: usize) -> Vec<u8> {
        (0..n)
            .map(|_| {
                self.garbage = self
                    .garbage
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1);
                let b = (self.garbage >> 56) as u8;
                if matches!(b, b'\n' | b'\r' | 0x55 | 0xfd | 0xfe) {
                    b'#'
                } else {
                    b
                }
            })
            .collect()
    }

    /// The whole lines its terminal holds: the firmware's answered here, the fixture's returned.
    fn commands(&mut self, controls: &mut Vec<Control>) {
        let Some(master) = self.master.as_mut() else {
            return;
        };
        let mut buf = [0u8; 256];
        if let Ok(n) = master.read(&mut buf) {
            self.line.extend_from_slice(&buf[..n]);
        }
        while let Some(i) = self.line.iter().position(|&b| b == b'\n' || b == b'\r') {
            let text = String::from_utf8_lossy(&self.line[..i]).into_owned();
            self.line.drain(..=i);
            if let Some(reply) = self.firmware.handle(text.trim()) {
                if !self.struck {
                    let _ = master.write_all(format!("{reply}\n").as_bytes());
                }
                continue;
            }
            match parse_command(&text) {
                Ok(Some(c)) => controls.push(c),
                Ok(None) => {}
                Err(e) => eprintln!("memscal simulate: {}: {e}", self.path),
            }
        }
    }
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

    /// Answer every whole command line the table's terminal holds, turning every unit on it
    /// (the first one's answer is the table's).
    fn serve(&mut self, units: &mut [SimUnit]) {
        let Some((first, others)) = units.split_first_mut() else {
            return;
        };
        self.table.advance(first.source.imu());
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
            for u in others.iter_mut() {
                // The same command on the same table: each unit's own state follows it.
                let _ = self.table.clone().handle(&text, u.source.imu());
            }
            let reply = self.table.handle(&text, first.source.imu());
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

/// The fixture's loop: every unit's samples in real time (× `--speed`), the table served, and
/// a command from any terminal carried out on every unit (one fixture moves them all).
fn stream(
    units: &mut [SimUnit],
    protocol: &Protocol,
    plan: &Plan,
    args: &PtyArgs,
    mut table: Option<&mut TablePty>,
) {
    let start = Instant::now();
    let rate = args.rate_hz * args.speed;
    let mut controls = Vec::new();
    while !crate::io::files::interrupted() {
        let due = (start.elapsed().as_secs_f64() * rate) as u64;
        for u in units.iter_mut() {
            if u.send(due, protocol, args.duration_s) {
                return;
            }
        }
        if let Some(t) = table.as_deref_mut() {
            t.serve(units);
        }
        for u in units.iter_mut() {
            u.commands(&mut controls);
        }
        for c in controls.drain(..) {
            match c {
                Control::Sim(c) => units.iter_mut().for_each(|u| u.source.imu().command(c)),
                Control::Script => units.iter_mut().for_each(|u| {
                    let imu = u.source.imu().clone();
                    u.source = script(imu, plan);
                }),
                Control::Quit => return,
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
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
