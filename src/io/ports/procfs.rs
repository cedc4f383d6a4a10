//! Who has a port open, from `/proc/*/fd` under a [`Root`]; the parsing of `comm` and `fdinfo`
//! is pure.

use super::findings::Holder;
use super::sysfs::Root;
use std::path::Path;

/// A process's name from its `comm` file's text.
pub fn parse_comm(text: &str) -> String {
    text.trim_end_matches('\n').to_string()
}

/// A pseudo-terminal master's index (`/dev/pts/N`'s N) from its `fdinfo` text (`tty-index:`).
pub fn parse_tty_index(fdinfo: &str) -> Option<u32> {
    fdinfo
        .lines()
        .find_map(|l| l.strip_prefix("tty-index:"))
        .and_then(|v| v.trim().parse().ok())
}

/// The index of a pseudo-terminal's slave path (`/dev/pts/3` → 3).
pub fn pts_index(dev: &str) -> Option<u32> {
    dev.strip_prefix("/dev/pts/")?.parse().ok()
}

/// What one process holds that matters here: whether it has `dev` open, and whether it holds
/// the master of pseudo-terminal `pts` (then it is the port's other end, not a rival).
fn scan_fds(proc_dir: &Path, dev: &str, pts: Option<u32>) -> (bool, bool) {
    let Ok(fds) = std::fs::read_dir(proc_dir.join("fd")) else {
        return (false, false);
    };
    let (mut holds, mut master) = (false, false);
    for fd in fds.flatten() {
        let Ok(target) = std::fs::read_link(fd.path()) else {
            continue;
        };
        let target = target.to_string_lossy();
        if target == dev {
            holds = true;
        } else if pts.is_some() && (target == "/dev/ptmx" || target == "/dev/pts/ptmx") {
            let info = std::fs::read_to_string(proc_dir.join("fdinfo").join(fd.file_name()));
            if info.ok().and_then(|t| parse_tty_index(&t)) == pts {
                master = true;
            }
        }
    }
    (holds, master)
}

/// Every process but `me` with `dev` (a device's own path, links resolved) open, leaving out a
/// pseudo-terminal's own master side (the simulated unit). Processes this user may not look
/// into are not seen.
pub fn holders(root: &Root, dev: &str, me: u32) -> Vec<Holder> {
    let Ok(procs) = std::fs::read_dir(root.at("/proc")) else {
        return Vec::new();
    };
    let pts = pts_index(dev);
    let mut out: Vec<Holder> = procs
        .flatten()
        .filter_map(|e| {
            let pid: u32 = e.file_name().to_str()?.parse().ok()?;
            if pid == me {
                return None;
            }
            let (holds, master) = scan_fds(&e.path(), dev, pts);
            if !holds || master {
                return None;
            }
            let name = std::fs::read_to_string(e.path().join("comm"))
                .map(|t| parse_comm(&t))
                .unwrap_or_else(|_| "?".into());
            Some(Holder { pid, name })
        })
        .collect();
    out.sort_by_key(|h| h.pid);
    out
}
