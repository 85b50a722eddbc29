//! datagrace researcher tools over a published release: the release as BIDS motion, export a fold (or its frames,
//! scores or per-user MCAP), score predictions (eval), say what changed between two
//! releases (diff: tables and the bump they need, then row by row), and plot a user's fROM; `info` is [`release_reader::info`]. Each reads a release only after
//! checking it against its manifest.

pub mod baseline;
pub mod bids;
pub mod compare;
pub mod diff;
mod error;
pub mod eval;
pub mod export;
pub mod folds;
pub mod grace;
pub mod labels;
pub mod plot;
pub mod predictions;
pub mod report;
pub mod score;
pub mod stats;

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
