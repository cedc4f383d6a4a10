//! The binary, driven as a technician or a script would.

use std::path::Path;

use crate::bin::{json, memscal, p, text};

#[test]
fn simulate_then_fit_recovers_the_truth_through_the_files() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, truth, cal) = (
        p(&dir, "rec.csv"),
        p(&dir, "truth.json"),
        p(&dir, "cal.json"),
    );
    let o = memscal(&[
        "simulate",
        "--plan",
        "quick",
        "--noise-free",
        "--shuffle",
        "--seed",
        "4",
        "--out",
        &rec,
        "--truth",
        &truth,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = memscal(&[
        "fit", &rec, "--plan", "quick", "--out", &cal, "--serial", "SN-0042",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("accepted"), "{}", text(&o));
    let (t, c) = (json(Path::new(&truth)), json(Path::new(&cal)));
    assert_eq!(c["format"], "memscal-calibration");
    assert_eq!(c["version"], 1);
    assert_eq!(c["metadata"]["unit_serial"], "SN-0042");
    for triad in ["accelerometer", "gyroscope"] {
        for method in ["ls", "rls", "ft"] {
            let block = &c["methods"][method][triad];
            for i in 0..3 {
                for j in 0..3 {
                    let got = block["correction_matrix"][i][j].as_f64().unwrap();
                    let want = t[triad]["correction_matrix"][i][j].as_f64().unwrap();
                    assert!(
                        (got - want).abs() < 1e-9,
                        "{method} {triad} T[{i}][{j}] {got} vs {want}"
                    );
                }
                let got = block["offset"][i].as_f64().unwrap();
                let want = t[triad]["offset"][i].as_f64().unwrap();
                assert!(
                    (got - want).abs() < 1e-9,
                    "{method} {triad} c[{i}] {got} vs {want}"
                );
                let b = block["bias"][i].as_f64().unwrap();
                assert!((b - t[triad]["bias"][i].as_f64().unwrap()).abs() < 1e-9);
            }
        }
        let top = &c[triad];
        assert_eq!(top["method"], "ls");
        assert_eq!(top["scale_factors"][1], top["correction_matrix"][1][1]);
        assert_eq!(top["misalignment"]["zx"], top["correction_matrix"][2][0]);
    }
}

#[test]
fn a_missing_pose_is_refused_with_exit_code_2_and_keeps_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let plan = p(&dir, "five.toml");
    std::fs::write(&plan, "name = \"five poses\"\n[accelerometer]\nposes = [\"+x\", \"-x\", \"+y\", \"-y\", \"+z\"]\nhold_s = 20.0\n").unwrap();
    let (rec, cal) = (p(&dir, "rec.csv"), p(&dir, "cal.json"));
    assert!(memscal(&["simulate", "--plan", &plan, "--out", &rec])
        .status
        .success());
    let six = p(&dir, "six.toml");
    std::fs::write(
        &six,
        std::fs::read_to_string(&plan)
            .unwrap()
            .replace("\"+z\"]", "\"+z\", \"-z\"]"),
    )
    .unwrap();
    let o = memscal(&["fit", &rec, "--plan", &six, "--out", &cal]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("pose -z missing: k_z, m_xz, m_yz rest on pose +z alone"),
        "{}",
        text(&o)
    );
    assert!(!Path::new(&cal).exists());
    let o = memscal(&[
        "fit",
        &rec,
        "--plan",
        &six,
        "--allow-partial",
        "--out",
        &cal,
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(json(Path::new(&cal))["quality"]["warnings"]
        .to_string()
        .contains("pose -z missing"));
}

#[test]
fn malformed_lines_are_skipped_and_reported_by_line_number() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, cal) = (p(&dir, "rec.csv"), p(&dir, "cal.json"));
    assert!(memscal(&["simulate", "--plan", "quick", "--out", &rec])
        .status
        .success());
    let mut lines: Vec<String> = std::fs::read_to_string(&rec)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    lines[100] = "0.5,1,2".into();
    lines[2000] = "nan,nan,nan,nan,nan,nan,nan".into();
    lines[3000] = "\u{fffd}\u{0}garbage".into();
    std::fs::write(&rec, lines.join("\n")).unwrap();
    let o = memscal(&["fit", &rec, "--plan", "quick", "--out", &cal]);
    assert!(o.status.success(), "{}", text(&o));
    let out = text(&o);
    assert!(out.contains("3 malformed line(s) skipped (line 101: 3 fields, the header names 7; line 2001: field 2 is not finite"), "{out}");
}

#[test]
fn saved_segments_read_back_give_the_same_result() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, seg, a, b) = (
        p(&dir, "rec.csv"),
        p(&dir, "seg.json"),
        p(&dir, "a.json"),
        p(&dir, "b.json"),
    );
    assert!(memscal(&["simulate", "--plan", "quick", "--out", &rec])
        .status
        .success());
    assert!(memscal(&[
        "fit",
        &rec,
        "--plan",
        "quick",
        "--out",
        &a,
        "--save-segments",
        &seg
    ])
    .status
    .success());
    let o = memscal(&[
        "fit",
        &rec,
        "--plan",
        "quick",
        "--segments",
        &seg,
        "--out",
        &b,
        "--method",
        "rls",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let (a, b) = (json(Path::new(&a)), json(Path::new(&b)));
    assert_eq!(a["methods"], b["methods"]);
    assert_eq!(b["accelerometer"], b["methods"]["rls"]["accelerometer"]);
}

#[test]
fn bad_arguments_exit_1_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let o = memscal(&[
        "fit",
        "/nonexistent.csv",
        "--plan",
        "quick",
        "--out",
        &p(&dir, "x.json"),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).contains("/nonexistent.csv"), "{}", text(&o));
    let o = memscal(&[
        "fit",
        "/nonexistent.csv",
        "--plan",
        "nosuchplan",
        "--out",
        &p(&dir, "x.json"),
    ]);
    assert!(
        text(&o).contains("plan 'nosuchplan': not a preset"),
        "{}",
        text(&o)
    );
}
