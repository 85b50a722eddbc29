//! `datagrace eval`: score predicted fROM labels the way the paper did — for every fold of
//! a scheme, the test users' predictions at every Θ_union point against the release's
//! labels, as the normalised Matthews correlation nMCC = (MCC + 1) / 2, per fold and per
//! user, with the mean and sample standard deviation over folds.

use crate::scan::checked_scan;
use crate::ToolsError;
use datasets::release::read::Release;
use datasets::splits::Scheme;
use polars::prelude::*;
use schema::Table;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// A binary confusion matrix.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Confusion {
    pub tp: u64,
    pub tn: u64,
    pub fp: u64,
    pub fn_: u64,
}

impl Confusion {
    pub fn add(&mut self, truth: bool, predicted: bool) {
        match (truth, predicted) {
            (true, true) => self.tp += 1,
            (false, false) => self.tn += 1,
            (false, true) => self.fp += 1,
            (true, false) => self.fn_ += 1,
        }
    }

    pub fn merge(self, other: Confusion) -> Confusion {
        Confusion {
            tp: self.tp + other.tp,
            tn: self.tn + other.tn,
            fp: self.fp + other.fp,
            fn_: self.fn_ + other.fn_,
        }
    }

    /// Matthews correlation; 0 when a row or column of the matrix is empty (as
    /// scikit-learn's `matthews_corrcoef`).
    pub fn mcc(&self) -> f64 {
        let [tp, tn, fp, fn_] = [self.tp, self.tn, self.fp, self.fn_].map(|v| v as f64);
        let margins = [tp + fp, tp + fn_, tn + fp, tn + fn_];
        if margins.contains(&0.0) {
            return 0.0;
        }
        (tp * tn - fp * fn_) / margins.iter().product::<f64>().sqrt()
    }

    pub fn nmcc(&self) -> f64 {
        (self.mcc() + 1.0) / 2.0
    }
}

/// Where the predictions come from and how to read them.
pub struct EvalRequest<'a> {
    pub release: &'a Path,
    pub scheme: Scheme,
    /// Only this seed of a seeded scheme; all seeds when `None`.
    pub seed: Option<u32>,
    /// CSV or Parquet: `user_id, grid_id` and `label` (0/1 or boolean) or `probability`;
    /// optional `seed` and `fold` columns when a user's predictions differ between folds.
    pub predictions: &'a Path,
    /// Probabilities at or above it are predicted inside.
    pub threshold: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct UserScore {
    pub user_id: String,
    pub points: u64,
    pub nmcc: f64,
    pub confusion: Confusion,
}

#[derive(Debug, Clone, Serialize)]
pub struct FoldScore {
    pub seed: Option<u32>,
    pub fold: u32,
    pub nmcc: f64,
    pub confusion: Confusion,
    pub users: Vec<UserScore>,
}

#[derive(Debug, Clone, Serialize)]
pub struct EvalReport {
    pub release: PathBuf,
    pub scheme: &'static str,
    pub folds: Vec<FoldScore>,
    /// Mean nMCC over folds.
    pub mean: f64,
    /// Sample standard deviation (n − 1) of the folds' nMCC; 0 for one fold.
    pub sd: f64,
}

pub fn mean_sd(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = values.iter().sum::<f64>() / n;
    if values.len() < 2 {
        return (mean, 0.0);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

pub fn evaluate(req: &EvalRequest) -> Result<EvalReport, ToolsError> {
    // Without a seed a seeded scheme is scored over all its seeds.
    if let Some(problem) = req.seed.and_then(|_| req.scheme.seed_problem(req.seed)) {
        return Err(ToolsError::Usage(problem));
    }
    let release = Release::open(req.release)?;
    let splits = checked_scan(&release, Table::Splits)?;
    let labels = checked_scan(&release, Table::Labels)?;
    let mut test = splits.filter(
        col("scheme")
            .eq(lit(req.scheme.name()))
            .and(col("role").eq(lit("test"))),
    );
    if let Some(seed) = req.seed {
        test = test.filter(col("seed").eq(lit(seed)));
    }
    let truth = test
        .select([col("seed"), col("fold"), col("user_id")])
        .join(
            labels,
            [col("user_id")],
            [col("user_id")],
            JoinArgs::new(JoinType::Inner),
        );
    let predictions = read_predictions(req)?;
    let per_fold = predictions.schema_has_fold;
    let keys: Vec<Expr> = if per_fold {
        ["seed", "fold", "user_id", "grid_id"].map(col).to_vec()
    } else {
        ["user_id", "grid_id"].map(col).to_vec()
    };
    let joined = truth.join(
        predictions.frame,
        keys.clone(),
        keys,
        JoinArgs::new(JoinType::Left),
    );
    let count = |e: Expr| e.cast(DataType::UInt64).sum();
    let (label, predicted) = (col("label"), col("predicted"));
    let table = joined
        .group_by([col("seed"), col("fold"), col("user_id")])
        .agg([
            count(predicted.clone().is_null()).alias("missing"),
            count(label.clone().and(predicted.clone())).alias("tp"),
            count(label.clone().not().and(predicted.clone().not())).alias("tn"),
            count(label.clone().not().and(predicted.clone())).alias("fp"),
            count(label.and(predicted.not())).alias("fn"),
        ])
        .sort(["seed", "fold", "user_id"], SortMultipleOptions::default())
        .collect()
        .map_err(ToolsError::query(req.predictions))?;
    report(req, table)
}

struct Predictions {
    frame: LazyFrame,
    schema_has_fold: bool,
}

fn read_predictions(req: &EvalRequest) -> Result<Predictions, ToolsError> {
    let path = req.predictions;
    let text = path.to_string_lossy().into_owned();
    let scan = match path.extension().and_then(|e| e.to_str()) {
        Some("parquet") => LazyFrame::scan_parquet(PlRefPath::new(&text), Default::default()),
        Some("csv") => LazyCsvReader::new(PlRefPath::new(&text))
            .with_has_header(true)
            .finish(),
        _ => {
            return Err(ToolsError::refused(
                path,
                "predictions must be a .csv or .parquet file",
            ))
        }
    }
    .map_err(ToolsError::query(path))?;
    let mut lf = scan;
    let schema = lf.collect_schema().map_err(ToolsError::query(path))?;
    let has = |c: &str| schema.get(c).is_some();
    for required in ["user_id", "grid_id"] {
        if !has(required) {
            return Err(ToolsError::refused(path, format!("no `{required}` column")));
        }
    }
    let predicted = if has("label") {
        col("label").cast(DataType::Boolean)
    } else if has("probability") {
        col("probability")
            .cast(DataType::Float64)
            .gt_eq(lit(req.threshold))
    } else {
        return Err(ToolsError::refused(
            path,
            "needs a `label` (0/1) or a `probability` column",
        ));
    };
    let per_fold = has("fold");
    let mut columns = vec![
        col("user_id").cast(DataType::String),
        col("grid_id").cast(DataType::UInt32),
        predicted.alias("predicted"),
    ];
    if per_fold {
        columns.push(col("fold").cast(DataType::UInt32));
        columns.push(if has("seed") {
            col("seed").cast(DataType::UInt32)
        } else {
            lit(NULL).cast(DataType::UInt32).alias("seed")
        });
    }
    Ok(Predictions {
        frame: lf.select(columns),
        schema_has_fold: per_fold,
    })
}

fn report(req: &EvalRequest, table: DataFrame) -> Result<EvalReport, ToolsError> {
    let path = req.predictions;
    let err = ToolsError::query(path);
    let u64s = |name: &str| -> Result<Vec<u64>, ToolsError> {
        let c = table.column(name).map_err(&err)?;
        let c = c.u64().map_err(&err)?;
        Ok(c.iter().map(|v| v.unwrap_or(0)).collect())
    };
    let seeds: Vec<Option<u32>> = table
        .column("seed")
        .and_then(|c| c.u32().cloned())
        .map_err(&err)?
        .iter()
        .collect();
    let folds: Vec<u32> = table
        .column("fold")
        .and_then(|c| c.u32().cloned())
        .map_err(&err)?
        .iter()
        .map(|v| v.unwrap_or(0))
        .collect();
    let users: Vec<String> = table
        .column("user_id")
        .and_then(|c| c.str().cloned())
        .map_err(&err)?
        .iter()
        .map(|v| v.unwrap_or_default().to_string())
        .collect();
    let (missing, tp, tn, fp, fn_) = (
        u64s("missing")?,
        u64s("tp")?,
        u64s("tn")?,
        u64s("fp")?,
        u64s("fn")?,
    );
    if users.is_empty() {
        return Err(ToolsError::refused(
            req.release,
            format!("{} has no test users to evaluate", req.scheme.name()),
        ));
    }
    if let Some(k) = missing.iter().position(|&m| m > 0) {
        return Err(ToolsError::refused(
            path,
            format!(
                "no prediction for {} Θ_union points of test user {} (fold {}); every \
                 point of every test user needs one",
                missing[k], users[k], folds[k]
            ),
        ));
    }
    let mut out: Vec<FoldScore> = Vec::new();
    for k in 0..users.len() {
        let confusion = Confusion {
            tp: tp[k],
            tn: tn[k],
            fp: fp[k],
            fn_: fn_[k],
        };
        let user = UserScore {
            user_id: users[k].clone(),
            points: tp[k] + tn[k] + fp[k] + fn_[k],
            nmcc: confusion.nmcc(),
            confusion,
        };
        match out.last_mut() {
            Some(f) if f.seed == seeds[k] && f.fold == folds[k] => {
                f.confusion = f.confusion.merge(confusion);
                f.users.push(user);
            }
            _ => out.push(FoldScore {
                seed: seeds[k],
                fold: folds[k],
                nmcc: 0.0,
                confusion,
                users: vec![user],
            }),
        }
    }
    for f in &mut out {
        f.nmcc = f.confusion.nmcc();
    }
    let (mean, sd) = mean_sd(&out.iter().map(|f| f.nmcc).collect::<Vec<_>>());
    Ok(EvalReport {
        release: req.release.to_path_buf(),
        scheme: req.scheme.name(),
        folds: out,
        mean,
        sd,
    })
}

impl std::fmt::Display for EvalReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "{} — {}", self.release.display(), self.scheme)?;
        writeln!(f, "| seed | fold | test users | points | nMCC |")?;
        writeln!(f, "|---|---|---|---|---|")?;
        for fold in &self.folds {
            let points: u64 = fold.users.iter().map(|u| u.points).sum();
            let seed = fold.seed.map_or("-".to_string(), |s| s.to_string());
            let users: Vec<&str> = fold.users.iter().map(|u| u.user_id.as_str()).collect();
            writeln!(
                f,
                "| {seed} | {} | {} | {points} | {:.4} |",
                fold.fold,
                users.join(" "),
                fold.nmcc
            )?;
        }
        write!(
            f,
            "nMCC over {} folds: {:.4} ± {:.4} (mean ± sd)",
            self.folds.len(),
            self.mean,
            self.sd
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn confusion(truth: &[u8], predicted: &[u8]) -> Confusion {
        let mut c = Confusion::default();
        for (t, p) in truth.iter().zip(predicted) {
            c.add(*t == 1, *p == 1);
        }
        c
    }

    // Expected values: sklearn.metrics.matthews_corrcoef(truth, predicted), scikit-learn 1.9.
    #[test]
    fn mcc_matches_scikit_learn_on_fixed_vectors() {
        let truth = [1, 1, 1, 0, 0, 0, 1, 0, 1, 1];
        let predicted = [1, 0, 1, 0, 1, 0, 1, 0, 0, 1];
        let c = confusion(&truth, &predicted);
        assert!(
            (c.mcc() - 0.408_248_290_463_863).abs() < 1e-12,
            "{}",
            c.mcc()
        );
        assert!((c.nmcc() - 0.704_124_145_231_931_5).abs() < 1e-12);
        let c = confusion(&[1, 1, 0, 0, 1, 0], &[0, 0, 1, 1, 0, 1]);
        assert!((c.mcc() + 1.0).abs() < 1e-12);
        assert_eq!(c.nmcc(), 0.0);
    }

    #[test]
    fn one_class_predictions_score_mcc_zero() {
        let c = confusion(&[1, 0, 1, 1, 0], &[1, 1, 1, 1, 1]);
        assert_eq!(c.mcc(), 0.0);
        assert_eq!(c.nmcc(), 0.5);
        let c = confusion(&[1, 1, 1], &[1, 1, 1]);
        assert_eq!(c.mcc(), 0.0, "a single class in truth and prediction");
    }

    #[test]
    fn mean_and_sample_sd_over_folds() {
        let (m, sd) = mean_sd(&[0.5, 0.7, 0.9]);
        assert!((m - 0.7).abs() < 1e-15);
        assert!((sd - 0.2).abs() < 1e-15);
        assert_eq!(mean_sd(&[0.8]), (0.8, 0.0));
    }
}
