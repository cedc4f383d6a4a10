//! What several pages draw with: plots, the globe, the fonts and images.

pub mod assets;
pub mod form;
pub mod globe;
pub mod hand_held_log;
pub mod numbers;
pub mod open_log;
pub mod palette;
pub mod plots;
pub mod port_doctor;
pub mod status_log;
pub mod table_bar;
pub mod table_form;
pub mod units;
pub mod words;
