//! Fuzzed recordings never panic: the reader skips what it cannot read, and the fit either
//! refuses or returns finite numbers.

use memscal::calib::estimate::fit::{fit, FitSettings};
use memscal::calib::plan::detect::detect;
use memscal::calib::plan::Plan;
use memscal::io::recording::read_csv;
use proptest::prelude::*;

const HEADER: &str = "t_s,ax,ay,az,gx,gy,gz\n";

fn field() -> impl Strategy<Value = String> {
    prop_oneof![
        (-20.0f64..20.0).prop_map(|v| v.to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("".to_string()),
        "[ -~]{0,6}",
        Just("1e999".to_string()),
    ]
}

fn line() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => proptest::collection::vec(field(), 7).prop_map(|f| f.join(",")),
        1 => proptest::collection::vec(field(), 0..10).prop_map(|f| f.join(",")),
        1 => proptest::collection::vec(any::<u8>(), 0..40).prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn no_decoder_panics_on_arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..3000), cut in 0usize..3000) {
        for name in ["text", "mavlink", "witmotion"] {
            let mut d = memscal::io::protocol::Protocol::from_name(name).unwrap().decoder();
            let mut out = Vec::new();
            let cut = cut.min(bytes.len());
            d.feed(&bytes[..cut], &mut out);
            d.feed(&bytes[cut..], &mut out);
            for s in &out {
                prop_assert!(s.accel.iter().chain(s.gyro.iter()).all(|v| v.is_finite()), "{name}");
            }
        }
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2000)) {
        let _ = read_csv(&bytes[..], Some(100.0));
        let mut with_header = HEADER.as_bytes().to_vec();
        with_header.extend_from_slice(&bytes);
        let _ = read_csv(&with_header[..], None);
    }

    #[test]
    fn every_valid_line_is_kept_and_every_other_one_counted(lines in proptest::collection::vec(line(), 1..200)) {
        let lines: Vec<String> = lines.into_iter().map(|l| l.replace(['\n', '\r'], " ")).collect();
        let text = format!("{HEADER}{}", lines.join("\n"));
        // The independent rule: seven fields, each a finite number to the standard library.
        let valid = |l: &str| {
            let f: Vec<&str> = l.split(',').collect();
            f.len() == 7 && f.iter().all(|x| x.trim().parse::<f64>().is_ok_and(f64::is_finite))
        };
        let want = lines.iter().filter(|l| valid(l)).count();
        let bad = lines.iter().filter(|l| !l.trim().is_empty() && !valid(l)).count();
        match read_csv(text.as_bytes(), None) {
            Ok(rec) => {
                prop_assert_eq!(rec.samples.len(), want);
                prop_assert_eq!(rec.skipped, bad);
            }
            Err(_) => prop_assert_eq!(want, 0),
        }
    }

    #[test]
    fn fit_on_random_data_refuses_or_stays_finite(
        values in proptest::collection::vec(-15.0f64..15.0, 6 * 50..6 * 3000),
        still in 0usize..5,
    ) {
        // Piecewise-constant stretches make the detector find something to classify.
        let n = values.len() / 6;
        let samples: Vec<_> = (0..n)
            .map(|i| {
                let k = if still > 0 { (i / 400) * 6 % (values.len() - 6) } else { i * 6 };
                let v = &values[k..k + 6];
                memscal::calib::core::samples::Sample {
                    t_s: i as f64 * 0.01,
                    accel: nalgebra::Vector3::new(v[0], v[1], v[2]),
                    gyro: nalgebra::Vector3::new(v[3], v[4], v[5]) * 0.1,
                }
            })
            .collect();
        let mut plan = Plan::quick();
        plan.accelerometer.hold_s = 2.0;
        let det = detect(&samples, 100.0, &plan);
        if let Ok(report) = fit(&samples, 100.0, &det.segments, &plan, &FitSettings::default()) {
            if report.accepted() {
                prop_assert!(report.accel.ls.cal.params().iter().all(|v| v.is_finite()));
            }
        }
    }
}
