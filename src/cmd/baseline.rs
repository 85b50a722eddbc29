//! `datagrace baseline RELEASE --scheme S --method M [--k 5] --out PRED`: reference predictions.

use super::args::SchemeArgs;
use super::{by_name, print_report, Outcome};
use reference_models::baseline::{baseline, BaselineRequest, Method};
use reference_models::grace::{GraceOptions, Points};
use std::path::PathBuf;

/// The paper's non-personalised baselines, and a k-nearest-neighbours vote in σ, as
/// predictions for every fold of a scheme, in the format eval reads, with their nMCC: the
/// floor a model must beat.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    on: SchemeArgs,
    /// user-agnostic: majority vote of the fold's training users at each point;
    /// condition: the same vote over the training users with the test user's condition;
    /// score-knn: the same vote over the --k training users nearest in σ; grace: the
    /// paper's model (score autoencoder and classifier), trained per fold.
    #[arg(long, value_parser = by_name::<Method>())]
    method: Method,
    /// Neighbours of score-knn (Euclidean on the released σ; ties in user id order).
    #[arg(long = "k", default_value_t = 5)]
    neighbours: usize,
    /// Training epochs of grace.
    #[arg(long, default_value_t = 10)]
    epochs: usize,
    /// Seed of grace's initialisation and sampling (--seed is the scheme's).
    #[arg(long, default_value_t = 0)]
    model_seed: u64,
    /// What an epoch of grace passes over: `all` (every Θ_union point of every training
    /// user, shuffled: the paper's schedule) or N points per training user, drawn with
    /// replacement.
    #[arg(long = "points-per-user", default_value = "all")]
    points: Points,
    /// The predictions file to write, .parquet or .csv.
    #[arg(long)]
    out: PathBuf,
    /// Replace an existing --out.
    #[arg(long)]
    force: bool,
    /// Print the scores as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: Args) -> Outcome {
    let s = baseline(&BaselineRequest {
        release: &a.on.release,
        scheme: a.on.scheme,
        seed: a.on.seed,
        method: a.method,
        neighbours: a.neighbours,
        grace: GraceOptions {
            epochs: a.epochs,
            seed: a.model_seed,
            points: a.points,
        },
        out: &a.out,
        force: a.force,
    })?;
    if !a.json {
        println!(
            "wrote {}: {} predictions ({})",
            s.out.display(),
            s.rows,
            a.method.name()
        );
    }
    print_report(&s.report, a.json)
}
