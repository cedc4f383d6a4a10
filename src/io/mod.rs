//! Bytes to samples and back: recordings, segment annotations, calibration files.

pub mod calcheck;
pub mod calfile;
pub mod decode;
pub mod device;
pub mod files;
pub mod formats;
pub mod freecal;
pub mod history;
pub mod limits;
pub mod livesim;
pub mod magblock;
pub mod magcols;
pub mod magrec;
pub mod magverify;
pub mod noisefile;
pub mod protocol;
pub mod reader;
pub mod recorder;
pub mod recording;
pub mod report;
pub mod segfile;
pub mod sha;
pub mod table;
pub mod thermalblock;
pub mod timestamps;
