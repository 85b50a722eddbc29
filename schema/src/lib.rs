//! The datagrace data model that every stage shares: identifiers, the skeleton's bones,
//! the four joint degrees of freedom, raters, agreement scopes and severities, the column
//! names of the raw study files, a release's manifest and the SHA-256 digests it records,
//! publishing outputs atomically, and the seeded generator that splits and synth draw from.

pub mod agreement;
mod bones;
pub mod digest;
mod dof;
pub mod error;
mod ids;
pub mod manifest;
pub mod mcap;
pub mod memory;
pub mod output;
pub mod raw;
pub mod rng;
pub mod tables;
pub mod version;

pub use agreement::Severity;
pub use bones::{Bone, Side};
pub use dof::{Convention, Dof};
pub use ids::{ConditionId, ParticipantId, Rater, UserId};
pub use tables::Table;

/// `n` and a noun in the number it takes: "1 problem", "3 problems".
pub fn counted(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// A unit enum's value as datagrace writes it: its serde name (`SeverelyLimits` →
/// `severely_limits` under `rename_all = "snake_case"`), the same text study.toml and the
/// raw tables use to read it.
pub fn serde_name(value: &impl serde::Serialize) -> String {
    match serde_json::to_value(value) {
        Ok(serde_json::Value::String(name)) => name,
        Ok(other) => other.to_string(),
        Err(e) => e.to_string(),
    }
}
