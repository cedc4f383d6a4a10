//! The error model and what it acts on: axes, a triad's calibration, samples, the correction.

pub mod axis;
pub mod correction;
pub mod model;
pub mod samples;
pub mod text;
