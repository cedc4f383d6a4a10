//! Pure numerics: the error model, the plan, segments, estimators, quality, the simulator.
//! No GUI, no devices, no threads, no files.

pub mod allan;
pub mod axis;
pub mod correction;
pub mod coverage;
pub mod detect;
pub mod dynamic;
pub mod dynsim;
pub mod fit;
pub mod free;
pub mod freqresp;
pub mod ft;
pub mod handedness;
pub mod ls;
pub mod model;
pub mod mounting;
pub mod noise;
pub mod plan;
pub mod progress;
pub mod quality;
pub mod rls;
pub mod samples;
pub mod segments;
pub mod sim;
pub mod spectra;
pub mod still_span;
pub mod text;
pub mod thermal;
pub mod thermal_noise;
pub mod thermal_sim;
pub mod thermal_verify;
pub mod uncertainty;
pub mod verify;
