//! Fuzzed logs never panic: arbitrary bytes behind each format's magic, and real logs with
//! bytes flipped, cut or dropped, read to a recording of finite samples or refused in words.

use memscal::io::logs::{cdr, dataflash, px4, ros2, Choice};
use proptest::prelude::*;

/// The first 64 KiB of a real PX4 log (its definitions and the first samples).
fn ulog_head() -> Vec<u8> {
    let b = std::fs::read("tests/data/ulog/sample_log_small.ulg").unwrap();
    b[..b.len().min(64 << 10)].to_vec()
}

fn finite(rec: &memscal::io::logs::LogRecording) -> bool {
    rec.recording
        .samples
        .iter()
        .all(|s| s.t_s.is_finite() && s.accel.iter().chain(s.gyro.iter()).all(|v| v.is_finite()))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_behind_each_magic_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..4000)) {
        let mut u = memscal::io::logs::ulog::MAGIC.to_vec();
        u.extend([1u8; 9]);
        u.extend(&bytes);
        if let Ok(r) = px4::read_bytes(&u, &Choice::default()) { prop_assert!(finite(&r)); }
        let mut d = vec![0xA3, 0x95, 0x80];
        d.extend(&bytes);
        if let Ok(r) = dataflash::read_bytes(&d, &Choice::default()) { prop_assert!(finite(&r)); }
        let mut m = ros2::MCAP_MAGIC.to_vec();
        m.extend(&bytes);
        let _ = ros2::visit_mcap(&m[..], std::path::Path::new("fuzz.mcap"), &mut |_, _, _, _| {});
        let _ = cdr::imu(&bytes);
        let _ = cdr::magnetic_field(&bytes);
    }

    #[test]
    fn a_real_ulog_with_bytes_flipped_and_cut_never_panics(
        flips in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..40),
        cut in any::<prop::sample::Index>(),
        drop in any::<prop::sample::Index>(),
    ) {
        let mut b = ulog_head();
        for (at, v) in &flips {
            let i = at.index(b.len());
            b[i] = *v;
        }
        let d = drop.index(b.len());
        b.drain(d..(d + 13).min(b.len()));
        b.truncate(cut.index(b.len()) + 1);
        for topic in [None, Some("sensor_accel:1"), Some("sensor_combined")] {
            let choice = Choice { topic: topic.map(String::from), ..Choice::default() };
            if let Ok(r) = px4::read_bytes(&b, &choice) { prop_assert!(finite(&r)); }
        }
    }
}
