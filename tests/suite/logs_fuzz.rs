//! Fuzzed logs never panic: arbitrary bytes behind each format's magic, and real logs with
//! bytes flipped, cut or dropped, read to a recording of finite samples or refused in words.

use memscal::io::logs::{cdr, dataflash, px4, ros1, ros2, Choice};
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
        let mut r1 = memscal::io::logs::ros1::MAGIC.to_vec();
        r1.extend(&bytes);
        let _ = ros1::visit(&r1[..], std::path::Path::new("fuzz.bag"), &mut |_, _, b, _| {
            let _ = ros1::imu(b);
        });
        let _ = ros1::imu(&bytes);
        let _ = ros1::magnetic_field(&bytes);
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

/// One ROS 1 bag record, from the format's description.
fn ros1_record(header: &[(&str, &[u8])], data: &[u8]) -> Vec<u8> {
    let mut h = Vec::new();
    for (name, v) in header {
        h.extend(((name.len() + 1 + v.len()) as u32).to_le_bytes());
        h.extend(name.as_bytes());
        h.push(b'=');
        h.extend(*v);
    }
    let mut r = (h.len() as u32).to_le_bytes().to_vec();
    r.extend(h);
    r.extend((data.len() as u32).to_le_bytes());
    r.extend(data);
    r
}

/// A ROS 1 bag of three chunks (none, bz2, lz4), each a connection and 20 `Imu` messages.
fn ros1_bag() -> Vec<u8> {
    use std::io::Write;
    let mut bag = ros1::MAGIC.to_vec();
    for (k, kind) in ["none", "bz2", "lz4"].into_iter().enumerate() {
        let conn = (k as u32).to_le_bytes();
        let mut inner = ros1_record(
            &[("op", &[7]), ("conn", &conn), ("topic", b"/imu")],
            &ros1_record(&[("type", b"sensor_msgs/Imu")], &[])[8..],
        );
        for i in 0..20u32 {
            let mut m = i.to_le_bytes().to_vec();
            m.extend(i.to_le_bytes());
            m.extend(0u32.to_le_bytes());
            m.extend(0u32.to_le_bytes());
            for v in 0..37 {
                m.extend((v as f64 * 0.1).to_le_bytes());
            }
            let mut time = i.to_le_bytes().to_vec();
            time.extend(0u32.to_le_bytes());
            inner.extend(ros1_record(
                &[("op", &[2]), ("conn", &conn), ("time", &time)],
                &m,
            ));
        }
        let data = match kind {
            "bz2" => {
                let mut e = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::fast());
                e.write_all(&inner).unwrap();
                e.finish().unwrap()
            }
            "lz4" => {
                let mut e = lz4_flex::frame::FrameEncoder::new(Vec::new());
                e.write_all(&inner).unwrap();
                e.finish().unwrap()
            }
            _ => inner.clone(),
        };
        let size = (inner.len() as u32).to_le_bytes();
        bag.extend(ros1_record(
            &[
                ("op", &[5]),
                ("compression", kind.as_bytes()),
                ("size", &size),
            ],
            &data,
        ));
    }
    bag
}

#[test]
fn the_fuzzed_ros1_bag_reads_whole_when_untouched() {
    let mut n = 0;
    let (declared, notes) = ros1::visit(
        &ros1_bag()[..],
        std::path::Path::new("f.bag"),
        &mut |_, _, b, _| {
            ros1::imu(b).unwrap();
            n += 1;
        },
    )
    .unwrap();
    assert_eq!((n, declared.len()), (60, 3), "{notes:?}");
    assert!(notes.is_empty(), "{notes:?}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn a_ros1_bag_with_bytes_flipped_cut_and_dropped_never_panics(
        flips in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..40),
        cut in any::<prop::sample::Index>(),
        drop in any::<prop::sample::Index>(),
    ) {
        let mut b = ros1_bag();
        for (at, v) in &flips {
            let i = at.index(b.len());
            b[i] = *v;
        }
        let d = drop.index(b.len());
        b.drain(d..(d + 13).min(b.len()));
        b.truncate(cut.index(b.len()) + 1);
        let _ = ros1::visit(&b[..], std::path::Path::new("fuzz.bag"), &mut |_, _, m, _| {
            let _ = ros1::imu(m);
        });
    }
}
