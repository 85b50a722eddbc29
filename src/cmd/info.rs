//! `datagrace info RELEASE`: a release at a glance.

use super::{print_report, Outcome};
use std::path::PathBuf;

/// What a release holds: version, tables, users by condition, QC and kappa headlines.
#[derive(clap::Args)]
pub struct Args {
    /// The release directory.
    release: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: Args) -> Outcome {
    print_report(&release_reader::info::release_info(&a.release)?, a.json)
}
