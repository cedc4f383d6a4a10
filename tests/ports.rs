//! The port doctor through the binary on real pseudo-terminals: a port of group `dialout` that
//! an unprivileged user may not open, a port a program named ModemManager holds; and what the
//! Debian package carries (the udev rule, the man pages, the completions).

use serialport::{SerialPort, TTYPort};
use std::os::fd::AsRawFd;
use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
use std::process::{Command, Stdio};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_memscal")
}

/// Whether this test may change owners and users: root; under CI it must be.
fn root_or_skip(what: &str) -> bool {
    // SAFETY: geteuid only reads this process's credentials.
    let root = unsafe { libc::geteuid() } == 0;
    if !root {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "{what}: needs root (chown of a terminal, running as another user), and CI runs as root"
        );
        eprintln!(
            "SKIPPED {what}: not root (it chowns a terminal and runs memscal as another user)"
        );
    }
    root
}

/// A group's id from /etc/group.
fn gid_of(group: &str) -> u32 {
    let text = std::fs::read_to_string("/etc/group").unwrap();
    text.lines()
        .find_map(|l| {
            let f: Vec<&str> = l.split(':').collect();
            (f[0] == group).then(|| f[2].parse().unwrap())
        })
        .unwrap_or_else(|| panic!("no group {group} in /etc/group"))
}

/// memscal as the unprivileged `nobody` (no supplementary group), in `dir`.
fn as_nobody(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    Command::new("setpriv")
        .args(["--reuid=65534", "--regid=65534", "--clear-groups", "--"])
        .arg(bin())
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .output()
        .expect("setpriv runs")
}

#[test]
fn a_dialout_terminal_refuses_an_unprivileged_user_naming_the_group_and_usermod() {
    if !root_or_skip("the dialout refusal") {
        return;
    }
    let (master, slave) = TTYPort::pair().unwrap();
    // Neither end inherited by what another test starts meanwhile.
    // SAFETY: fcntl on descriptors this test owns.
    unsafe { libc::fcntl(master.as_raw_fd(), libc::F_SETFD, libc::FD_CLOEXEC) };
    unsafe { libc::fcntl(slave.as_raw_fd(), libc::F_SETFD, libc::FD_CLOEXEC) };
    let pts = slave.name().unwrap();
    std::os::unix::fs::chown(&pts, Some(0), Some(gid_of("dialout"))).unwrap();
    std::fs::set_permissions(&pts, std::fs::Permissions::from_mode(0o660)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o777)).unwrap();
    let exe = std::fs::metadata(bin()).unwrap().permissions().mode();
    assert!(exe & 0o001 != 0, "{}: others may not run it", bin());
    let cal = dir.path().join("cal.json");
    let out = as_nobody(
        dir.path(),
        &[
            "calibrate",
            "--port",
            &pts,
            "--plan",
            "quick",
            "--out",
            cal.to_str().unwrap(),
            "--no-history",
            "--timeout-s",
            "5",
        ],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains(&format!("{pts}: permission denied")), "{err}");
    assert!(err.contains("belongs to group `dialout`"), "{err}");
    assert!(err.contains("sudo usermod -aG dialout $USER"), "{err}");
    assert!(err.contains("log out and in again"), "{err}");
    assert!(!cal.exists());
    // `memscal ports PORT` says the same and exits 1.
    let out = as_nobody(dir.path(), &["ports", &pts]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("sudo usermod -aG dialout $USER"), "{err}");
}

/// A copy of `sleep` named ModemManager holding `pts` open (as its standard input).
fn fake_modem_manager(dir: &std::path::Path, pts: &str) -> std::process::Child {
    let sleep = ["/usr/bin/sleep", "/bin/sleep"]
        .into_iter()
        .find(|p| std::path::Path::new(p).exists())
        .expect("sleep is installed");
    let mm = dir.join("ModemManager");
    std::fs::copy(sleep, &mm).unwrap();
    std::fs::set_permissions(&mm, std::fs::Permissions::from_mode(0o755)).unwrap();
    let held = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(libc::O_NOCTTY)
        .open(pts)
        .unwrap();
    // Another test's child forked while the copy was still open for writing holds that write
    // descriptor until it execs, and exec of a file open for writing fails with ETXTBSY: wait
    // for that brief window to pass and try again (the well-known fork/exec race).
    for _ in 0..50 {
        match Command::new(&mm)
            .arg("60")
            .stdin(held.try_clone().unwrap())
            .spawn()
        {
            Err(e) if e.raw_os_error() == Some(libc::ETXTBSY) => {
                std::thread::sleep(std::time::Duration::from_millis(20))
            }
            spawned => return spawned.unwrap(),
        }
    }
    panic!("{} stayed busy (ETXTBSY) for a second", mm.display())
}

#[test]
fn a_port_held_by_modem_manager_names_it_and_its_pid_when_memscal_connects() {
    let (master, slave) = TTYPort::pair().unwrap();
    // The master is opened without close-on-exec: without this the fake ModemManager would
    // inherit it and be taken for the terminal's other end (the unit's side), as it then is.
    // SAFETY: fcntl on a descriptor this test owns.
    unsafe { libc::fcntl(master.as_raw_fd(), libc::F_SETFD, libc::FD_CLOEXEC) };
    // The same for this end: a memscal that another test starts meanwhile would inherit it and
    // be named as a second reader of the port.
    // SAFETY: as above.
    unsafe { libc::fcntl(slave.as_raw_fd(), libc::F_SETFD, libc::FD_CLOEXEC) };
    let pts = slave.name().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut mm = fake_modem_manager(dir.path(), &pts);
    let pid = mm.id();
    let comm = std::fs::read_to_string(format!("/proc/{pid}/comm")).unwrap();
    assert_eq!(comm.trim(), "ModemManager");
    let cal = dir.path().join("cal.json");
    let out = Command::new(bin())
        .args([
            "calibrate",
            "--port",
            &pts,
            "--plan",
            "quick",
            "--out",
            cal.to_str().unwrap(),
            "--no-history",
            "--timeout-s",
            "1",
        ])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let ports = Command::new(bin()).args(["ports", &pts]).output().unwrap();
    let _ = mm.kill();
    let _ = mm.wait();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("ModemManager (pid {pid}) has it open")),
        "{err}"
    );
    assert!(err.contains("sudo systemctl stop ModemManager"), "{err}");
    // Only the rival: not this test, which holds the terminal's master (the unit's side).
    assert_eq!(err.matches("(pid ").count(), 1, "{err}");
    assert_eq!(
        out.status.code(),
        Some(3),
        "no unit answered: timed out\n{err}"
    );
    let said = String::from_utf8_lossy(&ports.stderr);
    assert!(
        said.contains(&format!("ModemManager (pid {pid})")),
        "{said}"
    );
    assert_eq!(ports.status.code(), Some(0), "{said}");
}

#[test]
fn the_udev_rule_keeps_modem_manager_off_every_adapter_the_doctor_knows() {
    let rule = std::fs::read_to_string("packaging/60-memscal-serial.rules").unwrap();
    assert!(rule.contains(r#"ENV{ID_MM_DEVICE_IGNORE}="1", GROUP="dialout", MODE="0660""#));
    assert!(rule.contains(r#"DRIVER=="ftdi_sio", ATTR{latency_timer}="1""#));
    let mut ids = 0;
    for line in rule.lines().filter(|l| l.contains("idVendor")) {
        let quoted: Vec<&str> = line.split('"').collect();
        let vid = u16::from_str_radix(quoted[1], 16).unwrap();
        let pids: Vec<u16> = match line.contains("idProduct") {
            true => quoted[3]
                .split('|')
                .map(|p| u16::from_str_radix(p, 16).unwrap())
                .collect(),
            false => vec![0x0001, 0x1016],
        };
        for pid in pids {
            let known = memscal::io::ports::sysfs::known_adapter(vid, pid);
            assert!(
                known.is_some(),
                "{vid:04x}:{pid:04x} in the rule, unknown to the doctor"
            );
            ids += 1;
        }
    }
    // FTDI ×5, CP210x ×3, CH340 ×3, PL2303 ×2, STM32, ArduPilot ×2, and three vendors whole.
    assert_eq!(ids, 5 + 3 + 3 + 2 + 1 + 2 + 3 * 2);
    for (vid, pid) in [
        (0x0403, 0x6001),
        (0x10c4, 0xea60),
        (0x1a86, 0x7523),
        (0x067b, 0x2303),
    ] {
        let v = format!("ATTRS{{idVendor}}==\"{vid:04x}\"");
        let line = rule.lines().find(|l| l.contains(&v)).unwrap_or_default();
        assert!(
            line.contains(&format!("{pid:04x}")),
            "{vid:04x}:{pid:04x} not in the rule"
        );
    }
}

#[test]
fn the_man_pages_and_completions_come_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let man = dir.path().join("man");
    let out = Command::new(bin())
        .args(["manpage", man.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let page = std::fs::read_to_string(man.join("memscal.1")).unwrap();
    assert!(page.starts_with(".ie"), "{}", &page[..80.min(page.len())]);
    assert!(page.contains(".TH memscal 1"), "roff title");
    for sub in ["calibrate", "fit", "ports", "device"] {
        let p = std::fs::read_to_string(man.join(format!("memscal-{sub}.1"))).unwrap();
        assert!(
            p.contains(&format!(".TH memscal-{sub} 1")),
            "memscal-{sub}.1"
        );
    }
    assert!(
        !man.join("memscal-manpage.1").exists(),
        "the hidden generator has no page"
    );
    let bash = Command::new(bin())
        .args(["completions", "bash"])
        .output()
        .unwrap();
    let bash = String::from_utf8_lossy(&bash.stdout);
    assert!(
        bash.contains("complete -F") && bash.contains("calibrate"),
        "{bash}"
    );
    let bad = Command::new(bin())
        .args(["completions", "tcsh"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(1));
}
