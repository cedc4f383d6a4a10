//! Flight controllers in a batch: a unit that speaks MAVLink and tells no `--serial` is named by
//! its board's UID (AUTOPILOT_VERSION `uid2`, else `uid`). Each board is a pretend ArduPilot or
//! PX4 (`tests/device/mavboard.rs`, written from MAVLink's public pages: HEARTBEAT, and
//! AUTOPILOT_VERSION on MAV_CMD_REQUEST_MESSAGE) whose IMU traffic is a simulated unit's
//! MAVLink stream; the truth is the simulated unit's own parameters and the UID the board was
//! given.

#[path = "device/mavboard.rs"]
#[allow(dead_code)]
mod mavboard;

mod units_common;

use mavboard::Board;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use units_common::{bin, history_rows, json, matches_truth, text};

/// An ArduPilot board telling its `uid`, a PX4 board telling a `uid2` (which supersedes the
/// `uid` it also sends), each streaming its own simulated unit: each calibration is written as
/// `DIR/<UID>.json`, matching its own unit's truth, with its recording and its history record
/// under the UID.
#[test]
fn flight_controllers_are_named_by_their_board_uid() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("imu");
    let truth = dir.path().join("truth.json");
    let mut sim = Command::new(bin())
        .args(["simulate", "--pty", "--plan", "quick", "--auto"])
        .args(["--speed", "40", "--start-after-s", "4", "--units", "2"])
        .args(["--seed", "41", "--protocol", "mavlink"])
        .args(["--link", link.to_str().unwrap()])
        .args(["--truth", truth.to_str().unwrap()])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let links: Vec<PathBuf> = (1..=2)
        .map(|k| dir.path().join(format!("imu{k}")))
        .collect();
    let deadline = Instant::now() + Duration::from_secs(10);
    while !links.iter().all(|l| l.exists()) && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut ardupilot = Board::ardupilot((0.0, 0.0));
    ardupilot.uid = 0x0012_3456_789A_BCDE;
    let ids = [(0, 2_490_378), (1_310_988, 20_000_009), (1_310_996, 0)];
    let mut px4 = Board::px4((0.0, 0.0), ids);
    px4.uid = 0x0BAD;
    px4.uid2 = [
        0x32, 0x00, 0x1F, 0x00, 0x0C, 0x51, 0x38, 0x30, 0x33, 0x34, 0x39, 0x36, 0, 0, 0, 0, 0, 0,
    ];
    let (uid_a, uid_b) = ("00123456789ABCDE", "32001F000C51383033343936000000000000");
    let boards = [
        mavboard::serve_streaming(ardupilot, &links[0]),
        mavboard::serve_streaming(px4, &links[1]),
    ];
    let (out_dir, db) = (dir.path().join("cals"), dir.path().join("history.sqlite"));
    let mut c = Command::new(bin());
    c.args(["calibrate", "--plan", "quick", "--timeout-s", "120"]);
    for b in &boards {
        c.args(["--port", b.link.to_str().unwrap()]);
    }
    let o = c
        .args([
            "--protocol",
            "mavlink",
            "--out-dir",
            out_dir.to_str().unwrap(),
        ])
        .args(["--db", db.to_str().unwrap()])
        .output()
        .unwrap();
    let _ = sim.kill();
    let _ = sim.wait();
    drop(boards);
    let said = text(&o);
    assert!(o.status.success(), "{said}");
    assert!(
        said.contains("serial from the flight controller's AUTOPILOT_VERSION uid"),
        "{said}"
    );
    for (k, uid) in [(1, uid_a), (2, uid_b)] {
        let cal = out_dir.join(format!("{uid}.json"));
        let truth = dir.path().join(format!("truth{k}.json"));
        matches_truth(&cal, &truth).unwrap_or_else(|e| panic!("{uid}: {e}\n{said}"));
        let c = json(&cal);
        assert_eq!(c["metadata"]["unit_serial"], uid);
        assert!(out_dir.join(format!("{uid}.csv")).exists(), "{said}");
        assert_eq!(history_rows(&db, uid), 1, "{uid}\n{said}");
    }
}
