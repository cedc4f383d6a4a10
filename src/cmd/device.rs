//! `memscal device read` and `memscal device write`: the calibration a unit holds, and
//! a calibration written into it — what the firmware cannot hold and what that costs said
//! before anything is written, out-of-range values refused before the first write, the values
//! found saved to a backup first, each write echoed and compared, everything read back, a
//! failure half-way undone parameter by parameter, and the write recorded in the history.
//! The procedure is `io::device::session`'s (the wizard calls the same); this is its command
//! line face. docs/device.md.

use super::device_guard as guard;
use super::history::Recording;
use super::paths::Paths;
use super::{Exit, Failure};
use crate::calib::core::model::Triad;
use crate::calib::device::{map_parts, Mapping, Pair, Poses, Source};
use crate::calib::plan::segments::SegmentStats;
use crate::io::calfile::CalibrationFile;
use crate::io::device::compass::MagTarget;
use crate::io::device::engine::{self, Backup, Progress, Row, State, WritePlan};
use crate::io::device::session::{self, Options, SessionError, Target};
use crate::io::device::{link, DeviceError, Firmware, ParamDevice, Patience};
use crate::io::history::devices::DeviceWriteEntry;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Which unit, on which port, and how patiently.
#[derive(Clone, Debug)]
pub struct UnitArgs {
    /// `--port` (only `--dry-run` goes without).
    pub port: Option<String>,
    /// `--firmware`.
    pub firmware: Firmware,
    /// `--imu N`.
    pub imu: u8,
    /// Whether `--imu` was given (a restore takes the backup's instance otherwise).
    pub imu_given: bool,
    /// `--compass N`.
    pub compass: u8,
    /// `--accel-id` (PX4).
    pub accel_id: Option<i64>,
    /// `--gyro-id` (PX4).
    pub gyro_id: Option<i64>,
    /// `--baud`.
    pub baud: u32,
    /// `--reply-ms`, `--tries`.
    pub patience: Patience,
}

/// `memscal device read`'s arguments.
#[derive(Clone, Debug)]
pub struct ReadArgs {
    /// The unit.
    pub unit: UnitArgs,
    /// `--out`: what was read, as JSON.
    pub out: Option<PathBuf>,
}

/// `memscal device write`'s arguments.
#[derive(Clone, Debug)]
pub struct WriteArgs {
    /// The unit.
    pub unit: UnitArgs,
    /// The calibration file (absent with `--restore`).
    pub calibration: Option<PathBuf>,
    /// `--dry-run`.
    pub dry_run: bool,
    /// `--recording`: re-fit the reduced model on its segments.
    pub recording: Option<PathBuf>,
    /// `--restore BACKUP`.
    pub restore: Option<PathBuf>,
    /// `--backup`: where the values found are saved.
    pub backup: Option<PathBuf>,
    /// `--on-top`: the calibration was fitted on the unit's corrected output, so it is
    /// composed with what the unit holds.
    pub on_top: bool,
    /// `--force-unit`: write although the unit says it is another than the file's.
    pub force_unit: bool,
    /// The history.
    pub history: Recording,
}

fn options(u: &UnitArgs) -> Options {
    Options {
        firmware: u.firmware,
        instance: u.imu,
        compass: u.compass,
        accel_id: u.accel_id,
        gyro_id: u.gyro_id,
        patience: u.patience,
    }
}

/// A device's error as the command's failure, with its place in the exit table.
pub fn device_failure(e: &DeviceError) -> Failure {
    let code = match e {
        DeviceError::NoReply { .. } => Exit::TimedOut,
        DeviceError::Io { .. } => Exit::PortLost,
        DeviceError::Mismatch { .. }
        | DeviceError::Refused { .. }
        | DeviceError::IdChanged { .. } => Exit::DeviceFailed,
        _ => Exit::Error,
    };
    Failure::new(code, e.to_string())
}

fn session_failure(e: SessionError) -> Failure {
    match e {
        SessionError::Device(d) => device_failure(&d),
        SessionError::Backup { .. } | SessionError::OtherUnit(_) => Failure::error(e.to_string()),
        SessionError::Write(_) => Failure::new(Exit::DeviceFailed, e.to_string()),
    }
}

fn connect(u: &UnitArgs) -> Result<Box<dyn ParamDevice>, Failure> {
    let port = u
        .port
        .as_deref()
        .ok_or_else(|| Failure::error("--port is needed (only --dry-run goes without)"))?;
    let l = link::open_serial(port, u.baud).map_err(|e| device_failure(&e))?;
    session::open(u.firmware, Box::new(l), u.patience).map_err(|e| device_failure(&e))
}

/// `memscal device read`: print the calibration the unit holds (and write it with `--out`).
pub fn read(args: &ReadArgs, out: &mut dyn Write) -> Result<(), Failure> {
    let mut paths = Paths::new();
    if let Some(p) = &args.out {
        paths.output("--out", p);
    }
    paths.check()?;
    let mut dev = connect(&args.unit)?;
    let held =
        session::read_held(dev.as_mut(), &options(&args.unit)).map_err(|e| device_failure(&e))?;
    let _ = writeln!(out, "{}: {}", dev.describe(), held.slots);
    for h in held.values.iter().chain(&held.ids) {
        let _ = writeln!(out, "  {} = {}", h.name, h.value);
    }
    let c = &held.correction;
    for (name, t) in [("accelerometer", &c.accel), ("gyroscope", &c.gyro)] {
        let _ = writeln!(
            out,
            "{name}: T diagonal {:?}, offset c {:?} (corrected = T · raw + c, SI)",
            <[f64; 3]>::from(t.scale_factors()),
            <[f64; 3]>::from(t.offset)
        );
    }
    if let Some(p) = &args.out {
        let doc = held_json(&args.unit, dev.describe(), &held);
        super::write_file(p, &format!("{doc:#}\n"))?;
        let _ = writeln!(out, "{}: written", p.display());
    }
    Ok(())
}

fn held_json(u: &UnitArgs, device: String, held: &session::HeldCalibration) -> serde_json::Value {
    let triad = |t: &crate::calib::core::model::TriadCalibration| {
        let m = t.corrected_from_raw;
        serde_json::json!({
            "correction_matrix": [[m[(0,0)], m[(0,1)], m[(0,2)]], [m[(1,0)], m[(1,1)], m[(1,2)]], [m[(2,0)], m[(2,1)], m[(2,2)]]],
            "offset": <[f64; 3]>::from(t.offset),
            "bias": t.bias().map(<[f64; 3]>::from),
            "scale_factors": <[f64; 3]>::from(t.scale_factors()),
        })
    };
    let list = |v: &[engine::Held]| {
        v.iter()
            .map(|h| serde_json::json!({"name": h.name, "value": h.value}))
            .collect::<Vec<_>>()
    };
    serde_json::json!({
        "format": "memscal-device-calibration",
        "version": 1,
        "firmware": u.firmware.name(),
        "instance": u.imu,
        "slots": held.slots,
        "device": device,
        "read_utc": crate::io::history::now_utc(),
        "accelerometer": triad(&held.correction.accel),
        "gyroscope": triad(&held.correction.gyro),
        "values": list(&held.values),
        "ids": list(&held.ids),
    })
}

/// The backup's path, and every path of a write checked before the unit is asked anything.
fn write_paths(
    args: &WriteArgs,
    cal_path: &Path,
) -> Result<(PathBuf, super::paths::Ready), Failure> {
    let backup_path = args.backup.clone().unwrap_or_else(|| {
        crate::io::device::backup_path(cal_path, args.unit.firmware, args.unit.imu)
    });
    let mut paths = Paths::new();
    paths.input("the calibration", cal_path);
    if let Some(r) = &args.recording {
        paths.input("--recording", r);
    }
    if !args.dry_run {
        if std::fs::symlink_metadata(&backup_path).is_ok() {
            return Err(Failure::error(format!(
                "--backup {}: exists already, and a backup is never written over: give a new name, or leave --backup out (the default name carries the time)",
                backup_path.display()
            )));
        }
        paths.new_file("the backup", &backup_path);
        paths.history(&args.history)?;
    }
    Ok((backup_path, paths.check()?))
}

/// `memscal device write`: a calibration into the unit, or `--restore` a backup.
pub fn write(args: &WriteArgs, out: &mut dyn Write) -> Result<(), Failure> {
    if let Some(b) = &args.restore {
        return restore(args, b, out);
    }
    if args.on_top && args.unit.port.is_none() {
        return Err(Failure::error(
            "--on-top composes with what the unit holds: give --port to read it",
        ));
    }
    let cal_path = args.calibration.as_deref().ok_or_else(|| {
        Failure::error("device write: give the calibration file (or --restore BACKUP)")
    })?;
    let (backup_path, ready) = write_paths(args, cal_path)?;
    let (file, target, calibrated) = prepare(args, cal_path, out)?;
    if args.dry_run && args.unit.port.is_none() {
        return dry_run_offline(args, &target, calibrated, out);
    }
    let mut dev = connect(&args.unit)?;
    let unit = guard::check_unit(
        dev.as_ref(),
        &file.metadata.unit_serial,
        args.force_unit,
        out,
    )?;
    let target = on_top(dev.as_mut(), args, target, out)?;
    let plan = session::plan(dev.as_mut(), &options(&args.unit), &target)
        .map_err(|e| device_failure(&e))?;
    let plan = guard::only_calibrated(plan, calibrated)?;
    say_plan(&plan, dev.describe(), out);
    let refused = engine::refusals(&plan);
    if !refused.is_empty() {
        return Err(Failure::refused(refused.join("\n")));
    }
    let before =
        engine::read_backup(dev.as_mut(), &plan, &mut |_| {}).map_err(|e| device_failure(&e))?;
    if args.dry_run {
        say_values(&plan, Some(&before), out);
        let _ = writeln!(out, "--dry-run: nothing written");
        return Ok(());
    }
    let sha = crate::io::sha::of_file(cal_path).unwrap_or_default();
    let mut store = ready.history;
    let ids = guard::ids_json(&before);
    let serial = &file.metadata.unit_serial;
    let how = (args.on_top, args.unit.firmware, args.unit.imu);
    guard::check_composed_once(store.as_mut(), how, serial, &sha, &ids, out)?;
    if !args.on_top && guard::holds_already(dev.as_ref(), &plan, &before) {
        say_values(&plan, Some(&before), out);
        let _ = writeln!(
            out,
            "the unit holds these values already: nothing written (no backup, no history row)"
        );
        return Ok(());
    }
    let done = Done {
        serial,
        sha: &sha,
        backup_path: &backup_path,
        forced: unit.forced.as_deref(),
    };
    write_and_record(
        dev.as_mut(),
        args,
        &plan,
        before,
        &done,
        store.as_mut(),
        out,
    )
}

/// The calibration file read and mapped onto the firmware, the mapping said: the file, what
/// is to be written, and which triads it calibrated.
fn prepare(
    args: &WriteArgs,
    cal_path: &Path,
    out: &mut dyn Write,
) -> Result<(CalibrationFile, Target, (bool, bool)), Failure> {
    let loaded = crate::io::formats::load::from_file(cal_path)?;
    let file = loaded.memscal.ok_or_else(|| {
        Failure::error(format!(
            "{}: an imucal file has no plan to judge the mapping on: export it from memscal first",
            cal_path.display()
        ))
    })?;
    let calibrated = (
        file.accelerometer.is_calibrated(),
        file.gyroscope.is_calibrated(),
    );
    let m = mapping(&file, &loaded.correction, args, calibrated)?;
    say_mapping(&m, args.unit.firmware, out);
    let target = Target {
        accel: m.accel,
        gyro: m.gyro,
        full: loaded.correction,
        mag: mag_target(&file, args, out),
    };
    Ok((file, target, calibrated))
}

/// What a write is recorded with.
struct Done<'a> {
    serial: &'a str,
    sha: &'a str,
    backup_path: &'a Path,
    forced: Option<&'a str>,
}

/// The backup saved, the plan written, the outcome said and recorded; after a failure, the
/// backup and the command that puts it back named.
fn write_and_record(
    dev: &mut dyn ParamDevice,
    args: &WriteArgs,
    plan: &WritePlan,
    before: Backup,
    d: &Done,
    mut store: Option<&mut crate::io::history::Store>,
    out: &mut dyn Write,
) -> Result<(), Failure> {
    let _ = writeln!(
        out,
        "backup: {} (the values found, saved before anything is written)",
        d.backup_path.display()
    );
    let result = {
        let mut progress = progress_line(out);
        session::write_backup_then(dev, plan, before, d.backup_path, &mut progress)
    };
    let outcome = |o: &str| match d.forced {
        Some(w) => format!("{o} (--force-unit: {w})"),
        None => o.to_string(),
    };
    match result {
        Ok(w) => {
            say_rows(&w.rows, &w.backup, out);
            let o = outcome("written");
            let e = entry(d.serial, &w.backup, &w.rows, &o, d.sha, d.backup_path);
            record(store.as_deref_mut(), &e, out)?;
            let _ = writeln!(out, "{}", unit_note(args.unit.firmware));
            Ok(())
        }
        Err(SessionError::Write(f)) => {
            if let Ok(text) = std::fs::read_to_string(d.backup_path) {
                if let Ok(b) = serde_json::from_str::<Backup>(&text) {
                    let o = outcome(&format!("failed: {}", f.cause));
                    let e = entry(d.serial, &b, &f.rows, &o, d.sha, d.backup_path);
                    let _ = record(store, &e, out);
                }
            }
            let mut failure = session_failure(SessionError::Write(f));
            failure.message += &format!(
                "\nthe values found before are in the backup {}; to put them back: {}",
                d.backup_path.display(),
                guard::restore_command(
                    (args.unit.firmware, args.unit.port.as_deref(), args.unit.imu),
                    d.backup_path
                )
            );
            Err(failure)
        }
        Err(e) => Err(session_failure(e)),
    }
}

/// What the unit holds now, under the calibration: composed with it (`--on-top`), or named
/// when it is not the identity (then the calibration replaces it, which is right only when it
/// was fitted on the unit's raw readings).
fn on_top(
    dev: &mut dyn ParamDevice,
    args: &WriteArgs,
    target: Target,
    out: &mut dyn Write,
) -> Result<Target, Failure> {
    let held = session::read_held(dev, &options(&args.unit)).map_err(|e| device_failure(&e))?;
    let identity = |t: &crate::calib::core::model::TriadCalibration| {
        (t.params() - crate::calib::core::model::TriadCalibration::identity().params()).amax()
            < 1e-9
    };
    let holds = !(identity(&held.correction.accel) && identity(&held.correction.gyro));
    if args.on_top {
        let _ = writeln!(
            out,
            "--on-top: the calibration is composed with what the unit holds ({}), as it was fitted on its corrected output",
            if holds { "a correction" } else { "nothing yet" }
        );
        return Ok(session::compose(&target, &held.correction));
    }
    if holds {
        let _ = writeln!(
            out,
            "note: the unit holds a correction already; the values below replace it. That is right when the calibration was fitted on the unit's raw readings; if it was fitted on this unit's corrected output (a flight controller's SCALED_IMU or RAW_IMU, a WitMotion module's output, memscal firmware after a write), write with --on-top"
        );
    }
    Ok(target)
}

fn progress_line(out: &mut dyn Write) -> impl FnMut(Progress) + '_ {
    move |p| {
        if let Progress::Restoring { name } = p {
            let _ = writeln!(out, "restoring {name} after the failure");
        }
    }
}

fn unit_note(f: Firmware) -> &'static str {
    match f {
        Firmware::Ardupilot => "INS_GYR_CAL = 0: the board keeps these gyro offsets at boot; reboot it and check its SCALED_IMU in the six poses (memscal verify --port)",
        Firmware::Px4 => "PX4 applies a change of more than 0.01 (accelerometer) or 0.001 rad/s (gyro) at once, a smaller one at the next boot; its gyro calibration at boot (IMU_GYRO_CAL_EN, SENS_IMU_AUTOCAL) may adjust the offsets: reboot, then check SCALED_IMU in the six poses (memscal verify --port)",
        Firmware::Witmotion => "saved to the module's flash (FF AA 00 00 00)",
        Firmware::Memscal => "saved (MC SAVE): the unit now streams corrected readings",
    }
}

/// What the board takes of the calibration's magnetometer, said: its hard iron and symmetric
/// soft iron for a flight stack (the turn against the accelerometer left out); nothing for the
/// others, nor with `--on-top` (a soft iron fitted on a corrected output does not compose).
fn mag_target(file: &CalibrationFile, args: &WriteArgs, out: &mut dyn Write) -> Option<MagTarget> {
    let block = file.magnetometer.as_ref()?;
    let flight = matches!(args.unit.firmware, Firmware::Ardupilot | Firmware::Px4);
    if !flight || args.on_top {
        let why = match flight {
            true => "--on-top: a soft iron fitted on the corrected output does not compose with the board's",
            false => "this firmware holds no magnetometer calibration memscal can write",
        };
        let _ = writeln!(out, "magnetometer: not written ({why})");
        return None;
    }
    let m = MagTarget::of(block);
    let _ = writeln!(
        out,
        "magnetometer: hard iron and symmetric soft iron written; left out: its {:.2}° turn against the accelerometer (headings off by up to that)",
        m.left_out_deg
    );
    Some(m)
}

fn mapping(
    file: &CalibrationFile,
    full: &crate::calib::core::correction::Correction,
    args: &WriteArgs,
    calibrated: (bool, bool),
) -> Result<Mapping, Failure> {
    let pairs = match &args.recording {
        Some(r) => Some(recording_pairs(file, full, r)?),
        None => None,
    };
    let holds = args.unit.firmware.holds();
    let pairs = pairs.as_ref().map(|(a, g)| (a.as_slice(), g.as_slice()));
    map_parts(full, &file.plan, holds, pairs, calibrated)
        .ok_or_else(|| Failure::refused("the calibration's matrix is singular: nothing to map onto the unit (check the file with memscal verify)"))
}

/// Each segment of the calibration's recording as a pair (its raw mean, its reference).
fn recording_pairs(
    file: &CalibrationFile,
    full: &crate::calib::core::correction::Correction,
    path: &Path,
) -> Result<(Vec<Pair>, Vec<Pair>), Failure> {
    let rec = crate::io::recording::read_csv_file(path, Some(file.sample_rate_hz))
        .map_err(|e| Failure::error(format!("{}: {e}", path.display())))?;
    if let (Some(want), Some(got)) = (&file.metadata.recording_sha256, &rec.sha256) {
        if want != got {
            return Err(Failure::error(format!(
                "--recording {}: not the calibration's recording (SHA-256 {got}, the calibration names {want}): its segments would not be the same",
                path.display()
            )));
        }
    }
    if let (true, Some(free)) = (file.segments.is_empty(), &file.quality.free) {
        return free_pairs(&free.windows, &rec.samples, full, file.plan.gravity(), path);
    }
    if file.segments.is_empty() {
        return Err(Failure::error("--recording: the calibration lists no segments (a table-only session): write it without --recording"));
    }
    let mut accel = Vec::new();
    let mut gyro = Vec::new();
    for s in &file.segments {
        let seg = s.segment;
        let Some(samples) = rec.samples.get(seg.start..seg.end) else {
            return Err(Failure::error(format!(
                "--recording {}: segment {} ends at sample {}, the recording has {}",
                path.display(),
                seg.kind.label(),
                seg.end,
                rec.samples.len()
            )));
        };
        for (triad, v) in [
            (Triad::Accelerometer, &mut accel),
            (Triad::Gyroscope, &mut gyro),
        ] {
            if !seg.used_for(triad) {
                continue;
            }
            let st = SegmentStats::of(samples, triad);
            v.push(Pair {
                raw: st.mean,
                reference: seg.reference(triad, &file.plan),
                weight: st.n as f64,
                still: seg.kind.is_pose(),
            });
        }
    }
    Ok((accel, gyro))
}

/// A free session's still windows as pairs: each window's raw mean, and for the accelerometer
/// gravity along the direction the full model corrects it to (its attitude), for the gyroscope
/// zero rate.
fn free_pairs(
    windows: &[crate::io::calfile::WindowRecord],
    samples: &[crate::calib::core::samples::Sample],
    full: &crate::calib::core::correction::Correction,
    g: f64,
    path: &Path,
) -> Result<(Vec<Pair>, Vec<Pair>), Failure> {
    let mut accel = Vec::new();
    let mut gyro = Vec::new();
    for (k, w) in windows.iter().enumerate() {
        let Some(win) = samples.get(w.start..w.end).filter(|s| !s.is_empty()) else {
            return Err(Failure::error(format!(
                "--recording {}: still window {} ends at sample {}, the recording has {}",
                path.display(),
                k + 1,
                w.end,
                samples.len()
            )));
        };
        let a = SegmentStats::of(win, Triad::Accelerometer);
        let r = full.accel.apply(&a.mean);
        if r.norm() > 0.0 {
            accel.push(Pair {
                raw: a.mean,
                reference: r.normalize() * g,
                weight: a.n as f64,
                still: true,
            });
        }
        let gs = SegmentStats::of(win, Triad::Gyroscope);
        gyro.push(Pair {
            raw: gs.mean,
            reference: nalgebra::Vector3::zeros(),
            weight: gs.n as f64,
            still: true,
        });
    }
    Ok((accel, gyro))
}

fn say_mapping(m: &Mapping, f: Firmware, out: &mut dyn Write) {
    let _ = writeln!(out, "mapping ({}): {}", f.title(), f.mapping_words());
    let (ha, hg) = m.holds;
    let at = |v: nalgebra::Vector3<f64>, unit: f64, u: &str| {
        let c = |x: f64| crate::io::device::shown((x / unit * 10.0).round() / 10.0);
        format!("[{}, {}, {}] {u}", c(v.x), c(v.y), c(v.z))
    };
    let not = "not calibrated by this file (not_calibrated): none of its parameters is written; the unit keeps what it holds";
    let poses = match m.poses {
        Poses::Plan => "the plan's poses",
        Poses::Windows => "the still windows' attitudes",
        Poses::Nominal => "±1 g along each axis (the plan has no poses; --recording fits them at the still windows' attitudes)",
    };
    match m.calibrated.0 {
        false => {
            let _ = writeln!(out, "accelerometer: {not}");
        }
        true => {
            let _ = writeln!(
                out,
                "left out, accelerometer: {}: worst {:.2} mg at {poses} (at {})",
                ha.left_out(),
                m.accel_cost.worst / crate::calib::plan::STANDARD_GRAVITY * 1000.0,
                at(m.accel_cost.at, crate::calib::plan::STANDARD_GRAVITY, "g")
            );
        }
    }
    let rates = if m.nominal_rates {
        "±100 °/s about each axis (the plan has no rate steps)"
    } else {
        "the plan's rates"
    };
    match m.calibrated.1 {
        false => {
            let _ = writeln!(out, "gyroscope: {not}");
        }
        true => {
            let _ = writeln!(
                out,
                "left out, gyroscope: {}: worst {:.3} °/s at {rates} (at {})",
                hg.left_out(),
                m.gyro_cost.worst.to_degrees(),
                at(m.gyro_cost.at, 1f64.to_radians(), "°/s")
            );
        }
    }
    let _ = writeln!(out, "values: {}", match m.source {
        Source::Full => "the calibration's 12 parameters per triad, whole",
        Source::PlanReferences => "least squares of the reduced model on the full model at the plan's poses (gyro offset: the reading at rest); --recording re-fits them on the recording's segments",
        Source::Recording => "least squares of the reduced model on the recording's segments (the fit's own; gyro offset on the still ones)",
    });
}

fn say_plan(plan: &WritePlan, device: String, out: &mut dyn Write) {
    let _ = writeln!(out, "unit: {device}; writing {}", plan.slots);
    if !plan.ids.is_empty() {
        let _ = writeln!(
            out,
            "never written (read before and after): {}",
            plan.ids.join(", ")
        );
    }
}

fn say_values(plan: &WritePlan, before: Option<&Backup>, out: &mut dyn Write) {
    for (k, s) in plan.writes.iter().enumerate() {
        let was = before
            .and_then(|b| b.params.get(k))
            .map(|h| format!(" (now {})", h.value))
            .unwrap_or_default();
        let _ = writeln!(out, "  {} = {}{was}  {}", s.name, s.value, s.what);
    }
    for h in before.map(|b| b.ids.as_slice()).unwrap_or(&[]) {
        let _ = writeln!(out, "  {} = {} (kept)", h.name, h.value);
    }
}

fn dry_run_offline(
    args: &WriteArgs,
    target: &Target,
    calibrated: (bool, bool),
    out: &mut dyn Write,
) -> Result<(), Failure> {
    let opts = options(&args.unit);
    let plan = match args.unit.firmware {
        Firmware::Px4 => crate::io::device::flightstack::px4_plan(
            (args.unit.imu, args.unit.imu),
            Vec::new(),
            args.unit.imu,
            &target.accel,
            &target.gyro,
        ),
        _ => {
            // Every other firmware's names are fixed: no unit needed to list them.
            struct Offline;
            impl ParamDevice for Offline {
                fn describe(&self) -> String {
                    "no unit".into()
                }
                fn read(&mut self, n: &str) -> Result<f64, DeviceError> {
                    Err(DeviceError::Refused {
                        name: n.into(),
                        reason: "offline".into(),
                    })
                }
                fn write(&mut self, n: &str, _: f64) -> Result<f64, DeviceError> {
                    self.read(n)
                }
                fn save(&mut self) -> Result<(), DeviceError> {
                    Ok(())
                }
            }
            session::plan(&mut Offline, &opts, target).map_err(|e| device_failure(&e))?
        }
    };
    let plan = guard::only_calibrated(plan, calibrated)?;
    if args.unit.firmware == Firmware::Px4 {
        let _ = writeln!(out, "PX4: the slot is chosen on the board by its CAL_ACCn_ID/CAL_GYROn_ID (shown for slot {})", args.unit.imu);
    }
    say_values(&plan, None, out);
    let refused = engine::refusals(&plan);
    let _ = writeln!(
        out,
        "--dry-run: nothing written (no --port: the unit was not asked)"
    );
    match refused.is_empty() {
        true => Ok(()),
        false => Err(Failure::refused(refused.join("\n"))),
    }
}

fn say_rows(rows: &[Row], backup: &Backup, out: &mut dyn Write) {
    for r in rows {
        let state = match &r.state {
            State::Written => "written, echoed, read back".to_string(),
            other => format!("{other:?}"),
        };
        let _ = writeln!(
            out,
            "  {} = {} (was {}): {state}",
            r.name, r.asked, r.before
        );
    }
    for h in &backup.ids {
        let _ = writeln!(out, "  {} = {}: unchanged", h.name, h.value);
    }
    let _ = writeln!(
        out,
        "written: {} values, every one read back as written",
        rows.len()
    );
}

fn entry(
    serial: &str,
    b: &Backup,
    rows: &[Row],
    outcome: &str,
    sha: &str,
    backup: &Path,
) -> DeviceWriteEntry {
    let values: Vec<serde_json::Value> = rows
        .iter()
        .map(|r| serde_json::json!({"name": r.name, "before": r.before, "asked": r.asked, "state": format!("{:?}", r.state)}))
        .collect();
    DeviceWriteEntry {
        serial: serial.to_string(),
        firmware: b.firmware.name().into(),
        instance: b.instance as i64,
        slots: b.slots.clone(),
        device: b.device.clone(),
        ids_json: guard::ids_json(b),
        values_json: serde_json::Value::Array(values).to_string(),
        outcome: outcome.to_string(),
        calibration_sha256: sha.to_string(),
        backup_path: backup.display().to_string(),
    }
}

fn record(
    store: Option<&mut crate::io::history::Store>,
    e: &DeviceWriteEntry,
    out: &mut dyn Write,
) -> Result<(), Failure> {
    if let Some(s) = store {
        let id = s
            .add_device_write(e)
            .map_err(super::history::history_failure)?;
        let _ = writeln!(
            out,
            "recorded in the history ({}, device write {id})",
            s.target()
        );
    }
    Ok(())
}

fn restore(args: &WriteArgs, backup_path: &Path, out: &mut dyn Write) -> Result<(), Failure> {
    let mut paths = Paths::new();
    paths.input("--restore", backup_path);
    if !args.dry_run {
        paths.history(&args.history)?;
    }
    let ready = paths.check()?;
    let text = crate::io::limits::read_document(backup_path, "backup")
        .map_err(|e| Failure::error(format!("--restore {}: {e}", backup_path.display())))?;
    let backup: Backup = serde_json::from_str(&text).map_err(|e| {
        Failure::error(format!(
            "--restore {}: not a memscal device backup: {e}",
            backup_path.display()
        ))
    })?;
    if backup.format != engine::BACKUP_FORMAT || backup.firmware != args.unit.firmware {
        return Err(Failure::error(format!(
            "--restore {}: a backup of {} ({}), not of --firmware {}",
            backup_path.display(),
            backup.firmware.name(),
            backup.format,
            args.unit.firmware.name()
        )));
    }
    if args.unit.imu_given && args.unit.imu != backup.instance {
        return Err(Failure::error(format!(
            "--restore {}: the backup is of IMU {}, not --imu {}: nothing was written (leave --imu out, or give --imu {})",
            backup_path.display(),
            backup.instance,
            args.unit.imu,
            backup.instance
        )));
    }
    let plan = crate::io::device::restore::checked_plan(&backup)
        .map_err(|e| guard::backup_refused(backup_path, e))?;
    let mut dev = connect(&args.unit)?;
    let _ = writeln!(
        out,
        "unit: {}; restoring {} ({} values from {})",
        dev.describe(),
        backup.slots,
        backup.params.len(),
        backup.created_utc
    );
    if args.dry_run {
        say_values(&plan, Some(&backup), out);
        let _ = writeln!(out, "--dry-run: nothing written");
        return Ok(());
    }
    let rows = {
        let mut progress = progress_line(out);
        session::restore(dev.as_mut(), &plan, &backup, &mut progress).map_err(session_failure)?
    };
    say_rows(&rows, &backup, out);
    let mut store = ready.history;
    let e = entry("", &backup, &rows, "restored", "", backup_path);
    record(store.as_mut(), &e, out)
}
