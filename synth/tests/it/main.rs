//! synth's integration tests, one module per area, linked as one binary.

mod synth_qc;
mod synth_study;
