//! The doctor on a fake machine: a sysfs, `/dev/serial/by-id`, `/proc` and `/etc` laid out in a
//! temporary folder as the kernel lays out its own (an FTDI adapter, a flight controller on
//! `cdc_acm`, a CH340 that brltty took).

use super::access::{why_refused, Asker, Owned};
use super::*;
use std::os::unix::fs::symlink;
use std::path::Path;

fn write(root: &Path, rel: &str, text: &str) {
    let p = root.join(rel);
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(p, text).unwrap();
}

fn link(root: &Path, rel: &str, target: &str) {
    let p = root.join(rel);
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    symlink(target, p).unwrap();
}

/// A USB device folder with its ids and names.
fn usb(root: &Path, dev: &str, vid: &str, pid: &str, product: &str, serial: &str) {
    write(root, &format!("{dev}/idVendor"), &format!("{vid}\n"));
    write(root, &format!("{dev}/idProduct"), &format!("{pid}\n"));
    write(root, &format!("{dev}/product"), &format!("{product}\n"));
    write(root, &format!("{dev}/serial"), &format!("{serial}\n"));
}

/// The machine: ttyUSB0 on an FTDI FT232R (latency 16 ms), ttyACM0 on an ArduPilot board,
/// a CH340 with no port, a legacy ttyS0 with no UART behind it, and two programs holding ports.
fn machine(brltty: bool) -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    let r = d.path();
    let abs = |rel: &str| r.join(rel).to_string_lossy().into_owned();
    let bus = "sys/devices/pci0000:00/0000:00:14.0/usb1";
    usb(
        r,
        &format!("{bus}/1-1"),
        "0403",
        "6001",
        "FT232R USB UART",
        "A10K5XYZ",
    );
    let ftdi = format!("{bus}/1-1/1-1:1.0/ttyUSB0");
    write(r, &format!("{ftdi}/latency_timer"), "16\n");
    link(
        r,
        &format!("{ftdi}/driver"),
        "../../../../../../../bus/usb-serial/drivers/ftdi_sio",
    );
    link(r, "sys/class/tty/ttyUSB0/device", &abs(&ftdi));
    usb(
        r,
        &format!("{bus}/1-2"),
        "1209",
        "5741",
        "CubeOrange",
        "3E0032",
    );
    let acm = format!("{bus}/1-2/1-2:1.0");
    std::fs::create_dir_all(r.join(&acm).join("tty/ttyACM0")).unwrap();
    link(
        r,
        &format!("{acm}/driver"),
        "../../../../../../bus/usb/drivers/cdc_acm",
    );
    link(r, "sys/class/tty/ttyACM0/device", &abs(&acm));
    usb(r, &format!("{bus}/1-3"), "1a86", "7523", "USB Serial", "");
    std::fs::create_dir_all(r.join(format!("{bus}/1-3/1-3:1.0"))).unwrap();
    for u in ["1-1", "1-2", "1-3"] {
        link(
            r,
            &format!("sys/bus/usb/devices/{u}"),
            &abs(&format!("{bus}/{u}")),
        );
    }
    write(r, "sys/class/tty/ttyS0/type", "0\n");
    std::fs::create_dir_all(r.join("sys/class/tty/tty0")).unwrap();
    link(
        r,
        "dev/serial/by-id/usb-FTDI_FT232R_USB_UART_A10K5XYZ-if00-port0",
        "../../ttyUSB0",
    );
    // ModemManager probing the flight controller; a second memscal on a pseudo-terminal; the
    // simulated unit holding that terminal's master and its slave; this process (pid 300).
    write(r, "proc/100/comm", "ModemManager\n");
    link(r, "proc/100/fd/7", "/dev/ttyACM0");
    write(r, "proc/200/comm", "memscal\n");
    link(r, "proc/200/fd/3", "/dev/pts/5");
    write(r, "proc/201/comm", "memscal\n");
    link(r, "proc/201/fd/3", "/dev/ptmx");
    write(
        r,
        "proc/201/fdinfo/3",
        "pos:\t0\nflags:\t02\ntty-index:\t5\n",
    );
    link(r, "proc/201/fd/4", "/dev/pts/5");
    write(r, "proc/300/comm", "memscal\n");
    link(r, "proc/300/fd/3", "/dev/ttyACM0");
    if brltty {
        write(r, "usr/bin/brltty", "");
    }
    d
}

#[test]
fn every_serial_port_with_its_usb_ids_driver_and_stable_name() {
    let d = machine(false);
    let ports = sysfs::list(&Root(d.path().to_path_buf()));
    let names: Vec<&str> = ports.iter().map(|p| p.tty.as_str()).collect();
    assert_eq!(
        names,
        ["ttyACM0", "ttyUSB0"],
        "tty0 and a ttyS0 with no UART left out"
    );
    let (acm, ftdi) = (&ports[0], &ports[1]);
    assert_eq!(ftdi.driver.as_deref(), Some("ftdi_sio"));
    let u = ftdi.usb.as_ref().unwrap();
    assert_eq!((u.vid, u.pid), (0x0403, 0x6001));
    assert_eq!(u.serial.as_deref(), Some("A10K5XYZ"));
    assert_eq!(u.product.as_deref(), Some("FT232R USB UART"));
    assert_eq!(
        ftdi.by_id.as_deref(),
        Some("/dev/serial/by-id/usb-FTDI_FT232R_USB_UART_A10K5XYZ-if00-port0")
    );
    assert_eq!(ftdi.latency_ms, Some(16));
    assert_eq!(acm.driver.as_deref(), Some("cdc_acm"));
    let u = acm.usb.as_ref().unwrap();
    assert_eq!((u.vid, u.pid), (0x1209, 0x5741));
    assert_eq!(sysfs::known_adapter(u.vid, u.pid), Some("ArduPilot board"));
    assert_eq!((acm.by_id.clone(), acm.latency_ms), (None, None));
}

#[test]
fn a_program_holding_the_port_is_named_with_its_pid_but_not_this_one_nor_the_pty_master() {
    let d = machine(false);
    let root = Root(d.path().to_path_buf());
    let f = on_open_in(&root, "/dev/ttyACM0", 300);
    let held = Finding::HeldBy {
        port: "/dev/ttyACM0".into(),
        holder: Holder {
            pid: 100,
            name: "ModemManager".into(),
        },
    };
    assert_eq!(f.0, vec![held.clone()]);
    let words = held.to_string();
    assert!(words.contains("ModemManager (pid 100)"), "{words}");
    assert_eq!(
        held.command().as_deref(),
        Some("sudo systemctl stop ModemManager")
    );
    // On the pseudo-terminal: process 200 is a second memscal; 201 holds the master (the
    // simulated unit's side) and is no rival.
    let f = on_open_in(&root, "/dev/pts/5", 300);
    let pids: Vec<u32> =
        f.0.iter()
            .filter_map(|x| match x {
                Finding::HeldBy { holder, .. } => Some(holder.pid),
                _ => None,
            })
            .collect();
    assert_eq!(pids, [200]);
    assert!(f.to_string().contains("a second memscal (pid 200)"), "{f}");
    assert!(f.to_string().contains("kill 200"), "{f}");
}

#[test]
fn a_busy_port_with_no_holder_in_sight_says_how_to_find_it() {
    let d = machine(false);
    let root = Root(d.path().to_path_buf());
    let f = on_open_error_in(&root, "/dev/ttyUSB0", Trouble::Busy, 300);
    assert_eq!(
        f.0,
        [Finding::HeldUnseen {
            port: "/dev/ttyUSB0".into()
        }]
    );
    assert!(f.to_string().contains("sudo fuser -v /dev/ttyUSB0"), "{f}");
    assert!(f.blocks());
}

#[test]
fn an_ftdi_latency_of_16_ms_is_said_with_the_command_for_1_ms() {
    let d = machine(false);
    let root = Root(d.path().to_path_buf());
    let f = on_open_in(&root, "/dev/ttyUSB0", 300);
    assert_eq!(f.0.len(), 1, "{f}");
    let Finding::FtdiLatency { ms, tty, .. } = &f.0[0] else {
        panic!("{f}")
    };
    assert_eq!((*ms, tty.as_str()), (16, "ttyUSB0"));
    assert_eq!(
        f.0[0].command().as_deref(),
        Some("echo 1 | sudo tee /sys/bus/usb-serial/devices/ttyUSB0/latency_timer")
    );
    assert!(f.0[0].to_string().contains("lumps of about 16 samples"));
    assert!(!f.blocks());
}

#[test]
fn brltty_is_named_only_when_installed_and_a_ch340_has_no_port() {
    let with = machine(true);
    let f = brltty(&Root(with.path().to_path_buf()));
    assert_eq!(
        f,
        [Finding::BrlttyGrabs {
            adapter: "CH340",
            usb_id: (0x1a86, 0x7523)
        }],
        "the FTDI and the board have ports; the CH340 has none"
    );
    assert_eq!(f[0].command().as_deref(), Some("sudo apt remove brltty"));
    let without = machine(false);
    assert!(brltty(&Root(without.path().to_path_buf())).is_empty());
    let root = Root(with.path().to_path_buf());
    let missing = on_open_error_in(&root, "/dev/ttyUSB7", Trouble::Missing, 300);
    assert_eq!(missing.0, f);
}

#[test]
fn examine_all_puts_the_refusal_first_and_brltty_apart() {
    let d = machine(true);
    let root = Root(d.path().to_path_buf());
    let (ports, general) = examine_all_in(&root, 300, |p| p != "/dev/ttyUSB0");
    assert_eq!(ports.len(), 2);
    assert!(ports[0].may_open && !ports[1].may_open);
    assert!(matches!(ports[0].findings.0[0], Finding::HeldBy { .. }));
    assert_eq!(general.0.len(), 1);
}

const GROUP: &str = "root:x:0:\ntty:x:5:\ndialout:x:20:\nann:x:1000:\n";
const PASSWD: &str = "root:x:0:0:root:/root:/bin/bash\nann:x:1000:1000::/home/ann:/bin/bash\n";

fn ann(gids: &[u32]) -> Asker {
    Asker {
        uid: 1000,
        name: Some("ann".into()),
        gids: gids.to_vec(),
    }
}

#[test]
fn permission_names_the_owning_group_and_usermod() {
    let owned = Owned {
        uid: 0,
        gid: 20,
        mode: 0o20660,
    };
    let f = why_refused("/dev/ttyUSB0", owned, &ann(&[1000]), GROUP, PASSWD);
    assert_eq!(
        f,
        Finding::NotInGroup {
            port: "/dev/ttyUSB0".into(),
            group: "dialout".into(),
            mode: 0o660
        }
    );
    assert_eq!(
        f.command().as_deref(),
        Some("sudo usermod -aG dialout $USER")
    );
    assert!(f.to_string().contains("log out and in again"), "{f}");
    // Another distribution's group is named as it is.
    let uucp = "uucp:x:14:\n";
    let f = why_refused(
        "/dev/ttyUSB0",
        Owned { gid: 14, ..owned },
        &ann(&[1000]),
        uucp,
        PASSWD,
    );
    assert_eq!(f.command().as_deref(), Some("sudo usermod -aG uucp $USER"));
}

#[test]
fn added_to_the_group_but_not_logged_in_again_says_so() {
    let owned = Owned {
        uid: 0,
        gid: 20,
        mode: 0o20660,
    };
    let group = GROUP.replace("dialout:x:20:", "dialout:x:20:bob,ann");
    let f = why_refused("/dev/ttyUSB0", owned, &ann(&[1000]), &group, PASSWD);
    assert!(matches!(f, Finding::GroupNotYetActive { ref group, .. } if group == "dialout"));
    // In the group in this login too: the mode is what refuses (owner only).
    let owned = Owned {
        mode: 0o20600,
        ..owned
    };
    let f = why_refused("/dev/ttyUSB0", owned, &ann(&[1000, 20]), &group, PASSWD);
    assert!(matches!(f, Finding::OwnerOnly { ref owner, mode: 0o600, .. } if owner == "root"));
}

#[test]
fn the_rate_is_short_only_by_more_than_five_percent_over_enough_seconds() {
    let f = rate_check("/dev/ttyUSB0", 6_250, 10.0, 1000.0, 5.0).unwrap();
    let words = f.to_string();
    assert!(
        words.contains("625.0 samples/s") && words.contains("38 % short"),
        "{words}"
    );
    assert!(rate_check("/dev/ttyUSB0", 9_600, 10.0, 1000.0, 5.0).is_none());
    assert!(rate_check("/dev/ttyUSB0", 100, 3.0, 1000.0, 5.0).is_none());
}
