//! exports' integration tests, one module per area, linked as one binary.

mod bids;
mod common;
mod export;
