//! `datagrace diff OLD NEW`: what changed between two releases.

use super::Outcome;
use release_reader::read::Release;
use std::path::PathBuf;

/// What changed between two releases, and the version bump it requires.
#[derive(clap::Args)]
pub struct Args {
    /// The earlier release directory.
    old: PathBuf,
    /// The later release directory.
    new: PathBuf,
    /// Print the difference as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: Args) -> Outcome {
    let (old, new) = (Release::open(&a.old)?, Release::open(&a.new)?);
    let diff = release_views::diff::diff(&old, &new)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&diff)?);
    } else {
        println!("{diff}");
    }
    Ok(())
}
