//! fROM completion, the maths (docs/design.md §7, docs/from.md): a one-class SVM (RBF,
//! libsvm's SMO, as scikit-learn fits it) per user on their usable frames, the 40⁴ joint
//! mesh over Θ_bound, and every user's labels over Θ_union. Numbers in, numbers out: no
//! files, so each piece is tested against scikit-learn on its own.

mod cache;
pub mod grid;
mod kernel;
pub mod labels;
pub mod svm;
mod violation;
