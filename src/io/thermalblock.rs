//! The `thermal` block of a calibration file (issue 13): the reference temperature, the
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
    pub accelerometer: ThermalTriadBlock,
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
    pub fn model(&self) -> Result<ThermalModel, String> {
        let [lo, hi] = self.range_c;
        if !(lo.is_finite() && hi.is_finite() && lo <= hi && lo >= -273.15 && hi <= 1000.0) {
            return Err(format!(
                "thermal.range_c = [{lo}, {hi}]: not a temperature range (−273.15 … 1000 °C, low first)"
            ));
        }
        let r = self.reference_c;
        if !(r.is_finite() && (-273.15..=1000.0).contains(&r)) {
            return Err(format!("thermal.reference_c = {r}: not a temperature"));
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
    fn triad(&self, at: &str, triad: Triad) -> Result<ThermalTriad, String> {
        if self.unit != triad.unit() {
            return Err(format!(
                "{at}.unit = '{}': expected {}",
                self.unit,
                triad.unit()
            ));
        }
        let full = match self.scope.as_str() {
            "full" => true,
            "offset_only" => false,
            other => {
                return Err(format!(
                    "{at}.scope = '{other}': expected full or offset_only"
                ))
            }
        };
        let o = self.orders;
        if o.offset > MAX_OFFSET_ORDER
            || o.scale > MAX_SLOPE_ORDER
            || o.misalignment > MAX_SLOPE_ORDER
        {
            return Err(format!(
                "{at}.orders = {}/{}/{}: at most 3 (offset), 1 (scale), 1 (misalignment)",
                o.offset, o.scale, o.misalignment
            ));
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
            if let Some(x) = s.iter().find(|x| **x < 0.0) {
                return Err(format!("{at}.std.{name} holds {x}: a 1σ is never negative"));
            }
            set(&mut m, p, &v, &s);
        }
        Ok(m)
    }
}

/// The list of `name`, of `order + 1` finite values within [`ABSURD`].
fn list(
    map: &BTreeMap<String, Vec<f64>>,
    at: &str,
    key: &str,
    name: &str,
    order: usize,
) -> Result<Vec<f64>, String> {
    let v = map
        .get(name)
        .ok_or_else(|| format!("{at}.{key}: missing {name}"))?;
    if v.len() != order + 1 {
        return Err(format!(
            "{at}.{key}.{name}: {} coefficient(s), order {order} needs {}",
            v.len(),
            order + 1
        ));
    }
    if let Some(x) = v.iter().find(|x| !(x.is_finite() && x.abs() <= ABSURD)) {
        return Err(format!("{at}.{key}.{name} holds {x:e}: not a coefficient"));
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
