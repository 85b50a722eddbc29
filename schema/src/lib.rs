//! The datagrace data model that every stage shares: identifiers, the skeleton's bones,
//! the four joint degrees of freedom, raters, and the column names of the raw study files.

mod bones;
mod dof;
mod ids;
pub mod mcap;
pub mod raw;
pub mod tables;

pub use bones::{Bone, Side};
pub use dof::Dof;
pub use ids::{ConditionId, ParticipantId, Rater, UserId};
