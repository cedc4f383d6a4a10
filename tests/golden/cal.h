/* memscal calibration, generated: do not edit.
 * unit: SN-0042
 * operator: A. Technician
 * created (UTC): 2026-12-14T12:00:00Z
 * software: memscal 0.1.0
 * method: ls
 * plan: quick
 * recording: sim-seed-11.csv
 * notes: golden fixture
 * gravity: 9.80665 m/s^2, sample rate: 100.00000000009096 Hz
 * Raw readings in SI units: accelerometer m/s^2, gyroscope rad/s.
 */
#ifndef MEMSCAL_CALIBRATION_SN_0042_H
#define MEMSCAL_CALIBRATION_SN_0042_H

/* memscal_accel: corrected = memscal_accel_correction * raw + memscal_accel_offset, m/s^2 in and out. */
static const float memscal_accel_correction[3][3] = {
    { 1.02370941e0f, -9.81342096e-4f, 7.71199243e-3f },
    { 6.41304248e-3f, 1.02263539e0f, -6.15512617e-3f },
    { 3.87008550e-3f, -6.41618605e-3f, 9.88454385e-1f },
};
static const float memscal_accel_offset[3] = { 1.39153597e-1f, 1.10249916e-1f, -1.43821534e-1f }; /* m/s^2 */

/* memscal_gyro: corrected = memscal_gyro_correction * raw + memscal_gyro_offset, rad/s in and out. */
static const float memscal_gyro_correction[3][3] = {
    { 9.86577175e-1f, 8.12001639e-3f, 7.24735418e-3f },
    { -8.86933758e-3f, 9.82144289e-1f, -5.60110258e-3f },
    { -4.24389616e-3f, 8.40008355e-3f, 9.70506615e-1f },
};
static const float memscal_gyro_offset[3] = { -2.18541912e-2f, 3.22723551e-2f, 1.08440673e-3f }; /* rad/s */

#endif /* MEMSCAL_CALIBRATION_SN_0042_H */
