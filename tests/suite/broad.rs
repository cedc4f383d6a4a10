//! The magnetometer on real recordings with a true orientation: BROAD's trials
//! (`tests/data/broad/`, its README), an IMU moved by hand under optical motion capture. Each
//! sample's corrected field, turned into the world by the optical orientation, should keep its
//! azimuth: the spread of that azimuth (rms about its circular mean, degrees) is the truth
//! here, for the raw readings, for an ellipsoid fit of the same samples (the plain algebraic
//! quadric fit, made here) and for what `memscal fit --plan mag` writes. memscal must be no
//! worse than either, or decline the magnetometer and say why.

use crate::bin::{memscal, p, text};
use nalgebra::{DMatrix, DVector, Matrix3, UnitQuaternion, Vector3};

const DIR: &str = "tests/data/broad";

/// One trial: the three triads, the optical orientation (`None` where the markers were not
/// seen) and the rate.
struct Trial {
    acc: Vec<Vector3<f64>>,
    gyr: Vec<Vector3<f64>>,
    mag: Vec<Vector3<f64>>,
    quat: Vec<Option<UnitQuaternion<f64>>>,
    rate_hz: f64,
}

/// An N×k double array of the file, row by row (MATLAB stores columns).
fn columns(file: &matfile::MatFile, name: &str, k: usize) -> Vec<Vec<f64>> {
    let a = file
        .find_by_name(name)
        .expect("the variable is in the file");
    let matfile::NumericData::Double { real, .. } = a.data() else {
        panic!("{name} is not double");
    };
    let n = a.size()[0];
    assert_eq!(a.size()[1], k, "{name}");
    (0..n)
        .map(|i| (0..k).map(|j| real[j * n + i]).collect())
        .collect()
}

fn load(name: &str) -> Trial {
    let f = std::fs::File::open(format!("{DIR}/{name}.mat")).unwrap();
    let file = matfile::MatFile::parse(f).unwrap();
    let v3 = |n| {
        columns(&file, n, 3)
            .into_iter()
            .map(|r| Vector3::new(r[0], r[1], r[2]))
            .collect::<Vec<_>>()
    };
    let quat = columns(&file, "opt_quat", 4)
        .into_iter()
        .map(|r| {
            r.iter().all(|v| v.is_finite()).then(|| {
                UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(r[0], r[1], r[2], r[3]))
            })
        })
        .collect();
    Trial {
        acc: v3("imu_acc"),
        gyr: v3("imu_gyr"),
        mag: v3("imu_mag"),
        quat,
        rate_hz: columns(&file, "sampling_rate", 1)[0][0],
    }
}

/// The trial as a memscal recording.
fn csv(t: &Trial) -> String {
    let mut s = String::from("t_s,ax,ay,az,gx,gy,gz,mx,my,mz\n");
    for i in 0..t.acc.len() {
        let (a, g, m) = (t.acc[i], t.gyr[i], t.mag[i]);
        s += &format!(
            "{:.6},{},{},{},{},{},{},{},{},{}\n",
            i as f64 / t.rate_hz,
            a.x,
            a.y,
            a.z,
            g.x,
            g.y,
            g.z,
            m.x,
            m.y,
            m.z
        );
    }
    s
}

/// The spread of the corrected field's azimuth in the world (east, north, up), degrees.
fn heading_rms(t: &Trial, w: &Matrix3<f64>, b: &Vector3<f64>) -> f64 {
    let az: Vec<f64> = t
        .mag
        .iter()
        .zip(&t.quat)
        .filter_map(|(m, q)| {
            let f = q.as_ref()? * (w * (m - b));
            Some(f.x.atan2(f.y))
        })
        .collect();
    let (s, c) = az
        .iter()
        .fold((0.0, 0.0), |(s, c), a| (s + a.sin(), c + a.cos()));
    let mean = s.atan2(c);
    let ms = az
        .iter()
        .map(|a| {
            let d = (a - mean).sin().atan2((a - mean).cos());
            d * d
        })
        .sum::<f64>()
        / az.len() as f64;
    ms.sqrt().to_degrees()
}

/// The plain algebraic ellipsoid fit (`xᵀ A x + 2 vᵀ x = 1` by linear least squares), as
/// `W = A^½` scaled to `det W = 1` and the centre; `None` where the quadric is no ellipsoid.
fn ellipsoid(mag: &[Vector3<f64>]) -> Option<(Matrix3<f64>, Vector3<f64>)> {
    let scale = mag.iter().map(|m| m.norm()).sum::<f64>() / mag.len() as f64;
    let rows: Vec<f64> = mag
        .iter()
        .flat_map(|m| {
            let (x, y, z) = (m.x / scale, m.y / scale, m.z / scale);
            [
                x * x,
                y * y,
                z * z,
                2. * x * y,
                2. * x * z,
                2. * y * z,
                2. * x,
                2. * y,
                2. * z,
            ]
        })
        .collect();
    let d = DMatrix::from_row_slice(mag.len(), 9, &rows);
    let v = (d.transpose() * &d)
        .lu()
        .solve(&(d.transpose() * DVector::from_element(mag.len(), 1.0)))?;
    let a = Matrix3::new(v[0], v[3], v[4], v[3], v[1], v[5], v[4], v[5], v[2]);
    let c = -a.try_inverse()? * Vector3::new(v[6], v[7], v[8]);
    let a = a / (1.0 + (c.transpose() * a * c)[0]);
    let e = a.symmetric_eigen();
    if e.eigenvalues.iter().any(|&l| l <= 0.0) {
        return None;
    }
    let w = e.eigenvectors
        * Matrix3::from_diagonal(&e.eigenvalues.map(f64::sqrt))
        * e.eigenvectors.transpose();
    Some((w / w.determinant().cbrt(), c * scale))
}

fn matrix(v: &serde_json::Value) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| v[i][j].as_f64().unwrap())
}

/// Each trial: the raw readings' heading spread, the ellipsoid fit's, and memscal's (or its
/// reason for declining), all printed; memscal no worse than either (a hundredth of a degree
/// for the printing), or declined on heading, never a fit that did not settle.
#[test]
fn broad_magnetometer_is_never_worse_on_heading_than_raw_or_the_ellipsoid() {
    let dir = tempfile::tempdir().unwrap();
    for name in [
        "02_undisturbed_slow_rotation_B",
        "06_undisturbed_fast_rotation_A",
        "10_undisturbed_slow_translation_A",
        "30_disturbed_stationary_magnet_C",
        "33_disturbed_attached_magnet_2cm",
    ] {
        let t = load(name);
        let raw = heading_rms(&t, &Matrix3::identity(), &Vector3::zeros());
        let ell = ellipsoid(&t.mag).map(|(w, b)| heading_rms(&t, &w, &b));
        let rec = p(&dir, &format!("{name}.csv"));
        std::fs::write(&rec, csv(&t)).unwrap();
        let cal = p(&dir, &format!("{name}.json"));
        let o = memscal(&["fit", &rec, "--plan", "mag", "--out", &cal]);
        let said = text(&o);
        assert!(
            !said.contains("did not settle") && !said.contains("LostPatience"),
            "{name}: {said}"
        );
        let best = ell.map_or(raw, |e| e.min(raw));
        if o.status.success() {
            let m = &crate::bin::json(&cal)["magnetometer"];
            let (w, b) = (matrix(&m["soft_iron"]), m["hard_iron"].clone());
            let b = Vector3::new(
                b[0].as_f64().unwrap(),
                b[1].as_f64().unwrap(),
                b[2].as_f64().unwrap(),
            );
            let ours = heading_rms(&t, &w, &b);
            eprintln!("{name}: raw {raw:.3}°, ellipsoid {ell:.3?}°, memscal {ours:.3}°");
            assert!(
                ours <= best + 0.01,
                "{name}: memscal {ours:.3}° against {best:.3}°\n{said}"
            );
        } else {
            eprintln!("{name}: raw {raw:.3}°, ellipsoid {ell:.3?}°, memscal declined");
            assert!(
                said.contains("magnetometer: not calibrated"),
                "{name}: refused without a reason on heading\n{said}"
            );
        }
    }
}
