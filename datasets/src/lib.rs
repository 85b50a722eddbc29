//! datagrace datasets, the release core: the fROM fitted to recordings and studies (the
//! maths are the `from` crate), train/test splits, and releases written — on one machine
//! or as shards merged into the same bytes.

pub mod angles_parquet;
mod chunks;
mod error;
pub mod fits;
pub mod frames_table;
pub mod grid_table;
pub mod labels_table;
pub mod membership;
pub mod parquet_out;
pub mod release;
mod row_groups;
pub mod splits;
pub mod take_parquet;

pub use error::DatasetsError;
