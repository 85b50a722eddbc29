//! datasets' integration tests, one module per area, linked as one binary.

mod angles_parquet;
mod frames_table;
mod release;
