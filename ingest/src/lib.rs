//! datagrace ingest: read and check the raw material of a study — its definition
//! (study.toml), its participants and sessions, and (in later stages) takes and score sheets.

pub mod angle_series;
pub mod angles;
pub mod arm;
pub mod cohort;
mod csv_text;
pub mod duplicates;
mod error;
pub mod inspect;
pub mod kinematics;
pub mod marker_model;
pub mod pii;
pub mod qc;
mod raw_study;
pub mod recipes;
pub mod scores;
pub mod study;
pub mod take;
pub mod validate;

pub use error::{IngestError, Location};
pub use raw_study::RawStudy;
