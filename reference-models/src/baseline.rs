//! `datagrace baseline`: the paper's non-personalised baselines as reference predictions,
//! for every fold of a scheme, in the format `eval` reads (with the release's identity in
//! the file), scored as `eval` scores them: the floor a personalised model must beat.
//!
//! - `user-agnostic`: at each Θ_union point, 1 iff at least half of the fold's training
//!   users have label 1 there (a majority vote);
//! - `condition`: the same vote over the training users with the test user's condition,
//!   or over all training users when the fold has none (held-out-condition);
//! - `score-knn`: the same vote over the k training users nearest the test user in σ
//!   (Euclidean over the items both have scores for; equal distances in user id order):
//!   the simplest model that uses the functional scores;
//! - `grace`: the paper's model ([`crate::grace`]), trained per fold; its predictions are
//!   probabilities, scored at 0.5.

use crate::grace::{self, GraceOptions, Inputs};
use arrow_array::{ArrayRef, Float32Array, RecordBatch, StringArray, UInt32Array, UInt8Array};
use arrow_schema::{DataType, Field, Schema};
use evaluator::predictions::csv_identity_line;
use evaluator::score::{EvalReport, Scoring};
use parquet_out::write_parquet;
use release_reader::read::{Release, ReleaseIdentity};
use release_reader::splits::Scheme;
use release_views::labels::Bits;
use release_views::sigma::Sigma;
use release_views::ResearchError;
use schema::tables::{FOLD, GRID_ID, LABEL, SEED, USER_ID};
use schema::UserId;
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    UserAgnostic,
    Condition,
    ScoreKnn,
    Grace,
}

impl Method {
    pub const ALL: [Method; 4] = [
        Method::UserAgnostic,
        Method::Condition,
        Method::ScoreKnn,
        Method::Grace,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Method::UserAgnostic => "user-agnostic",
            Method::Condition => "condition",
            Method::ScoreKnn => "score-knn",
            Method::Grace => "grace",
        }
    }
}

pub struct BaselineRequest<'a> {
    pub release: &'a Path,
    pub scheme: Scheme,
    /// Only this seed of a seeded scheme; all seeds when `None`.
    pub seed: Option<u32>,
    pub method: Method,
    /// The neighbours of `score-knn` (at least 1; more than the training users is all).
    pub neighbours: usize,
    /// The epochs and the seed of `grace`.
    pub grace: GraceOptions,
    /// `.parquet` or `.csv`.
    pub out: &'a Path,
    /// Replace an existing output.
    pub force: bool,
}

pub struct BaselineSummary {
    pub out: PathBuf,
    pub rows: u64,
    pub report: EvalReport,
}

pub fn baseline(req: &BaselineRequest) -> Result<BaselineSummary, ResearchError> {
    if let Some(problem) = req.seed.and_then(|_| req.scheme.seed_problem(req.seed)) {
        return Err(ResearchError::Usage(problem));
    }
    let csv = match req.out.extension().and_then(|e| e.to_str()) {
        Some("parquet") => false,
        Some("csv") => true,
        _ => {
            return Err(ResearchError::Usage(format!(
                "--out {}: the file must end in .parquet or .csv",
                req.out.display()
            )))
        }
    };
    release_views::check_out(req.out, req.force)?;
    if req.method == Method::ScoreKnn && req.neighbours == 0 {
        return Err(ResearchError::Usage(
            "--k 0: score-knn needs at least one neighbour".into(),
        ));
    }
    let release = Release::open(req.release)?;
    let scoring = Scoring::load(&release, req.scheme, req.seed, &[])?;
    let sigma = match req.method {
        Method::ScoreKnn => Some(Sigma::read(&release)?),
        _ => None,
    };
    let probabilities = if req.method == Method::Grace {
        if req.grace.epochs == 0 {
            return Err(ResearchError::Usage(
                "--epochs 0: grace trains for at least one epoch".into(),
            ));
        }
        let inputs = Inputs::read(&release, &scoring)?;
        Some(grace::predict(&scoring, &inputs, req.grace))
    } else {
        None
    };
    let predicted = match &probabilities {
        Some(p) => at_half(p),
        None => predict(
            &scoring,
            req.method,
            sigma.as_ref().map(|s| (s, req.neighbours)),
        ),
    };
    let values = Values {
        labels: &predicted,
        probabilities: probabilities.as_deref(),
    };
    let rows = if csv {
        write_csv(req, &release.identity, &scoring, &values)?
    } else {
        write_predictions_parquet(req, &release.identity, &scoring, &values)?
    };
    let report = scoring.score(
        req.release.to_path_buf(),
        req.scheme.name(),
        |k, j| &predicted[k][j],
        vec![],
    );
    Ok(BaselineSummary {
        out: req.out.to_path_buf(),
        rows,
        report,
    })
}

/// The baseline's predictions for the `j`-th test user of fold `k`, as `[k][j]`; `knn` is
/// every user's σ and the neighbours, for `score-knn`.
fn predict(scoring: &Scoring, method: Method, knn: Option<(&Sigma, usize)>) -> Vec<Vec<Bits>> {
    let points = scoring.union.len();
    scoring
        .folds
        .iter()
        .enumerate()
        .map(|(k, fold)| {
            let train = &scoring.train[k];
            let everyone = majority(scoring, train, points);
            let mut by_condition: HashMap<&str, Bits> = HashMap::new();
            fold.test
                .iter()
                .map(|tested| {
                    if let Some((sigma, k)) = knn {
                        let voters = nearest(sigma, tested, &fold.train, train, k);
                        return majority(scoring, &voters, points);
                    }
                    let c = tested.condition.0.as_str();
                    let voters: Vec<usize> = (0..train.len())
                        .filter(|&t| fold.train[t].condition.0 == c)
                        .map(|t| train[t])
                        .collect();
                    if method == Method::UserAgnostic || voters.is_empty() {
                        return everyone.clone();
                    }
                    by_condition
                        .entry(c)
                        .or_insert_with(|| majority(scoring, &voters, points))
                        .clone()
                })
                .collect()
        })
        .collect()
}

/// What a baseline predicts: labels, and for a model that gives them, the probabilities
/// the labels are cut from (the file holds the probabilities then).
struct Values<'a> {
    labels: &'a [Vec<Bits>],
    probabilities: Option<&'a [Vec<Vec<f32>>]>,
}

/// Inside where the probability is at least 0.5, as eval reads probabilities by default.
fn at_half(probabilities: &[Vec<Vec<f32>>]) -> Vec<Vec<Bits>> {
    probabilities
        .iter()
        .map(|fold| {
            fold.iter()
                .map(|user| {
                    let mut bits = Bits::new(user.len());
                    for (p, &v) in user.iter().enumerate() {
                        if f64::from(v) >= 0.5 {
                            bits.set(p);
                        }
                    }
                    bits
                })
                .collect()
        })
        .collect()
}

/// The label-book indices of the `k` training users nearest `tested` in σ; equal
/// distances in user id order, so the choice never depends on the fold's order.
fn nearest(
    sigma: &Sigma,
    tested: &UserId,
    train: &[UserId],
    book: &[usize],
    k: usize,
) -> Vec<usize> {
    let tested = tested.to_string();
    let mut by_distance: Vec<(f64, String, usize)> = train
        .iter()
        .zip(book)
        .map(|(u, &b)| {
            let id = u.to_string();
            (sigma_distance(sigma, &tested, &id), id, b)
        })
        .collect();
    by_distance.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    by_distance.into_iter().take(k).map(|(_, _, b)| b).collect()
}

/// Euclidean distance between two users' σ over the items both have; infinite when they
/// share none.
fn sigma_distance(sigma: &Sigma, a: &str, b: &str) -> f64 {
    let (Some(a), Some(b)) = (sigma.by_user.get(a), sigma.by_user.get(b)) else {
        return f64::INFINITY;
    };
    let both: Vec<f64> = a
        .iter()
        .zip(b)
        .filter_map(|(x, y)| Some((x.as_ref()? - y.as_ref()?).powi(2)))
        .collect();
    if both.is_empty() {
        f64::INFINITY
    } else {
        both.iter().sum::<f64>().sqrt()
    }
}

/// 1 where at least half of `voters` have label 1.
fn majority(scoring: &Scoring, voters: &[usize], points: usize) -> Bits {
    let mut votes = vec![0u32; points];
    for &v in voters {
        for p in scoring.book.truth[v].ones() {
            votes[p] += 1;
        }
    }
    let mut out = Bits::new(points);
    let n = voters.len() as u32;
    for (p, &count) in votes.iter().enumerate() {
        if n > 0 && 2 * count >= n {
            out.set(p);
        }
    }
    out
}

/// The metadata every predictions file carries: the release it was made for and how.
fn provenance(req: &BaselineRequest, id: &ReleaseIdentity) -> Vec<(String, String)> {
    let mut m: Vec<(String, String)> = id
        .metadata()
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
    m.push(("datagrace.baseline".into(), req.method.name().into()));
    if req.method == Method::ScoreKnn {
        m.push(("datagrace.baseline.k".into(), req.neighbours.to_string()));
    }
    if req.method == Method::Grace {
        m.push((
            "datagrace.baseline.epochs".into(),
            req.grace.epochs.to_string(),
        ));
        m.push(("datagrace.baseline.seed".into(), req.grace.seed.to_string()));
        m.push((
            "datagrace.baseline.points_per_user".into(),
            req.grace.points.to_string(),
        ));
    }
    m.push(("datagrace.scheme".into(), req.scheme.name().into()));
    m
}

fn predictions_schema(req: &BaselineRequest, id: &ReleaseIdentity) -> Schema {
    let f = |name: &str, ty: DataType, nullable: bool, description: &str| {
        parquet_out::field(name, ty, nullable, "", description)
    };
    let fields: Vec<Field> = vec![
        f(
            SEED,
            DataType::UInt32,
            true,
            "seed of the fold; null for unseeded schemes",
        ),
        f(
            FOLD,
            DataType::UInt32,
            false,
            "fold number within the scheme and seed",
        ),
        f(USER_ID, DataType::Utf8, false, "the test user"),
        f(GRID_ID, DataType::UInt32, false, "Θ_union mesh point id"),
        if req.method == Method::Grace {
            f(
                "probability",
                DataType::Float32,
                false,
                "predicted probability that the point is in the user's fROM",
            )
        } else {
            f(
                LABEL,
                DataType::UInt8,
                false,
                "predicted fROM membership, 0 or 1",
            )
        },
    ];
    let metadata: HashMap<String, String> = provenance(req, id).into_iter().collect();
    Schema::new(fields).with_metadata(metadata)
}

fn write_predictions_parquet(
    req: &BaselineRequest,
    id: &ReleaseIdentity,
    scoring: &Scoring,
    values: &Values,
) -> Result<u64, ResearchError> {
    let schema = Arc::new(predictions_schema(req, id));
    let mut pairs =
        (0..scoring.folds.len()).flat_map(|k| (0..scoring.test[k].len()).map(move |j| (k, j)));
    let mut rows = 0u64;
    write_parquet(req.out, schema.clone(), &[GRID_ID], || {
        let (k, j) = pairs.next()?;
        let fold = &scoring.folds[k];
        let n = scoring.union.len();
        let bits = &values.labels[k][j];
        rows += n as u64;
        let value: ArrayRef = match values.probabilities {
            Some(p) => Arc::new(Float32Array::from(p[k][j].clone())),
            None => Arc::new(UInt8Array::from_iter_values(
                (0..n).map(|p| u8::from(bits.get(p))),
            )),
        };
        let columns: Vec<ArrayRef> = vec![
            Arc::new(UInt32Array::from(vec![fold.seed; n])),
            Arc::new(UInt32Array::from(vec![fold.fold; n])),
            Arc::new(StringArray::from(vec![fold.test[j].to_string(); n])),
            Arc::new(UInt32Array::from(scoring.union.grid_ids.clone())),
            value,
        ];
        Some(RecordBatch::try_new(schema.clone(), columns))
    })?;
    Ok(rows)
}

fn write_csv(
    req: &BaselineRequest,
    id: &ReleaseIdentity,
    scoring: &Scoring,
    values: &Values,
) -> Result<u64, ResearchError> {
    let mut rows = 0u64;
    let column = if values.probabilities.is_some() {
        "probability"
    } else {
        LABEL
    };
    schema::output::write_atomically(req.out, |w| {
        w.write_all(csv_identity_line(id).as_bytes())?;
        writeln!(w, "seed,fold,user_id,grid_id,{column}")?;
        for (k, fold) in scoring.folds.iter().enumerate() {
            let seed = fold.seed.map_or(String::new(), |s| s.to_string());
            for (j, user) in fold.test.iter().enumerate() {
                let bits = &values.labels[k][j];
                for (p, grid_id) in scoring.union.grid_ids.iter().enumerate() {
                    let fold = fold.fold;
                    match values.probabilities {
                        Some(pr) => writeln!(w, "{seed},{fold},{user},{grid_id},{}", pr[k][j][p])?,
                        None => writeln!(
                            w,
                            "{seed},{fold},{user},{grid_id},{}",
                            u8::from(bits.get(p))
                        )?,
                    }
                }
                rows += scoring.union.len() as u64;
            }
        }
        Ok(())
    })?;
    Ok(rows)
}
