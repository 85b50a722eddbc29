//! `datagrace diff OLD NEW`: what changed between two releases.

use super::Outcome;
use datasets::release;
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
    let change = release::diff::diff(&old.facts()?, &new.facts()?);
    let content = research::compare::compare(&old, &new)?;
    let bump = release::required_bump(&change);
    if a.json {
        let value =
            serde_json::json!({ "diff": change, "content": content, "required_bump": bump });
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        println!("{}", change.to_string().trim_end());
        let bump = bump.map_or("none".to_string(), |b| b.to_string());
        println!(
            "required bump: {bump}\n\n{}",
            content.to_string().trim_end()
        );
    }
    Ok(())
}
