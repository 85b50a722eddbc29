//! `datagrace info`: what a release holds, at a glance — version, tables with rows and
//! sizes, users by condition, frames, QC and kappa headlines, Θ_union, split schemes.

use crate::scan::{checked_scan, headline_agreement};
use crate::ToolsError;
use datasets::release::read::Release;
use polars::prelude::*;
use schema::Table;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

#[derive(Debug, Clone, Serialize)]
pub struct ReleaseInfo {
    pub dataset_id: String,
    pub version: String,
    pub tool_version: String,
    pub tables: Vec<TableInfo>,
    pub bytes: u64,
    pub users: u64,
    pub users_by_condition: BTreeMap<String, u64>,
    pub participants: u64,
    pub frames: u64,
    pub usable_frames: u64,
    /// QC findings by severity.
    pub qc: BTreeMap<String, u64>,
    pub kappa: Vec<KappaHeadline>,
    pub mesh_points: u64,
    pub union_points: u64,
    /// Folds per split scheme (seeds × folds for seeded schemes).
    pub splits: BTreeMap<String, u64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct TableInfo {
    pub table: String,
    pub rows: u64,
    pub bytes: u64,
}

#[derive(Debug, Clone, Serialize)]
pub struct KappaHeadline {
    pub scope: String,
    pub kappa: Option<f64>,
    pub band: Option<String>,
    pub n: u64,
}

/// Rows of a two-column (text key, count) result as a map.
fn counts(df: &DataFrame, key: &str, value: &str) -> PolarsResult<BTreeMap<String, u64>> {
    let keys = df.column(key)?.str()?.clone();
    let values = df.column(value)?.cast(&DataType::UInt64)?;
    let values = values.u64()?.clone();
    Ok(keys
        .iter()
        .zip(values.iter())
        .filter_map(|(k, v)| Some((k?.to_string(), v?)))
        .collect())
}

fn scalar(df: &DataFrame, name: &str) -> PolarsResult<u64> {
    let c = df.column(name)?.cast(&DataType::UInt64)?;
    Ok(c.u64()?.get(0).unwrap_or(0))
}

pub fn release_info(dir: &Path) -> Result<ReleaseInfo, ToolsError> {
    let release = Release::open(dir)?;
    let m = &release.manifest;
    let err = ToolsError::query(dir);
    let takes = checked_scan(&release, Table::Takes)?
        .collect()
        .map_err(&err)?;
    let by_condition = takes
        .clone()
        .lazy()
        .group_by([col("condition_id")])
        .agg([len().alias("n")])
        .collect()
        .map_err(&err)?;
    let totals = takes
        .clone()
        .lazy()
        .select([
            len().alias("users"),
            col("participant_id").n_unique().alias("participants"),
            col("frames").sum().alias("frames"),
            col("usable_frames").sum().alias("usable"),
        ])
        .collect()
        .map_err(&err)?;
    let qc = checked_scan(&release, Table::MarkerQc)?
        .group_by([col("severity")])
        .agg([len().alias("n")])
        .collect()
        .map_err(&err)?;
    let grid = checked_scan(&release, Table::Grid)?
        .select([
            len().alias("points"),
            col("in_union").cast(DataType::UInt64).sum().alias("union"),
        ])
        .collect()
        .map_err(&err)?;
    let splits = checked_scan(&release, Table::Splits)?
        .select([col("scheme"), col("seed"), col("fold")])
        .unique(None, UniqueKeepStrategy::First)
        .group_by([col("scheme")])
        .agg([len().alias("folds")])
        .collect()
        .map_err(&err)?;
    Ok(ReleaseInfo {
        dataset_id: m.dataset_id.clone(),
        version: m.version.clone(),
        tool_version: m.tool_version.clone(),
        tables: m
            .files
            .iter()
            .filter_map(|f| {
                Some(TableInfo {
                    table: f.path.strip_suffix(".parquet")?.to_string(),
                    rows: f.rows?,
                    bytes: f.bytes,
                })
            })
            .collect(),
        bytes: m.files.iter().map(|f| f.bytes).sum(),
        users: scalar(&totals, "users").map_err(&err)?,
        users_by_condition: counts(&by_condition, "condition_id", "n").map_err(&err)?,
        participants: scalar(&totals, "participants").map_err(&err)?,
        frames: scalar(&totals, "frames").map_err(&err)?,
        usable_frames: scalar(&totals, "usable").map_err(&err)?,
        qc: counts(&qc, "severity", "n").map_err(&err)?,
        kappa: kappa_headlines(&release)?,
        mesh_points: scalar(&grid, "points").map_err(&err)?,
        union_points: scalar(&grid, "union").map_err(&err)?,
        splits: counts(&splits, "scheme", "folds").map_err(&err)?,
    })
}

fn kappa_headlines(release: &Release) -> Result<Vec<KappaHeadline>, ToolsError> {
    let err = ToolsError::query(&release.dir);
    let df = headline_agreement(release)?;
    let get = |name: &str| df.column(name).cloned().map_err(&err);
    let (scope, id, kappa, band, n) = (
        get("scope")?,
        get("id")?,
        get("kappa")?,
        get("band")?,
        get("n")?,
    );
    let (scope, id, band) = (
        scope.str().map_err(&err)?.clone(),
        id.str().map_err(&err)?.clone(),
        band.str().map_err(&err)?.clone(),
    );
    let (kappa, n) = (
        kappa.f64().map_err(&err)?.clone(),
        n.u64().map_err(&err)?.clone(),
    );
    Ok((0..df.height())
        .map(|k| KappaHeadline {
            scope: match (scope.get(k), id.get(k)) {
                (Some("overall"), _) => "all items".to_string(),
                (_, Some(i)) => i.to_string(),
                _ => String::new(),
            },
            kappa: kappa.get(k),
            band: band.get(k).map(str::to_string),
            n: n.get(k).unwrap_or(0),
        })
        .collect())
}

impl fmt::Display for ReleaseInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{} {} (datagrace {}), {:.1} MB",
            self.dataset_id,
            self.version,
            self.tool_version,
            self.bytes as f64 / 1e6
        )?;
        let by: Vec<String> = self
            .users_by_condition
            .iter()
            .map(|(c, n)| format!("{c} {n}"))
            .collect();
        writeln!(
            f,
            "users: {} from {} participants ({}); frames {}, {} usable",
            self.users,
            self.participants,
            by.join(", "),
            self.frames,
            self.usable_frames
        )?;
        let qc: Vec<String> = self.qc.iter().map(|(s, n)| format!("{n} {s}s")).collect();
        writeln!(
            f,
            "marker QC: {}",
            if qc.is_empty() {
                "no findings".into()
            } else {
                qc.join(", ")
            }
        )?;
        for k in &self.kappa {
            writeln!(
                f,
                "kappa {}: {} ({}), n {}",
                k.scope,
                k.kappa.map_or("undefined".into(), |v| format!("{v:.3}")),
                k.band.as_deref().unwrap_or("-"),
                k.n
            )?;
        }
        writeln!(
            f,
            "Θ_union: {} of {} mesh points",
            self.union_points, self.mesh_points
        )?;
        let splits: Vec<String> = self
            .splits
            .iter()
            .map(|(s, n)| format!("{s} {n}"))
            .collect();
        writeln!(f, "split folds: {}", splits.join(", "))?;
        writeln!(f, "| table | rows | MB |")?;
        writeln!(f, "|---|---|---|")?;
        for t in &self.tables {
            writeln!(
                f,
                "| {} | {} | {:.2} |",
                t.table,
                t.rows,
                t.bytes as f64 / 1e6
            )?;
        }
        Ok(())
    }
}
