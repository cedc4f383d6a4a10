//! The one way memscal writes a file: beside the target, synced, then renamed over it. A write
//! that fails (disk full, a file-size limit, a bug half-way, Ctrl-C) leaves the old file as it was
//! and no temporary file behind; a reader never sees half a file. A symlink is written through
//! (the file it names is replaced, the link stays); a device or FIFO (`/dev/null`, a pipe) is
//! written directly, never replaced; a read-only file or a folder is refused. Also: refusing to
//! write over an input.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

/// Write `path` whole from what `fill` writes, atomically: the old file (if any) stays until the
/// new one is complete and synced. `fill` gets a buffered writer; its error aborts the write.
pub fn write_with<F>(path: &Path, fill: F) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    match Target::of(path)? {
        Target::File(real) => stage(&real, fill)?.commit(),
        Target::Special(real) => write_special(&real, fill),
    }
}

/// Write `path` whole from `bytes`, atomically (see [`write_with`]).
pub fn write_bytes(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_with(path, |w| w.write_all(bytes))
}

/// Several files, all or none: each is written and synced beside its target first, and only
/// when every one is complete are they renamed into place (a calibration and its segments).
pub fn write_all_or_none(files: &[(&Path, &[u8])]) -> io::Result<()> {
    let mut staged = Vec::new();
    let mut special = Vec::new();
    for (path, bytes) in files {
        match Target::of(path)? {
            Target::File(real) => staged.push(stage(&real, |w| w.write_all(bytes))?),
            Target::Special(real) => special.push((real, *bytes)),
        }
    }
    for s in staged {
        s.commit()?;
    }
    for (real, bytes) in special {
        write_special(&real, |w| w.write_all(bytes))?;
    }
    Ok(())
}

/// Write `path` whole, atomically as [`write_with`], but never over a file that is there: a name
/// already taken (before the write or while it ran) is refused with
/// [`io::ErrorKind::AlreadyExists`] and nothing is written (a calibration's files, which other
/// files point at).
pub fn write_new_with<F>(path: &Path, fill: F) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    if std::fs::symlink_metadata(path).is_ok() {
        return Err(taken(path));
    }
    let mut staged = stage(path, fill)?;
    if let Some(tmp) = staged.tmp.take() {
        // Persisted, or removed when the name is taken; the drop of `staged` clears its slot.
        tmp.persist_noclobber(&staged.path)
            .map_err(|e| match e.error.kind() {
                io::ErrorKind::AlreadyExists => taken(path),
                _ => e.error,
            })?;
    }
    if let Ok(d) = File::open(parent_dir(path)) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Write `path` whole from `bytes`, never over a file that is there (see [`write_new_with`]).
pub fn write_new_bytes(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_new_with(path, |w| w.write_all(bytes))
}

fn taken(path: &Path) -> io::Error {
    io::Error::new(
        io::ErrorKind::AlreadyExists,
        format!(
            "{} exists already and is never replaced: nothing written",
            path.display()
        ),
    )
}

/// Where a write to `path` really goes.
enum Target {
    /// A regular file, existing or not (after following links): written beside and renamed.
    File(PathBuf),
    /// A device or FIFO: written in place, as a shell's `>` would, never replaced.
    Special(PathBuf),
}

impl Target {
    fn of(path: &Path) -> io::Result<Target> {
        let real = resolve_links(path)?;
        let Ok(meta) = std::fs::metadata(&real) else {
            return Ok(Target::File(real));
        };
        let kind = meta.file_type();
        if kind.is_dir() {
            return Err(refused(path, "is a folder"));
        }
        if !kind.is_file() {
            return Ok(Target::Special(real));
        }
        // A rename needs only the folder's permission; the user's read-only mark is respected.
        if let Err(e) = std::fs::OpenOptions::new().write(true).open(&real) {
            if e.kind() == io::ErrorKind::PermissionDenied {
                return Err(refused(
                    path,
                    "is read-only (its permissions forbid writing)",
                ));
            }
        }
        Ok(Target::File(real))
    }
}

fn refused(path: &Path, why: &str) -> io::Error {
    io::Error::new(
        io::ErrorKind::PermissionDenied,
        format!("{} {why}: nothing written", path.display()),
    )
}

/// Follow symlinks to the path they end at (which may not exist yet), so that the link itself
/// is never replaced by a regular file.
fn resolve_links(path: &Path) -> io::Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let target = std::fs::read_link(&p)?;
                p = if target.is_absolute() {
                    target
                } else {
                    parent_dir(&p).join(target)
                };
            }
            _ => return Ok(p),
        }
    }
    Err(io::Error::other(format!(
        "{}: too many levels of symbolic links",
        path.display()
    )))
}

/// A file written and synced beside its target, not yet in place; dropped, it is removed.
struct Staged {
    tmp: Option<tempfile::NamedTempFile>,
    path: PathBuf,
    slot: Option<usize>,
    _guard: Interruptible,
}

impl Drop for Staged {
    fn drop(&mut self) {
        // The temporary file removed first, then its path forgotten: a forced exit in between
        // finds a path that is gone.
        drop(self.tmp.take());
        if let Some(k) = self.slot.take() {
            forget_temporary(k);
        }
    }
}

/// Temporary files being written, as C strings a signal handler can `unlink` before a forced
/// exit (a second stop signal while a write is under way): a fixed table of atomics, so the
/// handler takes no lock and allocates nothing.
const TEMP_SLOTS: usize = 32;
static TEMPORARIES: [std::sync::atomic::AtomicPtr<libc::c_char>; TEMP_SLOTS] =
    [const { std::sync::atomic::AtomicPtr::new(std::ptr::null_mut()) }; TEMP_SLOTS];

/// Note a temporary file's path for [`remove_temporaries`]; its slot (none when all are taken,
/// or the path holds a NUL).
fn note_temporary(path: &Path) -> Option<usize> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(path.as_os_str().as_bytes()).ok()?;
    // Leaked on purpose: a handler may still hold the pointer after the slot is cleared.
    let ptr = c.into_raw();
    for (k, slot) in TEMPORARIES.iter().enumerate() {
        let free = slot.compare_exchange(
            std::ptr::null_mut(),
            ptr,
            Ordering::SeqCst,
            Ordering::SeqCst,
        );
        if free.is_ok() {
            return Some(k);
        }
    }
    None
}

fn forget_temporary(k: usize) {
    TEMPORARIES[k].store(std::ptr::null_mut(), Ordering::SeqCst);
}

/// Remove every temporary file under way (async-signal-safe: atomics and `unlink` only).
fn remove_temporaries() {
    for slot in &TEMPORARIES {
        let p = slot.load(Ordering::SeqCst);
        if !p.is_null() {
            // SAFETY: `p` came from `CString::into_raw` and is never freed; unlink is
            // async-signal-safe.
            unsafe { libc::unlink(p) };
        }
    }
}

impl Staged {
    /// Rename it over the target, and sync the folder so the rename itself is durable.
    fn commit(mut self) -> io::Result<()> {
        if let Some(tmp) = self.tmp.take() {
            // Persisted, or removed when the rename fails; either way its slot is cleared by
            // the drop that follows.
            tmp.persist(&self.path).map_err(|e| e.error)?;
        }
        if let Ok(d) = File::open(parent_dir(&self.path)) {
            let _ = d.sync_all();
        }
        Ok(())
    }
}

fn stage<F>(path: &Path, fill: F) -> io::Result<Staged>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let dir = parent_dir(path);
    let name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "not a file name"))?;
    if !dir.is_dir() {
        let why = format!("the folder {} does not exist", dir.display());
        return Err(io::Error::new(io::ErrorKind::NotFound, why));
    }
    // A dot-name beside the target: the rename stays on one file system, and a crash leaves
    // only a hidden `.NAME.*.tmp` that nothing reads.
    let mut prefix = std::ffi::OsString::from(".");
    prefix.push(name);
    prefix.push(".");
    let guard = Interruptible::new();
    let tmp = tempfile::Builder::new()
        .prefix(&prefix)
        .suffix(".tmp")
        .tempfile_in(&dir)?;
    let staged = Staged {
        slot: note_temporary(tmp.path()),
        tmp: Some(tmp),
        path: path.to_path_buf(),
        _guard: guard,
    };
    let Some(tmp) = staged.tmp.as_ref() else {
        return Err(io::Error::other("the temporary file is gone"));
    };
    {
        let mut w = BufWriter::with_capacity(1 << 20, Checked(tmp.as_file()));
        fill(&mut w)?;
        w.flush()?;
    }
    keep_permissions(path, tmp.as_file())?;
    tmp.as_file().sync_all()?;
    Ok(staged)
}

fn write_special<F>(path: &Path, fill: F) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let _guard = Interruptible::new();
    let file = open_special(path)?;
    let mut w = BufWriter::with_capacity(1 << 20, Checked(&file));
    fill(&mut w)?;
    w.flush()
}

/// How long a FIFO's reader may take to appear (it may be started at the same moment).
const FIFO_READER_WAIT: std::time::Duration = std::time::Duration::from_secs(2);

/// A device or FIFO opened for writing without blocking in `open()`: a FIFO that nobody reads
/// would block there for good (deaf to a stop signal). Its reader gets [`FIFO_READER_WAIT`] to
/// appear; then the file is switched back to blocking writes.
fn open_special(path: &Path) -> io::Result<File> {
    use std::os::unix::fs::OpenOptionsExt;
    use std::os::unix::io::AsRawFd;
    let start = std::time::Instant::now();
    let file = loop {
        let opened = std::fs::OpenOptions::new()
            .write(true)
            .custom_flags(libc::O_NONBLOCK)
            .open(path);
        match opened {
            Ok(f) => break f,
            Err(e) if e.raw_os_error() == Some(libc::ENXIO) => {
                if interrupted() {
                    return Err(io::Error::other(StoppedBySignal));
                }
                if start.elapsed() >= FIFO_READER_WAIT {
                    return Err(io::Error::new(
                        io::ErrorKind::BrokenPipe,
                        format!(
                            "{} is a FIFO (named pipe) that no program reads: nothing written (start its reader first, or give a regular file)",
                            path.display()
                        ),
                    ));
                }
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
            Err(e) => return Err(e),
        }
    };
    // SAFETY: fcntl on a descriptor this function owns, with flags it has just read.
    let fd = file.as_raw_fd();
    let flags = unsafe { libc::fcntl(fd, libc::F_GETFL) };
    if flags < 0 || unsafe { libc::fcntl(fd, libc::F_SETFL, flags & !libc::O_NONBLOCK) } < 0 {
        return Err(io::Error::last_os_error());
    }
    Ok(file)
}

/// How long an input FIFO's writer may take to send its first byte (or close) before the read
/// is given up: it may be started at the same moment, but a pipe nobody writes is not waited
/// for forever.
pub const FIFO_WRITER_WAIT: std::time::Duration = std::time::Duration::from_secs(4);

/// Open `path` to read. A FIFO (named pipe) is opened without blocking in `open()` and its
/// writer given [`FIFO_WRITER_WAIT`] to send something or close; a stop signal cuts the wait
/// short. Anything else is opened as usual.
pub fn open_input(path: &Path) -> io::Result<File> {
    use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
    use std::os::unix::io::AsRawFd;
    let fifo = std::fs::metadata(path).is_ok_and(|m| m.file_type().is_fifo());
    if !fifo {
        return File::open(path);
    }
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)?;
    let fd = file.as_raw_fd();
    let start = std::time::Instant::now();
    loop {
        let mut p = libc::pollfd {
            fd,
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: one pollfd this function owns, for a descriptor it owns.
        let n = unsafe { libc::poll(&mut p, 1, 50) };
        if n > 0 && p.revents & (libc::POLLIN | libc::POLLHUP | libc::POLLERR) != 0 {
            break;
        }
        if interrupted() {
            return Err(io::Error::other(StoppedBySignal));
        }
        if start.elapsed() >= FIFO_WRITER_WAIT {
            return Err(io::Error::new(
                io::ErrorKind::TimedOut,
                format!(
                    "{} is a FIFO (named pipe) that no program writes: nothing came in {} s, nothing read (start its writer first, or give a regular file)",
                    path.display(),
                    FIFO_WRITER_WAIT.as_secs()
                ),
            ));
        }
    }
    // SAFETY: fcntl on a descriptor this function owns, with flags it has just read.
    let flags = unsafe { libc::fcntl(fd, libc::F_GETFL) };
    if flags < 0 || unsafe { libc::fcntl(fd, libc::F_SETFL, flags & !libc::O_NONBLOCK) } < 0 {
        return Err(io::Error::last_os_error());
    }
    Ok(file)
}

/// Whether a write to `path` can succeed, checked before anything is read or written: not a
/// folder, not a read-only file, its folder there and taking new files (a read-only mount, a
/// folder without write permission). Links are followed; a device or FIFO is not opened here
/// (opening a FIFO would end its reader's input), only when written.
pub fn check_destination(path: &Path) -> io::Result<()> {
    let real = match Target::of(path)? {
        Target::File(real) => real,
        Target::Special(_) => return Ok(()),
    };
    let dir = parent_dir(&real);
    if !dir.is_dir() {
        return Err(io::Error::new(
            io::ErrorKind::NotFound,
            format!(
                "{}: the folder {} does not exist: nothing written",
                path.display(),
                dir.display()
            ),
        ));
    }
    // A file made and removed at once: the only sure test (permissions, a read-only mount,
    // an ACL, root's exemptions) is to try.
    tempfile::Builder::new()
        .prefix(".memscal-probe.")
        .suffix(".tmp")
        .tempfile_in(&dir)
        .map(drop)
        .map_err(|e| {
            io::Error::new(
                e.kind(),
                format!(
                    "{}: the folder {} takes no new file ({e}): nothing written",
                    path.display(),
                    dir.display()
                ),
            )
        })
}

/// The file under a write, failing the write once a stop was asked (SIGINT, SIGTERM, SIGHUP):
/// the write then unwinds as any failed write does, and its temporary file is removed.
struct Checked<'a>(&'a File);

impl Write for Checked<'_> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if interrupted() {
            // Not `ErrorKind::Interrupted`: `write_all` retries on that, forever.
            return Err(io::Error::other(StoppedBySignal));
        }
        let mut f: &File = self.0;
        f.write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        let mut f: &File = self.0;
        f.flush()
    }
}

/// The error of a write cut short by a stop signal (see [`is_stop`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("stopped by a signal before the file was complete: nothing written")]
pub struct StoppedBySignal;

/// Whether an I/O error is a write cut short by a stop signal.
pub fn is_stop(e: &io::Error) -> bool {
    e.get_ref()
        .is_some_and(|inner| inner.is::<StoppedBySignal>())
}

/// Raised by SIGINT, SIGTERM or SIGHUP while an [`Interruptible`] is alive.
fn stop_asked() -> &'static Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| Arc::new(AtomicBool::new(false)))
}

/// True while no [`Interruptible`] is alive: a stop signal then ends the process at once.
fn idle() -> &'static Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| Arc::new(AtomicBool::new(true)))
}

/// How many [`Interruptible`] guards are alive.
static BUSY: AtomicUsize = AtomicUsize::new(0);

/// Whether a stop was asked while an [`Interruptible`] guard was alive.
pub fn interrupted() -> bool {
    stop_asked().load(Ordering::SeqCst)
}

/// While one lives, SIGINT/SIGTERM/SIGHUP do not end the process at once: they set
/// [`interrupted`], so the holder can finish cleanly (remove a temporary file, a link). With
/// none alive the process ends at once, as by default. Needs [`handle_stop_signals`] first.
pub struct Interruptible(());

impl Interruptible {
    /// Hold the signals off until dropped.
    pub fn new() -> Interruptible {
        BUSY.fetch_add(1, Ordering::SeqCst);
        idle().store(false, Ordering::SeqCst);
        Interruptible(())
    }
}

impl Interruptible {
    /// A guard for a holder that polls [`interrupted`] often and must finish its cleanup (the
    /// simulator's link): a second signal does not force the exit while it lives.
    pub fn unforced() -> Unforced {
        UNFORCED.fetch_add(1, Ordering::SeqCst);
        Unforced(Interruptible::new())
    }
}

/// See [`Interruptible::unforced`].
pub struct Unforced(#[allow(dead_code)] Interruptible);

impl Drop for Unforced {
    fn drop(&mut self) {
        UNFORCED.fetch_sub(1, Ordering::SeqCst);
    }
}

impl Default for Interruptible {
    fn default() -> Self {
        Interruptible::new()
    }
}

impl Drop for Interruptible {
    fn drop(&mut self) {
        if BUSY.fetch_sub(1, Ordering::SeqCst) == 1 {
            idle().store(true, Ordering::SeqCst);
        }
    }
}

/// The exit status of a process a stop signal ended (the exit table's "stopped", 130 for
/// SIGINT, SIGTERM and SIGHUP alike).
pub const STOPPED_EXIT: i32 = 130;

/// Holders that must always finish their cleanup (a link to remove): a second signal does not
/// force the exit while one is alive.
static UNFORCED: AtomicUsize = AtomicUsize::new(0);

/// Once per process: SIGINT, SIGTERM and SIGHUP end it at once (exit [`STOPPED_EXIT`]) unless
/// an [`Interruptible`] is alive, which then sees [`interrupted`]; a second signal ends it,
/// except while an [`Interruptible::unforced`] is alive.
pub fn handle_stop_signals() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let (idle, asked) = (idle().clone(), stop_asked().clone());
    for sig in [SIGINT, SIGTERM, SIGHUP] {
        let (idle, asked) = (idle.clone(), asked.clone());
        let action = move || {
            // A second signal forces the exit, should the holder be stuck.
            let forced = asked.load(Ordering::SeqCst) && UNFORCED.load(Ordering::SeqCst) == 0;
            if idle.load(Ordering::SeqCst) || forced {
                // A write under way leaves no `.NAME.*.tmp` behind.
                remove_temporaries();
                signal_hook::low_level::exit(STOPPED_EXIT);
            }
            asked.store(true, Ordering::SeqCst);
        };
        // SAFETY: the action only loads and stores atomics and calls `_exit`, all
        // async-signal-safe; it allocates nothing and takes no lock.
        let _ = unsafe { signal_hook::low_level::register(sig, action) };
    }
}

/// A new file that must not exist yet (a recording): never truncates what is there.
pub fn create_new(path: &Path) -> io::Result<File> {
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
}

fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// A replaced file keeps its mode; a new one gets the usual 0644 (the temporary file is 0600).
fn keep_permissions(path: &Path, file: &File) -> io::Result<()> {
    use std::os::unix::fs::PermissionsExt;
    let mode = std::fs::metadata(path)
        .map(|m| m.permissions().mode())
        .unwrap_or(0o644);
    file.set_permissions(std::fs::Permissions::from_mode(mode))
}

/// Whether two paths name the same existing file (also through links and `..`).
pub fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        // A file not there yet is the same as another only by its spelled-out location.
        _ => absolute(a).is_some_and(|x| absolute(b).is_some_and(|y| x == y)),
    }
}

/// The path with its folder resolved (the file itself may not exist yet).
fn absolute(p: &Path) -> Option<PathBuf> {
    let dir = std::fs::canonicalize(parent_dir(p)).ok()?;
    Some(dir.join(p.file_name()?))
}

/// Two roles given the same file: an output that would replace an input, or two outputs.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{output_role} {output} is the same file as {other_role} {other}: nothing written")]
pub struct SamePath {
    /// What the output is for, e.g. `--out`.
    pub output_role: String,
    /// The output as given.
    pub output: String,
    /// What the other path is for, e.g. `the recording` or `--save-segments`.
    pub other_role: String,
    /// The other path as given.
    pub other: String,
}

/// Refuse before anything is opened for writing: every output against every input, and the
/// outputs against each other. Each path comes with the role it plays, for the message.
pub fn check_distinct(inputs: &[(&str, &Path)], outputs: &[(&str, &Path)]) -> Result<(), SamePath> {
    for (i, (out_role, out)) in outputs.iter().enumerate() {
        let others = inputs.iter().chain(&outputs[..i]);
        if let Some((role, other)) = others.into_iter().find(|(_, p)| same_file(out, p)) {
            return Err(SamePath {
                output_role: out_role.to_string(),
                output: out.display().to_string(),
                other_role: role.to_string(),
                other: other.display().to_string(),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_whole_and_keeps_old_on_failure() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cal.json");
        write_bytes(&p, b"old").unwrap();
        let err = write_with(&p, |w| {
            w.write_all(b"half")?;
            Err(io::Error::other("disk full"))
        });
        assert!(err.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1, "no temporary file is left");
        write_bytes(&p, b"new").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
    }

    #[test]
    fn same_file_through_a_link_and_dots() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.csv");
        std::fs::write(&a, "x").unwrap();
        let link = dir.path().join("l.csv");
        std::os::unix::fs::symlink(&a, &link).unwrap();
        let dotted = dir.path().join(".").join("sub").join("..").join("a.csv");
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        assert!(same_file(&a, &link));
        assert!(same_file(&a, &dotted));
        let new = dir.path().join("new.json");
        assert!(!same_file(&a, &new));
        assert!(same_file(&new, &dir.path().join("sub/../new.json")));
        let e = check_distinct(&[("the recording", &a)], &[("--out", &link)]).unwrap_err();
        assert_eq!(e.other_role, "the recording");
        let e = check_distinct(&[], &[("--out", &new), ("--save-segments", &new)]).unwrap_err();
        assert_eq!(e.output_role, "--save-segments");
    }

    #[test]
    fn create_new_refuses_an_existing_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("rec.csv");
        std::fs::write(&p, "keep me").unwrap();
        assert!(create_new(&p).is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"keep me");
    }
}
