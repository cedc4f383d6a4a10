//! Driving the binary from a test: run it, read what it said, name files in a temporary folder.

use std::path::Path;
use std::process::{Command, Output};

pub fn memscal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_memscal"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Standard output then standard error.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

pub fn json(path: impl AsRef<Path>) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

pub fn p(dir: &tempfile::TempDir, name: &str) -> String {
    dir.path().join(name).display().to_string()
}
