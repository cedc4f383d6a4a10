//! Why this user may not open a port: the group that owns it, whether the user is in it in
//! `/etc/group` and in this login. The parsing and the reasoning are pure; [`port_access`]
//! reads.

use super::findings::Finding;
use super::sysfs::Root;

/// Who owns a device and how it may be opened, as `stat` gives it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Owned {
    /// The owner's user id.
    pub uid: u32,
    /// The owning group's id.
    pub gid: u32,
    /// The permission bits (`0o660`).
    pub mode: u32,
}

/// The user asking, and the groups this login runs with.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Asker {
    /// User id.
    pub uid: u32,
    /// The user's name, when `/etc/passwd` has it.
    pub name: Option<String>,
    /// The primary and supplementary group ids of this process.
    pub gids: Vec<u32>,
}

/// A group's name and members from `/etc/group`'s text (`dialout:x:20:ann,bob`).
pub fn group_entry(etc_group: &str, gid: u32) -> Option<(String, Vec<String>)> {
    etc_group.lines().find_map(|l| {
        let mut f = l.split(':');
        let name = f.next()?;
        let _pw = f.next()?;
        let id: u32 = f.next()?.trim().parse().ok()?;
        let members = f.next().unwrap_or("");
        (id == gid).then(|| {
            let m = members
                .split(',')
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(String::from)
                .collect();
            (name.to_string(), m)
        })
    })
}

/// A user's name and primary group from `/etc/passwd`'s text.
pub fn passwd_entry(etc_passwd: &str, uid: u32) -> Option<(String, u32)> {
    etc_passwd.lines().find_map(|l| {
        let f: Vec<&str> = l.split(':').collect();
        let id: u32 = f.get(2)?.parse().ok()?;
        let gid: u32 = f.get(3)?.parse().ok()?;
        (id == uid).then(|| (f[0].to_string(), gid))
    })
}

/// What keeps `asker` from a port `owned` as it is, given `/etc/group` and `/etc/passwd`.
pub fn why_refused(
    port: &str,
    owned: Owned,
    asker: &Asker,
    etc_group: &str,
    etc_passwd: &str,
) -> Finding {
    let mode = owned.mode & 0o7777;
    let group = group_entry(etc_group, owned.gid);
    let group_name = group
        .as_ref()
        .map(|(n, _)| n.clone())
        .unwrap_or_else(|| owned.gid.to_string());
    if owned.mode & 0o060 != 0o060 && asker.uid != owned.uid {
        let owner = passwd_entry(etc_passwd, owned.uid)
            .map(|(n, _)| n)
            .unwrap_or_else(|| owned.uid.to_string());
        return Finding::OwnerOnly {
            port: port.to_string(),
            owner,
            mode,
        };
    }
    let listed = asker.name.as_ref().is_some_and(|me| {
        let member = group.as_ref().is_some_and(|(_, m)| m.contains(me));
        let primary = passwd_entry(etc_passwd, asker.uid).is_some_and(|(_, g)| g == owned.gid);
        member || primary
    });
    if listed && !asker.gids.contains(&owned.gid) {
        return Finding::GroupNotYetActive {
            port: port.to_string(),
            group: group_name,
        };
    }
    Finding::NotInGroup {
        port: port.to_string(),
        group: group_name,
        mode,
    }
}

/// This process's user and groups.
pub fn this_asker(root: &Root) -> Asker {
    // SAFETY: getuid, getgid and getgroups only read this process's credentials into the buffer
    // given with its length.
    let (uid, gid) = unsafe { (libc::getuid(), libc::getgid()) };
    let mut gids = vec![libc::gid_t::default(); 256];
    // SAFETY: as above: the buffer holds 256 ids and says so.
    let n = unsafe { libc::getgroups(gids.len() as libc::c_int, gids.as_mut_ptr()) };
    gids.truncate(n.max(0) as usize);
    gids.push(gid);
    let passwd = std::fs::read_to_string(root.at("/etc/passwd")).unwrap_or_default();
    Asker {
        uid,
        name: passwd_entry(&passwd, uid).map(|(n, _)| n),
        gids,
    }
}

/// Why this user may not open `path`, read from the device and the system's files; none when
/// the device cannot be looked at.
pub fn port_access(root: &Root, path: &str) -> Option<Finding> {
    use std::os::unix::fs::MetadataExt;
    let meta = std::fs::metadata(path).ok()?;
    let owned = Owned {
        uid: meta.uid(),
        gid: meta.gid(),
        mode: meta.mode(),
    };
    let group = std::fs::read_to_string(root.at("/etc/group")).unwrap_or_default();
    let passwd = std::fs::read_to_string(root.at("/etc/passwd")).unwrap_or_default();
    Some(why_refused(path, owned, &this_asker(root), &group, &passwd))
}

/// Whether this user may read and write `path` (`access(2)`, by this login's groups), without
/// opening it (opening resets some boards).
pub fn may_open(path: &str) -> bool {
    let Ok(c) = std::ffi::CString::new(path) else {
        return false;
    };
    // SAFETY: `c` is a NUL-terminated path that outlives the call.
    unsafe { libc::access(c.as_ptr(), libc::R_OK | libc::W_OK) == 0 }
}
