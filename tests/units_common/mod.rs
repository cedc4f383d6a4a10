//! What the batch tests share (`tests/units.rs`, `tests/units_fc.rs`, `tests/units_single.rs`):
//! the binary, a file's JSON, a command's words, the one-unit tolerances against a simulated
//! unit's truth, the history's records of a serial.

#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

/// The memscal binary under test.
pub fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_memscal")
}

/// The JSON of the file at `path`.
pub fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// What a command said, its output then its errors.
pub fn text(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr)
}

/// The one-unit tolerances of `tests/serial.rs`: T within 2e-4, c within 2e-3.
pub fn matches_truth(cal: &Path, truth: &Path) -> Result<(), String> {
    if !cal.exists() {
        return Err(format!("{}: not written", cal.display()));
    }
    let (c, t) = (json(cal), json(truth));
    for triad in ["accelerometer", "gyroscope"] {
        for i in 0..3 {
            for j in 0..3 {
                let got = c[triad]["correction_matrix"][i][j].as_f64().unwrap();
                let want = t[triad]["correction_matrix"][i][j].as_f64().unwrap();
                if (got - want).abs() >= 2e-4 {
                    return Err(format!("{triad} T[{i}][{j}]: {got} vs {want}"));
                }
            }
            let got = c[triad]["offset"][i].as_f64().unwrap();
            let want = t[triad]["offset"][i].as_f64().unwrap();
            if (got - want).abs() >= 2e-3 {
                return Err(format!("{triad} c[{i}]: {got} vs {want}"));
            }
        }
    }
    Ok(())
}

/// How many of the history's records in `db` are of `serial`.
pub fn history_rows(db: &Path, serial: &str) -> usize {
    let o = Command::new(bin())
        .args(["history", serial, "--csv", "--db", db.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .skip(1)
        .filter(|l| l.contains(serial))
        .count()
}
