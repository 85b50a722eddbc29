//! The models a release's benchmark is scored with: `baseline` (the baselines, and GRACE
//! through it) and `grace` (the paper's model: hand-written dense layers and Adam).

pub mod baseline;
pub mod grace;
