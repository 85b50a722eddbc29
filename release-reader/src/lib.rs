//! A sealed datagrace release, read-only: opening it (a damaged one is refused by name),
//! streaming its tables, verifying it against its manifest with the leakage proof,
//! reporting the verdict in a CI's own form, and summarising it (`info`). Light on
//! purpose — arrow, parquet, sha2, memmap2, serde and libc — so that a CI job can build a verifier in
//! minutes (`cargo install --no-default-features --features verify`).

pub mod ci_report;
pub mod diff;
mod error;
pub mod files;
pub mod info;
pub mod problem;
mod proofs;
pub mod read;
pub mod scan;
pub mod signature;
pub mod splits;
pub mod verify;

pub use error::ReaderError;

fn refuse(path: &std::path::Path, message: impl Into<String>) -> ReaderError {
    ReaderError::refused(path, message)
}
