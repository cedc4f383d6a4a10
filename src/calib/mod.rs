//! Pure numerics: the error model, the plan, segments, estimators, quality, the simulator.
//! No GUI, no devices, no threads, no files.

pub mod core;
pub mod device;
pub mod dynamic;
pub mod estimate;
pub mod free;
pub mod mag;
pub mod noise;
pub mod plan;
pub mod sim;
pub mod thermal;
pub mod verify;
