//! `datagrace release`: a versioned release directory (docs/design.md §9) built from a raw study —
//! checks, angles, scores and kappa, fROM per user, the Θ_bound grid, Θ_union labels and
//! splits with their leakage proof — written as Parquet tables with units, a datasheet,
//! croissant.json, CHANGELOG.md, manifest.json and SHA256SUMS. The release is built in a
//! hidden sibling directory and renamed into place at the end; an existing version is
//! never overwritten. Same inputs ⇒ the same bytes.

pub mod cache;
mod changelog;
mod content;
mod croissant;
mod datasheet;
mod date;
mod hf_card;
pub mod progress;
pub mod shard;
pub mod signing;
pub(crate) mod tables;

use crate::frames_table::write_frames;
use crate::grid_table::{grid_row_groups, write_grid};
use crate::labels_table::{write_labels as write_labels_table, LabelsLayout};
use crate::DatasetsError;
pub use content::{Content, GridSource, LabelSource, RecordedTake, UserPart};
use ingest::angle_series::dof_columns;
use ingest::RawStudy;
use parquet_out::{properties, write_parquet};
use progress::Progress;
use rayon::prelude::*;
use schema::digest::{file_sha256, schema_fingerprint, text_sha256};
use schema::manifest::{
    FileEntry, Manifest, CHANGELOG, CROISSANT, DATASHEET, FORMAT_VERSION, MANIFEST, README,
    SHA256SUMS,
};
use schema::output::StagedDir;
pub use schema::version::{Bump, Version};
use schema::Table;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Mesh points per DOF of Θ_bound.
pub const GRID_STEPS: usize = 40;

pub struct ReleaseOptions<'a> {
    pub version: Version,
    /// The directory that holds releases.
    pub out: &'a Path,
    /// The release this one follows; its CHANGELOG continues and the version bump is
    /// checked against the difference.
    pub previous: Option<&'a Path>,
    /// Seconds since the epoch for dates in the documents (SOURCE_DATE_EPOCH); no date
    /// is written without it.
    pub source_date_epoch: Option<i64>,
    /// Refuse the release when study.toml leaves out what a datasheet needs, rather than
    /// warn.
    pub strict: bool,
    /// Where per-user parts and memberships are kept between releases ([`cache`]).
    pub cache: Option<&'a Path>,
    /// The key that signs the release before it is published ([`signing`]).
    pub sign: Option<&'a signing::SigningKey>,
}

#[derive(Debug, Clone)]
pub struct ReleaseSummary {
    pub dir: PathBuf,
    pub users: usize,
    pub frames: usize,
    pub union_points: usize,
    pub mesh_points: usize,
    pub files: usize,
    /// Unweighted kappa over all items, when defined.
    pub kappa: Option<f64>,
    /// The bump relative to `--previous`.
    pub bump: Option<Bump>,
    /// What the datasheet and Croissant cannot say because the study does not.
    pub warnings: Vec<ReleaseWarning>,
    /// SHA-256 of manifest.json: what `verify --expect-manifest` pins.
    pub manifest_sha256: String,
    /// How `--cache` was used, when it was given.
    pub cache: Option<cache::CacheUse>,
    /// The key id that signed the release (`--sign`).
    pub signed_by: Option<String>,
}

fn refuse(path: &Path, message: impl Into<String>) -> DatasetsError {
    DatasetsError::refused(path, message)
}

impl<'a> ReleaseOptions<'a> {
    /// The options of `release` and `merge`, the date from SOURCE_DATE_EPOCH.
    pub fn with_epoch_from_env(
        version: Version,
        out: &'a Path,
        previous: Option<&'a Path>,
        strict: bool,
    ) -> Result<ReleaseOptions<'a>, DatasetsError> {
        Ok(ReleaseOptions {
            version,
            out,
            previous,
            source_date_epoch: source_date_epoch()?,
            strict,
            cache: None,
            sign: None,
        })
    }
}

/// SOURCE_DATE_EPOCH from the environment: absent is `None`, malformed is an error.
pub fn source_date_epoch() -> Result<Option<i64>, DatasetsError> {
    match std::env::var("SOURCE_DATE_EPOCH") {
        Err(_) => Ok(None),
        Ok(v) => v.trim().parse::<i64>().map(Some).map_err(|_| {
            refuse(
                Path::new("SOURCE_DATE_EPOCH"),
                format!("`{v}` is not a number of seconds since 1970-01-01"),
            )
        }),
    }
}

pub fn build_release(
    raw_dir: &Path,
    options: &ReleaseOptions,
    progress: &dyn Progress,
) -> Result<ReleaseSummary, DatasetsError> {
    let plan = Plan::new(RawStudy::open(raw_dir)?, options)?;
    let cache = options.cache.map(cache::Cache::open).transpose()?;
    let content = content::compute(plan.raw, cache.as_ref(), progress)?;
    let mut summary = seal(content, plan.sealing, options, progress)?;
    summary.cache = cache.map(|c| c.used());
    Ok(summary)
}

/// A release about to be computed: the raw study, and what sealing it needs, checked
/// before any take is read.
pub(crate) struct Plan {
    pub raw: RawStudy,
    pub sealing: Sealing,
}

/// What sealing a computed release needs besides its content.
pub(crate) struct Sealing {
    target: PathBuf,
    previous: Option<release_reader::read::Release>,
    warnings: Vec<ReleaseWarning>,
}

impl Plan {
    /// Refuses an existing version, an unverified `--previous` and, with `--strict`, a
    /// study that leaves out what the datasheet needs.
    pub fn new(raw: RawStudy, options: &ReleaseOptions) -> Result<Plan, DatasetsError> {
        let target = options.out.join(format!("datagrace-{}", options.version));
        if target.exists() {
            return Err(refuse(
                &target,
                "this version exists; a published version is never overwritten — bump --version",
            ));
        }
        let previous = options
            .previous
            .map(release_reader::read::Release::open_verified)
            .transpose()?;
        let warnings = statement_warnings(&raw, options.source_date_epoch);
        if options.strict && !warnings.is_empty() {
            return Err(refuse(
                &raw.dir.join(schema::raw::STUDY_FILE),
                format!(
                    "--strict: {}",
                    warnings
                        .iter()
                        .map(ToString::to_string)
                        .collect::<Vec<_>>()
                        .join("; ")
                ),
            ));
        }
        Ok(Plan {
            raw,
            sealing: Sealing {
                target,
                previous,
                warnings,
            },
        })
    }
}

/// Writes the tables and documents of `content` in a hidden directory, seals them with
/// manifest.json and SHA256SUMS and renames the directory into place.
pub(crate) fn seal(
    content: Content,
    sealing: Sealing,
    options: &ReleaseOptions,
    progress: &dyn Progress,
) -> Result<ReleaseSummary, DatasetsError> {
    let Sealing {
        target,
        previous,
        warnings,
    } = sealing;
    let version = options.version;
    std::fs::create_dir_all(options.out).map_err(|e| DatasetsError::io(options.out, e))?;
    let staging = StagedDir::beside(&target)?;
    let dir = staging.path();
    let mut files = write_tables(dir, &content, progress)?;
    let mut manifest = Manifest {
        dataset_id: content.raw.study.study.dataset_id.clone(),
        version: version.to_string(),
        format_version: FORMAT_VERSION,
        tool_version: env!("CARGO_PKG_VERSION").to_string(),
        source_digest: content.source_digest.clone(),
        synthetic: content.raw.study.dataset.synthetic,
        files: vec![],
    };
    let date = options.source_date_epoch.map(date::iso_date);
    let (entry, bump) = match &previous {
        Some(prev) => {
            let staged = release_reader::read::Facts::staged(&manifest, &files, content.users());
            let change = release_reader::diff::diff(&prev.facts()?, &staged);
            let bump = changelog::check_bump(&prev.manifest.version, &version, &change)
                .map_err(|e| refuse(&target, e.to_string()))?;
            (
                changelog::entry(&version, date.as_deref(), Some(&change)),
                Some(bump),
            )
        }
        None => (changelog::entry(&version, date.as_deref(), None), None),
    };
    let version_text = version.to_string();
    let sheet = datasheet::render(&content, &version_text, date.as_deref());
    files.push(write_document(dir, DATASHEET, &sheet)?);
    let croissant = croissant::render(&content, &version_text, date.as_deref(), &files);
    files.push(write_document(dir, CROISSANT, &croissant)?);
    let log = changelog::render(&entry, previous.as_ref().map(|p| p.changelog.as_str()));
    files.push(write_document(dir, CHANGELOG, &log)?);
    files.push(write_document(
        dir,
        README,
        &hf_card::render(&content, &version_text),
    )?);
    manifest.files = files;
    let manifest_text = serde_json::to_string_pretty(&manifest)
        .map_err(|e| DatasetsError::io(dir, std::io::Error::other(e)))?
        + "\n";
    write(&dir.join(MANIFEST), &manifest_text)?;
    let manifest_sha256 = text_sha256(&manifest_text);
    write(
        &dir.join(SHA256SUMS),
        &manifest.sha256sums(&manifest_sha256),
    )?;
    if let Some(key) = options.sign {
        signing::sign_release(dir, key, false)?;
    }
    if target.exists() {
        return Err(refuse(
            &target,
            "this version appeared while building; it is left untouched",
        ));
    }
    staging.publish()?;
    Ok(ReleaseSummary {
        dir: target,
        users: content.takes.len(),
        frames: content.frames(),
        union_points: content.labelling.union.len(),
        mesh_points: content.mesh.len(),
        files: manifest.files.len() + 2,
        kappa: content.overall_kappa(),
        bump,
        warnings,
        manifest_sha256,
        cache: None,
        signed_by: options.sign.map(|k| k.key_id.clone()),
    })
}

/// What a release will lack, said before it is built (`--strict` refuses it instead).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ReleaseWarning {
    /// A recommended study.toml key (`dataset.license`, …) is not given.
    UnstatedField(&'static str),
    /// A file in takes/ that no session names.
    OrphanTake(String),
    /// SOURCE_DATE_EPOCH is not set.
    NoPublicationDate,
}

impl std::fmt::Display for ReleaseWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReleaseWarning::UnstatedField(key) => write!(
                f,
                "study.toml gives no `{key}`: the datasheet says \"not stated\" (docs/study-toml.md)"
            ),
            ReleaseWarning::OrphanTake(take) => write!(
                f,
                "{take} is in takes/ but no session names it; it is not in the release"
            ),
            ReleaseWarning::NoPublicationDate => write!(
                f,
                "SOURCE_DATE_EPOCH is not set: the documents carry no publication date"
            ),
        }
    }
}

/// What the release will lack: each recommended `[dataset]` field study.toml leaves out,
/// takes no session names, and the publication date without SOURCE_DATE_EPOCH.
fn statement_warnings(raw: &RawStudy, source_date_epoch: Option<i64>) -> Vec<ReleaseWarning> {
    let mut out: Vec<ReleaseWarning> = raw
        .study
        .dataset
        .missing()
        .into_iter()
        .map(ReleaseWarning::UnstatedField)
        .collect();
    out.extend(
        raw.orphan_takes()
            .into_iter()
            .map(ReleaseWarning::OrphanTake),
    );
    if source_date_epoch.is_none() {
        out.push(ReleaseWarning::NoPublicationDate);
    }
    out
}

fn write(path: &Path, text: &str) -> Result<(), DatasetsError> {
    std::fs::write(path, text).map_err(|e| DatasetsError::io(path, e))
}

fn write_document(dir: &Path, file: &str, text: &str) -> Result<FileEntry, DatasetsError> {
    let path = dir.join(file);
    write(&path, text)?;
    Ok(FileEntry {
        path: file.to_string(),
        sha256: text_sha256(text),
        bytes: text.len() as u64,
        rows: None,
        schema_fingerprint: None,
    })
}

/// Every table, written on all cores (each file is one stream; the largest, labels, sets
/// the pace), listed in `Table::ALL` order; the first failure in that order is reported.
fn write_tables(
    dir: &Path,
    content: &Content,
    progress: &dyn Progress,
) -> Result<Vec<FileEntry>, DatasetsError> {
    let dofs = dof_columns(content.raw.study.kinematics.convention);
    progress.start("writing tables", Table::ALL.len() as u64);
    let written: Vec<Result<FileEntry, DatasetsError>> = Table::ALL
        .par_iter()
        .map(|&table| {
            let entry = write_table(dir, content, table, &dofs);
            progress.advance(1);
            entry
        })
        .collect();
    progress.finish();
    written.into_iter().collect()
}

fn write_table(
    dir: &Path,
    content: &Content,
    table: Table,
    dofs: &[&str; 4],
) -> Result<FileEntry, DatasetsError> {
    let schema = Arc::new(
        table
            .schema(dofs)
            .with_metadata(table_metadata(content, table)),
    );
    let path = dir.join(table.file_name());
    let rows = if table == Table::Frames {
        let users: Vec<_> = content
            .takes
            .iter()
            .map(|t| &t.user)
            .zip(&content.frames)
            .collect();
        write_frames(&path, schema.clone(), &users)?;
        content.frames() as u64
    } else if table == Table::Grid {
        let encoding = |e| DatasetsError::io(&path, std::io::Error::other(e));
        let groups = match &content.grid {
            GridSource::Mesh => {
                grid_row_groups(&schema, &content.mesh, &content.labelling).map_err(encoding)?
            }
            GridSource::Encoded(groups) => groups.clone(),
        };
        write_grid(&path, schema.clone(), groups)?;
        content.mesh.len() as u64
    } else if let Some(mut batches) = table_batches(table, &schema, content) {
        let mut rows = 0u64;
        write_parquet(&path, schema.clone(), table.unique_columns(), || {
            let batch = batches.next()?;
            if let Ok(b) = &batch {
                rows += b.num_rows() as u64;
            }
            Some(batch)
        })?;
        rows
    } else {
        write_labels(&path, &schema, content)?
    };
    let (sha256, bytes) = file_sha256(&path).map_err(|e| DatasetsError::io(&path, e))?;
    Ok(FileEntry {
        path: table.file_name(),
        sha256,
        bytes,
        rows: Some(rows),
        schema_fingerprint: Some(schema_fingerprint(&schema)),
    })
}

/// File-level metadata of every table. The release version is deliberately not in it: a
/// table whose rows did not change keeps its bytes from one version to the next, which is
/// what lets `diff` and `--previous` tell a correction from a re-release.
fn table_metadata(content: &Content, table: Table) -> std::collections::HashMap<String, String> {
    [
        (
            "datagrace.dataset_id",
            content.raw.study.study.dataset_id.clone(),
        ),
        ("datagrace.format_version", FORMAT_VERSION.to_string()),
        ("datagrace.table", table.name().to_string()),
        ("datagrace.description", table.description().to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

/// labels.parquet: one row group per user, each user's labels gathered from its mesh
/// membership as its row group is encoded (a few users' labels in memory at a time).
fn write_labels(
    path: &Path,
    schema: &Arc<arrow_schema::Schema>,
    content: &Content,
) -> Result<u64, DatasetsError> {
    let union = &content.labelling.union;
    let encoding =
        |e: parquet::errors::ParquetError| DatasetsError::io(path, std::io::Error::other(e));
    let layout = LabelsLayout::new(schema, union).map_err(encoding)?;
    let props = properties(schema, Table::Labels.unique_columns());
    let users: Vec<(String, &LabelSource)> = content
        .takes
        .iter()
        .map(|t| t.user.to_string())
        .zip(&content.labels)
        .collect();
    write_labels_table(
        path,
        schema.clone(),
        &layout,
        props,
        &users,
        |(user, source)| {
            let label = match source {
                LabelSource::Membership(m) => layout
                    .label_chunk(user, &m.labels(&content.labelling, path)?)
                    .map_err(encoding)?,
                LabelSource::Encoded(chunk) => chunk.as_ref().clone(),
            };
            layout.user_row_group(user, label).map_err(encoding)
        },
    )?;
    Ok((users.len() * union.len()) as u64)
}

type Batches<'a> = Box<dyn Iterator<Item = tables::Batch> + Send + 'a>;

/// The table's record batches; `None` for labels.parquet, frames.parquet and grid.parquet,
/// whose row groups are built whole ([`write_labels`], [`write_frames`], [`write_grid`]).
fn table_batches<'a>(
    table: Table,
    schema: &'a Arc<arrow_schema::Schema>,
    c: &'a Content,
) -> Option<Batches<'a>> {
    let (raw, takes) = (&c.raw, &c.takes);
    let one = |b: tables::Batch| -> Batches<'a> { Box::new(std::iter::once(b)) };
    Some(match table {
        Table::Participants => one(tables::participants(schema, raw)),
        Table::Conditions => one(tables::conditions(schema, &raw.study)),
        Table::Sessions => one(tables::sessions(schema, raw)),
        Table::Takes => one(tables::takes(schema, takes)),
        Table::MarkerQc => one(tables::marker_qc(schema, takes)),
        Table::Scores => one(tables::scores(schema, &raw.study, &c.scores)),
        Table::ScoreVectors => one(tables::score_vectors(schema, &c.vectors)),
        Table::Agreement => one(tables::agreement(schema, &c.agreement)),
        Table::FromModels => one(tables::from_models(schema, takes, &c.models)),
        Table::Labels | Table::Frames | Table::Grid => return None,
        Table::Splits => one(tables::splits(schema, &c.splits)),
    })
}
