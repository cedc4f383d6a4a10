//! Inputs are bounded and checked: long lines, sizes, plans, calibrations, time columns.

use super::bin::{memscal, p, text};
use std::process::{Command, Output};
use tempfile::TempDir;

const BIN: &str = env!("CARGO_BIN_EXE_memscal");

/// A small simulated session (the six poses, 200 Hz, ~10 000 lines) and its header and lines.
fn session(dir: &TempDir) -> (String, Vec<String>) {
    let rec = p(dir, "rec.csv");
    let o = memscal(&["simulate", "--plan", "poses", "--out", &rec]);
    assert!(o.status.success(), "{}", text(&o));
    let lines: Vec<String> = std::fs::read_to_string(&rec)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    (rec, lines)
}

fn write_lines(dir: &TempDir, name: &str, lines: &[String]) -> String {
    let path = p(dir, name);
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    path
}

fn fit(rec: &str, dir: &TempDir, extra: &[&str]) -> Output {
    let out = p(dir, "cal.json");
    let mut args = vec!["fit", rec, "--plan", "poses", "--out", &out];
    args.extend_from_slice(extra);
    memscal(&args)
}

/// A fitted calibration file of the simulated session.
fn calibration(dir: &TempDir) -> (String, String) {
    let (rec, _) = session(dir);
    let o = fit(&rec, dir, &[]);
    assert!(o.status.success(), "{}", text(&o));
    (rec, p(dir, "cal.json"))
}

/// A shell command line, under `ulimit -v` (KiB of address space).
fn bash_limited(kib: u64, script: &str) -> Output {
    Command::new("bash")
        .arg("-c")
        .arg(format!("ulimit -v {kib}; {script}"))
        .env("MEMSCAL", BIN)
        .output()
        .expect("bash runs")
}

fn no_control_bytes(s: &str) -> bool {
    !s.chars().any(|c| c.is_control() && c != '\n' && c != '\t')
}

#[test]
fn a_300_mb_line_is_one_skipped_line_in_bounded_memory() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, _) = session(&dir);
    let out = p(&dir, "cal.json");
    // 300 MB of NULs as line 5001, streamed through a pipe, under 150 MB of address space: a
    // reader that collected the line would need twice that.
    let script = format!(
        "{{ head -n 5000 {rec}; head -c 300M /dev/zero; printf '\\n'; tail -n +5001 {rec}; }} \
         | \"$MEMSCAL\" fit /dev/stdin --plan poses --out {out}"
    );
    let o = bash_limited(150_000, &script);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    assert!(
        t.contains("1 malformed line(s) skipped (line 5001: a line of 314572800 bytes, over the limit of 65536"),
        "{t}"
    );
    assert!(t.len() < 20_000, "the output is {} bytes", t.len());
    assert!(no_control_bytes(&t));
}

#[test]
fn a_file_of_nothing_but_nuls_is_refused_briefly() {
    let dir = tempfile::tempdir().unwrap();
    let out = p(&dir, "cal.json");
    let o = bash_limited(
        150_000,
        &format!("head -c 300M /dev/zero | \"$MEMSCAL\" fit /dev/stdin --plan poses --out {out}"),
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(
        t.contains("is not a header: a line of 314572800 bytes"),
        "{t}"
    );
    assert!(t.len() < 1000 && no_control_bytes(&t), "{t}");
}

#[test]
fn a_long_line_in_an_imucal_session_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let mut lines = vec!["acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z".to_string()];
    for k in 0..3000 {
        let z = if k < 1500 { 9.81 } else { -9.81 };
        lines.push(format!("0.01,0.02,{z},0.1,0.2,0.3"));
    }
    lines.insert(100, "9".repeat(100_000));
    let rec = write_lines(&dir, "s.csv", &lines);
    let out = p(&dir, "cal.json");
    let o = memscal(&[
        "fit",
        &rec,
        "--format",
        "imucal",
        "--rate-hz",
        "100",
        "--out",
        &out,
    ]);
    let t = text(&o);
    assert!(
        t.contains("line 101: a line of 100000 bytes, over the limit of 65536"),
        "{t}"
    );
    assert!(t.len() < 20_000, "{}", t.len());
}

#[test]
fn an_empty_file_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let rec = p(&dir, "empty.csv");
    std::fs::write(&rec, "").unwrap();
    let o = fit(&rec, &dir, &[]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(
        t.contains("empty.csv is empty: no header and no samples"),
        "{t}"
    );
}

#[test]
fn a_header_alone_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let rec = p(&dir, "header.csv");
    std::fs::write(&rec, "t_s,ax,ay,az,gx,gy,gz\n\n").unwrap();
    let o = fit(&rec, &dir, &[]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(
        t.contains("a header (line 1) and no sample lines after it"),
        "{t}"
    );
}

#[test]
fn binary_input_prints_no_control_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let rec = p(&dir, "bin.csv");
    let bytes: Vec<u8> = (0..20_000u32).map(|k| (k * 7919 % 251) as u8).collect();
    std::fs::write(&rec, &bytes).unwrap();
    let o = fit(&rec, &dir, &[]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("header (line 1)"), "{t}");
    assert!(no_control_bytes(&t), "{t:?}");
    assert!(t.len() < 1000, "{}", t.len());
}

#[test]
fn semicolon_and_tab_separated_recordings_are_read() {
    for (sep, name) in [(";", "semi.csv"), ("\t", "tab.csv")] {
        let dir = tempfile::tempdir().unwrap();
        let (_, lines) = session(&dir);
        let lines: Vec<String> = lines.iter().map(|l| l.replace(',', sep)).collect();
        let rec = write_lines(&dir, name, &lines);
        let o = fit(&rec, &dir, &[]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(0), "{name}: {t}");
        assert!(t.contains(&format!("{} samples", lines.len() - 1)), "{t}");
        assert!(!t.contains("malformed"), "{t}");
    }
}

#[test]
fn a_decimal_comma_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let (_, lines) = session(&dir);
    let mut lines: Vec<String> = lines.iter().map(|l| l.replace(',', ";")).collect();
    lines[10] = lines[10].replacen('.', ",", 2);
    let rec = write_lines(&dir, "semi.csv", &lines);
    let o = fit(&rec, &dir, &[]);
    let t = text(&o);
    assert!(t.contains("line 11: field"), "{t}");
    assert!(t.contains("a decimal comma?"), "{t}");
}

#[test]
fn a_1e308_value_is_named_with_line_column_and_value() {
    let dir = tempfile::tempdir().unwrap();
    let (_, mut lines) = session(&dir);
    // Line 1500 is inside the +x hold.
    let mut f: Vec<String> = lines[1499].split(',').map(String::from).collect();
    f[3] = "1e308".into();
    lines[1499] = f.join(",");
    let rec = write_lines(&dir, "big.csv", &lines);
    let o = fit(&rec, &dir, &[]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    assert!(
        t.contains("line 1500: field 4 (az) = 1e308 is beyond any sensor's range"),
        "{t}"
    );
    assert!(t.contains("segment  1: pose +x"), "{t}");
    assert!(!t.contains("segment  7"), "the pose is not split: {t}");
}

#[test]
fn a_calibration_json_with_a_bom_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, cal) = calibration(&dir);
    let mut bytes = b"\xef\xbb\xbf".to_vec();
    bytes.extend(std::fs::read(&cal).unwrap());
    let bom = p(&dir, "bom.json");
    std::fs::write(&bom, bytes).unwrap();
    let h = p(&dir, "cal.h");
    let o = memscal(&["export", &bom, "--format", "c", "--out", &h]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let out = p(&dir, "corrected.csv");
    let o = memscal(&["apply", &bom, &rec, "--out", &out]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
}

/// The calibration file with its top-level accelerometer matrix replaced.
fn with_matrix(dir: &TempDir, cal: &str, name: &str, m: serde_json::Value) -> String {
    let mut v = super::bin::json(cal);
    v["accelerometer"]["correction_matrix"] = m;
    let path = p(dir, name);
    std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
    path
}

#[test]
fn a_singular_or_absurd_calibration_is_refused_by_apply_export_and_verify() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, cal) = calibration(&dir);
    let zero = with_matrix(
        &dir,
        &cal,
        "zero.json",
        serde_json::json!([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]),
    );
    let huge = with_matrix(
        &dir,
        &cal,
        "huge.json",
        serde_json::json!([[1e300, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
    );
    let out = p(&dir, "corrected.csv");
    let o = memscal(&["apply", &zero, &rec, "--out", &out]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("singular"), "{t}");
    assert!(
        t.contains("accelerometer: scale k_x = 0.0000 outside [0.8, 1.2]"),
        "{t}"
    );
    assert!(!std::path::Path::new(&out).exists());
    let h = p(&dir, "cal.h");
    let o = memscal(&["export", &huge, "--format", "c", "--out", &h]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("correction_matrix[0][0] = 1e300"), "{t}");
    assert!(!std::path::Path::new(&h).exists());
    let o = memscal(&["verify", &zero, &rec, "--plan", "poses"]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("singular"), "{t}");
}

#[test]
fn a_calibration_past_the_sanity_limits_is_refused_naming_the_parameter() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, cal) = calibration(&dir);
    let mut v = super::bin::json(&cal);
    v["gyroscope"]["offset"] = serde_json::json!([1.0, 0.0, 0.0]); // 57 °/s
    let bad = p(&dir, "bias.json");
    std::fs::write(&bad, serde_json::to_string(&v).unwrap()).unwrap();
    let o = memscal(&["apply", &bad, &rec, "--out", &p(&dir, "c.csv")]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("gyroscope: bias b_x = -57.2958 °/s"), "{t}");
}

#[test]
fn an_imucal_calibration_with_a_zero_matrix_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, cal) = calibration(&dir);
    let imu = p(&dir, "imucal.json");
    let o = memscal(&["export", &cal, "--format", "imucal", "--out", &imu]);
    assert!(o.status.success(), "{}", text(&o));
    let mut v = super::bin::json(&imu);
    let comment = v["comment"].as_str().unwrap().to_string();
    assert!(comment.starts_with("memscal 0.1"), "{comment}");
    assert!(!comment.contains("memscal memscal"), "{comment}");
    v["K_a"] = serde_json::json!([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]);
    std::fs::write(&imu, serde_json::to_string(&v).unwrap()).unwrap();
    let o = memscal(&["apply", &imu, &rec, "--out", &p(&dir, "c.csv")]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("singular"), "{t}");
}

#[test]
fn a_10000_step_plan_is_refused_in_a_short_message() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, _) = session(&dir);
    let rates: Vec<String> = (1..=10_000).map(|r| format!("{}.5", r % 400 + 1)).collect();
    let plan = p(&dir, "big.toml");
    std::fs::write(
        &plan,
        format!(
            "name = \"big\"\n[accelerometer]\nposes = [\"+x\"]\nhold_s = 1\n[gyroscope]\nmountings = [\"+z\"]\nrates_dps = [{}]\nhold_s = 1\n",
            rates.join(", ")
        ),
    )
    .unwrap();
    let o = memscal(&["fit", &rec, "--plan", &plan, "--out", &p(&dir, "c.json")]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(
        t.contains("gyroscope.rates_dps = 10000 rates × 1 mountings"),
        "{t}"
    );
    assert!(t.contains("at most 1000 rate steps"), "{t}");
    assert!(t.len() < 500, "{} bytes", t.len());
}

#[test]
fn a_hold_of_years_is_refused_naming_the_field_and_limit() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, _) = session(&dir);
    let plan = p(&dir, "long.toml");
    std::fs::write(
        &plan,
        "name = \"long\"\n[accelerometer]\nposes = [\"+x\", \"-x\"]\nhold_s = 1e9\n",
    )
    .unwrap();
    let o = memscal(&["fit", &rec, "--plan", &plan, "--out", &p(&dir, "c.json")]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("accelerometer.hold_s = 1000000000"), "{t}");
    assert!(t.contains("86400 s"), "{t}");
}

#[test]
fn oversized_json_and_toml_are_refused_before_reading() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, _) = session(&dir);
    // Sparse files: 1 GB on paper, nothing on disk; refused by their size, not read.
    let big = |name: &str| {
        let path = p(&dir, name);
        std::fs::File::create(&path)
            .unwrap()
            .set_len(1 << 30)
            .unwrap();
        path
    };
    let (cal, plan, segs) = (big("cal.json"), big("plan.toml"), big("segs.json"));
    let cases: [Vec<&str>; 3] = [
        vec!["export", &cal, "--format", "c", "--out", "/dev/null"],
        vec!["fit", &rec, "--plan", &plan, "--out", "/dev/null"],
        vec![
            "fit",
            &rec,
            "--plan",
            "poses",
            "--segments",
            &segs,
            "--out",
            "/dev/null",
        ],
    ];
    for args in cases {
        let o = bash_limited(
            150_000,
            &format!(
                "\"$MEMSCAL\" {}",
                args.iter()
                    .map(|a| format!("'{a}'"))
                    .collect::<Vec<_>>()
                    .join(" ")
            ),
        );
        let t = text(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {t}");
        assert!(
            t.contains("1073741824 bytes: larger than the 16777216 bytes"),
            "{t}"
        );
    }
}

/// The session with its time column rewritten by `f(line index, time)`.
fn retimed(dir: &TempDir, name: &str, f: impl Fn(usize, f64) -> f64) -> String {
    let (_, lines) = session(dir);
    let mut out = vec![lines[0].clone()];
    for (k, l) in lines.iter().enumerate().skip(1) {
        let (t, rest) = l.split_once(',').unwrap();
        out.push(format!("{},{rest}", f(k, t.parse().unwrap())));
    }
    write_lines(dir, name, &out)
}

#[test]
fn a_time_column_of_duplicates_or_running_backwards_uses_rate_hz() {
    for (name, f) in [
        ("dup.csv", (|_, _| 5.0) as fn(usize, f64) -> f64),
        ("back.csv", |_, t| 100.0 - t),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let rec = retimed(&dir, name, f);
        let o = fit(&rec, &dir, &[]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(1), "{name}: {t}");
        // Rows written twice are named as such, a time running backwards
        // as not increasing.
        let said = if name == "dup.csv" {
            t.contains("its time column repeats: line 3 has the time of line 2")
        } else {
            t.contains("its time column does not increase")
        };
        assert!(said && t.contains("--rate-hz"), "{t}");
        let o = fit(&rec, &dir, &["--rate-hz", "200"]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(0), "{name}: {t}");
        assert!(t.contains("timed by their order at --rate-hz 200"), "{t}");
        assert!(t.contains("at 200.00 Hz"), "{t}");
    }
}

#[test]
fn a_clock_reset_and_a_two_hour_gap_are_warned_with_line_numbers() {
    let dir = tempfile::tempdir().unwrap();
    // Line 3001 jumps two hours ahead; from line 7001 the clock restarts at zero.
    let rec = retimed(&dir, "clock.csv", |k, t| match k {
        _ if k >= 7000 => (k - 7000) as f64 * 0.005,
        _ if k >= 3000 => t + 7200.0,
        _ => t,
    });
    let o = fit(&rec, &dir, &[]);
    let t = text(&o);
    assert!(
        t.contains("time column: 1 gap(s) over 10× the median period"),
        "{t}"
    );
    assert!(t.contains("line 3001 ("), "{t}");
    assert!(t.contains("time column: 1 clock reset(s)"), "{t}");
    assert!(t.contains("line 7001 (0 s after"), "{t}");
}

#[test]
fn many_duplicated_timestamps_are_summarised() {
    let dir = tempfile::tempdir().unwrap();
    let rec = retimed(
        &dir,
        "dups.csv",
        |k, t| if k % 2 == 0 { t - 0.005 } else { t },
    );
    let o = fit(&rec, &dir, &[]);
    let t = text(&o);
    assert!(t.contains("duplicated timestamp(s) (line 3 ("), "{t}");
    assert!(t.contains("more)"), "{t}");
    assert!(t.len() < 20_000, "{}", t.len());
}

#[test]
fn a_segment_listed_twice_is_refused_naming_both() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, _) = session(&dir);
    let segs = p(&dir, "segs.json");
    let o = fit(&rec, &dir, &["--save-segments", &segs]);
    assert!(o.status.success(), "{}", text(&o));
    let mut v = super::bin::json(&segs);
    let first = v["segments"][0].clone();
    v["segments"].as_array_mut().unwrap().push(first);
    // With a byte-order mark, which is read past as in a CSV.
    let mut bytes = b"\xef\xbb\xbf".to_vec();
    bytes.extend(serde_json::to_string(&v).unwrap().into_bytes());
    std::fs::write(&segs, bytes).unwrap();
    let o = fit(&rec, &dir, &["--segments", &segs]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("entries 1 and 7 overlap"), "{t}");
    assert!(t.contains("pose +x"), "{t}");
}

#[test]
fn a_unit_option_that_does_not_apply_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let o = memscal(&[
        "calibrate",
        "--port",
        "/nonexistent/tty",
        "--protocol",
        "witmotion",
        "--accel-unit",
        "g",
        "--plan",
        "quick",
        "--out",
        &p(&dir, "c.json"),
    ]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(
        t.contains("--accel-unit g: WitMotion frames have fixed units"),
        "{t}"
    );
}
