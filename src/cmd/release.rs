//! `datagrace release RAW --version X.Y.Z --out DIR`: a versioned release; with
//! `--shard K/N`, one shard of it for `merge`.

use super::Outcome;
use crate::progress::Bars;
use datasets::release::shard::{
    build_labels_shard, build_mesh_shard, build_shard, ShardPhase, ShardSpec,
};
use datasets::release::{self, ReleaseOptions, ReleaseSummary, Version};
use std::path::PathBuf;

/// Build a versioned release of a raw study: Parquet tables, splits, datasheet,
/// croissant.json, CHANGELOG.md, manifest.json, SHA256SUMS.
#[derive(clap::Args)]
pub struct Args {
    /// The raw study directory.
    raw: PathBuf,
    /// Semantic version X.Y.Z of the release.
    #[arg(long)]
    version: Version,
    /// Directory that holds releases; the release is OUT/datagrace-X.Y.Z. With --shard,
    /// the directory of the shards; the shard is OUT/shard-K-of-N.
    #[arg(long)]
    out: PathBuf,
    /// Compute only shard K of N (K from 0): the users whose position in the sorted user
    /// list is ≡ K (mod N). `datagrace merge` seals the N shards into the release
    /// (docs/scaling.md).
    #[arg(long, value_name = "K/N", conflicts_with_all = ["previous", "strict"])]
    shard: Option<ShardSpec>,
    /// With --shard, the phase to compute: `fit` (take, QC, angles, fROM fit; the
    /// default); once all N fit shards are in OUT, `mesh` (each user's fROM on the Θ_bound
    /// mesh); once all N mesh shards are, `labels` (each user's labels at Θ_union).
    #[arg(
        long,
        value_name = "fit|mesh|labels",
        requires = "shard",
        default_value = "fit"
    )]
    phase: ShardPhase,
    /// The release this one follows: the version bump is checked against the
    /// difference and the CHANGELOG continues.
    #[arg(long)]
    previous: Option<PathBuf>,
    /// Refuse, rather than warn, when study.toml's [dataset] leaves out what a datasheet
    /// needs (licence, citation, ethics, …) or SOURCE_DATE_EPOCH is not set.
    #[arg(long)]
    strict: bool,
    /// Keep every user's part and mesh membership in DIR, keyed by a digest of what it is
    /// computed from, and reuse them: a rebuild after one corrected score sheet or one
    /// replaced take recomputes only what the change touches. Damaged or foreign entries
    /// are computed again. The release is byte-identical to one built without it.
    #[arg(long, value_name = "DIR")]
    cache: Option<PathBuf>,
    /// Sign the release with this minisign secret key before it is published
    /// (manifest.json.minisig; as `datagrace sign`).
    #[arg(long, value_name = "SECRET_KEY", conflicts_with = "shard")]
    sign: Option<PathBuf>,
}

pub fn run(a: Args) -> Outcome {
    if let Some(spec) = a.shard {
        let bars = Bars::new();
        let (s, what) = match a.phase {
            ShardPhase::Fit => {
                let s = build_shard(&a.raw, a.version, spec, &a.out, a.cache.as_deref(), &bars)?;
                let frames = format!("fit phase, {} users, {} frames", s.users, s.frames);
                (s, frames)
            }
            ShardPhase::Mesh => {
                let s =
                    build_mesh_shard(&a.raw, a.version, spec, &a.out, a.cache.as_deref(), &bars)?;
                let users = format!("mesh phase, {} users", s.users);
                (s, users)
            }
            ShardPhase::Labels => {
                let s = build_labels_shard(&a.raw, a.version, spec, &a.out, &bars)?;
                let users = format!("labels phase, {} users", s.users);
                (s, users)
            }
        };
        println!("wrote {}: shard {spec}, {what}", s.dir.display());
        return Ok(());
    }
    let mut options =
        ReleaseOptions::with_epoch_from_env(a.version, &a.out, a.previous.as_deref(), a.strict)?;
    options.cache = a.cache.as_deref();
    let key = a.sign.as_deref().map(super::sign::load_key).transpose()?;
    options.sign = key.as_ref();
    print_summary(&release::build_release(&a.raw, &options, &Bars::new())?);
    Ok(())
}

pub fn print_summary(s: &ReleaseSummary) {
    for w in &s.warnings {
        eprintln!("warning: {w}");
    }
    println!(
        "wrote {}: {} files; {} users, {} frames; Θ_union {} of {} mesh points; kappa {}{}\n\
         manifest.json SHA-256 {} (verify --expect-manifest)",
        s.dir.display(),
        s.files,
        s.users,
        s.frames,
        s.union_points,
        s.mesh_points,
        s.kappa.map_or("undefined".into(), |k| format!("{k:.3}")),
        s.bump.map_or(String::new(), |b| format!("; {b} bump")),
        s.manifest_sha256
    );
    if let Some(key) = &s.signed_by {
        println!("signed by key {key} (manifest.json.minisig)");
    }
    if let Some(c) = s.cache {
        println!(
            "cache: {} entries reused, {} computed, {} damaged or foreign and computed again",
            c.reused, c.computed, c.replaced
        );
    }
}
