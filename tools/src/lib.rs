//! datagrace researcher tools over a published release: export a fold (or its frames,
//! scores or per-user MCAP), score predictions (eval), summarise (info), compare two
//! releases row by row (compare), and plot a user's fROM. Each reads a release only after
//! checking it against its manifest.

pub mod compare;
mod error;
pub mod eval;
pub mod export;
mod export_mcap;
pub mod info;
pub mod plot;
mod scan;

pub use error::ToolsError;
