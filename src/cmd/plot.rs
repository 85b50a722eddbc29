//! `datagrace plot RELEASE --user U --out DIR`: figures of one user.

use super::Outcome;
use std::path::PathBuf;

/// SVG figures of one user: fROM slices with the frames, the take's QC
/// findings, and the release's kappa.
#[derive(clap::Args)]
pub struct Args {
    /// The release directory.
    release: PathBuf,
    /// The user to draw, as `P01-C2`.
    #[arg(long)]
    user: String,
    /// Directory for the figures (created if missing).
    #[arg(long)]
    out: PathBuf,
}

pub fn run(a: Args) -> Outcome {
    for file in report::plot::plot_user(&a.release, &a.user, &a.out)? {
        println!("wrote {}", file.display());
    }
    Ok(())
}
