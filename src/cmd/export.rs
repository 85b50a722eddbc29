//! `datagrace export RELEASE --scheme S --fold K --out OUT`: one fold for a researcher.

use super::{by_name, Outcome};
use datasets::splits::{Role, Scheme};
use exports::{human_bytes, plan, ExportRequest, Format, Layout, View};
use std::path::PathBuf;

/// One fold of a release: the classification set [σ_u; θ] → label (normalized: users,
/// points and labels tables; or wide: one table), or the fold's frames or scores.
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
    /// What rows the export holds (default: classification; frames for --format mcap).
    #[arg(long, value_parser = by_name::<View>())]
    view: Option<View>,
    /// Layout of the classification view: a directory of three tables, or one table.
    #[arg(long, value_parser = by_name::<Layout>(), default_value = "normalized")]
    layout: Layout,
    /// Output format; normalized and mcap exports write a directory.
    #[arg(long, value_parser = by_name::<Format>(), default_value = "parquet")]
    format: Format,
    /// Output file, or directory for normalized and mcap exports; its directory must exist.
    #[arg(long)]
    out: PathBuf,
    /// Replace an existing --out.
    #[arg(long)]
    force: bool,
}

pub fn run(a: Args) -> Outcome {
    let view = a.view.unwrap_or(match a.format {
        Format::Mcap => View::Frames,
        _ => View::Classification,
    });
    let request = ExportRequest {
        release: &a.release,
        scheme: a.scheme,
        fold: a.fold,
        seed: a.seed,
        role: a.role,
        view,
        layout: a.layout,
        format: a.format,
        out: &a.out,
        force: a.force,
    };
    let plan = plan(&request)?;
    eprintln!(
        "exporting {} rows, about {}",
        plan.rows,
        human_bytes(plan.estimated_bytes)
    );
    let s = plan.write()?;
    let train = s.users.iter().filter(|(_, r)| *r == Role::Train).count();
    let test = s.users.len() - train;
    println!(
        "wrote {}: {} rows; {train} train and {test} test users",
        s.out.display(),
        s.rows
    );
    Ok(())
}
