//! What a device can hold of a calibration, pure: the reduced model a flight stack
//! or a sensor module keeps (offsets and per-axis scales, or offsets alone), its least-squares
//! fit to the full 12-parameter model or to a recording's segments, and what leaving the rest
//! out costs at the plan's poses and rates. The protocols that write it are `io::device`.

pub mod mapping;
pub mod reduced;

pub use mapping::{map, map_parts, Mapping, Poses, Source};
pub use reduced::{
    cost, fit_pairs, from_full, plan_references, Cost, Holds, Pair, PlanReferences, Reduced,
};
