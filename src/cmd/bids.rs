//! `datagrace bids RELEASE --out DIR`: the release's recordings as a BIDS motion dataset.

use super::Outcome;
use exports::bids::write_bids;
use std::path::PathBuf;

/// Write the release's recordings as a BIDS 1.9 motion dataset (docs/bids.md): one
/// recording per user, joint angles per frame as JNTANG channels, the frame flags as MISC.
#[derive(clap::Args)]
pub struct Args {
    /// The release directory.
    release: PathBuf,
    /// The dataset directory to create; it must not exist or be empty.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(a: Args) -> Outcome {
    let s = write_bids(&a.release, &a.out)?;
    println!(
        "wrote {}: BIDS motion, {} subjects, {} recordings, {} frames",
        s.out.display(),
        s.subjects,
        s.recordings,
        s.frames
    );
    Ok(())
}
