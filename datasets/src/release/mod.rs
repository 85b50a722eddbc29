//! `datagrace release`: a versioned release directory (SPEC §5) built from a raw study —
//! checks, angles, scores and kappa, fROM per user, the Θ_bound grid, Θ_union labels —
//! written as Parquet tables with units, plus manifest.json and SHA256SUMS. The release is
//! built in a hidden sibling directory and renamed into place at the end; an existing
//! version is never overwritten. Same inputs ⇒ the same bytes.
//!
//! Not yet here (issue 6): splits and their leakage proof, datasheet, Croissant metadata,
//! CHANGELOG and `--previous`.

mod digest;
pub mod manifest;
mod tables;
pub mod verify;

use crate::from::labels::{label_users, theta_bound};
use crate::from::svm::{fit, OneClassSvm, SvmParams};
use crate::parquet_out::{write_parquet, ROWS_PER_GROUP};
use crate::DatasetsError;
use digest::{file_sha256, schema_fingerprint, text_sha256};
use ingest::angles::{dof_columns, take_angles, AngleSeries};
use ingest::qc::{check_take, TakeQc};
use ingest::scores::kappa::agreement_table;
use ingest::scores::report::study_scores;
use ingest::scores::score_vectors;
use ingest::take::{read_recording, Recording};
use ingest::RawStudy;
use manifest::{FileEntry, Manifest, FORMAT_VERSION, MANIFEST, SHA256SUMS};
use rayon::prelude::*;
use schema::UserId;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Mesh points per DOF of Θ_bound.
pub const GRID_STEPS: usize = 40;

/// A usable session's take as the release uses it.
pub struct RecordedTake {
    pub user: UserId,
    pub take_file: String,
    pub sha256: String,
    pub format: String,
    pub rate_hz: f64,
    pub qc: TakeQc,
    pub series: AngleSeries,
}

#[derive(Debug, Clone)]
pub struct ReleaseSummary {
    pub dir: PathBuf,
    pub users: usize,
    pub frames: usize,
    pub union_points: usize,
    pub mesh_points: usize,
    pub files: usize,
}

fn refuse(path: &Path, message: impl Into<String>) -> DatasetsError {
    DatasetsError::Refused {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Semantic version `X.Y.Z`.
fn check_version(version: &str, out: &Path) -> Result<(), DatasetsError> {
    let parts: Vec<&str> = version.split('.').collect();
    let numeric = parts.len() == 3
        && parts
            .iter()
            .all(|p| !p.is_empty() && p.chars().all(|c| c.is_ascii_digit()));
    if numeric {
        Ok(())
    } else {
        Err(refuse(
            out,
            format!("--version `{version}` is not a semantic version X.Y.Z"),
        ))
    }
}

pub fn build_release(
    raw_dir: &Path,
    version: &str,
    out: &Path,
) -> Result<ReleaseSummary, DatasetsError> {
    check_version(version, out)?;
    let name = format!("datagrace-{version}");
    let target = out.join(&name);
    if target.exists() {
        return Err(refuse(
            &target,
            "this version exists; a published version is never overwritten — bump --version",
        ));
    }
    let raw = RawStudy::open(raw_dir)?;
    let problems = raw.consistency();
    if let Some(first) = problems.first() {
        return Err(refuse(
            raw_dir,
            format!(
                "{} problem(s) in the study tables, first: {first}",
                problems.len()
            ),
        ));
    }
    let takes = record_takes(&raw)?;
    let set = study_scores(&raw)?;
    if let Some(first) = set
        .findings
        .iter()
        .find(|f| f.severity == ingest::qc::Severity::Error)
    {
        return Err(refuse(
            raw_dir,
            format!("{} score-sheet error(s), first: {first}", set.errors()),
        ));
    }
    let agreement = agreement_table(&raw.study, &set);
    if let Some(bad) = agreement
        .iter()
        .find(|a| a.gate == Some(ingest::qc::Severity::Error))
    {
        return Err(refuse(
            raw_dir,
            format!(
                "kappa below the release policy's minimum: {:?} {:?}",
                bad.scope, bad.kappa.kappa
            ),
        ));
    }
    let vectors = score_vectors(&raw.study, &set);
    let params = SvmParams::default();
    let models: Vec<OneClassSvm> = takes
        .par_iter()
        .map(|t| {
            fit(&usable(&t.series), &params)
                .map_err(|e| refuse(Path::new(&t.take_file), e.to_string()))
        })
        .collect::<Result<_, _>>()?;
    let frames: Vec<Vec<[f64; 4]>> = takes.iter().map(|t| usable(&t.series)).collect();
    let mesh = theta_bound(frames.iter().map(Vec::as_slice), GRID_STEPS)
        .ok_or_else(|| refuse(raw_dir, "no usable frames"))?;
    let labelling = label_users(&models, &mesh);

    std::fs::create_dir_all(out).map_err(|e| DatasetsError::io(out, e))?;
    let staging = tempfile::Builder::new()
        .prefix(&format!(".{name}.partial-"))
        .tempdir_in(out)
        .map_err(|e| DatasetsError::io(out, e))?;
    let dir = staging.path();
    let convention = raw.study.kinematics.convention;
    let dofs = dof_columns(convention);
    let mut files = Vec::new();
    for table in schema::tables::TABLES {
        let schema =
            Arc::new(schema::tables::table(table, &dofs).expect("every listed table has a schema"));
        let path = dir.join(format!("{table}.parquet"));
        let mut rows = 0u64;
        let mut batches = table_batches(
            table, &schema, &raw, &takes, &set, &agreement, &vectors, &models, &mesh, &labelling,
        );
        write_parquet(&path, schema.clone(), unique_columns(table), || {
            let batch = batches.next()?;
            if let Ok(b) = &batch {
                rows += b.num_rows() as u64;
            }
            Some(batch)
        })?;
        let (sha256, bytes) = file_sha256(&path).map_err(|e| DatasetsError::io(&path, e))?;
        files.push(FileEntry {
            path: format!("{table}.parquet"),
            sha256,
            bytes,
            rows: Some(rows),
            schema_fingerprint: Some(schema_fingerprint(&schema)),
        });
    }
    let manifest = Manifest {
        dataset_id: raw.study.study.dataset_id.clone(),
        version: version.to_string(),
        format_version: FORMAT_VERSION,
        tool_version: env!("CARGO_PKG_VERSION").to_string(),
        source_digest: source_digest(&raw, &takes)?,
        files,
    };
    let manifest_text = serde_json::to_string_pretty(&manifest)
        .map_err(|e| DatasetsError::io(dir, std::io::Error::other(e)))?
        + "\n";
    write(&dir.join(MANIFEST), &manifest_text)?;
    write(
        &dir.join(SHA256SUMS),
        &manifest.sha256sums(&text_sha256(&manifest_text)),
    )?;
    if target.exists() {
        return Err(refuse(
            &target,
            "this version appeared while building; it is left untouched",
        ));
    }
    let built = staging.keep();
    std::fs::rename(&built, &target).map_err(|e| DatasetsError::io(&target, e))?;
    Ok(ReleaseSummary {
        dir: target,
        users: takes.len(),
        frames: takes.iter().map(|t| t.series.frames.len()).sum(),
        union_points: labelling.union.len(),
        mesh_points: mesh.len(),
        files: manifest.files.len() + 2,
    })
}

fn write(path: &Path, text: &str) -> Result<(), DatasetsError> {
    std::fs::write(path, text).map_err(|e| DatasetsError::io(path, e))
}

fn usable(series: &AngleSeries) -> Vec<[f64; 4]> {
    series
        .values
        .iter()
        .zip(&series.flags)
        .filter(|(_, f)| f.usable())
        .map(|(v, _)| *v)
        .collect()
}

fn unique_columns(table: &str) -> &'static [&'static str] {
    match table {
        "frames" => &["frame", "time_s"],
        "grid" | "labels" => &["grid_id"],
        _ => &[],
    }
}

/// Reads, checks and computes the angles of every usable take; any error refuses.
fn record_takes(raw: &RawStudy) -> Result<Vec<RecordedTake>, DatasetsError> {
    let sessions: Vec<_> = raw.usable_sessions().collect();
    sessions
        .par_iter()
        .map(|s| {
            let path = raw.dir.join(&s.take_file);
            let Recording::Take(take) = read_recording(&path)? else {
                return Err(refuse(
                    &path,
                    "a release needs motion capture takes, not solved-angle tables",
                ));
            };
            let qc = check_take(&take, &raw.study);
            if let Some(e) = qc
                .findings
                .iter()
                .find(|f| f.severity == ingest::qc::Severity::Error)
            {
                return Err(refuse(&path, format!("QC error: {}", e.message)));
            }
            let series = take_angles(&take, &raw.study, raw.study.kinematics.convention)?;
            let (sha256, _) = file_sha256(&path).map_err(|e| DatasetsError::io(&path, e))?;
            Ok(RecordedTake {
                user: UserId {
                    participant: s.participant_id.clone(),
                    condition: s.condition_id.clone(),
                },
                take_file: s.take_file.clone(),
                sha256,
                format: take.format.describe(),
                rate_hz: take.rate_hz,
                qc,
                series,
            })
        })
        .collect()
}

/// SHA-256 over the sorted (path, SHA-256) of the raw files the release reads.
fn source_digest(raw: &RawStudy, takes: &[RecordedTake]) -> Result<String, DatasetsError> {
    let mut entries: Vec<(String, String)> = Vec::new();
    for name in [
        schema::raw::STUDY_FILE,
        schema::raw::PARTICIPANTS_FILE,
        schema::raw::SESSIONS_FILE,
    ] {
        let path = raw.dir.join(name);
        entries.push((
            name.to_string(),
            file_sha256(&path)
                .map_err(|e| DatasetsError::io(&path, e))?
                .0,
        ));
    }
    for sheet in &raw.score_sheets {
        let rel = sheet
            .strip_prefix(&raw.dir)
            .unwrap_or(sheet)
            .to_string_lossy()
            .replace('\\', "/");
        entries.push((
            rel,
            file_sha256(sheet)
                .map_err(|e| DatasetsError::io(sheet, e))?
                .0,
        ));
    }
    entries.extend(
        takes
            .iter()
            .map(|t| (t.take_file.clone(), t.sha256.clone())),
    );
    entries.sort();
    let text: String = entries.iter().map(|(p, h)| format!("{h}  {p}\n")).collect();
    Ok(text_sha256(&text))
}

type Batches<'a> = Box<dyn Iterator<Item = tables::Batch> + 'a>;

#[allow(clippy::too_many_arguments)]
fn table_batches<'a>(
    table: &str,
    schema: &'a Arc<arrow_schema::Schema>,
    raw: &'a RawStudy,
    takes: &'a [RecordedTake],
    set: &'a ingest::scores::ScoreSet,
    agreement: &'a [ingest::scores::kappa::ScopeAgreement],
    vectors: &'a [ingest::scores::ScoreVector],
    models: &'a [OneClassSvm],
    mesh: &'a crate::from::grid::Mesh,
    labelling: &'a crate::from::labels::Labelling,
) -> Batches<'a> {
    let one = |b: tables::Batch| -> Batches<'a> { Box::new(std::iter::once(b)) };
    match table {
        "participants" => one(tables::participants(schema, raw)),
        "conditions" => one(tables::conditions(schema, &raw.study)),
        "sessions" => one(tables::sessions(schema, raw)),
        "takes" => one(tables::takes(schema, takes)),
        "marker_qc" => one(tables::marker_qc(schema, takes)),
        "frames" => Box::new(takes.iter().map(move |t| tables::frames(schema, t))),
        "scores" => one(tables::scores(schema, &raw.study, set)),
        "score_vectors" => one(tables::score_vectors(schema, vectors)),
        "agreement" => one(tables::agreement(schema, agreement)),
        "from_models" => one(tables::from_models(schema, takes, models)),
        "grid" => Box::new((0..mesh.len()).step_by(ROWS_PER_GROUP).map(move |s| {
            tables::grid(
                schema,
                mesh,
                labelling,
                s..(s + ROWS_PER_GROUP).min(mesh.len()),
            )
        })),
        "labels" => Box::new(
            takes
                .iter()
                .enumerate()
                .map(move |(u, t)| tables::labels(schema, &t.user.to_string(), labelling, u)),
        ),
        other => {
            unreachable!("table `{other}` is listed in schema::tables::TABLES without a builder")
        }
    }
}
