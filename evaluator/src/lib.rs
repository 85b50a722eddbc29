//! Predictions scored against a release: read and checked (`predictions`), scored per
//! fold with nMCC (`score`), `eval` over a file or an Arrow stream, and `compare` of two
//! methods' per-fold scores with paired tests (`stats`: the t-test and Wilcoxon as scipy
//! computes them). The reference models it scores live elsewhere (reference-models).

pub mod compare;
pub mod eval;
pub mod predictions;
pub mod score;
pub mod stats;
