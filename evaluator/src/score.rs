//! Scores of predicted fROM labels the way the paper did: for every fold of a scheme, the
//! test users' predictions at every Θ_union point against the release's labels, as the
//! normalised Matthews correlation nMCC = (MCC + 1) / 2, per fold and per user, with the
//! mean and sample standard deviation over folds.

use release_reader::read::Release;
use release_reader::splits::Scheme;
use release_views::folds::{scheme_folds, Fold};
use release_views::labels::{Bits, LabelBook, Union};
use release_views::ResearchError;
use schema::UserId;
use serde::Serialize;
use std::collections::BTreeSet;
use std::path::PathBuf;

/// A binary confusion matrix.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Confusion {
    pub tp: u64,
    pub tn: u64,
    pub fp: u64,
    #[serde(rename = "fn")]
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

impl Confusion {
    /// The confusion of `predicted` against `truth`, from popcounts.
    pub fn of(truth: &Bits, predicted: &Bits) -> Confusion {
        let n = truth.len() as u64;
        let (t, p, tp) = (truth.count(), predicted.count(), truth.count_and(predicted));
        Confusion {
            tp,
            fp: p - tp,
            fn_: t - tp,
            tn: n - t - p + tp,
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct UserScore {
    pub user_id: UserId,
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

/// What the scorer noticed but did not refuse. Serialized as its message, as `--json`
/// has always carried warnings.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum EvalWarning {
    /// The predictions name no release (no `datagrace.*` metadata): they may be another
    /// release's.
    Unidentified { file: PathBuf, release: String },
    /// Rows for users or folds not scored here.
    RowsNotScored(u64),
}

impl std::fmt::Display for EvalWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EvalWarning::Unidentified { file, release } => write!(
                f,
                "{} names no release (datagrace.* metadata); check that it was predicted for {release}",
                file.display()
            ),
            EvalWarning::RowsNotScored(rows) => write!(
                f,
                "{rows} rows are for users or folds not scored here and were not used"
            ),
        }
    }
}

impl Serialize for EvalWarning {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct EvalReport {
    pub release: PathBuf,
    pub scheme: &'static str,
    /// What the scorer noticed but did not refuse.
    pub warnings: Vec<EvalWarning>,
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

/// What scoring a scheme needs from a release: its folds (those asked for), Θ_union, and
/// every user's labels; each fold's users resolved to their place in the label book.
pub struct Scoring {
    pub folds: Vec<Fold>,
    /// Label-book index of each fold's test users, then of its train users.
    pub test: Vec<Vec<usize>>,
    pub train: Vec<Vec<usize>>,
    pub union: Union,
    pub book: LabelBook,
}

impl Scoring {
    /// The folds of `scheme` (one seed, or all), only `only` (fold numbers) when not empty.
    pub fn load(
        release: &Release,
        scheme: Scheme,
        seed: Option<u32>,
        only: &[u32],
    ) -> Result<Scoring, ResearchError> {
        let all = scheme_folds(release, scheme, seed)?;
        if all.is_empty() {
            return Err(ResearchError::refused(
                &release.dir,
                format!("the release has no folds of {}", scheme.name()),
            ));
        }
        if let Some(k) = only.iter().find(|k| !all.iter().any(|f| f.fold == **k)) {
            let numbers: BTreeSet<u32> = all.iter().map(|f| f.fold).collect();
            return Err(ResearchError::Usage(format!(
                "{} has no fold {k} (folds {}–{})",
                scheme.name(),
                numbers.first().unwrap_or(&0),
                numbers.last().unwrap_or(&0)
            )));
        }
        let folds: Vec<Fold> = all
            .into_iter()
            .filter(|f| only.is_empty() || only.contains(&f.fold))
            .collect();
        let union = Union::read(release)?;
        let book = LabelBook::read(release, &union)?;
        let resolve = |users: &[UserId]| -> Result<Vec<usize>, ResearchError> {
            users
                .iter()
                .map(|u| {
                    book.user(&u.to_string()).ok_or_else(|| {
                        ResearchError::refused(
                            &release.dir,
                            format!("splits name user {u} but labels has none"),
                        )
                    })
                })
                .collect()
        };
        let test = folds
            .iter()
            .map(|f| resolve(&f.test))
            .collect::<Result<_, _>>()?;
        let train = folds
            .iter()
            .map(|f| resolve(&f.train))
            .collect::<Result<_, _>>()?;
        Ok(Scoring {
            folds,
            test,
            train,
            union,
            book,
        })
    }

    /// Scores every fold: `predicted(k, j)` gives the predictions for the `j`-th test user
    /// of fold `k`.
    pub fn score<'a>(
        &self,
        release: PathBuf,
        scheme: &'static str,
        predicted: impl Fn(usize, usize) -> &'a Bits,
        warnings: Vec<EvalWarning>,
    ) -> EvalReport {
        let scored: Vec<FoldScore> = self
            .folds
            .iter()
            .enumerate()
            .map(|(k, fold)| {
                let users: Vec<UserScore> = self.test[k]
                    .iter()
                    .enumerate()
                    .map(|(j, &u)| {
                        let truth = &self.book.truth[u];
                        let confusion = Confusion::of(truth, predicted(k, j));
                        UserScore {
                            user_id: fold.test[j].clone(),
                            points: truth.len() as u64,
                            nmcc: confusion.nmcc(),
                            confusion,
                        }
                    })
                    .collect();
                let confusion = users
                    .iter()
                    .fold(Confusion::default(), |c, u| c.merge(u.confusion));
                FoldScore {
                    seed: fold.seed,
                    fold: fold.fold,
                    nmcc: confusion.nmcc(),
                    confusion,
                    users,
                }
            })
            .collect();
        let (mean, sd) = mean_sd(&scored.iter().map(|f| f.nmcc).collect::<Vec<_>>());
        EvalReport {
            release,
            scheme,
            warnings,
            folds: scored,
            mean,
            sd,
        }
    }
}

impl std::fmt::Display for EvalReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "{} — {}", self.release.display(), self.scheme)?;
        for w in &self.warnings {
            writeln!(f, "warning: {w}")?;
        }
        writeln!(f, "| seed | fold | test users | points | nMCC |")?;
        writeln!(f, "|---|---|---|---|---|")?;
        for fold in &self.folds {
            let points: u64 = fold.users.iter().map(|u| u.points).sum();
            let seed = fold.seed.map_or("-".to_string(), |s| s.to_string());
            let users: Vec<String> = fold.users.iter().map(|u| u.user_id.to_string()).collect();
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
    fn the_confusion_from_bitsets_is_the_one_counted_point_by_point() {
        let truth = [1, 1, 1, 0, 0, 0, 1, 0, 1, 1];
        let predicted = [1, 0, 1, 0, 1, 0, 1, 0, 0, 1];
        let bits = |v: &[u8]| {
            let mut b = Bits::new(v.len());
            v.iter()
                .enumerate()
                .filter(|(_, x)| **x == 1)
                .for_each(|(i, _)| b.set(i));
            b
        };
        let counted = confusion(&truth, &predicted);
        assert_eq!(Confusion::of(&bits(&truth), &bits(&predicted)), counted);
        assert_eq!(
            serde_json::to_value(counted).unwrap(),
            serde_json::json!({"tp": 4, "tn": 3, "fp": 1, "fn": 2})
        );
    }

    #[test]
    fn mean_and_sample_sd_over_folds() {
        let (m, sd) = mean_sd(&[0.5, 0.7, 0.9]);
        assert!((m - 0.7).abs() < 1e-15);
        assert!((sd - 0.2).abs() < 1e-15);
        assert_eq!(mean_sd(&[0.8]), (0.8, 0.0));
    }
}
