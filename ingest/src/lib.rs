//! datagrace ingest: the raw material of a study read and checked — its definition
//! (study.toml), participants and sessions, marker QC, joint angles (from bones or from
//! markers), score sheets and kappa — over the takes the `takes` crate reads.

pub mod angle_series;
pub mod angles;
pub mod cohort;
pub mod coordinates;
pub mod duplicates;
pub mod inspect;
pub mod kinematics;
pub mod marker_model;
pub mod pii;
pub mod qc;
mod raw_study;
pub mod recipes;
pub mod study;
pub mod xsens;

pub use raw_study::RawStudy;
pub use takes::{FileError, Location};
