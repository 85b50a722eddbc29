//! What datagrace's researcher tools read from a published release, read once and shared
//! by them: the folds of each split scheme, the labels as per-user bitsets over Θ_union,
//! every user's σ, each user's take and model, the release's documented schema, and what
//! changed between two releases (`diff`). Each reads a release only after checking it
//! against its manifest.

pub mod diff;
mod error;
pub mod folds;
pub mod labels;
pub mod release_schema;
pub mod sigma;
pub mod takes;

pub use error::ResearchError;

/// Refuses an existing output file `out` unless `force`, before any work is done.
pub fn check_out(out: &std::path::Path, force: bool) -> Result<(), ResearchError> {
    if out.exists() && !force {
        return Err(ResearchError::refused(
            out,
            "exists; give another --out, or --force to replace it",
        ));
    }
    Ok(())
}
