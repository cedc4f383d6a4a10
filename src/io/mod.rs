//! Bytes to samples and back: recordings, segment annotations, calibration files.

pub mod calfile;
pub mod decode;
pub mod recording;
pub mod segfile;
