//! `datagrace compare RELEASE --scheme S --predictions A --predictions B …`: methods side
//! by side, with paired tests on their per-fold nMCC.

use super::args::SchemeArgs;
use super::{print_report, Outcome};
use evaluator::compare::{compare, CompareRequest};
use std::path::PathBuf;

/// Score two or more methods' predictions on one scheme (nMCC mean ± sd over folds, and
/// over users where a fold has several), and test every pair on its per-fold nMCC: the
/// paired t-test and the Wilcoxon signed-rank test, two-sided, as scipy computes them.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    on: SchemeArgs,
    /// A method's predictions (CSV or Parquet, as eval reads them); repeat, two or more.
    #[arg(long = "predictions", required = true)]
    predictions: Vec<PathBuf>,
    /// Probabilities at or above it count as inside the fROM.
    #[arg(long, default_value_t = 0.5)]
    threshold: f64,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: Args) -> Outcome {
    let report = compare(&CompareRequest {
        release: &a.on.release,
        scheme: a.on.scheme,
        seed: a.on.seed,
        predictions: &a.predictions,
        threshold: a.threshold,
    })?;
    print_report(&report, a.json)
}
