//! Parquet as datagrace writes it, for every table of a release and every file a stage
//! writes alone: each field typed with `unit` and `description` metadata, zstd, bounded
//! row groups encoded on all threads, a pinned `created_by` (the same rows give the same
//! bytes) and an atomic rename into place ([`writer`]); a take's table (`convert`,
//! [`take`]) and an angle series (`angles`, and the release's frame columns, [`angles`]).

pub mod angles;
pub mod chunks;
pub mod grouped;
mod row_groups;
pub mod take;
pub mod writer;

pub use writer::{field, properties, write_parquet, ROWS_PER_GROUP};
