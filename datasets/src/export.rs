//! `datagrace export`: one fold of a release in the format a researcher's code reads.
//! Polars lazy scans over the release's Parquet tables with the fold's users pushed down
//! into the scans, executed by the streaming engine straight into the output file, so the
//! full label table never has to fit in memory. Every file read is first checked against
//! the manifest's SHA-256; the output appears only when complete.

use crate::release::read::Release;
use crate::splits::{Role, Scheme};
use crate::DatasetsError;
use polars::prelude::*;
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

pub fn export(req: &ExportRequest) -> Result<ExportSummary, DatasetsError> {
    let release = Release::open(req.release)?;
    if req.format == Format::Mcap {
        return export_mcap(&release, req);
    }
    let tables: &[&str] = match req.view {
        View::Classification => &["splits", "labels", "grid", "score_vectors"],
        View::Frames => &["splits", "frames"],
        View::Scores => &["splits", "scores"],
    };
    for table in tables {
        release.checked_path(table)?;
    }
    let users = fold_users(&release, req)?;
    let base = match req.view {
        View::Classification => "labels",
        View::Frames => "frames",
        View::Scores => "scores",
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

fn scan(release: &Release, table: &str) -> Result<LazyFrame, DatasetsError> {
    let path = release.dir.join(format!("{table}.parquet"));
    let text = path.to_string_lossy().into_owned();
    LazyFrame::scan_parquet(PlRefPath::new(&text), ScanArgsParquet::default())
        .map_err(DatasetsError::query(&path))
}

/// The users of the requested fold and side, with their roles, in splits order.
fn fold_users(
    release: &Release,
    req: &ExportRequest,
) -> Result<Vec<(String, Role)>, DatasetsError> {
    let path = release.dir.join("splits.parquet");
    let seed = match (req.scheme, req.seed) {
        (Scheme::Benchmark, None) => {
            return Err(DatasetsError::refused(
                req.release,
                "the benchmark scheme needs --seed (0–4)",
            ))
        }
        (Scheme::Benchmark, Some(s)) => col("seed").eq(lit(s)),
        (_, Some(_)) => {
            return Err(DatasetsError::refused(
                req.release,
                format!("{} draws no random numbers; drop --seed", req.scheme.name()),
            ))
        }
        (_, None) => col("seed").is_null(),
    };
    let of_scheme = col("scheme").eq(lit(req.scheme.name())).and(seed);
    let mut filter = of_scheme.clone().and(col("fold").eq(lit(req.fold)));
    if let Some(role) = req.role {
        filter = filter.and(col("role").eq(lit(role.name())));
    }
    let df = scan(release, "splits")?
        .filter(filter)
        .select([col("user_id"), col("role")])
        .collect()
        .map_err(DatasetsError::query(&path))?;
    let text = |name: &str| -> Result<Vec<String>, DatasetsError> {
        let column = df.column(name).and_then(|c| c.str().cloned());
        let column = column.map_err(DatasetsError::query(&path))?;
        Ok(column.iter().flatten().map(str::to_string).collect())
    };
    let users: Vec<(String, Role)> = text("user_id")?
        .into_iter()
        .zip(text("role")?)
        .filter_map(|(u, r)| Role::parse(&r).map(|r| (u, r)))
        .collect();
    if users.is_empty() {
        let folds = scan(release, "splits")?
            .filter(of_scheme)
            .select([col("fold").n_unique().alias("folds")])
            .collect()
            .map_err(DatasetsError::query(&path))?;
        let folds = folds
            .column("folds")
            .ok()
            .and_then(|c| c.get(0).ok())
            .map_or("0".to_string(), |v| v.to_string());
        return Err(DatasetsError::refused(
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
    table: &str,
    users: &[(String, Role)],
) -> Result<u64, DatasetsError> {
    let path = release.dir.join(format!("{table}.parquet"));
    let df = scan(release, table)?
        .filter(user_filter(users))
        .select([len().alias("rows")])
        .collect()
        .map_err(DatasetsError::query(&path))?;
    let rows = df
        .column("rows")
        .and_then(|c| c.get(0))
        .map_err(DatasetsError::query(&path))?;
    Ok(rows.extract::<u64>().unwrap_or(0))
}

fn inner_keep_left_order() -> JoinArgs {
    JoinArgs {
        maintain_order: MaintainOrderJoin::Left,
        ..JoinArgs::new(JoinType::Inner)
    }
}

/// Rows of `table` for the fold's users, with their `role`.
fn with_roles(table: LazyFrame, users: &[(String, Role)]) -> Result<LazyFrame, DatasetsError> {
    let ids: Vec<&str> = users.iter().map(|(u, _)| u.as_str()).collect();
    let roles: Vec<&str> = users.iter().map(|(_, r)| r.name()).collect();
    let roles = df!("user_id" => ids, "role" => roles)
        .map_err(|e| DatasetsError::refused(Path::new("splits.parquet"), e.to_string()))?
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
fn classification(release: &Release, users: &[(String, Role)]) -> Result<LazyFrame, DatasetsError> {
    let path = release.dir.join("score_vectors.parquet");
    let vectors = scan(release, "score_vectors")?
        .select([
            col("user_id"),
            col("item_id"),
            col("position"),
            col("sigma"),
        ])
        .collect()
        .map_err(DatasetsError::query(&path))?;
    let (sigma, sigma_columns) = sigma_wide(&vectors).map_err(DatasetsError::query(&path))?;
    let mut grid = scan(release, "grid")?.drop(cols(["in_union"]));
    let theta: Vec<String> = grid
        .collect_schema()
        .map_err(DatasetsError::query(&path))?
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
    Ok(with_roles(scan(release, "labels")?, users)?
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
fn sink_atomically(query: LazyFrame, format: Format, out: &Path) -> Result<(), DatasetsError> {
    let dir = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let tmp = tempfile::Builder::new()
        .prefix(".datagrace-export-")
        .tempfile_in(dir)
        .map_err(|e| DatasetsError::io(dir, e))?
        .into_temp_path();
    let text = tmp.to_string_lossy().into_owned();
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
        .map_err(DatasetsError::query(out))?;
    sink.collect_with_engine(Engine::Streaming)
        .map_err(DatasetsError::query(out))?;
    ingest::output::make_readable(&tmp).map_err(|e| DatasetsError::io(out, e))?;
    tmp.persist(out)
        .map_err(|e| DatasetsError::io(out, e.error))?;
    Ok(())
}

/// One `<user_id>.mcap` per user of the fold in the directory `req.out`, built in a hidden
/// sibling and renamed into place; an existing directory is refused.
fn export_mcap(release: &Release, req: &ExportRequest) -> Result<ExportSummary, DatasetsError> {
    for table in ["splits", "frames", "from_models"] {
        release.checked_path(table)?;
    }
    if req.out.exists() {
        return Err(DatasetsError::refused(
            req.out,
            "exists; an MCAP export writes a new directory of per-user files",
        ));
    }
    let users = fold_users(release, req)?;
    let mut frames = scan(release, "frames")?;
    let dofs: Vec<String> = frames
        .collect_schema()
        .map_err(DatasetsError::query(req.out))?
        .iter_names()
        .map(|n| n.to_string())
        .filter(|n| n.ends_with("_deg"))
        .collect();
    let parent = match req.out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let staging = tempfile::Builder::new()
        .prefix(".datagrace-export-")
        .tempdir_in(parent)
        .map_err(|e| DatasetsError::io(parent, e))?;
    let mut rows = 0u64;
    for (user, _) in &users {
        let take = crate::export_mcap::read_user(
            user,
            frames.clone(),
            scan(release, "from_models")?,
            &dofs,
            &release.dir,
        )?;
        rows += take.frames.len() as u64;
        let path = staging.path().join(format!("{user}.mcap"));
        let file = std::fs::File::create(&path).map_err(|e| DatasetsError::io(&path, e))?;
        crate::export_mcap::write_user_mcap(&take, file)
            .map_err(|e| DatasetsError::io(&path, e))?;
        ingest::output::make_readable(&path).map_err(|e| DatasetsError::io(&path, e))?;
    }
    let built = staging.keep();
    ingest::output::make_readable(&built).map_err(|e| DatasetsError::io(&built, e))?;
    std::fs::rename(&built, req.out).map_err(|e| DatasetsError::io(req.out, e))?;
    Ok(ExportSummary {
        out: req.out.to_path_buf(),
        rows,
        users,
    })
}
