//! `datagrace verify RELEASE`: a release against its manifest, and its leakage proof.

use super::{print_verdict, Outcome};
use schema::counted;
use std::path::PathBuf;

/// Check a release against its manifest: hashes, sizes, rows, schemas, no extra files,
/// and that its splits do not leak.
#[derive(clap::Args)]
pub struct Args {
    /// The release directory (holds manifest.json and SHA256SUMS).
    release: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: Args) -> Outcome {
    let report = datasets::release::verify::verify_release(&a.release)?;
    print_verdict(&report, a.json, report.passed(), || {
        format!(
            "{}: {}",
            a.release.display(),
            counted(report.problems.len(), "problem")
        )
    })
}
