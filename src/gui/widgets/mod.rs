//! What several pages draw with: plots, the globe, the fonts and images.

pub mod assets;
pub mod globe;
pub mod plots;
