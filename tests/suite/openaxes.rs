//! A real fixture-free session of a BMI160 (the OpenAXES IMU's example calibration recording,
//! vendored under `tests/data/openaxes/`, see its README): memscal's `--plan free` fit judged by
//! the two figures against imu_tk's fit of the same session.

use memscal::calib::core::model::TriadCalibration;
use memscal::calib::core::samples::Sample;
use memscal::calib::estimate::quality::Limits;
use memscal::calib::free::{self, gyro, still::still_windows};
use memscal::calib::plan::{Detection, FreePlan, STANDARD_GRAVITY};
use nalgebra::{Matrix3, Vector3};

const FILE: &str = "tests/data/openaxes/log_imu9_2022-06-22_22-13-55.csv";

/// imu_tk's fixture-free fit of the BMI160 on this session (imu_tk_matlab as OpenAXES patches
/// it, run by the held-out judging of memscal on this very file), judged by memscal's two
/// figures on memscal's windows and moves: rms `|T ū + c| − g` over the still windows, m/s², and
/// rms angle of gravity after each move against the gyroscope's prediction, degrees. These are
/// the figures that judging stated for imu_tk; they are not memscal's output.
const IMU_TK_NORM_MPS2: f64 = 0.0080391;
/// See [`IMU_TK_NORM_MPS2`].
const IMU_TK_TURN_DEG: f64 = 0.9629;

/// The BMI160's accelerometer and gyroscope, timed by the IMU's own sample counter at 100 Hz
/// (the `TIME` column is the host's receive time of each radio notification, bursts 0.2–43 ms
/// apart; OpenAXES's own scripts take the counter too).
fn bmi160() -> Vec<Sample> {
    let text = std::fs::read_to_string(FILE).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(';').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let (index, acc, gyr) = (col("INDEX"), col("ACCEL_BMI160_0"), col("GYRO_0"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(';').map(|v| v.parse().unwrap()).collect())
        .collect();
    let first = rows[0][index];
    rows.iter()
        .map(|r| Sample {
            t_s: (r[index] - first) * 0.01,
            accel: Vector3::new(r[acc], r[acc + 1], r[acc + 2]),
            gyro: Vector3::new(r[gyr], r[gyr + 1], r[gyr + 2]),
        })
        .collect()
}

/// imu_tk's own result for this file as OpenAXES's `calibration/README.md` prints it (the BMI160
/// accelerometer's and the gyroscope's misalignment·scale matrices, column by column, and bias
/// vectors, five figures each), in memscal's form `T u + c` with `c = −T b`.
fn imu_tk_published() -> (TriadCalibration, TriadCalibration) {
    let cal = |m: [f64; 9], b: [f64; 3]| {
        let t = Matrix3::from_column_slice(&m);
        TriadCalibration {
            corrected_from_raw: t,
            offset: -(t * Vector3::from(b)),
        }
    };
    (
        cal(
            [
                0.95418, 0.0, 0.0, 0.0031573, 0.96061, 0.0, 0.009235, 0.00049713, 0.9501,
            ],
            [-0.033224, 0.080497, 0.01579],
        ),
        cal(
            [
                0.97288,
                0.0076747,
                -0.0063582,
                -0.011829,
                1.0062,
                -0.00033403,
                0.010087,
                0.00029571,
                1.0068,
            ],
            [-0.00020494, 0.00063007, -0.00036962],
        ),
    )
}

/// memscal's free fit beats imu_tk's on the norm figure (the BMI160's offset drifts as the unit
/// warms, 0.04 m/s² over the session, and the fit models it). On the turn figure it does not
/// beat it: both are at about 1° a move, a residual that no term tried explains beyond what its
/// free parameters would fit of noise (docs/estimators.md), and memscal's lies within 1 % of
/// imu_tk's (0.968° against 0.9629°; the rms over 38 moves has a sampling scatter of about 8 %).
/// imu_tk's published coefficients give about the stated figures through memscal's figure code
/// on the same windows, so the two are judged alike.
#[test]
fn openaxes_bmi160_norm_beats_imu_tk_and_turn_holds() {
    let samples = bmi160();
    let plan = FreePlan::default();
    let g = STANDARD_GRAVITY;
    let windows = still_windows(&samples, 100.0, &plan, &Detection::default());
    let r = free::fit(&samples, 100.0, &windows, &plan, g, &Limits::default()).unwrap();
    assert!(r.rejections.is_empty(), "{:?}", r.rejections);
    assert!(
        r.windows.len() >= 35 && r.figures.moves >= 35,
        "{:?}",
        r.figures
    );
    let drift = r.accel_drift.expect("the BMI160's offset drift is found");
    println!("memscal {:?}; drift {drift:?}", r.figures);
    // One offset for the session gives 0.00802 m/s², imu_tk's figure less 0.3 %: the drift is
    // what beats it, by more than half.
    assert!(
        r.figures.norm_rms_mps2 < 0.5 * IMU_TK_NORM_MPS2,
        "norm {:.7} m/s² against imu_tk's {IMU_TK_NORM_MPS2}",
        r.figures.norm_rms_mps2
    );
    assert!(
        r.figures.move_rms_deg < 1.01 * IMU_TK_TURN_DEG,
        "turn {:.4}° against imu_tk's {IMU_TK_TURN_DEG}°",
        r.figures.move_rms_deg
    );
    // imu_tk's published result through memscal's figures on memscal's windows: near the stated
    // figures (imu_tk took g = 9.81744 m/s²; its coefficients are rounded to five figures).
    let (acc, gyr) = imu_tk_published();
    let dirs: Vec<Vector3<f64>> = r
        .windows
        .iter()
        .map(|w| acc.apply(&w.accel.mean).normalize())
        .collect();
    let (moves, _) = gyro::moves(&samples, &r.windows, &dirs, plan.max_move_s);
    let theirs = free::figures(&samples, 100.0, &r.windows, &moves, &acc, &gyr, 9.81744);
    println!("imu_tk's published coefficients: {theirs:?}");
    assert!(
        (theirs.norm_rms_mps2 / IMU_TK_NORM_MPS2 - 1.0).abs() < 0.1,
        "{theirs:?}"
    );
    assert!(
        (theirs.move_rms_deg / IMU_TK_TURN_DEG - 1.0).abs() < 0.05,
        "{theirs:?}"
    );
}

/// The BMI160's accelerometer on the same board as an ADXL355 (its own columns, no drift found
/// in it): the direction of gravity each window gives is the same for both chips up to one fixed
/// rotation between their frames. With the BMI160's drifting offset modelled, its windows'
/// directions agree with the ADXL355's to 0.041° rms after the best rotation; with one offset
/// for the session, to 0.074°: the drift is the chip's, not a fit of noise, and what it moves
/// (the gravity each move of the gyroscope is judged against) moves towards an independent
/// reading of it.
#[test]
fn the_bmi160s_drift_moves_its_gravity_towards_the_adxl355s() {
    use memscal::calib::free::accel::{self, MeanReading};
    use memscal::calib::free::drift;
    use memscal::calib::free::still::StillWindow;
    let samples = bmi160();
    let text = std::fs::read_to_string(FILE).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(';').collect();
    let adx = head.iter().position(|h| *h == "ACCEL_ADXL355_0").unwrap();
    let adxl: Vec<Sample> = lines
        .zip(&samples)
        .map(|(l, s)| {
            let r: Vec<f64> = l.split(';').map(|v| v.parse().unwrap()).collect();
            Sample {
                accel: Vector3::new(r[adx], r[adx + 1], r[adx + 2]),
                ..*s
            }
        })
        .collect();
    let plan = FreePlan::default();
    let g = STANDARD_GRAVITY;
    let windows = still_windows(&samples, 100.0, &plan, &Detection::default());
    let r = free::fit(&samples, 100.0, &windows, &plan, g, &Limits::default()).unwrap();
    let w = &r.windows;
    let times: Vec<f64> = w
        .iter()
        .map(|x| 0.5 * (samples[x.start].t_s + samples[x.end - 1].t_s))
        .collect();
    let counts: Vec<usize> = w.iter().map(|x| x.accel.n).collect();
    // Each chip's windows over the same samples, fitted with one offset and with the drift.
    let directions = |chip: &[Sample], with_drift: bool| {
        let ws: Vec<StillWindow> = w
            .iter()
            .map(|x| StillWindow::of(chip, x.start, x.end))
            .collect();
        let means: Vec<MeanReading> = ws.iter().map(MeanReading::of).collect();
        let raw: Vec<Vector3<f64>> = means.iter().map(|m| m.mean).collect();
        let nine = accel::fit(&means, g).unwrap();
        let found = drift::fit(&nine, &means, &times, &counts, g);
        let dirs = match (&found, with_drift) {
            (Some((fit, d)), true) => drift::directions(&fit.cal, Some(d), &raw, &times),
            _ => drift::directions(&nine.cal, None, &raw, &times),
        };
        (dirs, found.map(|(_, d)| d))
    };
    let (adxl_dirs, adxl_drift) = directions(&adxl, false);
    assert!(adxl_drift.is_none(), "the ADXL355 drifts: {adxl_drift:?}");
    // The rms angle between two chips' directions after the best rotation between the frames.
    let apart_deg = |a: &[Vector3<f64>], b: &[Vector3<f64>]| {
        let h: Matrix3<f64> = a.iter().zip(b).map(|(x, y)| y * x.transpose()).sum();
        let svd = h.svd(true, true);
        let (u, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
        let mut d = Matrix3::identity();
        d[(2, 2)] = (u * vt).determinant().signum();
        let rot = u * d * vt;
        let s: f64 = a
            .iter()
            .zip(b)
            .map(|(x, y)| (rot * x).angle(y).to_degrees().powi(2))
            .sum();
        (s / a.len() as f64).sqrt()
    };
    let (one, _) = directions(&samples, false);
    let (drifting, found) = directions(&samples, true);
    assert!(found.is_some(), "the BMI160's drift is not found");
    let (apart_one, apart_drift) = (
        apart_deg(&one, &adxl_dirs),
        apart_deg(&drifting, &adxl_dirs),
    );
    println!(
        "BMI160 against ADXL355: one offset {apart_one:.4}°, with the drift {apart_drift:.4}°"
    );
    assert!(
        apart_drift < 0.7 * apart_one,
        "with the drift {apart_drift:.4}° against {apart_one:.4}° with one offset"
    );
}

/// What the file holds for the BMI160 (the drift fit's `T` and the session's mean offset, one
/// offset for every window) read as any reader applies it: the fit says the norm residual that
/// gives on the session's windows, computed here independently through the figures' own code,
/// and it is above the nine-parameter fit's (the session drifts, the file cannot say so).
#[test]
fn the_bmi160s_file_as_written_is_said_with_its_own_figure() {
    let samples = bmi160();
    let plan = FreePlan::default();
    let g = STANDARD_GRAVITY;
    let windows = still_windows(&samples, 100.0, &plan, &Detection::default());
    let r = free::fit(&samples, 100.0, &windows, &plan, g, &Limits::default()).unwrap();
    let d = r.accel_drift.expect("the BMI160's offset drift is found");
    let as_written = free::figures(
        &samples,
        100.0,
        &r.windows,
        &r.gyro.moves,
        &r.accel.cal,
        &r.gyro.cal,
        g,
    );
    assert!(
        (d.norm_rms_as_written / as_written.norm_rms_mps2 - 1.0).abs() < 1e-9,
        "{d:?} against {as_written:?}"
    );
    assert!(d.norm_rms_as_written > d.norm_rms_constant, "{d:?}");
    let said = format!("{:.5} m/s² (the drift is in them", d.norm_rms_as_written);
    assert!(
        r.warnings.iter().any(|w| w.contains(&said)),
        "{:?}",
        r.warnings
    );
}
