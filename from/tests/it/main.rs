//! from's integration tests, one module per area, linked as one binary.

mod svm;
