//! datasets' integration tests, one module per area, linked as one binary.

mod frames_table;
mod release;
