//! datagrace datasets, the release core: fROM completion (one-class SVM, the Θ_bound grid,
//! Θ_union labels), train/test splits with their leakage proof, and releases — written,
//! read back and verified.

pub mod angles_parquet;
mod error;
pub mod from;
pub mod parquet_out;
pub mod release;
mod row_groups;
pub mod splits;
pub mod take_parquet;

pub use error::DatasetsError;
