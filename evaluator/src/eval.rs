//! `datagrace eval`: scores a predictions file against the release's labels (see
//! [`crate::score`]). The file is read batch by batch into per-user bitsets and checked
//! row by row ([`crate::predictions`]), so a whole leave-one-user-out file (42 M rows at
//! full scale) is scored in constant memory.

use crate::predictions::{read_prediction_stream, read_predictions, Reading, Slots};
use crate::score::{EvalReport, EvalWarning, Scoring};
use arrow_array::RecordBatchReader;
use release_reader::read::Release;
use release_reader::splits::Scheme;
use release_views::ResearchError;
use std::path::Path;

/// Where the predictions come from and how to read them.
pub struct EvalRequest<'a> {
    pub release: &'a Path,
    pub scheme: Scheme,
    /// Only this seed of a seeded scheme; all seeds when `None`.
    pub seed: Option<u32>,
    /// Only these folds; all when empty.
    pub folds: &'a [u32],
    /// CSV or Parquet: `user_id, grid_id` and `label` (0/1 or boolean) or `probability`;
    /// optional `seed` and `fold` columns when a user's predictions differ between folds.
    pub predictions: &'a Path,
    /// Probabilities at or above it are predicted inside.
    pub threshold: f64,
}

pub fn evaluate(req: &EvalRequest) -> Result<EvalReport, ResearchError> {
    score_predictions(req, read_predictions)
}

/// [`evaluate`] of predictions handed over as Arrow record batches rather than a file;
/// `req.predictions` names the stream in messages.
pub fn evaluate_stream(
    req: &EvalRequest,
    stream: impl RecordBatchReader,
) -> Result<EvalReport, ResearchError> {
    score_predictions(req, |reading| read_prediction_stream(reading, stream))
}

fn score_predictions(
    req: &EvalRequest,
    read: impl FnOnce(&Reading) -> Result<(Slots, Vec<EvalWarning>), ResearchError>,
) -> Result<EvalReport, ResearchError> {
    // Without a seed a seeded scheme is scored over all its seeds.
    if let Some(problem) = req.seed.and_then(|_| req.scheme.seed_problem(req.seed)) {
        return Err(ResearchError::Usage(problem));
    }
    if !(0.0..=1.0).contains(&req.threshold) {
        return Err(ResearchError::Usage(format!(
            "--threshold {} is not in [0, 1]",
            req.threshold
        )));
    }
    let release = Release::open(req.release)?;
    let scoring = Scoring::load(&release, req.scheme, req.seed, req.folds)?;
    let (slots, warnings) = read(&Reading {
        path: req.predictions,
        scoring: &scoring,
        threshold: req.threshold,
        release: &release.identity,
    })?;
    Ok(scoring.score(
        req.release.to_path_buf(),
        req.scheme.name(),
        |k, j| slots.at(k, j),
        warnings,
    ))
}
