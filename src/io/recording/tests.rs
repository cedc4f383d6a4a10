//! The recording reader and writer against hand-made files.

/// A recording with every kind of line a file can hold: timed or not, blank lines, garbage,
/// a line over the length limit, a wrong field count.
fn awkward_file(dir: &std::path::Path, timed: bool) -> std::path::PathBuf {
    let mut text = String::from(if timed {
        "t_s,ax,ay,az,gx,gy,gz,temp_c,table_dps\n"
    } else {
        "ax;ay;az;gx;gy;gz\n"
    });
    for k in 0..6000 {
        let v = k as f64 * 1e-3;
        if timed {
            text += &format!(
                "{},{v},{},{},0.1,0.2,{},25.5,{}\n",
                k as f64 * 0.01,
                -v,
                9.8,
                v,
                k % 7
            );
        } else {
            text += &format!("{v};{};9.8;0.1;0.2;{v}\n", -v);
        }
        match k % 997 {
            13 => text += "\n\n",
            101 => text += "garbage,1,2\n",
            300 if timed => text += "0.5,1,2,3,0.4,0.5,0.6,25,1\r\n",
            300 => text += "1;2;3;0.4;0.5;0.6\r\n",
            555 => text += &"x".repeat(70_000),
            556 => text += "\n",
            _ => {}
        }
    }
    let path = dir.join(if timed { "timed.csv" } else { "untimed.csv" });
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_file_read_in_parallel_chunks_equals_one_pass() {
    let dir = tempfile::tempdir().unwrap();
    for timed in [true, false] {
        let path = awkward_file(dir.path(), timed);
        let rate = (!timed).then_some(100.0);
        let one = read_csv(
            std::io::BufReader::new(std::fs::File::open(&path).unwrap()),
            rate,
        )
        .unwrap();
        assert!(one.skipped > 10, "{}", one.skipped);
        let size = std::fs::metadata(&path).unwrap().len();
        // Blocks smaller and larger than the long line (70 000 bytes), one thread or many.
        for (parts, block) in [
            (2, 1000),
            (3, 4096),
            (2, 65_537),
            (7, 100_000),
            (1, 1 << 22),
        ] {
            let file = std::fs::File::open(&path).unwrap();
            let many = parallel::read(file, size, parts, block, rate).unwrap();
            assert_eq!(many.sha256, Some(crate::io::sha::of_file(&path).unwrap()));
            assert_eq!(many.samples.len(), one.samples.len(), "{parts} parts");
            let bits = |s: &Reading| {
                [
                    s.t_s,
                    s.accel.x,
                    s.accel.y,
                    s.accel.z,
                    s.gyro.x,
                    s.gyro.y,
                    s.gyro.z,
                    f64::from(s.temp_c),
                ]
                .map(f64::to_bits)
            };
            let differ = (0..one.samples.len())
                .find(|&k| bits(&many.samples.reading(k)) != bits(&one.samples.reading(k)));
            assert_eq!(differ, None, "first different sample, {parts} parts");
            assert_eq!(many.skipped, one.skipped);
            assert_eq!(many.table_dps, one.table_dps);
            assert_eq!(many.bad_lines, one.bad_lines);
            for k in 0..one.samples.len() {
                assert_eq!(many.line_of(k), one.line_of(k), "sample {k}, {parts} parts");
            }
        }
    }
}

use super::*;
use crate::calib::core::samples::{Mag, Reading, Sample, Samples};

#[test]
fn reads_any_column_order_and_skips_bad_lines() {
    let text = "gx,gy,gz,t,ax,ay,az,extra\n\
                0.1,0.2,0.3,0.0,1,2,3,x\n\
                0.1,0.2,0.3,0.01,1,2,3,9\n\
                0.1,NaN,0.3,0.02,1,2,3,9\n\
                0.1,0.2\n\
                \u{1}\u{2}garbage\n\
                0.4,0.5,0.6,0.03,4,5,6,9\n";
    let rec = read_csv(text.as_bytes(), None).unwrap();
    assert_eq!(
        rec.samples.len(),
        3,
        "a non-number in an unused column does not matter"
    );
    assert_eq!(rec.samples[2].accel, Vector3::new(4.0, 5.0, 6.0));
    assert_eq!(rec.samples[2].gyro, Vector3::new(0.4, 0.5, 0.6));
    assert_eq!(rec.skipped, 3);
    let lines: Vec<usize> = rec.bad_lines.iter().map(|b| b.line).collect();
    assert_eq!(lines, vec![4, 5, 6]);
    assert!(
        rec.bad_lines[0].reason.contains("not finite"),
        "{:?}",
        rec.bad_lines[0]
    );
}

#[test]
fn semicolons_tabs_ranges_and_line_numbers() {
    let text =
        "\u{feff}t_s;ax;ay;az;gx;gy;gz\n0;1;2;3;4;5;6\n\n0.01;1e308;2;3;4;5;6\n0.02;1;2;3;4;5;6\n";
    let rec = read_csv(text.as_bytes(), None).unwrap();
    assert_eq!(rec.samples.len(), 2);
    assert_eq!(rec.bad_lines[0].line, 4);
    assert_eq!(
        rec.bad_lines[0].reason,
        "field 2 (ax) = 1e308 is beyond any sensor's range (|ax| ≤ 1e4 m/s²)"
    );
    // Sample 1 comes from line 5, after a blank and a skipped line.
    assert_eq!((rec.line_of(0), rec.line_of(1)), (2, 5));
    let tabs = text.replace(';', "\t");
    assert_eq!(read_csv(tabs.as_bytes(), None).unwrap().samples.len(), 2);
    let err = read_csv(&b""[..], None).unwrap_err();
    assert!(matches!(err, RecordingError::EmptyFile), "{err}");
}

#[test]
fn time_warnings_name_lines() {
    let mut text = String::from("t_s,ax,ay,az,gx,gy,gz\n");
    for k in 0..100 {
        let t = if k == 50 { 0.49 } else { k as f64 * 0.01 };
        text.push_str(&format!("{t},0,0,9.8,0,0,0\n"));
    }
    let rec = read_csv(text.as_bytes(), None).unwrap();
    let w = rec.time_warnings();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains("1 duplicated timestamp(s) (line 52 (0.49 s after 0.49 s))"),
        "{w:?}"
    );
}

/// A time of 1e308 is named as one number, not as its 309 digits.
#[test]
fn a_huge_time_is_printed_in_exponent_form() {
    let mut text = String::from("t_s,ax,ay,az,gx,gy,gz\n");
    for k in 0..100 {
        let t = if k == 50 { 1e308 } else { k as f64 * 0.01 };
        text.push_str(&format!("{t:e},0,0,9.8,0,0,0\n"));
    }
    let rec = read_csv(text.as_bytes(), None).unwrap();
    let w = rec.time_warnings().join("\n");
    assert!(w.contains("1.000000e308 s"), "{w}");
    assert!(w.len() < 600, "{w}");
}

#[test]
fn header_errors_name_the_column() {
    let err = read_csv("t_s,ax,ay,az,gx,gy\n".as_bytes(), None).unwrap_err();
    assert!(
        matches!(err, RecordingError::MissingColumn { column: "gz", .. }),
        "{err}"
    );
    // The words a user reads.
    assert_eq!(
        err.to_string(),
        "recording header (line 1) has no column 'gz' (found: 't_s,ax,ay,az,gx,gy'; expected t_s,ax,ay,az,gx,gy,gz separated by ',', ';' or tabs)"
    );
    let err = read_csv("ax,ay,az,gx,gy,gz\n1,2,3,4,5,6\n".as_bytes(), None).unwrap_err();
    assert!(matches!(err, RecordingError::NoRate));
}

#[test]
fn writes_and_reads_back_exactly() {
    let s = Reading {
        t_s: 0.005,
        accel: Vector3::new(9.80665, -1e-17, 0.1 + 0.2),
        gyro: Vector3::new(-3.0e-5, 1.0 / 3.0, 5.0),
        temp_c: 25.125,
        mag: Mag::NONE,
    };
    let mut w = CsvWriter::new(Vec::new(), true).unwrap();
    w.write(&s).unwrap();
    let bytes = w.into_inner();
    let rec = read_csv(&bytes[..], None).unwrap();
    assert_eq!(rec.samples, Samples::from(vec![s]));
    assert!(rec.has_temperature);
}

#[test]
fn the_temperature_and_the_field_read_back_exactly_in_their_own_digits() {
    // Values no f32 holds exactly: each is written as the shortest decimal of its f32, not
    // of the f64 it widens to (23.45, not 23.450000762939453), and reads back to it.
    let s = Reading {
        t_s: 0.01,
        accel: Vector3::new(0.0, 0.0, 9.80665),
        gyro: Vector3::zeros(),
        temp_c: 36.6,
        mag: Mag::new(Vector3::new(23.45, -0.1, 1e-3)),
    };
    let mut w = CsvWriter::with_mag(Vec::new(), true).unwrap();
    w.write(&s).unwrap();
    let bytes = w.into_inner();
    let text = String::from_utf8(bytes.clone()).unwrap();
    let row = text.lines().nth(1).unwrap();
    assert!(row.ends_with(",36.6,23.45,-0.1,0.001"), "{row}");
    let rec = read_csv(&bytes[..], None).unwrap();
    assert_eq!(rec.samples, Samples::from(vec![s]));
    assert_eq!(rec.samples.temp(0), 36.6f32);
    assert!(rec.samples.mag.is_some() && rec.samples.temp_c.is_some());
    let m = rec.samples.mag(0).get().unwrap();
    assert!((m - Vector3::new(23.45, -0.1, 1e-3)).amax() < 1e-6, "{m}");
}

#[test]
fn a_field_with_a_missing_axis_is_no_field() {
    assert!(Mag::new(Vector3::new(1.0, f64::NAN, 2.0)).is_none());
    assert!(Mag::from(None).is_none());
    assert_eq!(Mag::NONE, Mag::from(None));
    assert_ne!(Mag::NONE, Mag::new(Vector3::zeros()));
}

#[test]
fn live_recordings_with_empty_optional_fields_read_back() {
    let mut w = CsvWriter::with_device_time(Vec::new(), true).unwrap();
    let s = Sample {
        t_s: 1.0,
        accel: Vector3::new(1.0, 2.0, 3.0),
        gyro: Vector3::zeros(),
    };
    w.write_with_device_time(&Reading::of(s), f64::NAN).unwrap();
    w.write_with_device_time(&Reading::with(s, 20.5, Mag::NONE), 123.25)
        .unwrap();
    let bytes = w.into_inner();
    assert!(String::from_utf8_lossy(&bytes).contains("1.0,1.0,2.0,3.0,0.0,0.0,0.0,,\n"));
    let rec = read_csv(&bytes[..], None).unwrap();
    assert_eq!(rec.samples.len(), 2);
    assert!(rec.samples.temp(0).is_nan());
    assert_eq!(rec.samples.temp(1), 20.5);
}

/// A field as a recording may hold it: a number as the simulator or a person writes it, an
/// edge case of the float grammar, garbage, or nothing.
fn any_field() -> impl proptest::strategy::Strategy<Value = String> {
    use proptest::prelude::*;
    prop_oneof![
        1 => any::<f64>().prop_map(|v| ryu::Buffer::new().format(v).to_string()),
        12 => (-1e4f64..1e4).prop_map(|v| ryu::Buffer::new().format(v).to_string()),
        2 => (-1e3f64..1e3).prop_map(|v| format!("{v}")),
        2 => (-1e3f64..1e3, 0usize..20).prop_map(|(v, d)| format!("{v:.d$}")),
        1 => any::<f64>().prop_map(|v| format!("{v:e}")),
        2 => proptest::sample::select(vec![
            "", " 1", "1 ", "+1", "-0", ".5", "5.", "1e", "1e+", "1e-400", "1e400", "inf", "-inf",
            "NaN", "nan", "infinity", "0x10", "1,5", "--1", "1.2.3", "9999.9", "1e4", "10000.1",
            "\t2", "1e-5", "00012", "1_000", "١",
        ])
        .prop_map(str::to_string),
        1 => "[-+0-9.eE]{0,12}",
    ]
}

proptest::proptest! {
    /// The one-pass reading of a line gives what the field-by-field one gives whenever it
    /// accepts the line, bit for bit; a line it declines is the field-by-field one's to read.
    #[test]
    fn the_fast_line_parse_agrees_with_the_full_one(
        fields in proptest::collection::vec(any_field(), 10..13),
        exact in proptest::bool::weighted(0.8),
        sep in proptest::sample::select(vec![b',', b';', b'\t']),
        order in 0usize..4,
    ) {
        let names: &[&str] = match order {
            0 => &["t_s", "ax", "ay", "az", "gx", "gy", "gz", "temp_c", "table_dps"],
            1 => &["gz", "x", "ax", "gy", "temp_c", "ay", "gx", "az"],
            2 => &["t_s", "mx", "ax", "ay", "az", "my", "gx", "gy", "gz", "mz"],
            _ => &["ax", "ay", "az", "gx", "gy", "gz"],
        };
        let s = (sep as char).to_string();
        let cols = parse_header(&names.join(&s)).unwrap();
        // Mostly as many fields as the header names, else one or more too many.
        let line = if exact { fields[..names.len()].join(&s) } else { fields.join(&s) };
        let line = line.as_bytes().trim_ascii();
        let mut fast = [0.0f64; 12];
        let mut full = [0.0f64; 12];
        let by_fields = parse_fields(line, &cols, &mut full);
        if parse_fast(line, &cols, &mut fast, &mut memo::Memo::new()).is_some() {
            proptest::prop_assert!(by_fields.is_ok(), "{:?}: {by_fields:?}", String::from_utf8_lossy(line));
            let bits = |f: &[f64; 12]| {
                let mut b: Vec<u64> = f[..6].iter().map(|v| v.to_bits()).collect();
                if cols.time.is_some() {
                    b.push(f[6].to_bits());
                }
                // The optional fields: NaN for none, whatever NaN's bits.
                b.extend(f[7..].iter().map(|v| if v.is_nan() { 0 } else { v.to_bits() }));
                b
            };
            proptest::prop_assert_eq!(bits(&fast), bits(&full), "{:?}", String::from_utf8_lossy(line));
        }
        // Every fast-readable line is also read by `parse_line` to the same values.
        let mut via = [0.0f64; 12];
        proptest::prop_assert_eq!(parse_line(line, &cols, &mut via, &mut memo::Memo::new()).is_ok(), by_fields.is_ok());
    }

    /// Lines of numbers as the simulator writes them are all taken by the one-pass reading, to
    /// exactly what `str::parse` makes of each field.
    #[test]
    fn simulator_lines_are_read_in_one_pass_exactly(values in proptest::collection::vec(-999.0f64..999.0, 7)) {
        let cols = parse_header("t_s,ax,ay,az,gx,gy,gz").unwrap();
        let text: Vec<String> = values.iter().map(|v| ryu::Buffer::new().format(*v).to_string()).collect();
        let line = text.join(",");
        let mut fast = [0.0f64; 12];
        proptest::prop_assert!(parse_fast(line.as_bytes(), &cols, &mut fast, &mut memo::Memo::new()).is_some(), "{line}");
        let want: Vec<f64> = text.iter().map(|t| t.parse::<f64>().unwrap()).collect();
        let got = [fast[6], fast[0], fast[1], fast[2], fast[3], fast[4], fast[5]];
        proptest::prop_assert_eq!(got.map(f64::to_bits).to_vec(), want.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
    }
}
