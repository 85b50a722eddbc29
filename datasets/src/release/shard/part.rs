//! A user's part of a sharded release: the rows of the takes, marker_qc and from_models
//! tables that are that user's, written with the release's own table writers and read
//! back into exactly the [`UserPart`] they were written from (Parquet keeps every f64
//! bit); the user's frames as frames.parquet splices them ([`UserFrames`], never decoded
//! here); and frames.json, what the global steps need of the frames (their Θ_bound box and
//! run hashes).

use super::Bounds;
use crate::frames_table::UserFrames;
use crate::parquet_out::write_parquet;
use crate::release::tables;
use crate::release::{RecordedTake, UserPart};
use crate::DatasetsError;
use arrow_array::{
    Array, Float64Array, Int64Array, RecordBatch, StringArray, UInt32Array, UInt64Array,
};
use arrow_schema::Schema;
use bytes::Bytes;
use from::svm::OneClassSvm;
use ingest::qc::Finding;
use release_reader::scan::{all_batches, column, nullable_column};
use schema::digest::{file_sha256, schema_fingerprint};
use schema::manifest::FileEntry;
use schema::Severity;
use schema::{Table, UserId};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::path::Path;
use std::sync::Arc;

/// The release tables a user part holds rows of.
pub const PART_TABLES: [Table; 4] = [
    Table::Takes,
    Table::MarkerQc,
    Table::Frames,
    Table::FromModels,
];

/// The part's summary of its frames.
pub const FRAMES_SUMMARY: &str = "frames.json";

#[derive(Serialize, Deserialize)]
struct FramesSummary {
    bounds: Option<Bounds>,
    runs: BTreeSet<u64>,
}

/// Writes `part` under `dir` (created): one Parquet file per table and frames.json, and
/// lists them with paths relative to `base`.
pub fn write_part(
    dir: &Path,
    base: &Path,
    part: &UserPart,
    dofs: &[&str; 4],
) -> Result<Vec<FileEntry>, DatasetsError> {
    std::fs::create_dir_all(dir).map_err(|e| DatasetsError::io(dir, e))?;
    let take = std::slice::from_ref(&part.take);
    let mut files = Vec::new();
    let listed = |path: &Path, rows, schema: Option<&Schema>| -> Result<FileEntry, DatasetsError> {
        let (sha256, bytes) = file_sha256(path).map_err(|e| DatasetsError::io(path, e))?;
        let relative = path.strip_prefix(base).unwrap_or(path);
        Ok(FileEntry {
            path: relative.to_string_lossy().replace('\\', "/"),
            sha256,
            bytes,
            rows,
            schema_fingerprint: schema.map(schema_fingerprint),
        })
    };
    for table in PART_TABLES {
        let path = dir.join(table.file_name());
        let schema = Arc::new(table.schema(dofs));
        let batch = match table {
            Table::Takes => tables::takes(&schema, take),
            Table::MarkerQc => tables::marker_qc(&schema, take),
            Table::Frames => {
                write_file(&path, part.frames.file())?;
                files.push(listed(&path, Some(part.frames.rows() as u64), None)?);
                continue;
            }
            _ => tables::from_models(&schema, take, std::slice::from_ref(&part.model)),
        }
        .map_err(|e| DatasetsError::io(dir, std::io::Error::other(e)))?;
        let rows = batch.num_rows() as u64;
        let mut once = Some(Ok(batch));
        write_parquet(&path, schema.clone(), table.unique_columns(), || {
            once.take()
        })?;
        files.push(listed(&path, Some(rows), Some(&schema))?);
    }
    let summary = FramesSummary {
        bounds: part.take.bounds,
        runs: part.take.runs.clone(),
    };
    let path = dir.join(FRAMES_SUMMARY);
    let text = serde_json::to_vec(&summary).map_err(|e| DatasetsError::io(&path, e.into()))?;
    write_file(&path, &text)?;
    files.push(listed(&path, None, None)?);
    Ok(files)
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), DatasetsError> {
    std::fs::write(path, bytes).map_err(|e| DatasetsError::io(path, e))
}

/// Reads back the part of `user` that [`write_part`] wrote under `dir`.
pub fn read_part(dir: &Path, user: &UserId, dofs: &[&str; 4]) -> Result<UserPart, DatasetsError> {
    let batches = |table: Table| -> Result<_, DatasetsError> {
        let path = dir.join(table.file_name());
        let batches: Result<Vec<RecordBatch>, _> = all_batches(&path)?.collect();
        Ok((path, batches?))
    };
    let (path, b) = batches(Table::Takes)?;
    let mut take = read_take(&path, &b, user)?;
    let (path, b) = batches(Table::MarkerQc)?;
    take.findings = read_findings(&path, &b)?;
    let path = dir.join(Table::Frames.file_name());
    let file = std::fs::read(&path).map_err(|e| DatasetsError::io(&path, e))?;
    let frames = UserFrames::from_file(Bytes::from(file))
        .map_err(|e| wrong(&path, &format!("not a user's encoded frames ({e})")))?;
    if frames.rows() as u64 != take.frames {
        return Err(wrong(
            &path,
            "its frames disagree with the counts of the takes part",
        ));
    }
    let path = dir.join(FRAMES_SUMMARY);
    let text = std::fs::read(&path).map_err(|e| DatasetsError::io(&path, e))?;
    let summary: FramesSummary = serde_json::from_slice(&text)
        .map_err(|e| wrong(&path, &format!("not a frames summary ({e})")))?;
    if summary.bounds.is_none() != (take.usable_frames == 0) {
        return Err(wrong(&path, "its bounds disagree with the usable frames"));
    }
    (take.bounds, take.runs) = (summary.bounds, summary.runs);
    let model = read_part_model(dir, dofs)?;
    Ok(UserPart {
        take,
        model,
        frames,
    })
}

/// The fROM model of the part [`write_part`] wrote under `dir`.
pub fn read_part_model(dir: &Path, dofs: &[&str; 4]) -> Result<OneClassSvm, DatasetsError> {
    let path = dir.join(Table::FromModels.file_name());
    let batches: Result<Vec<RecordBatch>, _> = all_batches(&path)?.collect();
    read_model(&path, &batches?, dofs)
}

fn wrong(path: &Path, what: &str) -> DatasetsError {
    DatasetsError::refused(path, format!("not a user part datagrace wrote: {what}"))
}

fn read_take(
    path: &Path,
    batches: &[RecordBatch],
    user: &UserId,
) -> Result<RecordedTake, DatasetsError> {
    let [b] = batches else {
        return Err(wrong(path, "a takes part has one row"));
    };
    let text = |name| column::<StringArray>(path, b, name);
    if b.num_rows() != 1 || text("user_id")?.value(0) != user.to_string() {
        return Err(wrong(path, &format!("it is not the take of {user} alone")));
    }
    let count = |name| column::<UInt64Array>(path, b, name).map(|c| c.value(0));
    let take = RecordedTake {
        user: user.clone(),
        take_file: text("take_file")?.value(0).to_string(),
        sha256: text("sha256")?.value(0).to_string(),
        format: text("format")?.value(0).to_string(),
        rate_hz: column::<Float64Array>(path, b, "rate_hz")?.value(0),
        findings: vec![],
        frames: count("frames")?,
        usable_frames: count("usable_frames")?,
        bounds: None,
        runs: BTreeSet::new(),
    };
    Ok(take)
}

fn read_findings(path: &Path, batches: &[RecordBatch]) -> Result<Vec<Finding>, DatasetsError> {
    let mut out = Vec::new();
    for b in batches {
        let text = |name| column::<StringArray>(path, b, name);
        let (severity, check, unit, message) = (
            text("severity")?,
            text("check")?,
            text("unit")?,
            text("message")?,
        );
        let marker = nullable_column::<StringArray>(path, b, "marker")?;
        let first = nullable_column::<Int64Array>(path, b, "first_frame")?;
        let last = nullable_column::<Int64Array>(path, b, "last_frame")?;
        let value = column::<Float64Array>(path, b, "value")?;
        let threshold = column::<Float64Array>(path, b, "threshold")?;
        for r in 0..b.num_rows() {
            let severity = match Severity::parse(severity.value(r)) {
                Some(severity) => severity,
                None => {
                    let other = severity.value(r);
                    return Err(wrong(path, &format!("severity `{other}`")));
                }
            };
            let cell = |a: &Int64Array| a.is_valid(r).then(|| a.value(r));
            out.push(Finding {
                severity,
                check: check.value(r).to_string().into(),
                marker: marker.is_valid(r).then(|| marker.value(r).to_string()),
                first_frame: cell(first),
                last_frame: cell(last),
                value: value.value(r),
                threshold: threshold.value(r),
                unit: unit.value(r).to_string().into(),
                message: message.value(r).to_string(),
            });
        }
    }
    Ok(out)
}

/// The model as the release publishes it (see `OneClassSvm::default`).
fn read_model(
    path: &Path,
    batches: &[RecordBatch],
    dofs: &[&str; 4],
) -> Result<OneClassSvm, DatasetsError> {
    let mut model = OneClassSvm::default();
    for b in batches {
        let f = |name| column::<Float64Array>(path, b, name);
        let axes: Vec<&Float64Array> = dofs.iter().map(|d| f(d)).collect::<Result<_, _>>()?;
        let (alpha, rho, gamma, nu) = (f("alpha")?, f("rho")?, f("gamma")?, f("nu")?);
        let index = column::<UInt32Array>(path, b, "support_index")?;
        for r in 0..b.num_rows() {
            if index.value(r) as usize != model.support.len() {
                return Err(wrong(path, "support_index is not 0, 1, 2, …"));
            }
            model
                .support
                .push(std::array::from_fn(|d| axes[d].value(r)));
            model.coef.push(alpha.value(r));
            (model.rho, model.gamma, model.nu) = (rho.value(r), gamma.value(r), nu.value(r));
        }
    }
    if model.support.is_empty() {
        return Err(wrong(path, "a model has at least one support vector"));
    }
    Ok(model)
}
