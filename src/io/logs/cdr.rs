//! The two ROS 2 messages memscal reads, from their CDR bytes (OMG CDR as ROS 2's default
//! middleware writes it: a 4-byte encapsulation header, then each field aligned to its size
//! from the end of that header).
//!
//! `sensor_msgs/msg/Imu`: `std_msgs/Header header` (`int32 sec, uint32 nanosec, string
//! frame_id`), `Quaternion orientation`, `float64[9] orientation_covariance`, `Vector3
//! angular_velocity`, `float64[9]`, `Vector3 linear_acceleration`, `float64[9]`.
//! `sensor_msgs/msg/MagneticField`: the header, `Vector3 magnetic_field` (tesla), `float64[9]`.

/// A message's header stamp and the vectors memscal takes from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stamped<const N: usize> {
    /// `header.stamp`, ns.
    pub stamp_ns: i64,
    /// The vectors, in the message's order (`Imu`: angular velocity rad/s, linear acceleration
    /// m/s²; `MagneticField`: the field, tesla).
    pub v: [[f64; 3]; N],
}

/// Why a message could not be decoded.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CdrError {
    /// Shorter than its fields.
    #[error("the message ends at byte {len}, inside its {field}")]
    Short {
        /// Where it ended.
        len: usize,
        /// The field it was reading.
        field: &'static str,
    },
    /// An encapsulation memscal does not read (XCDR2's parameter lists, say).
    #[error("its CDR encapsulation is {0:#06x}, not plain CDR (0x0000 or 0x0001)")]
    Encapsulation(u16),
}

struct Cursor<'a> {
    b: &'a [u8],
    pos: usize,
    little: bool,
}

impl Cursor<'_> {
    fn align(&mut self, n: usize) {
        // From the end of the encapsulation header.
        let rel = self.pos - 4;
        self.pos += (n - rel % n) % n;
    }

    fn take<const K: usize>(&mut self, field: &'static str) -> Result<[u8; K], CdrError> {
        self.align(K);
        let end = self.pos + K;
        let bytes = self.b.get(self.pos..end).ok_or(CdrError::Short {
            len: self.b.len(),
            field,
        })?;
        self.pos = end;
        let mut out = [0u8; K];
        out.copy_from_slice(bytes);
        if !self.little {
            out.reverse();
        }
        Ok(out)
    }

    fn u32(&mut self, field: &'static str) -> Result<u32, CdrError> {
        Ok(u32::from_le_bytes(self.take::<4>(field)?))
    }

    fn f64(&mut self, field: &'static str) -> Result<f64, CdrError> {
        Ok(f64::from_le_bytes(self.take::<8>(field)?))
    }

    fn vec3(&mut self, field: &'static str) -> Result<[f64; 3], CdrError> {
        Ok([self.f64(field)?, self.f64(field)?, self.f64(field)?])
    }

    fn skip_f64s(&mut self, n: usize, field: &'static str) -> Result<(), CdrError> {
        for _ in 0..n {
            self.f64(field)?;
        }
        Ok(())
    }
}

/// The cursor after a message's header, and its stamp.
fn header(b: &[u8]) -> Result<(Cursor<'_>, i64), CdrError> {
    let enc = b.get(0..4).ok_or(CdrError::Short {
        len: b.len(),
        field: "encapsulation",
    })?;
    let kind = u16::from_be_bytes([enc[0], enc[1]]);
    let little = match kind {
        0x0000 => false,
        0x0001 => true,
        k => return Err(CdrError::Encapsulation(k)),
    };
    let mut c = Cursor { b, pos: 4, little };
    let sec = c.u32("header.stamp.sec")? as i32;
    let nanosec = c.u32("header.stamp.nanosec")?;
    let n = c.u32("header.frame_id")? as usize;
    c.pos = c
        .pos
        .checked_add(n)
        .filter(|&e| e <= b.len())
        .ok_or(CdrError::Short {
            len: b.len(),
            field: "header.frame_id",
        })?;
    Ok((c, sec as i64 * 1_000_000_000 + nanosec as i64))
}

/// `sensor_msgs/msg/Imu`: the stamp, the angular velocity (rad/s) and the linear acceleration (m/s²).
pub fn imu(b: &[u8]) -> Result<Stamped<2>, CdrError> {
    let (mut c, stamp_ns) = header(b)?;
    c.skip_f64s(4 + 9, "orientation")?;
    let gyro = c.vec3("angular_velocity")?;
    c.skip_f64s(9, "angular_velocity_covariance")?;
    let accel = c.vec3("linear_acceleration")?;
    Ok(Stamped {
        stamp_ns,
        v: [gyro, accel],
    })
}

/// `sensor_msgs/msg/MagneticField`: the stamp and the field, tesla.
pub fn magnetic_field(b: &[u8]) -> Result<Stamped<1>, CdrError> {
    let (mut c, stamp_ns) = header(b)?;
    let field = c.vec3("magnetic_field")?;
    Ok(Stamped {
        stamp_ns,
        v: [field],
    })
}

/// Only the header's stamp, ns (for listing a topic's span).
pub fn stamp(b: &[u8]) -> Result<i64, CdrError> {
    header(b).map(|h| h.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An Imu message laid out by hand from the CDR rules (little-endian, frame "imu").
    fn imu_bytes() -> Vec<u8> {
        let mut b = vec![0, 1, 0, 0];
        b.extend(5i32.to_le_bytes());
        b.extend(250_000_000u32.to_le_bytes());
        b.extend(4u32.to_le_bytes());
        b.extend(b"imu\0");
        // 16 bytes in: aligned to 8 for the doubles.
        let mut d: Vec<f64> = vec![0.0, 0.0, 0.0, 1.0];
        d.extend([0.0; 9]);
        d.extend([0.1, 0.2, 0.3]);
        d.extend([0.0; 9]);
        d.extend([1.0, 2.0, 9.8]);
        d.extend([0.0; 9]);
        for v in d {
            b.extend(v.to_le_bytes());
        }
        b
    }

    #[test]
    fn an_imu_message_by_hand_decodes() {
        let m = imu(&imu_bytes()).unwrap();
        assert_eq!(m.stamp_ns, 5_250_000_000);
        assert_eq!(m.v, [[0.1, 0.2, 0.3], [1.0, 2.0, 9.8]]);
    }

    #[test]
    fn a_frame_id_that_needs_padding_is_aligned() {
        let mut b = vec![0, 1, 0, 0];
        b.extend(1i32.to_le_bytes());
        b.extend(0u32.to_le_bytes());
        b.extend(2u32.to_le_bytes());
        b.extend(b"m\0");
        // 4 + 12 + 2 = 18 from the start, 14 from the header's end: 2 bytes of padding.
        b.extend([0xAA, 0xAA]);
        for v in [1e-5f64, -2e-5, 4e-5] {
            b.extend(v.to_le_bytes());
        }
        assert_eq!(magnetic_field(&b).unwrap().v, [[1e-5, -2e-5, 4e-5]]);
        assert!(matches!(
            magnetic_field(&b[..30]),
            Err(CdrError::Short { .. })
        ));
    }
}
