//! datagrace ingest: read and check the raw material of a study — its definition
//! (study.toml), its participants and sessions, and (in later stages) takes and score sheets.

pub mod cohort;
mod error;
pub mod kinematics;
mod raw_study;
pub mod study;

pub use error::{IngestError, Location};
pub use raw_study::RawStudy;
