//! The content half of `datagrace diff`: rows added, removed and changed per table,
//! matched on each table's key (`schema::tables::key`); label flips per user; and the
//! drift of the angle statistics, Θ_union and kappa between two releases.

use crate::labels::{LabelBook, Union};
use crate::scan::checked_scan;
use crate::ToolsError;
use datasets::release::read::Release;
use polars::prelude::*;
use schema::Table;
use serde::Serialize;
use std::fmt;

#[derive(Debug, Clone, Serialize)]
pub struct ContentDiff {
    pub tables: Vec<RowChanges>,
    /// Per user in both releases: points of Θ_union whose label differs. Empty when the
    /// grids differ (grid ids then name other joint angles).
    pub label_flips: Vec<LabelFlips>,
    pub grid_comparable: bool,
    pub drift: Vec<Drift>,
}

#[derive(Debug, Clone, Serialize)]
pub struct RowChanges {
    pub table: String,
    pub added: u64,
    pub removed: u64,
    pub changed: u64,
    /// The keys of the first rows added, removed or changed (up to ten), as
    /// `column=value` pairs: which scores, which users.
    pub examples: Vec<String>,
}

/// How many changed keys a diff names per table.
const EXAMPLES: u32 = 10;

#[derive(Debug, Clone, Serialize)]
pub struct LabelFlips {
    pub user_id: String,
    pub points: u64,
    pub flips: u64,
}

/// A statistic in the old and the new release.
#[derive(Debug, Clone, Serialize)]
pub struct Drift {
    pub statistic: String,
    pub old: Option<f64>,
    pub new: Option<f64>,
}

fn first_u64(df: &DataFrame, name: &str) -> PolarsResult<u64> {
    let c = df.column(name)?.cast(&DataType::UInt64)?;
    Ok(c.u64()?.get(0).unwrap_or(0))
}

fn first_f64(df: &DataFrame, name: &str) -> PolarsResult<Option<f64>> {
    let c = df.column(name)?.cast(&DataType::Float64)?;
    Ok(c.f64()?.get(0))
}

/// Compares the tables both releases have with the same schema.
pub fn compare(old: &Release, new: &Release) -> Result<ContentDiff, ToolsError> {
    let mut tables = Vec::new();
    for table in Table::ALL {
        let file = table.file_name();
        let entry = |r: &Release| r.manifest.files.iter().find(|f| f.path == file).cloned();
        let (Some(a), Some(b)) = (entry(old), entry(new)) else {
            continue;
        };
        if a.schema_fingerprint != b.schema_fingerprint || table == Table::Labels {
            continue;
        }
        let changes = if a.sha256 == b.sha256 {
            RowChanges {
                table: table.to_string(),
                added: 0,
                removed: 0,
                changed: 0,
                examples: vec![],
            }
        } else {
            row_changes(old, new, table)?
        };
        tables.push(changes);
    }
    let grid_comparable = same_file(old, new, Table::Grid);
    let label_flips = if grid_comparable {
        label_flips(old, new)?
    } else {
        vec![]
    };
    Ok(ContentDiff {
        tables,
        label_flips,
        grid_comparable,
        drift: drift(old, new)?,
    })
}

fn same_file(old: &Release, new: &Release, table: Table) -> bool {
    let file = table.file_name();
    let sha = |r: &Release| {
        r.manifest
            .files
            .iter()
            .find(|f| f.path == file)
            .map(|f| f.sha256.clone())
    };
    sha(old).is_some() && sha(old) == sha(new)
}

fn full_join(old: LazyFrame, new: LazyFrame, keys: &[&str]) -> LazyFrame {
    let on: Vec<Expr> = keys.iter().map(|k| col(*k)).collect();
    old.with_column(lit(true).alias("__old")).join(
        new.with_column(lit(true).alias("__new")),
        on.clone(),
        on,
        JoinArgs {
            suffix: Some("_new".into()),
            nulls_equal: true,
            coalesce: JoinCoalesce::CoalesceColumns,
            ..JoinArgs::new(JoinType::Full)
        },
    )
}

fn row_changes(old: &Release, new: &Release, table: Table) -> Result<RowChanges, ToolsError> {
    let keys = table.key();
    let a = checked_scan(old, table)?;
    let mut b = checked_scan(new, table)?;
    let columns = b.collect_schema().map_err(ToolsError::query(&new.dir))?;
    let values: Vec<String> = columns
        .iter_names()
        .map(|n| n.to_string())
        .filter(|n| !keys.contains(&n.as_str()))
        .collect();
    let both = col("__old").is_not_null().and(col("__new").is_not_null());
    let differs = values
        .iter()
        .map(|v| col(v.as_str()).neq_missing(col(format!("{v}_new"))))
        .reduce(|x, y| x.or(y))
        .unwrap_or(lit(false));
    let joined = full_join(a, b, keys);
    let status = when(col("__old").is_null())
        .then(lit("added"))
        .when(col("__new").is_null())
        .then(lit("removed"))
        .otherwise(lit("changed"));
    let touched = col("__old")
        .is_null()
        .or(col("__new").is_null())
        .or(both.clone().and(differs.clone()));
    let mut examples_columns: Vec<Expr> = keys.iter().map(|k| col(*k)).collect();
    examples_columns.push(status.alias("__status"));
    let sample = joined
        .clone()
        .filter(touched)
        .select(examples_columns)
        .limit(EXAMPLES)
        .collect()
        .map_err(ToolsError::query(&new.dir))?;
    let examples = describe_keys(&sample, keys).map_err(ToolsError::query(&new.dir))?;
    let counts = joined
        .select([
            col("__old")
                .is_null()
                .cast(DataType::UInt64)
                .sum()
                .alias("added"),
            col("__new")
                .is_null()
                .cast(DataType::UInt64)
                .sum()
                .alias("removed"),
            both.and(differs)
                .cast(DataType::UInt64)
                .sum()
                .alias("changed"),
        ])
        .collect()
        .map_err(ToolsError::query(&new.dir))?;
    let get = |n: &str| first_u64(&counts, n).map_err(ToolsError::query(&new.dir));
    Ok(RowChanges {
        table: table.to_string(),
        added: get("added")?,
        removed: get("removed")?,
        changed: get("changed")?,
        examples,
    })
}

/// `status: key=value, …` for every row of `sample`.
fn describe_keys(sample: &DataFrame, keys: &[&str]) -> PolarsResult<Vec<String>> {
    let status = sample.column("__status")?.str()?.clone();
    let columns: Vec<Column> = keys
        .iter()
        .map(|k| sample.column(k).and_then(|c| c.cast(&DataType::String)))
        .collect::<PolarsResult<_>>()?;
    let mut out = Vec::new();
    for row in 0..sample.height() {
        let pairs: Vec<String> = keys
            .iter()
            .zip(&columns)
            .map(|(k, c)| {
                let v = c.str().ok().and_then(|s| s.get(row)).unwrap_or("null");
                format!("{k}={v}")
            })
            .collect();
        out.push(format!(
            "{} {}",
            status.get(row).unwrap_or_default(),
            pairs.join(", ")
        ));
    }
    Ok(out)
}

/// Label flips per user in both releases, from the releases' label bitsets; only called
/// when both have the same grid, so Θ_union positions name the same points.
fn label_flips(old: &Release, new: &Release) -> Result<Vec<LabelFlips>, ToolsError> {
    let union = Union::read(old)?;
    let (a, b) = (LabelBook::read(old, &union)?, LabelBook::read(new, &union)?);
    let mut flips: Vec<LabelFlips> = a
        .users
        .iter()
        .enumerate()
        .filter_map(|(i, user)| {
            let j = b.user(user)?;
            let (x, y) = (&a.truth[i], &b.truth[j]);
            Some(LabelFlips {
                user_id: user.clone(),
                points: x.len() as u64,
                flips: x.count() + y.count() - 2 * x.count_and(y),
            })
        })
        .collect();
    flips.sort_by(|p, q| p.user_id.cmp(&q.user_id));
    Ok(flips)
}

/// Mean and standard deviation of every angle over usable frames, Θ_union size, kappa.
fn statistics(r: &Release) -> Result<Vec<(String, Option<f64>)>, ToolsError> {
    let mut frames = checked_scan(r, Table::Frames)?;
    let names = frames.collect_schema().map_err(ToolsError::query(&r.dir))?;
    let angles: Vec<String> = names
        .iter_names()
        .map(|n| n.to_string())
        .filter(|n| n.ends_with("_deg"))
        .collect();
    let mut exprs = Vec::new();
    for a in &angles {
        exprs.push(col(a.as_str()).mean().alias(format!("mean {a}")));
        exprs.push(col(a.as_str()).std(1).alias(format!("sd {a}")));
    }
    let df = frames
        .filter(col("usable"))
        .select(exprs)
        .collect()
        .map_err(ToolsError::query(&r.dir))?;
    let mut out = Vec::new();
    for name in df.get_column_names() {
        out.push((
            name.to_string(),
            first_f64(&df, name).map_err(ToolsError::query(&r.dir))?,
        ));
    }
    let union = checked_scan(r, Table::Grid)?
        .select([col("in_union").cast(DataType::UInt64).sum().alias("u")])
        .collect()
        .map_err(ToolsError::query(&r.dir))?;
    out.push((
        "Θ_union points".into(),
        first_f64(&union, "u").map_err(ToolsError::query(&r.dir))?,
    ));
    let kappa = checked_scan(r, Table::Agreement)?
        .filter(col("scope").eq(lit("overall")))
        .select([col("kappa")])
        .collect()
        .map_err(ToolsError::query(&r.dir))?;
    out.push((
        "kappa, all items".into(),
        first_f64(&kappa, "kappa").map_err(ToolsError::query(&r.dir))?,
    ));
    Ok(out)
}

fn drift(old: &Release, new: &Release) -> Result<Vec<Drift>, ToolsError> {
    let (a, b) = (statistics(old)?, statistics(new)?);
    let mut out: Vec<Drift> = a
        .iter()
        .map(|(name, v)| Drift {
            statistic: name.clone(),
            old: *v,
            new: b.iter().find(|(n, _)| n == name).and_then(|(_, v)| *v),
        })
        .collect();
    out.extend(
        b.iter()
            .filter(|(n, _)| !a.iter().any(|(m, _)| m == n))
            .map(|(name, v)| Drift {
                statistic: name.clone(),
                old: None,
                new: *v,
            }),
    );
    Ok(out)
}

impl fmt::Display for ContentDiff {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "| table | added | removed | changed |")?;
        writeln!(f, "|---|---|---|---|")?;
        for t in &self.tables {
            writeln!(
                f,
                "| {} | {} | {} | {} |",
                t.table, t.added, t.removed, t.changed
            )?;
        }
        for t in self.tables.iter().filter(|t| !t.examples.is_empty()) {
            writeln!(f, "{}: {}", t.table, t.examples.join("; "))?;
        }
        if self.grid_comparable {
            let flipped: Vec<String> = self
                .label_flips
                .iter()
                .filter(|l| l.flips > 0)
                .map(|l| format!("{} {}/{}", l.user_id, l.flips, l.points))
                .collect();
            if flipped.is_empty() {
                writeln!(f, "label flips: none")?;
            } else {
                writeln!(f, "label flips: {}", flipped.join(", "))?;
            }
        } else {
            writeln!(f, "label flips: not comparable, the Θ_bound grid differs")?;
        }
        writeln!(f, "| statistic | old | new |")?;
        writeln!(f, "|---|---|---|")?;
        let show = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.4}"));
        for d in &self.drift {
            writeln!(f, "| {} | {} | {} |", d.statistic, show(d.old), show(d.new))?;
        }
        Ok(())
    }
}
