//! datagrace datasets: the synthetic DataGRACE-shaped study and, in later stages, fROM
//! completion, splits and releases.

mod error;
pub mod from;
pub mod recipes;
pub mod synth;

pub use error::DatasetsError;
