//! The labels phase of a sharded release: `release RAW --shard K/N --phase labels --out
//! SHARDS`, once all N mesh shards are whole, ORs their union.bin into Θ_union (one packed
//! bitset each), gathers each of shard K's users' labels at Θ_union from its membership
//! and encodes them as the `label` column chunk labels.parquet holds for that user. It
//! writes `SHARDS/labels-K-of-N/`: labels.parquet, those chunks as a Parquet file of the
//! one column `label`, a row group per user in user order; and labels.json, which says
//! what they are, the Θ_union they are over and the file's SHA-256. The merge splices the
//! chunks' pages into labels.parquet and never gathers or compresses a label.

use super::merge::{whole_fit_shards, Shard};
use super::mesh::{open_mesh_shards, release_mesh, union_of};
use super::{ShardSpec, ShardSummary};
use crate::chunks::EncodedChunk;
use crate::labels_table::{read_label_chunks, LabelsLayout};
use crate::release::progress::Progress;
use crate::release::{refuse, Version};
use crate::DatasetsError;
use bytes::Bytes;
use from::labels::Labelling;
use ingest::angle_series::dof_columns;
use ingest::RawStudy;
use rayon::prelude::*;
use schema::digest::{bytes_sha256, file_sha256};
use schema::manifest::{FileEntry, FORMAT_VERSION};
use schema::output::StagedDir;
use schema::Table;
use serde::{Deserialize, Serialize};
use std::path::Path;

pub const LABELS_FORMAT: &str = "datagrace-labels-1";
pub const LABELS_MANIFEST: &str = "labels.json";
pub const LABEL_CHUNKS: &str = "labels.parquet";

/// labels.json: the label chunks of one shard's users and what they were computed from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LabelsManifest {
    pub format: String,
    pub dataset_id: String,
    pub version: String,
    pub tool_version: String,
    pub format_version: u32,
    pub study_digest: String,
    pub shard: usize,
    pub shards: usize,
    /// The Θ_union the labels are over.
    pub union: UnionIdentity,
    /// The users, in user order: one row group each.
    pub users: Vec<String>,
    pub labels: FileEntry,
}

/// Θ_union told apart from any other: its number of points and the SHA-256 of their mesh
/// ids (little-endian u32, ascending).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct UnionIdentity {
    pub points: usize,
    pub sha256: String,
}

impl UnionIdentity {
    pub fn of(labelling: &Labelling) -> UnionIdentity {
        let ids: Vec<u8> = labelling
            .union
            .iter()
            .flat_map(|id| id.to_le_bytes())
            .collect();
        UnionIdentity {
            points: labelling.union.len(),
            sha256: bytes_sha256(&ids),
        }
    }
}

/// `labels-K-of-N`.
fn dir_name(spec: ShardSpec) -> String {
    format!("labels-{}-of-{}", spec.index, spec.count)
}

/// labels.parquet's layout over `labelling`'s Θ_union.
pub(super) fn layout(raw: &RawStudy, labelling: &Labelling) -> Result<LabelsLayout, DatasetsError> {
    let schema = Table::Labels.schema(&dof_columns(raw.study.kinematics.convention));
    LabelsLayout::new(&schema, &labelling.union)
        .map_err(|e| DatasetsError::io(&raw.dir, std::io::Error::other(e)))
}

/// Computes the labels phase of shard `spec` into `out/labels-K-of-N/`, once all N fit
/// shards and all N mesh shards in `out` are whole. An existing one is never overwritten.
pub fn build_labels_shard(
    raw_dir: &Path,
    version: Version,
    spec: ShardSpec,
    out: &Path,
    progress: &dyn Progress,
) -> Result<ShardSummary, DatasetsError> {
    let target = out.join(dir_name(spec));
    if target.exists() {
        return Err(refuse(
            &target,
            "this labels shard exists; a shard is never overwritten — remove it to compute it again",
        ));
    }
    let raw = RawStudy::open(raw_dir)?;
    let shards = whole_fit_shards(out, spec, &raw, &version)?;
    let mesh = release_mesh(&shards, &raw)?;
    let mesh_shards = open_mesh_shards(out, &shards, &mesh)?;
    let labelling = union_of(&mesh_shards, &mesh)?;
    let own = &mesh_shards[spec.index];
    let memberships = own.memberships()?;
    let layout = layout(&raw, &labelling)?;
    let users = &shards[spec.index].manifest.users;
    progress.start("gathering labels at Θ_union", users.len() as u64);
    let chunks: Vec<EncodedChunk> = users
        .par_iter()
        .zip(&memberships)
        .map(|(user, m)| {
            let labels = m.labels(&labelling, own.dir())?;
            let chunk = layout
                .label_chunk(user, &labels)
                .map_err(|e| DatasetsError::io(own.dir(), std::io::Error::other(e)))?;
            progress.advance(1);
            Ok(chunk)
        })
        .collect::<Result<_, DatasetsError>>()?;
    progress.finish();
    let staging = StagedDir::beside(&target)?;
    let dir = staging.path();
    let path = dir.join(LABEL_CHUNKS);
    layout.write_label_chunks(&path, chunks)?;
    let (sha256, bytes) = file_sha256(&path).map_err(|e| DatasetsError::io(&path, e))?;
    let fit = &shards[spec.index].manifest;
    let manifest = LabelsManifest {
        format: LABELS_FORMAT.to_string(),
        dataset_id: fit.dataset_id.clone(),
        version: version.to_string(),
        tool_version: env!("CARGO_PKG_VERSION").to_string(),
        format_version: FORMAT_VERSION,
        study_digest: fit.study_digest.clone(),
        shard: spec.index,
        shards: spec.count,
        union: UnionIdentity::of(&labelling),
        users: users.clone(),
        labels: FileEntry {
            path: LABEL_CHUNKS.to_string(),
            sha256,
            bytes,
            rows: Some((users.len() * labelling.union.len()) as u64),
            schema_fingerprint: None,
        },
    };
    let text = serde_json::to_string_pretty(&manifest)
        .map_err(|e| DatasetsError::io(dir, std::io::Error::other(e)))?
        + "\n";
    let path = dir.join(LABELS_MANIFEST);
    std::fs::write(&path, &text).map_err(|e| DatasetsError::io(&path, e))?;
    staging.publish()?;
    Ok(ShardSummary {
        dir: target,
        users: users.len(),
        frames: 0,
    })
}

/// Every user's `label` chunk from the N labels shards, in each fit shard's user order,
/// each shard checked against its fit shard and against `labelling` (the Θ_union the
/// merge computes).
pub(super) fn read_label_shards(
    shards_dir: &Path,
    shards: &[Shard],
    labelling: &Labelling,
) -> Result<Vec<Vec<EncodedChunk>>, DatasetsError> {
    let union = UnionIdentity::of(labelling);
    shards
        .par_iter()
        .map(|shard| read_label_shard(shards_dir, shard, &union))
        .collect()
}

fn read_label_shard(
    shards_dir: &Path,
    shard: &Shard,
    union: &UnionIdentity,
) -> Result<Vec<EncodedChunk>, DatasetsError> {
    let m = &shard.manifest;
    let spec = ShardSpec {
        index: m.shard,
        count: m.shards,
    };
    let dir = shards_dir.join(dir_name(spec));
    let path = dir.join(LABELS_MANIFEST);
    let rerun = format!("run `datagrace release RAW --shard {spec} --phase labels --out SHARDS`");
    let text = std::fs::read_to_string(&path).map_err(|e| {
        refuse(
            &path,
            format!(
                "cannot be read ({e}): the labels phase of shard {spec} is not whole — {rerun}"
            ),
        )
    })?;
    let lm: LabelsManifest = serde_json::from_str(&text)
        .map_err(|e| refuse(&path, format!("not a labels shard manifest: {e}")))?;
    let problem = if lm.format != LABELS_FORMAT {
        Some(format!("format `{}`, not {LABELS_FORMAT}", lm.format))
    } else if (lm.shard, lm.shards) != (m.shard, m.shards) {
        Some(format!(
            "labels.json says it is shard {}/{}: a shard renamed or copied",
            lm.shard, lm.shards
        ))
    } else if lm.tool_version != m.tool_version
        || lm.format_version != m.format_version
        || lm.version != m.version
        || lm.study_digest != m.study_digest
    {
        Some(format!(
            "computed for another fit phase (datagrace {}, format {}, version {}, study digest {}): {rerun}",
            lm.tool_version, lm.format_version, lm.version, lm.study_digest
        ))
    } else if &lm.union != union {
        Some(format!(
            "computed over another Θ_union ({} points, SHA-256 {}) than the mesh shards' ({} points, {}): {rerun}",
            lm.union.points, lm.union.sha256, union.points, union.sha256
        ))
    } else if lm.users != m.users {
        Some(format!(
            "covers other users than shard {spec}'s fit phase: {rerun}"
        ))
    } else {
        None
    };
    if let Some(p) = problem {
        return Err(refuse(&dir, p));
    }
    let file = dir.join(&lm.labels.path);
    let bytes = std::fs::read(&file).map_err(|e| DatasetsError::io(&file, e))?;
    let (sha256, size) = (bytes_sha256(&bytes), bytes.len() as u64);
    if sha256 != lm.labels.sha256 || size != lm.labels.bytes {
        return Err(refuse(
            &file,
            format!(
                "is damaged: SHA-256 {sha256} ({size} bytes), labels.json says {} ({} bytes): {rerun}",
                lm.labels.sha256, lm.labels.bytes
            ),
        ));
    }
    let chunks = read_label_chunks(&Bytes::from(bytes))
        .map_err(|e| refuse(&file, format!("not a labels shard's chunks ({e}): {rerun}")))?;
    if chunks.len() != m.users.len() {
        return Err(refuse(
            &file,
            format!(
                "holds {} users' labels, labels.json lists {}: {rerun}",
                chunks.len(),
                m.users.len()
            ),
        ));
    }
    Ok(chunks)
}
