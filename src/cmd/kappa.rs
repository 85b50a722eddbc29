//! `datagrace kappa RAW|SHEET...`: live–video agreement of the score sheets.

use super::{load_study, print_verdict, Outcome};
use schema::counted;
use std::path::PathBuf;

/// Inter-rater agreement (Cohen's kappa) of a raw study's score sheets, or of sheet files.
#[derive(clap::Args)]
pub struct Args {
    /// A raw study directory, or score sheet files (CSV, XLSX).
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// Study definition for sheet files (default: DataGRACE's).
    #[arg(long)]
    study: Option<PathBuf>,
}

pub fn run(a: Args) -> Outcome {
    let (_, report) = scores::report::kappa_for(&a.inputs, || load_study(a.study.as_deref()))?;
    print_verdict(&report, a.json, report.passed(), || {
        format!(
            "score sheets failed with {}",
            counted(report.errors, "error")
        )
    })
}
