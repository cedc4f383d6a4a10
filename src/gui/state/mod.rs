//! The wizard's model: the session, its steps and their workers, with no egui and no page.

pub mod device;
pub mod dynamic;
pub mod errors;
pub mod free;
pub mod free_live;
pub mod free_mag;
pub mod held;
pub mod open_recording;
pub mod recovery;
pub mod samples;
pub mod session;
pub mod settings;
pub mod source;
pub mod table;
pub mod thermal;
pub mod tracking;
pub mod unit_tag;
pub mod units;
pub mod verify;
pub mod wizard;
