//! `datagrace export RELEASE --scheme S --fold K --format F --out FILE`: one fold as a file.

use super::{by_name, Failure, Outcome};
use datasets::splits::{Role, Scheme};
use std::path::PathBuf;
use tools::export::{export, ExportRequest, Format, View};

/// One fold of a release as a file: the classification set [σ_u; θ] → label, or the
/// fold's frames or scores.
#[derive(clap::Args)]
pub struct Args {
    /// The release directory.
    release: PathBuf,
    /// Split scheme (docs/splits.md).
    #[arg(long, value_parser = by_name::<Scheme>())]
    scheme: Scheme,
    /// Fold number within the scheme (and seed), from 0.
    #[arg(long)]
    fold: u32,
    /// Seed of a seeded scheme (benchmark: 0–4).
    #[arg(long)]
    seed: Option<u32>,
    /// Only the train or the test users of the fold (default: both, with a role column).
    #[arg(long, value_parser = by_name::<Role>())]
    role: Option<Role>,
    /// What rows the export holds.
    #[arg(long, value_parser = by_name::<View>(), default_value = "classification")]
    view: View,
    /// Output format; mcap writes a directory of per-user files.
    #[arg(long, value_parser = by_name::<Format>())]
    format: Format,
    /// Output file (a directory for mcap); must not name a missing directory's child.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(a: Args) -> Outcome {
    if let Some(problem) = a.scheme.seed_problem(a.seed) {
        return Err(Failure::Usage(problem));
    }
    let s = export(&ExportRequest {
        release: &a.release,
        scheme: a.scheme,
        fold: a.fold,
        seed: a.seed,
        role: a.role,
        view: a.view,
        format: a.format,
        out: &a.out,
    })?;
    let train = s.users.iter().filter(|(_, r)| *r == Role::Train).count();
    let test = s.users.len() - train;
    println!(
        "wrote {}: {} rows; {train} train and {test} test users",
        s.out.display(),
        s.rows
    );
    Ok(())
}
