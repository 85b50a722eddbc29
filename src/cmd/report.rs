//! `datagrace report RELEASE --out report.html`: one self-contained HTML page of a release.

use super::Outcome;
use release_views::check_out;
use report::{release_report, write_report};
use std::path::PathBuf;

/// A self-contained HTML report of a release (docs/report.md): overview, every user's
/// fROM projections over Θ_union with the frames, angle series and QC timeline, the
/// cohort's fROM volumes, score heat map and agreement, and the splits with their
/// leakage proof. The release is verified first; the same release gives the same bytes.
#[derive(clap::Args)]
pub struct Args {
    /// The release directory.
    release: PathBuf,
    /// The HTML file to write.
    #[arg(long)]
    out: PathBuf,
    /// Replace an existing --out.
    #[arg(long)]
    force: bool,
}

pub fn run(a: Args) -> Outcome {
    check_out(&a.out, a.force)?;
    let html = release_report(&a.release)?;
    write_report(&html, &a.out)?;
    println!("wrote {} ({} bytes)", a.out.display(), html.len());
    Ok(())
}
