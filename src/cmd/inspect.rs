//! `datagrace inspect TAKE`: what one take or solved-angle table holds.

use super::{print_report, Outcome};
use std::path::PathBuf;

/// Describe one take or solved-angle table: format, rate, frames, units, assets, coverage.
#[derive(clap::Args)]
pub struct Args {
    /// A Motive CSV (1.21–1.25), TRC or MCAP take, or a solved-angle CSV table.
    take: PathBuf,
    /// Print the description as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: Args) -> Outcome {
    let summary = ingest::inspect::summarize(&takes::read_recording(&a.take)?);
    print_report(&summary, a.json)
}
