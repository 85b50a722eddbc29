//! The binary's end-to-end tests, one module per area, linked as one binary.

mod bad_input;
mod cli;
mod common;
mod convert;
mod duplicates;
mod release_cli;
mod shards;
