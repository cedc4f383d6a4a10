//! The `thermal` block of a calibration file: the reference temperature, the
//! calibrated range and, per triad, the polynomial coefficients of every parameter in ascending
//! powers of `ΔT = T − reference_c` (°C), each with its 1σ, and the residual per plateau.

use crate::calib::core::model::{Triad, PARAM_NAMES};
use crate::calib::thermal::{
    Orders, PlateauResidual, ThermalModel, ThermalTriad, MAX_OFFSET_ORDER, MAX_SLOPE_ORDER,
};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Larger than any coefficient can be, in SI per °C^k.
const ABSURD: f64 = 1e6;

/// What is wrong with a `thermal` block read from a file, naming its key (`thermal.gyroscope.std.c_x`).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ThermalBlockError {
    /// `range_c` is not a range of temperatures: not finite, reversed, or outside −273.15 … 1000 °C.
    #[error(
        "thermal.range_c = [{low}, {high}]: not a temperature range (−273.15 … 1000 °C, low first)"
    )]
    Range {
        /// The first element, °C.
        low: f64,
        /// The second element, °C.
        high: f64,
    },
    /// `reference_c` is not finite, or outside −273.15 … 1000 °C.
    #[error("thermal.reference_c = {0}: not a temperature")]
    Reference(f64),
    /// A triad's `unit` is not its SI unit.
    #[error("{at}.unit = '{unit}': expected {expected}")]
    Unit {
        /// The triad's key: `thermal.accelerometer` or `thermal.gyroscope`.
        at: &'static str,
        /// The unit the file gives.
        unit: String,
        /// The triad's unit: `m/s^2` or `rad/s`.
        expected: &'static str,
    },
    /// A triad's `scope` is neither `full` nor `offset_only`.
    #[error("{at}.scope = '{scope}': expected full or offset_only")]
    Scope {
        /// The triad's key.
        at: &'static str,
        /// The scope the file gives.
        scope: String,
    },
    /// An order above what the chamber fit estimates.
    #[error(
        "{at}.orders = {}/{}/{}: at most {} (offset), {} (scale), {} (misalignment)",
        .orders.offset, .orders.scale, .orders.misalignment,
        MAX_OFFSET_ORDER, MAX_SLOPE_ORDER, MAX_SLOPE_ORDER
    )]
    Orders {
        /// The triad's key.
        at: &'static str,
        /// The orders the file gives.
        orders: Orders,
    },
    /// A parameter with no list under `coefficients` or `std`.
    #[error("{at}.{key}: missing {name}")]
    Missing {
        /// The triad's key.
        at: &'static str,
        /// `coefficients` or `std`.
        key: &'static str,
        /// The parameter (`k_x` … `c_z`).
        name: &'static str,
    },
    /// A list whose length is not its order plus one.
    #[error("{at}.{key}.{name}: {found} coefficient(s), order {order} needs {}", .order + 1)]
    Length {
        /// The triad's key.
        at: &'static str,
        /// `coefficients` or `std`.
        key: &'static str,
        /// The parameter.
        name: &'static str,
        /// Values in the list.
        found: usize,
        /// The polynomial order `orders` gives that parameter.
        order: usize,
    },
    /// A value that is not finite or beyond any coefficient (`limit`, SI per °C^k).
    #[error("{at}.{key}.{name} holds {value:e}: not a coefficient")]
    Absurd {
        /// The triad's key.
        at: &'static str,
        /// `coefficients` or `std`.
        key: &'static str,
        /// The parameter.
        name: &'static str,
        /// The first such value.
        value: f64,
        /// The largest magnitude accepted.
        limit: f64,
    },
    /// A negative 1σ.
    #[error("{at}.std.{name} holds {value}: a 1σ is never negative")]
    NegativeStd {
        /// The triad's key.
        at: &'static str,
        /// The parameter.
        name: &'static str,
        /// The first negative value.
        value: f64,
    },
}

/// One triad's thermal model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ThermalTriadBlock {
    /// `"m/s^2"` or `"rad/s"` (the coefficients are in this unit per °C^k).
    pub unit: String,
    /// `full`, or `offset_only` when `T = I` was held fixed.
    pub scope: String,
    /// Polynomial order of the offsets, the scales and the misalignments.
    pub orders: Orders,
    /// `k_x … m_xy … c_z`: coefficients of `ΔT⁰, ΔT¹, …` (one more than the order).
    pub coefficients: BTreeMap<String, Vec<f64>>,
    /// 1σ of each coefficient, keyed and ordered alike.
    pub std: BTreeMap<String, Vec<f64>>,
}

/// The thermal model of a unit, as a calibration file holds it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ThermalBlock {
    /// `T_ref`, °C: `ΔT = T − reference_c`.
    pub reference_c: f64,
    /// The calibrated range, °C: the lowest and highest plateau as measured.
    pub range_c: [f64; 2],
    /// The accelerometer's polynomials, m/s² per °C^k.
    pub accelerometer: ThermalTriadBlock,
    /// The gyroscope's polynomials, rad/s per °C^k.
    pub gyroscope: ThermalTriadBlock,
    /// The model's residual per plateau, then over the ramp windows.
    pub residuals: Vec<PlateauResidual>,
}

fn triad_block(t: &ThermalTriad, triad: Triad) -> ThermalTriadBlock {
    let coefs = t.coefficients();
    ThermalTriadBlock {
        unit: triad.unit().into(),
        scope: if t.full { "full" } else { "offset_only" }.into(),
        orders: t.orders,
        coefficients: coefs
            .iter()
            .map(|(n, v, _)| (n.to_string(), v.clone()))
            .collect(),
        std: coefs
            .iter()
            .map(|(n, _, s)| (n.to_string(), s.clone()))
            .collect(),
    }
}

impl ThermalBlock {
    /// The block of a fitted model.
    pub fn new(m: &ThermalModel) -> ThermalBlock {
        ThermalBlock {
            reference_c: m.reference_c,
            range_c: m.range_c,
            accelerometer: triad_block(&m.accel, Triad::Accelerometer),
            gyroscope: triad_block(&m.gyro, Triad::Gyroscope),
            residuals: m.residuals.clone(),
        }
    }

    /// The model the block describes, or what is wrong with it (naming the key).
    pub fn model(&self) -> Result<ThermalModel, ThermalBlockError> {
        let [lo, hi] = self.range_c;
        if !(lo.is_finite() && hi.is_finite() && lo <= hi && lo >= -273.15 && hi <= 1000.0) {
            return Err(ThermalBlockError::Range { low: lo, high: hi });
        }
        let r = self.reference_c;
        if !(r.is_finite() && (-273.15..=1000.0).contains(&r)) {
            return Err(ThermalBlockError::Reference(r));
        }
        Ok(ThermalModel {
            reference_c: r,
            range_c: self.range_c,
            accel: self
                .accelerometer
                .triad("thermal.accelerometer", Triad::Accelerometer)?,
            gyro: self
                .gyroscope
                .triad("thermal.gyroscope", Triad::Gyroscope)?,
            residuals: self.residuals.clone(),
        })
    }
}

impl ThermalTriadBlock {
    /// The coefficients as a model, every list the length its order says, every value finite
    /// and not absurd.
    fn triad(&self, at: &'static str, triad: Triad) -> Result<ThermalTriad, ThermalBlockError> {
        if self.unit != triad.unit() {
            return Err(ThermalBlockError::Unit {
                at,
                unit: self.unit.clone(),
                expected: triad.unit(),
            });
        }
        let full = match self.scope.as_str() {
            "full" => true,
            "offset_only" => false,
            other => {
                return Err(ThermalBlockError::Scope {
                    at,
                    scope: other.to_string(),
                })
            }
        };
        let o = self.orders;
        if o.offset > MAX_OFFSET_ORDER
            || o.scale > MAX_SLOPE_ORDER
            || o.misalignment > MAX_SLOPE_ORDER
        {
            return Err(ThermalBlockError::Orders { at, orders: o });
        }
        let mut m = ThermalTriad {
            orders: o,
            full,
            t0: Matrix3::identity(),
            t1: Matrix3::zeros(),
            offset: [Vector3::zeros(); 4],
            std_t0: Matrix3::zeros(),
            std_t1: Matrix3::zeros(),
            std_offset: [Vector3::zeros(); 4],
            misfit: Vector3::zeros(),
        };
        for (p, name) in PARAM_NAMES.iter().enumerate() {
            let order = match p {
                0..=2 => o.scale,
                3..=8 => o.misalignment,
                _ => o.offset,
            };
            let v = list(&self.coefficients, at, "coefficients", name, order)?;
            let s = list(&self.std, at, "std", name, order)?;
            if let Some(&value) = s.iter().find(|x| **x < 0.0) {
                return Err(ThermalBlockError::NegativeStd { at, name, value });
            }
            set(&mut m, p, &v, &s);
        }
        Ok(m)
    }
}

/// The list of `name`, of `order + 1` finite values within [`ABSURD`].
fn list(
    map: &BTreeMap<String, Vec<f64>>,
    at: &'static str,
    key: &'static str,
    name: &'static str,
    order: usize,
) -> Result<Vec<f64>, ThermalBlockError> {
    let v = map
        .get(name)
        .ok_or(ThermalBlockError::Missing { at, key, name })?;
    if v.len() != order + 1 {
        return Err(ThermalBlockError::Length {
            at,
            key,
            name,
            found: v.len(),
            order,
        });
    }
    if let Some(&value) = v.iter().find(|x| !(x.is_finite() && x.abs() <= ABSURD)) {
        return Err(ThermalBlockError::Absurd {
            at,
            key,
            name,
            value,
            limit: ABSURD,
        });
    }
    Ok(v.clone())
}

/// Put parameter `p`'s coefficients and 1σ into the model.
fn set(m: &mut ThermalTriad, p: usize, v: &[f64], s: &[f64]) {
    if p >= 9 {
        let i = p - 9;
        for k in 0..v.len() {
            m.offset[k][i] = v[k];
            m.std_offset[k][i] = s[k];
        }
        return;
    }
    let (i, j) = if p < 3 {
        (p, p)
    } else {
        crate::calib::core::model::MISALIGNMENT_CELLS[p - 3]
    };
    m.t0[(i, j)] = v[0];
    m.std_t0[(i, j)] = s[0];
    if v.len() > 1 {
        m.t1[(i, j)] = v[1];
        m.std_t1[(i, j)] = s[1];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn triad_block(unit: &str) -> ThermalTriadBlock {
        ThermalTriadBlock {
            unit: unit.into(),
            scope: "full".into(),
            orders: Orders {
                offset: 1,
                scale: 1,
                misalignment: 0,
            },
            coefficients: BTreeMap::new(),
            std: BTreeMap::new(),
        }
    }

    #[test]
    fn refusals_name_the_key() {
        let mut b = ThermalBlock {
            reference_c: 25.0,
            range_c: [30.0, 10.0],
            accelerometer: triad_block("m/s^2"),
            gyroscope: triad_block("rad/s"),
            residuals: Vec::new(),
        };
        let e = b.model().unwrap_err();
        assert_eq!(
            e,
            ThermalBlockError::Range {
                low: 30.0,
                high: 10.0
            }
        );
        // The words a user reads.
        assert_eq!(
            e.to_string(),
            "thermal.range_c = [30, 10]: not a temperature range (−273.15 … 1000 °C, low first)"
        );
        b.range_c = [10.0, 30.0];
        assert_eq!(
            b.model().unwrap_err(),
            ThermalBlockError::Missing {
                at: "thermal.accelerometer",
                key: "coefficients",
                name: "k_x"
            }
        );
        b.accelerometer.orders.offset = 4;
        let e = b.model().unwrap_err();
        assert_eq!(
            e.to_string(),
            "thermal.accelerometer.orders = 4/1/0: at most 3 (offset), 1 (scale), 1 (misalignment)"
        );
    }
}
