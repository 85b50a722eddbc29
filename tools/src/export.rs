//! `datagrace export`: one fold of a release in the format a researcher's code reads.
//! Polars lazy scans over the release's Parquet tables with the fold's users pushed down
//! into the scans, executed by the streaming engine straight into the output file, so the
//! full label table never has to fit in memory. Every file read is first checked against
//! the manifest's SHA-256; the output appears only when complete.

use crate::scan::scan;
use crate::ToolsError;
use datasets::release::read::Release;
use datasets::splits::{Role, Scheme};
use ingest::output::{StagedDir, StagedFile};
use polars::prelude::*;
use schema::Table;
use std::path::{Path, PathBuf};

/// What rows an export holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum View {
    /// The paper's classification set: `user_id, role, sigma_<item>…, θ…, label` for
    /// every user of the fold × every Θ_union point.
    Classification,
    /// The fold's users' frames (angles and flags) with their role.
    Frames,
    /// The fold's users' item-level scores (both raters) with their role.
    Scores,
}

impl View {
    pub const ALL: [View; 3] = [View::Classification, View::Frames, View::Scores];

    pub fn name(self) -> &'static str {
        match self {
            View::Classification => "classification",
            View::Frames => "frames",
            View::Scores => "scores",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Parquet,
    Csv,
    /// Arrow IPC file.
    Arrow,
    /// Newline-delimited JSON.
    Jsonl,
    /// A directory with one MCAP file per user (docs/mcap.md), whatever the view.
    Mcap,
}

impl Format {
    pub const ALL: [Format; 5] = [
        Format::Parquet,
        Format::Csv,
        Format::Arrow,
        Format::Jsonl,
        Format::Mcap,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Format::Parquet => "parquet",
            Format::Csv => "csv",
            Format::Arrow => "arrow",
            Format::Jsonl => "jsonl",
            Format::Mcap => "mcap",
        }
    }
}

pub struct ExportRequest<'a> {
    pub release: &'a Path,
    pub scheme: Scheme,
    pub fold: u32,
    /// Required by schemes that draw at random (`benchmark`).
    pub seed: Option<u32>,
    /// Only this side of the fold; both when `None`.
    pub role: Option<Role>,
    pub view: View,
    pub format: Format,
    pub out: &'a Path,
}

#[derive(Debug, Clone)]
pub struct ExportSummary {
    pub out: PathBuf,
    pub rows: u64,
    /// The fold's users that were exported, with their role.
    pub users: Vec<(String, Role)>,
}

pub fn export(req: &ExportRequest) -> Result<ExportSummary, ToolsError> {
    let release = Release::open(req.release)?;
    if req.format == Format::Mcap {
        return export_mcap(&release, req);
    }
    let tables: &[Table] = match req.view {
        View::Classification => &[
            Table::Splits,
            Table::Labels,
            Table::Grid,
            Table::ScoreVectors,
        ],
        View::Frames => &[Table::Splits, Table::Frames],
        View::Scores => &[Table::Splits, Table::Scores],
    };
    for &table in tables {
        release.checked_path(table)?;
    }
    let users = fold_users(&release, req)?;
    let base = match req.view {
        View::Classification => Table::Labels,
        View::Frames => Table::Frames,
        View::Scores => Table::Scores,
    };
    let rows = count_rows(&release, base, &users)?;
    let query = match req.view {
        View::Classification => classification(&release, &users)?,
        _ => with_roles(scan(&release, base)?, &users)?,
    };
    sink_atomically(query, req.format, req.out)?;
    Ok(ExportSummary {
        out: req.out.to_path_buf(),
        rows,
        users,
    })
}

/// The users of the requested fold and side, with their roles, in splits order.
fn fold_users(release: &Release, req: &ExportRequest) -> Result<Vec<(String, Role)>, ToolsError> {
    let path = release.dir.join(Table::Splits.file_name());
    if let Some(problem) = req.scheme.seed_problem(req.seed) {
        return Err(ToolsError::Usage(problem));
    }
    let seed = match req.seed {
        Some(s) => col("seed").eq(lit(s)),
        None => col("seed").is_null(),
    };
    let of_scheme = col("scheme").eq(lit(req.scheme.name())).and(seed);
    let mut filter = of_scheme.clone().and(col("fold").eq(lit(req.fold)));
    if let Some(role) = req.role {
        filter = filter.and(col("role").eq(lit(role.name())));
    }
    let df = scan(release, Table::Splits)?
        .filter(filter)
        .select([col("user_id"), col("role")])
        .collect()
        .map_err(ToolsError::query(&path))?;
    let text = |name: &str| -> Result<Vec<String>, ToolsError> {
        let column = df.column(name).and_then(|c| c.str().cloned());
        let column = column.map_err(ToolsError::query(&path))?;
        Ok(column.iter().flatten().map(str::to_string).collect())
    };
    let users: Vec<(String, Role)> = text("user_id")?
        .into_iter()
        .zip(text("role")?)
        .filter_map(|(u, r)| Role::parse(&r).map(|r| (u, r)))
        .collect();
    if users.is_empty() {
        let folds = scan(release, Table::Splits)?
            .filter(of_scheme)
            .select([col("fold").n_unique().alias("folds")])
            .collect()
            .map_err(ToolsError::query(&path))?;
        let folds = folds
            .column("folds")
            .ok()
            .and_then(|c| c.get(0).ok())
            .map_or("0".to_string(), |v| v.to_string());
        return Err(ToolsError::refused(
            req.release,
            format!(
                "{} has no fold {} (it has {folds} folds, numbered from 0)",
                req.scheme.name(),
                req.fold
            ),
        ));
    }
    Ok(users)
}

fn user_filter(users: &[(String, Role)]) -> Expr {
    let ids = Series::new(
        "ids".into(),
        users.iter().map(|(u, _)| u.as_str()).collect::<Vec<_>>(),
    );
    col("user_id").is_in(lit(ids).implode(false), false)
}

/// Rows of `table` that belong to the fold's users: what an export of it holds.
fn count_rows(
    release: &Release,
    table: Table,
    users: &[(String, Role)],
) -> Result<u64, ToolsError> {
    let path = release.dir.join(table.file_name());
    let df = scan(release, table)?
        .filter(user_filter(users))
        .select([len().alias("rows")])
        .collect()
        .map_err(ToolsError::query(&path))?;
    let rows = df
        .column("rows")
        .and_then(|c| c.get(0))
        .map_err(ToolsError::query(&path))?;
    Ok(rows.extract::<u64>().unwrap_or(0))
}

fn inner_keep_left_order() -> JoinArgs {
    JoinArgs {
        maintain_order: MaintainOrderJoin::Left,
        ..JoinArgs::new(JoinType::Inner)
    }
}

/// Rows of `table` for the fold's users, with their `role`.
fn with_roles(table: LazyFrame, users: &[(String, Role)]) -> Result<LazyFrame, ToolsError> {
    let ids: Vec<&str> = users.iter().map(|(u, _)| u.as_str()).collect();
    let roles: Vec<&str> = users.iter().map(|(_, r)| r.name()).collect();
    let roles = df!("user_id" => ids, "role" => roles)
        .map_err(|e| ToolsError::refused(Table::Splits.file_name(), e.to_string()))?
        .lazy();
    Ok(table.filter(user_filter(users)).join(
        roles,
        [col("user_id")],
        [col("user_id")],
        inner_keep_left_order(),
    ))
}

/// The classification set: labels joined with the user's σ (wide) and the point's θ,
/// as `user_id, role, grid_id, sigma_<item>…, θ…, label`.
fn classification(release: &Release, users: &[(String, Role)]) -> Result<LazyFrame, ToolsError> {
    let path = release.dir.join(Table::ScoreVectors.file_name());
    let vectors = scan(release, Table::ScoreVectors)?
        .select([
            col("user_id"),
            col("item_id"),
            col("position"),
            col("sigma"),
        ])
        .collect()
        .map_err(ToolsError::query(&path))?;
    let (sigma, sigma_columns) = sigma_wide(&vectors).map_err(ToolsError::query(&path))?;
    let mut grid = scan(release, Table::Grid)?.drop(cols(["in_union"]));
    let theta: Vec<String> = grid
        .collect_schema()
        .map_err(ToolsError::query(&path))?
        .iter_names()
        .filter(|n| n.as_str() != "grid_id")
        .map(|n| n.to_string())
        .collect();
    let order: Vec<Expr> = ["user_id", "role", "grid_id"]
        .into_iter()
        .map(String::from)
        .chain(sigma_columns)
        .chain(theta)
        .chain(["label".to_string()])
        .map(|c| col(c.as_str()))
        .collect();
    Ok(with_roles(scan(release, Table::Labels)?, users)?
        .join(
            sigma,
            [col("user_id")],
            [col("user_id")],
            inner_keep_left_order(),
        )
        .join(
            grid,
            [col("grid_id")],
            [col("grid_id")],
            inner_keep_left_order(),
        )
        .select(order))
}

/// σ as one row per user and one `sigma_<item_id>` column per item, in σ order; and the
/// names of those columns.
fn sigma_wide(vectors: &DataFrame) -> PolarsResult<(LazyFrame, Vec<String>)> {
    let users = vectors.column("user_id")?.str()?.clone();
    let items = vectors.column("item_id")?.str()?.clone();
    let positions = vectors.column("position")?.u32()?.clone();
    let sigma = vectors.column("sigma")?.f64()?.clone();
    let mut order: Vec<String> = Vec::new();
    let mut by_user: Vec<(String, Vec<(u32, f64)>)> = Vec::new();
    for k in 0..vectors.height() {
        let (Some(u), Some(item), Some(p), Some(s)) =
            (users.get(k), items.get(k), positions.get(k), sigma.get(k))
        else {
            continue;
        };
        if order.len() <= p as usize {
            order.resize(p as usize + 1, String::new());
        }
        order[p as usize] = item.to_string();
        match by_user.last_mut() {
            Some((last, values)) if last == u => values.push((p, s)),
            _ => by_user.push((u.to_string(), vec![(p, s)])),
        }
    }
    let mut columns = vec![Column::new(
        "user_id".into(),
        by_user.iter().map(|(u, _)| u.as_str()).collect::<Vec<_>>(),
    )];
    let names: Vec<String> = order.iter().map(|item| format!("sigma_{item}")).collect();
    for (p, name) in names.iter().enumerate() {
        let values: Vec<Option<f64>> = by_user
            .iter()
            .map(|(_, v)| v.iter().find(|(q, _)| *q as usize == p).map(|(_, s)| *s))
            .collect();
        columns.push(Column::new(name.as_str().into(), values));
    }
    Ok((DataFrame::new_infer_height(columns)?.lazy(), names))
}

/// Runs `query` into `out` through a temporary sibling, renamed into place when complete.
fn sink_atomically(query: LazyFrame, format: Format, out: &Path) -> Result<(), ToolsError> {
    let staged = StagedFile::beside(out)?;
    let text = staged.path().to_string_lossy().into_owned();
    let file_format = match format {
        Format::Parquet => FileWriteFormat::Parquet(Arc::new(ParquetWriteOptions {
            compression: ParquetCompression::Zstd(None),
            ..ParquetWriteOptions::default()
        })),
        Format::Csv => FileWriteFormat::Csv(CsvWriterOptions::default()),
        Format::Arrow => FileWriteFormat::Ipc(IpcWriterOptions::default()),
        Format::Jsonl => FileWriteFormat::NDJson(NDJsonWriterOptions::default()),
        Format::Mcap => unreachable!("MCAP exports are written by export_mcap"),
    };
    let sink = query
        .sink(
            SinkDestination::File {
                target: SinkTarget::Path(PlRefPath::new(&text)),
            },
            file_format,
            UnifiedSinkArgs::default(),
        )
        .map_err(ToolsError::query(out))?;
    sink.collect_with_engine(Engine::Streaming)
        .map_err(ToolsError::query(out))?;
    Ok(staged.publish()?)
}

/// One `<user_id>.mcap` per user of the fold in the directory `req.out`, built in a hidden
/// sibling and renamed into place; an existing directory is refused.
fn export_mcap(release: &Release, req: &ExportRequest) -> Result<ExportSummary, ToolsError> {
    for table in [Table::Splits, Table::Frames, Table::FromModels] {
        release.checked_path(table)?;
    }
    if req.out.exists() {
        return Err(ToolsError::refused(
            req.out,
            "exists; an MCAP export writes a new directory of per-user files",
        ));
    }
    let users = fold_users(release, req)?;
    let mut frames = scan(release, Table::Frames)?;
    let dofs: Vec<String> = frames
        .collect_schema()
        .map_err(ToolsError::query(req.out))?
        .iter_names()
        .map(|n| n.to_string())
        .filter(|n| n.ends_with("_deg"))
        .collect();
    let staging = StagedDir::beside(req.out)?;
    let mut rows = 0u64;
    for (user, _) in &users {
        let take = crate::export_mcap::read_user(
            user,
            frames.clone(),
            scan(release, Table::FromModels)?,
            &dofs,
            &release.dir,
        )?;
        rows += take.frames.len() as u64;
        let path = staging.path().join(format!("{user}.mcap"));
        let file = std::fs::File::create(&path).map_err(|e| ToolsError::io(&path, e))?;
        crate::export_mcap::write_user_mcap(&take, file).map_err(|e| ToolsError::io(&path, e))?;
    }
    staging.publish()?;
    Ok(ExportSummary {
        out: req.out.to_path_buf(),
        rows,
        users,
    })
}
