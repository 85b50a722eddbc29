//! ingest's integration tests, one module per area, linked as one binary.

mod bad_takes;
mod corpus;
mod fuzz_readers;
mod study_toml;
