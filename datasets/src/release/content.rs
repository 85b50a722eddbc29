//! Everything a release holds, computed from a raw study before anything is written:
//! checked takes and their angles, scores and agreement, one fROM model per user, the
//! Θ_bound mesh with Θ_union labels, and the splits with their leakage proof. Any check
//! that fails refuses the release here, so a refused release writes nothing.

use super::cache::Cache;
use super::progress::Progress;
use super::refuse;
use super::shard::Bounds;
use crate::frames_table::UserFrames;
use crate::grid_table::{
    encode_grid_row_groups, grid_row_group_count, read_grid_row_groups, GridRowGroup,
};
use crate::labels_table::{read_label_chunks, LabelsLayout, UnionIdentity};
use crate::membership::{memberships, union, Membership};
use crate::splits::{build_splits, leakage_problems, too_few_users, Assignment};
use crate::DatasetsError;
use bytes::Bytes;
use from::grid::Mesh;
use from::labels::Labelling;
use from::svm::{fit, OneClassSvm, SvmParams};
use ingest::angle_series::dof_columns;
use ingest::angle_series::AngleSeries;
use ingest::angles::study_take_angles;
use ingest::coordinates::coordinate_angles;
use ingest::duplicates::TakePrint;
use ingest::qc::{check_take, Finding};
use ingest::RawStudy;
use parquet_out::chunks::EncodedChunk;
use rayon::prelude::*;
use schema::agreement::Scope;
use schema::digest::{file_sha256, text_sha256};
use schema::raw::Session;
use schema::Severity;
use schema::Table;
use schema::UserId;
use scores::kappa::{agreement_table, ScopeAgreement};
use scores::report::study_scores;
use scores::{score_vectors, ScoreSet, ScoreVector};
use std::path::Path;
use std::sync::Arc;
use takes::{read_recording, Recording};

/// A usable session's take as the release publishes it in the takes and marker_qc
/// tables, and what the global steps need of its frames (which are in [`UserPart`],
/// encoded).
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedTake {
    pub user: UserId,
    pub take_file: String,
    pub sha256: String,
    pub format: String,
    pub rate_hz: f64,
    /// QC findings, none of them errors.
    pub findings: Vec<Finding>,
    pub frames: u64,
    /// The frames fROM fitting uses.
    pub usable_frames: u64,
    /// The box around the usable frames: the take's share of Θ_bound.
    pub bounds: Option<Bounds>,
    /// The hashes of the take's runs of usable frames ([`TakePrint`]): how a recording
    /// shared between users is found.
    pub runs: Vec<u64>,
}

impl RecordedTake {
    fn print(&self) -> TakePrint {
        TakePrint {
            take_file: self.take_file.clone(),
            user: self.user.clone(),
            sha256: self.sha256.clone(),
            runs: self.runs.clone(),
        }
    }
}

/// The frames fROM fitting uses.
fn usable(series: &AngleSeries) -> Vec<[f64; 4]> {
    series
        .values
        .iter()
        .zip(&series.flags)
        .filter(|(_, f)| f.usable())
        .map(|(v, _)| *v)
        .collect()
}

pub struct Content {
    pub raw: RawStudy,
    /// One per user, in session order.
    pub takes: Vec<RecordedTake>,
    pub scores: ScoreSet,
    pub agreement: Vec<ScopeAgreement>,
    pub vectors: Vec<ScoreVector>,
    /// One per take.
    pub models: Vec<OneClassSvm>,
    /// One per take: its rows of frames.parquet, encoded.
    pub frames: Vec<UserFrames>,
    /// One per take: where its rows of labels.parquet come from.
    pub labels: Vec<LabelSource>,
    /// Where grid.parquet's row groups come from.
    pub grid: GridSource,
    pub mesh: Mesh,
    pub labelling: Labelling,
    pub splits: Vec<Assignment>,
    /// SHA-256 over the raw files read ([`source_digest`]).
    pub source_digest: String,
}

impl Content {
    pub fn users(&self) -> Vec<UserId> {
        self.takes.iter().map(|t| t.user.clone()).collect()
    }

    pub fn frames(&self) -> usize {
        self.takes.iter().map(|t| t.frames as usize).sum()
    }

    pub fn usable_frames(&self) -> usize {
        self.takes.iter().map(|t| t.usable_frames as usize).sum()
    }

    /// Agreement rows of the overall and per-instrument scopes, in table order.
    pub fn headline_agreement(&self) -> impl Iterator<Item = &ScopeAgreement> {
        self.agreement
            .iter()
            .filter(|a| matches!(a.scope, Scope::Overall | Scope::Instrument(_)))
    }

    /// Unweighted live–video kappa over all items, when defined.
    pub fn overall_kappa(&self) -> Option<f64> {
        self.agreement
            .iter()
            .find(|a| a.scope == Scope::Overall)
            .and_then(|a| a.kappa.kappa)
    }
}

/// Where a user's rows of labels.parquet come from.
#[derive(Debug, Clone)]
pub enum LabelSource {
    /// Its model's bits on the mesh, gathered at Θ_union as the table is written.
    Membership(Membership),
    /// Its `label` chunk over Θ_union, encoded by a labels shard.
    Encoded(Box<EncodedChunk>),
}

/// Where grid.parquet's row groups come from.
#[derive(Debug, Clone)]
pub enum GridSource {
    /// Encoded from the mesh and Θ_union as the table is written.
    Mesh,
    /// Encoded by the labels shards, in row group order.
    Encoded(Vec<GridRowGroup>),
}

/// A release's score sheets, read, checked and agreed: what the global steps need of them.
pub struct Scored {
    pub scores: ScoreSet,
    pub agreement: Vec<ScopeAgreement>,
    pub vectors: Vec<ScoreVector>,
}

/// What one user contributes to a release: the take as published, its fROM model and its
/// rows of frames.parquet, encoded.
#[derive(Debug, Clone)]
pub struct UserPart {
    pub take: RecordedTake,
    pub model: OneClassSvm,
    pub frames: UserFrames,
}

pub fn compute(
    raw: RawStudy,
    cache: Option<&Cache>,
    progress: &dyn Progress,
) -> Result<Content, DatasetsError> {
    progress.start("checking the study", 1);
    let scored = check_study(&raw)?;
    progress.finish();
    let sessions: Vec<_> = raw.usable_sessions().collect();
    progress.start("reading takes and fitting", sessions.len() as u64);
    let parts = user_parts(&raw, &sessions, cache, progress)?;
    progress.finish();
    let (parts, keys): (Vec<UserPart>, Vec<Option<String>>) = parts.into_iter().unzip();
    refuse_shared_takes(&raw, &parts)?;
    let mesh = release_mesh(&raw, &parts)?;
    progress.start("evaluating each fROM on the mesh", 1);
    let models: Vec<&OneClassSvm> = parts.iter().map(|p| &p.model).collect();
    let memberships = cached_memberships(&models, &keys, &mesh, cache)?;
    progress.finish();
    progress.start("finding Θ_union", 1);
    let labelling = union(&mesh, &memberships, &raw.dir)?;
    progress.finish();
    let (labels, grid) = match cache {
        None => (
            memberships
                .into_iter()
                .map(LabelSource::Membership)
                .collect(),
            GridSource::Mesh,
        ),
        Some(cache) => {
            progress.start("gathering labels at Θ_union", 1);
            let users: Vec<&UserId> = parts.iter().map(|p| &p.take.user).collect();
            let cached = cached_labels(&raw, cache, &users, &keys, &memberships, &labelling)?;
            progress.finish();
            cached
        }
    };
    assemble(raw, scored, parts, labelling, labels, grid)
}

/// Every user's label chunk and grid.parquet's row groups, from `cache` where it has them
/// (`keys`: each user's part key), else encoded and kept.
fn cached_labels(
    raw: &RawStudy,
    cache: &Cache,
    users: &[&UserId],
    keys: &[Option<String>],
    memberships: &[Membership],
    labelling: &Labelling,
) -> Result<(Vec<LabelSource>, GridSource), DatasetsError> {
    let dofs = dof_columns(raw.study.kinematics.convention);
    let encoding =
        |e: parquet::errors::ParquetError| DatasetsError::io(&raw.dir, std::io::Error::other(e));
    let layout =
        LabelsLayout::new(&Table::Labels.schema(&dofs), &labelling.union).map_err(encoding)?;
    let union = UnionIdentity::of(labelling);
    let labels = users
        .par_iter()
        .zip(keys)
        .zip(memberships)
        .map(|((user, key), m)| {
            let user = user.to_string();
            let compute = || {
                let chunk = layout.label_chunk(&user, &m.labels(labelling, &raw.dir)?);
                layout
                    .label_chunks_file(vec![chunk.map_err(encoding)?])
                    .map_err(encoding)
            };
            let file = match key {
                Some(key) => cache.label_chunk(key, &labelling.mesh, &union, compute)?,
                None => compute()?,
            };
            let chunks = read_label_chunks(&Bytes::from(file)).map_err(encoding)?;
            let [chunk] = <[EncodedChunk; 1]>::try_from(chunks).map_err(|_| {
                refuse(
                    &raw.dir,
                    format!("{user}'s cached label chunk is not one row group"),
                )
            })?;
            Ok(LabelSource::Encoded(Box::new(chunk)))
        })
        .collect::<Result<_, DatasetsError>>()?;
    let schema = Arc::new(Table::Grid.schema(&dofs));
    let groups: Vec<Vec<GridRowGroup>> = (0..grid_row_group_count(&labelling.mesh))
        .into_par_iter()
        .map(|g| {
            let compute = || {
                encode_grid_row_groups(&schema, &labelling.mesh, labelling, &[g])
                    .map(|b| b.to_vec())
                    .map_err(encoding)
            };
            let file = cache.grid_row_group(g, &labelling.mesh, &union, compute)?;
            read_grid_row_groups(&Bytes::from(file), &schema).map_err(encoding)
        })
        .collect::<Result<_, DatasetsError>>()?;
    let grid = GridSource::Encoded(groups.into_iter().flatten().collect());
    Ok((labels, grid))
}

/// Θ_bound, the box around every user's usable frames, meshed ([`Bounds::mesh`]).
pub fn release_mesh(raw: &RawStudy, parts: &[UserPart]) -> Result<Mesh, DatasetsError> {
    Bounds::mesh(parts.iter().map(|p| p.take.bounds), raw)
}

/// The checks of the study tables and score sheets, which refuse a release (or its
/// merge) before any take is read.
pub fn check_study(raw: &RawStudy) -> Result<Scored, DatasetsError> {
    check_tables(raw)?;
    let scores = study_scores(raw)?;
    if let Some(first) = scores
        .findings
        .iter()
        .find(|f| f.severity == Severity::Error)
    {
        return Err(refuse(
            &raw.dir,
            format!("{} score-sheet error(s), first: {first}", scores.errors()),
        ));
    }
    let agreement = agreement_table(&raw.study, &scores);
    if let Some(bad) = agreement.iter().find(|a| a.gate == Some(Severity::Error)) {
        return Err(refuse(
            &raw.dir,
            format!(
                "kappa below the release policy's minimum: {:?} {:?}",
                bad.scope, bad.kappa.kappa
            ),
        ));
    }
    let vectors = score_vectors(&raw.study, &scores);
    Ok(Scored {
        scores,
        agreement,
        vectors,
    })
}

/// The checks of the study tables (participants, sessions, their takes), which refuse a
/// shard before any take is read. The score sheets are the merge's: the whole study's
/// scores are a global step (kappa), and no shard holds them.
pub fn check_tables(raw: &RawStudy) -> Result<(), DatasetsError> {
    let problems = raw.consistency();
    match problems.first() {
        Some(first) => Err(refuse(
            &raw.dir,
            format!(
                "{} problem(s) in the study tables, first: {first}",
                problems.len()
            ),
        )),
        None => Ok(()),
    }
}

/// The user parts of `sessions`, computed in parallel, in their order, each with its
/// cache key when `cache` is given (and then read from it where it can be).
pub fn user_parts(
    raw: &RawStudy,
    sessions: &[&Session],
    cache: Option<&Cache>,
    progress: &dyn Progress,
) -> Result<Vec<(UserPart, Option<String>)>, DatasetsError> {
    sessions
        .par_iter()
        .map(|s| {
            let path = raw.dir.join(&s.take_file);
            let io = |e| DatasetsError::io(&path, e);
            let compute = || user_part(raw, s, file_sha256(&path).map_err(io)?.0);
            let part = match cache {
                Some(cache) => {
                    // Keyed by the cheaper BLAKE3: a hit's part already holds the SHA-256.
                    let blake3 = cache.take_blake3(&path).map_err(io)?;
                    let (part, key) = cache.part(raw, &s.user(), &s.take_file, &blake3, compute)?;
                    (part, Some(key))
                }
                None => (compute()?, None),
            };
            progress.advance(1);
            Ok(part)
        })
        .collect()
}

fn user_part(raw: &RawStudy, s: &Session, sha256: String) -> Result<UserPart, DatasetsError> {
    let (take, series) = record_take(raw, &s.take_file, s.user(), sha256)?;
    let model = fit(&usable(&series), &SvmParams::default())
        .map_err(|e| refuse(Path::new(&take.take_file), e.to_string()))?;
    let frames = UserFrames::encode(&series)
        .map_err(|e| DatasetsError::io(Path::new(&take.take_file), std::io::Error::other(e)))?;
    Ok(UserPart {
        take,
        model,
        frames,
    })
}

/// Every model's membership on `mesh`, on all threads, in model order; from `cache`
/// where it has them (`keys`: each model's part key).
pub fn cached_memberships(
    models: &[&OneClassSvm],
    keys: &[Option<String>],
    mesh: &Mesh,
    cache: Option<&Cache>,
) -> Result<Vec<Membership>, DatasetsError> {
    match cache {
        None => Ok(memberships(models, mesh)),
        Some(cache) => models
            .par_iter()
            .zip(keys)
            .map(|(m, key)| match key {
                Some(key) => cache.membership(key, mesh, || Membership::of(m, mesh)),
                None => Ok(Membership::of(m, mesh)),
            })
            .collect(),
    }
}

/// The global steps over every user's part besides Θ_union (`labelling`, on the mesh of
/// [`release_mesh`]): the splits and the source digest. The parts are in session order,
/// `labels[i]` the labels of `parts[i]`.
pub fn assemble(
    raw: RawStudy,
    scored: Scored,
    parts: Vec<UserPart>,
    labelling: Labelling,
    labels: Vec<LabelSource>,
    grid: GridSource,
) -> Result<Content, DatasetsError> {
    let mut takes = Vec::with_capacity(parts.len());
    let mut models = Vec::with_capacity(parts.len());
    let mut frames = Vec::with_capacity(parts.len());
    for part in parts {
        takes.push(part.take);
        models.push(part.model);
        frames.push(part.frames);
    }
    let splits = release_splits(&raw, &takes)?;
    let source_digest = source_digest(&raw, &takes)?;
    let Scored {
        scores,
        agreement,
        vectors,
    } = scored;
    Ok(Content {
        raw,
        takes,
        scores,
        agreement,
        vectors,
        models,
        frames,
        labels,
        grid,
        mesh: labelling.mesh.clone(),
        labelling,
        splits,
        source_digest,
    })
}

fn release_splits(
    raw: &RawStudy,
    takes: &[RecordedTake],
) -> Result<Vec<Assignment>, DatasetsError> {
    let users: Vec<UserId> = takes.iter().map(|t| t.user.clone()).collect();
    let holdout = raw.study.release.benchmark_holdout_participants;
    let participants: std::collections::BTreeSet<_> =
        users.iter().map(|u| &u.participant).collect();
    if holdout >= participants.len() {
        return Err(refuse(
            &raw.dir,
            format!(
                "release.benchmark_holdout_participants = {holdout} leaves no training \
                 participant: the study has {} participants with usable takes",
                participants.len()
            ),
        ));
    }
    if let Some(why) = too_few_users(&users) {
        return Err(refuse(&raw.dir.join(schema::raw::SESSIONS_FILE), why));
    }
    let splits = build_splits(&users, holdout);
    let problems = leakage_problems(&users, &splits);
    if let Some(first) = problems.first() {
        return Err(refuse(&raw.dir, format!("split leakage: {first}")));
    }
    Ok(splits)
}

/// The take at `take_file` (whose SHA-256 is `sha256`) read, checked and turned into
/// angles; any QC error refuses.
fn record_take(
    raw: &RawStudy,
    take_file: &str,
    user: UserId,
    sha256: String,
) -> Result<(RecordedTake, AngleSeries), DatasetsError> {
    let path = raw.dir.join(take_file);
    let (format, rate_hz, findings, series) = match read_recording(&path)? {
        Recording::Take(take) => {
            let qc = check_take(&take, &raw.study);
            if let Some(e) = qc.findings.iter().find(|f| f.severity == Severity::Error) {
                return Err(refuse(&path, format!("QC error: {}", e.message)));
            }
            let participant = raw.participant(&user.participant);
            let series = study_take_angles(&take, &raw.study, participant)?;
            (take.format.describe(), take.rate_hz, qc.findings, series)
        }
        Recording::Coordinates(table) => {
            let series = coordinate_angles(&table, &raw.study)?;
            (table.form.describe().to_string(), table.rate_hz(), vec![], series)
        }
        Recording::Angles(_) => {
            return Err(refuse(
                &path,
                "a release needs motion capture takes or a model's coordinates, not solved-angle tables",
            ))
        }
    };
    let recorded = RecordedTake {
        take_file: take_file.to_string(),
        format,
        rate_hz,
        findings,
        frames: series.frames.len() as u64,
        usable_frames: series.usable_frames() as u64,
        bounds: Bounds::around(&usable(&series)),
        runs: TakePrint::new(take_file, user.clone(), sha256.clone(), &series).runs,
        user,
        sha256,
    };
    Ok((recorded, series))
}

/// Two users holding one recording would put a test user's frames in training: refused.
pub fn refuse_shared_takes(raw: &RawStudy, parts: &[UserPart]) -> Result<(), DatasetsError> {
    let prints: Vec<TakePrint> = parts.iter().map(|p| p.take.print()).collect();
    let shared = raw.undeclared_shared_takes(&prints);
    if shared.is_empty() {
        return Ok(());
    }
    let pairs: Vec<String> = shared.iter().map(ToString::to_string).collect();
    Err(refuse(
        &raw.dir.join(schema::raw::SESSIONS_FILE),
        format!(
            "{} pair(s) of users share a recording, which would leak between train and test \
             (if deliberate, declare it: `duplicate_of` and `reason`, docs/raw-study.md): {}",
            shared.len(),
            pairs.join("; ")
        ),
    ))
}

/// SHA-256 over the sorted (path, SHA-256) of the raw files the release reads.
fn source_digest(raw: &RawStudy, takes: &[RecordedTake]) -> Result<String, DatasetsError> {
    let mut entries = study_files(raw)?;
    entries.extend(
        takes
            .iter()
            .map(|t| (t.take_file.clone(), t.sha256.clone())),
    );
    Ok(digest_of(entries))
}

/// SHA-256 over the sorted (path, SHA-256) of the raw files besides the takes: what tells
/// the shards of one raw study from those of another.
pub fn study_digest(raw: &RawStudy) -> Result<String, DatasetsError> {
    Ok(digest_of(study_files(raw)?))
}

fn digest_of(mut entries: Vec<(String, String)>) -> String {
    entries.sort();
    let text: String = entries.iter().map(|(p, h)| format!("{h}  {p}\n")).collect();
    text_sha256(&text)
}

/// (path, SHA-256) of study.toml, participants.csv, sessions.csv and the score sheets.
fn study_files(raw: &RawStudy) -> Result<Vec<(String, String)>, DatasetsError> {
    let hash = |path: &Path| {
        file_sha256(path)
            .map(|(h, _)| h)
            .map_err(|e| DatasetsError::io(path, e))
    };
    let mut entries: Vec<(String, String)> = Vec::new();
    for name in [
        schema::raw::STUDY_FILE,
        schema::raw::PARTICIPANTS_FILE,
        schema::raw::SESSIONS_FILE,
    ] {
        entries.push((name.to_string(), hash(&raw.dir.join(name))?));
    }
    for sheet in &raw.score_files() {
        let rel = sheet
            .strip_prefix(&raw.dir)
            .unwrap_or(sheet)
            .to_string_lossy()
            .replace('\\', "/");
        entries.push((rel, hash(sheet)?));
    }
    Ok(entries)
}
