//! The C reference parser of memscal's command set (docs/firmware/): compiled with gcc as CI
//! does, its own tests run, and its answers held line by line against the simulated unit's
//! (`io::device::memscal_cmd::Unit`), which `device write --firmware memscal` is tested on.

use memscal::io::device::memscal_cmd::{parse_reply, Unit};
use std::io::Write;
use std::process::{Command, Stdio};

fn compile() -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let exe = dir.path().join("memscal_cmd_test");
    let root = env!("CARGO_MANIFEST_DIR");
    let o = Command::new("gcc")
        .args([
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-O1",
        ])
        .arg(format!("{root}/docs/firmware/memscal_cmd.c"))
        .arg(format!("{root}/docs/firmware/test_main.c"))
        .arg("-o")
        .arg(&exe)
        .arg("-lm")
        .output()
        .expect("gcc runs (.ci/setup installs it)");
    assert!(
        o.status.success(),
        "gcc: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    (dir, exe)
}

#[test]
fn the_c_parser_compiles_without_warnings_and_passes_its_tests() {
    let (_dir, exe) = compile();
    let o = Command::new(&exe).output().unwrap();
    assert!(
        o.status.success(),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn the_c_parser_answers_every_line_as_the_simulated_unit_does() {
    let (_dir, exe) = compile();
    let lines = [
        "MC INFO",
        "MC GET A",
        "MC SET A 1.0123 0.9876 1.001 0.004 -0.003 0.002 0.001 -0.005 0.0061 0.12 -0.25 0.0801",
        "MC GET A",
        "MC SET G 1 1 1 0 0 0 0 0 0 1e-3 -2.5e-4 3.14159e-2",
        "MC SET G 1 1 1 0 0.6 0 0 0 0 0 0 0",
        "MC SET A 1 1 1",
        "MC GET X",
        "MC SAVE",
        "MC GET G",
        "0.01,0.02,9.81,0.001,0.002,0.003",
        "MC NOPE",
    ];
    let mut child = Command::new(&exe)
        .args(["--serve", "SN5"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    {
        let mut stdin = child.stdin.take().unwrap();
        for l in lines {
            writeln!(stdin, "{l}").unwrap();
        }
    }
    let out = child.wait_with_output().unwrap();
    let c_lines: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(String::from)
        .collect();
    assert_eq!(c_lines.len(), lines.len(), "{c_lines:?}");
    let mut unit = Unit::new("SN5");
    for (l, c) in lines.iter().zip(&c_lines) {
        match unit.handle(l) {
            None => assert_eq!(
                c, "-",
                "{l}: the C parser answered a line that is no command"
            ),
            Some(rust) => {
                let (r, cc) = (parse_reply(&rust), parse_reply(c));
                match (&r, &cc) {
                    // Both refuse; their words may differ.
                    (
                        Some(memscal::io::device::memscal_cmd::Reply::Err(a)),
                        Some(memscal::io::device::memscal_cmd::Reply::Err(b)),
                    ) => {
                        if a.starts_with("range") || b.starts_with("range") {
                            assert_eq!(a, b, "{l}");
                        }
                    }
                    _ => assert_eq!(r, cc, "{l}: Rust '{rust}', C '{c}'"),
                }
            }
        }
    }
}
