//! report's integration tests, one module per area, linked as one binary.

mod common;
mod plot;
mod report;
