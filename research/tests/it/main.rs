//! research's integration tests, one module per area, linked as one binary.

mod bids;
mod common;
mod eval;
mod report;
mod researcher;
