//! parquet-out's integration tests: one binary.

mod angles;
mod grouped;
