//! Lazy Polars scans of release tables and of researchers' files.

use crate::ToolsError;
use datasets::release::read::Release;
use polars::prelude::{col, lit, DataFrame, LazyFrame, PlRefPath, ScanArgsParquet};
use schema::Table;
use std::path::Path;

/// A scan of a release table whose bytes were checked against the manifest.
pub(crate) fn checked_scan(release: &Release, table: Table) -> Result<LazyFrame, ToolsError> {
    parquet_scan(&release.checked_path(table)?)
}

/// A scan of a release table already checked with [`Release::checked_path`].
pub(crate) fn scan(release: &Release, table: Table) -> Result<LazyFrame, ToolsError> {
    parquet_scan(&release.dir.join(table.file_name()))
}

/// The agreement rows a summary shows: over all items and per instrument.
pub(crate) fn headline_agreement(release: &Release) -> Result<DataFrame, ToolsError> {
    let overall_or_instrument = col("scope")
        .eq(lit("overall"))
        .or(col("scope").eq(lit("instrument")));
    checked_scan(release, Table::Agreement)?
        .filter(overall_or_instrument)
        .collect()
        .map_err(ToolsError::query(&release.dir))
}

pub(crate) fn parquet_scan(path: &Path) -> Result<LazyFrame, ToolsError> {
    let text = path.to_string_lossy().into_owned();
    LazyFrame::scan_parquet(PlRefPath::new(&text), ScanArgsParquet::default())
        .map_err(|e| ToolsError::refused(path, format!("not a readable Parquet table: {e}")))
}
