//! reference-models' integration tests: the baselines trained, scored by the evaluator,
//! and compared, linked as one binary.

mod common;
mod eval;
