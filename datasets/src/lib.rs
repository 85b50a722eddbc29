//! datagrace datasets: the synthetic DataGRACE-shaped study, fROM completion, splits and
//! releases.

pub mod angles_parquet;
mod error;
pub mod eval;
pub mod export;
pub mod export_mcap;
pub mod from;
mod mcap_out;
pub mod parquet_out;
pub mod plot;
pub mod recipes;
pub mod release;
mod rng;
pub mod splits;
pub mod synth;

pub use error::DatasetsError;
