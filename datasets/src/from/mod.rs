//! fROM completion: each user's functional range of motion as the decision region of a
//! one-class SVM fitted to their usable frames (docs/from.md).

pub mod grid;
pub mod grid_parquet;
mod kernel;
pub mod labels;
pub mod model;
pub mod study;
pub mod svm;
