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

/// The Python of `.ci/imucal-venv` (or `$MEMSCAL_IMUCAL_PYTHON`) if it can import `module`;
/// else `None`, after saying the test is skipped — unless MEMSCAL_REQUIRE_IMUCAL is set, as
/// `.ci/run` sets it, where a missing Python fails the test.
pub fn python_with(module: &str) -> Option<std::path::PathBuf> {
    let candidates = [
        std::env::var("MEMSCAL_IMUCAL_PYTHON")
            .ok()
            .map(std::path::PathBuf::from),
        Some(std::path::PathBuf::from("target/imucal-venv/bin/python")),
    ];
    let found = candidates.into_iter().flatten().find(|p| {
        Command::new(p)
            .args(["-c", &format!("import {module}")])
            .output()
            .is_ok_and(|o| o.status.success())
    });
    if found.is_none() {
        assert!(
            std::env::var_os("MEMSCAL_REQUIRE_IMUCAL").is_none(),
            "MEMSCAL_REQUIRE_IMUCAL is set but no Python with {module} was found (bash .ci/imucal-venv)"
        );
        eprintln!("skipped: no Python with {module} (bash .ci/imucal-venv makes one)");
    }
    found
}
