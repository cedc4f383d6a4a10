//! A batch's summary for the bench's records: `DIR/batch.csv`, one row per unit. Its rows, its
//! text and its write are `io::batch`'s, shared with the wizard's export of several units.

pub use crate::io::batch::{write, Row};
