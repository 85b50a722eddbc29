//! datagrace datasets, the release core: the fROM fitted to recordings and studies (the
//! maths are the `from` crate), train/test splits, and releases written — on one machine
//! or as shards merged into the same bytes.

mod error;
pub mod fits;
pub mod frames_table;
pub mod grid_table;
pub mod labels_table;
pub mod membership;
pub mod release;
pub mod splits;

pub use error::DatasetsError;
