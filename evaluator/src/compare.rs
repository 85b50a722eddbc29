//! `datagrace compare`: two or more methods' predictions for one scheme of one release,
//! each scored as `eval` scores it (and refused where eval refuses it), then every pair
//! tested on its per-fold nMCC as the paper does: the paired t-test and the Wilcoxon
//! signed-rank test, two-sided ([`crate::stats`]).

use crate::eval::{evaluate, EvalRequest};
use crate::score::{mean_sd, EvalReport, EvalWarning};
use crate::stats::{paired_t, wilcoxon, TTest, Wilcoxon};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use release_reader::splits::Scheme;
use release_views::ResearchError;
use serde::Serialize;
use std::fmt;
use std::path::{Path, PathBuf};

pub struct CompareRequest<'a> {
    pub release: &'a Path,
    pub scheme: Scheme,
    pub seed: Option<u32>,
    /// One predictions file per method, at least two.
    pub predictions: &'a [PathBuf],
    pub threshold: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct MethodScore {
    pub predictions: String,
    /// nMCC per fold, in fold order.
    pub folds: Vec<f64>,
    pub mean: f64,
    pub sd: f64,
    /// Over the test users of every fold, where a fold has several.
    pub users: Option<Spread>,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Spread {
    pub n: usize,
    pub mean: f64,
    pub sd: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct PairTest {
    pub a: String,
    pub b: String,
    /// Folds paired.
    pub n: usize,
    pub t_test: TTest,
    pub wilcoxon: Wilcoxon,
}

#[derive(Debug, Clone, Serialize)]
pub struct CompareReport {
    pub release: String,
    pub scheme: &'static str,
    pub methods: Vec<MethodScore>,
    pub pairs: Vec<PairTest>,
    pub warnings: Vec<EvalWarning>,
}

pub fn compare(req: &CompareRequest) -> Result<CompareReport, ResearchError> {
    if req.predictions.len() < 2 {
        return Err(ResearchError::Usage(
            "compare needs two or more --predictions, one per method".into(),
        ));
    }
    let mut methods = Vec::new();
    let mut warnings = Vec::new();
    for path in req.predictions {
        refuse_other_scheme(path, req.scheme)?;
        let report = evaluate(&EvalRequest {
            release: req.release,
            scheme: req.scheme,
            seed: req.seed,
            folds: &[],
            predictions: path,
            threshold: req.threshold,
        })?;
        warnings.extend(report.warnings.iter().cloned());
        methods.push(method_score(path, &report));
    }
    let mut pairs = Vec::new();
    for (i, a) in methods.iter().enumerate() {
        for b in &methods[i + 1..] {
            pairs.push(PairTest {
                a: a.predictions.clone(),
                b: b.predictions.clone(),
                n: a.folds.len(),
                t_test: paired_t(&a.folds, &b.folds),
                wilcoxon: wilcoxon(&a.folds, &b.folds),
            });
        }
    }
    Ok(CompareReport {
        release: req.release.display().to_string(),
        scheme: req.scheme.name(),
        methods,
        pairs,
        warnings,
    })
}

/// Predictions that say which scheme they were made for (`datagrace.scheme`, as
/// `baseline` writes it) must name this one.
fn refuse_other_scheme(path: &Path, scheme: Scheme) -> Result<(), ResearchError> {
    let is_parquet = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("parquet"));
    if !is_parquet {
        return Ok(());
    }
    let file = std::fs::File::open(path).map_err(|e| ResearchError::io(path, e))?;
    let Ok(builder) = ParquetRecordBatchReaderBuilder::try_new(file) else {
        return Ok(()); // eval names what is wrong with the file
    };
    // The Arrow schema's metadata, as eval reads the release identity.
    let named = builder.schema().metadata().get("datagrace.scheme").cloned();
    match named {
        Some(other) if other != scheme.name() => Err(ResearchError::refused(
            path,
            format!(
                "these predictions are for scheme {other}, not {}; compare methods on the \
                 same scheme",
                scheme.name()
            ),
        )),
        _ => Ok(()),
    }
}

fn method_score(path: &Path, report: &EvalReport) -> MethodScore {
    let users: Vec<f64> = report
        .folds
        .iter()
        .flat_map(|f| f.users.iter().map(|u| u.nmcc))
        .collect();
    let several = report.folds.iter().any(|f| f.users.len() > 1);
    MethodScore {
        predictions: path.display().to_string(),
        folds: report.folds.iter().map(|f| f.nmcc).collect(),
        mean: report.mean,
        sd: report.sd,
        users: several.then(|| spread(&users)),
    }
}

fn spread(x: &[f64]) -> Spread {
    let (mean, sd) = mean_sd(x);
    Spread {
        n: x.len(),
        mean,
        sd,
    }
}

impl fmt::Display for CompareReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{} — scheme {}", self.release, self.scheme)?;
        for m in &self.methods {
            write!(
                f,
                "  {}: nMCC {:.4} ± {:.4} over {} folds",
                m.predictions,
                m.mean,
                m.sd,
                m.folds.len()
            )?;
            if let Some(u) = m.users {
                write!(f, "; {:.4} ± {:.4} over {} users", u.mean, u.sd, u.n)?;
            }
            writeln!(f)?;
        }
        for p in &self.pairs {
            writeln!(
                f,
                "  {} vs {} ({} folds): paired t {:.4}, df {}, p {:.3e}; Wilcoxon W {}, p {:.3e} ({})",
                p.a,
                p.b,
                p.n,
                p.t_test.t,
                p.t_test.df,
                p.t_test.p,
                p.wilcoxon.statistic,
                p.wilcoxon.p,
                p.wilcoxon.method
            )?;
        }
        for w in &self.warnings {
            writeln!(f, "  warning: {w}")?;
        }
        Ok(())
    }
}
