//! `datagrace eval RELEASE --scheme S --predictions FILE`: nMCC of predictions per fold.

use super::args::SchemeArgs;
use super::{print_report, Outcome};
use evaluator::eval::{evaluate, EvalRequest};
use std::path::PathBuf;

/// Score predicted labels per fold of a scheme: nMCC per fold and user, mean ± sd.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    on: SchemeArgs,
    /// Only this fold (repeatable; default: every fold).
    #[arg(long = "fold")]
    folds: Vec<u32>,
    /// CSV or Parquet with user_id, grid_id and label (0/1) or probability; optional
    /// seed and fold columns.
    #[arg(long)]
    predictions: PathBuf,
    /// Probabilities at or above it count as inside the fROM.
    #[arg(long, default_value_t = 0.5)]
    threshold: f64,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: Args) -> Outcome {
    let report = evaluate(&EvalRequest {
        release: &a.on.release,
        scheme: a.on.scheme,
        seed: a.on.seed,
        folds: &a.folds,
        predictions: &a.predictions,
        threshold: a.threshold,
    })?;
    print_report(&report, a.json)
}
