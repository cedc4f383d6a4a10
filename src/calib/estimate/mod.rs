//! The estimators and what judges them: LS, RLS, FT, their 1σ, the quality checks.

pub mod fit;
pub mod ft;
pub mod handedness;
pub mod holds;
pub mod join;
pub mod ls;
pub mod mounting;
pub mod quality;
pub mod rls;
pub mod uncertainty;
