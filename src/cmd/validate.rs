//! `datagrace validate RAW`: every check of a raw study.

use super::{print_verdict, Outcome};
use schema::counted;
use std::path::PathBuf;

/// Check a whole raw study: tables, score sheets, takes, marker QC, usable angles.
/// Exit 1 on any error.
#[derive(clap::Args)]
pub struct Args {
    /// The raw study directory (study.toml, participants.csv, sessions.csv, takes/, scores/).
    raw: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: Args) -> Outcome {
    let report = ingest::validate::validate_study(&a.raw)?;
    print_verdict(&report, a.json, report.passed(), || {
        format!(
            "{}: validation failed with {}",
            a.raw.display(),
            counted(report.errors, "error")
        )
    })
}
