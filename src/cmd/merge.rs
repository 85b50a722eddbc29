//! `datagrace merge SHARDS --version X.Y.Z --out DIR`: the release from its shards.

use super::Outcome;
use crate::cmd::release::print_summary;
use crate::progress::Bars;
use datasets::release::shard::merge_shards;
use datasets::release::{ReleaseOptions, Version};
use std::path::PathBuf;

/// Seal the shards of `release --shard K/N` into the release: checks that all N are
/// present, sealed, of one raw study, tool, format and version and cover every user once;
/// the release is byte-identical to `release` on one machine.
#[derive(clap::Args)]
pub struct Args {
    /// The directory holding shard-0-of-N … shard-(N-1)-of-N.
    shards: PathBuf,
    /// Semantic version X.Y.Z of the release; the shards must have been cut for it.
    #[arg(long)]
    version: Version,
    /// Directory that holds releases; the release is OUT/datagrace-X.Y.Z.
    #[arg(long)]
    out: PathBuf,
    /// The raw study, when it is not where the shards read it (another mount point).
    #[arg(long)]
    raw: Option<PathBuf>,
    /// The release this one follows, as for `release --previous`.
    #[arg(long)]
    previous: Option<PathBuf>,
    /// As for `release --strict`.
    #[arg(long)]
    strict: bool,
    /// As for `release --sign`.
    #[arg(long, value_name = "SECRET_KEY")]
    sign: Option<PathBuf>,
}

pub fn run(a: Args) -> Outcome {
    let mut options =
        ReleaseOptions::with_epoch_from_env(a.version, &a.out, a.previous.as_deref(), a.strict)?;
    let key = a.sign.as_deref().map(super::sign::load_key).transpose()?;
    options.sign = key.as_ref();
    let summary = merge_shards(&a.shards, a.raw.as_deref(), &options, &Bars::new())?;
    print_summary(&summary);
    Ok(())
}
