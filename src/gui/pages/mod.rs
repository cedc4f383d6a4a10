//! One file per step: each page reads the state and returns an action.

pub mod bode;
pub mod connect;
pub mod device_write;
pub mod dynamic_step;
pub mod export;
pub mod free_mag;
pub mod free_results;
pub mod free_step;
pub mod held;
pub mod noise_step;
pub mod plan_step;
pub mod poses;
pub mod previous;
pub mod rates;
pub mod records;
pub mod results;
pub mod thermal_step;
pub mod verify;
