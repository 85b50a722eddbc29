//! The labels phase of a sharded release: `release RAW --shard K/N --phase labels --out
//! SHARDS`, once all N mesh shards are whole, ORs their union.bin into Θ_union (one packed
//! bitset each), gathers each of shard K's users' labels at Θ_union from its membership
//! and encodes them as the `label` column chunk labels.parquet holds for that user; it also
//! encodes grid.parquet's row groups `g ≡ K (mod N)`, which depend on the mesh and Θ_union
//! only. It writes `SHARDS/labels-K-of-N/`: labels.parquet, the users' chunks as a Parquet
//! file of the one column `label`, a row group per user in user order; grid.parquet, its
//! share of grid.parquet's row groups in order; and labels.json, which says what they are,
//! the Θ_union they are over and the files' SHA-256. The merge splices their pages into
//! labels.parquet and grid.parquet and never gathers, encodes or compresses a label.

use super::listed::ListedFile;
use super::merge::{start_later_phase, Shard};
use super::mesh::{open_mesh_shards, union_of};
use super::{open_phase, PhaseIdentity, ShardSpec, ShardSummary};
use crate::grid_table::{
    encode_grid_row_groups, grid_row_group_count, read_grid_row_groups, GridRowGroup,
};
use crate::labels_table::{read_label_chunks, LabelsLayout, UnionIdentity};
use crate::release::progress::Progress;
use crate::release::{refuse, Version};
use crate::DatasetsError;
use arrow_schema::Schema;
use bytes::Bytes;
use from::grid::Mesh;
use from::labels::Labelling;
use ingest::angle_series::dof_columns;
use ingest::RawStudy;
use parquet::file::statistics::Statistics;
use parquet_out::chunks::EncodedChunk;
use parquet_out::ROWS_PER_GROUP;
use rayon::prelude::*;
use schema::output::StagedDir;
use schema::Table;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub const LABELS_FORMAT: &str = "datagrace-labels-2";
pub const LABELS_MANIFEST: &str = "labels.json";
pub const LABEL_CHUNKS: &str = "labels.parquet";
pub const GRID_ROW_GROUPS: &str = "grid.parquet";

/// labels.json: the label chunks of one shard's users and what they were computed from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LabelsManifest {
    #[serde(flatten)]
    pub identity: PhaseIdentity,
    /// The Θ_union the labels are over.
    pub union: UnionIdentity,
    /// The users, in user order: one row group each.
    pub users: Vec<String>,
    pub labels: ListedFile,
    /// grid.parquet's row groups `g ≡ K (mod N)`, in order.
    pub grid: ListedFile,
}

/// What the merge takes from one labels shard.
pub(super) struct LabelShard {
    /// The users' `label` chunks, in user order.
    pub chunks: Vec<EncodedChunk>,
    /// grid.parquet's row groups `g ≡ K (mod N)`, in order.
    pub grid: Vec<GridRowGroup>,
}

/// `labels-K-of-N`.
fn dir_name(spec: ShardSpec) -> String {
    format!("labels-{}-of-{}", spec.index, spec.count)
}

/// labels.parquet's layout over `labelling`'s Θ_union.
fn layout(raw: &RawStudy, labelling: &Labelling) -> Result<LabelsLayout, DatasetsError> {
    let schema = Table::Labels.schema(&dof_columns(raw.study.kinematics.convention));
    LabelsLayout::new(&schema, &labelling.union)
        .map_err(|e| DatasetsError::io(&raw.dir, std::io::Error::other(e)))
}

/// grid.parquet's row groups that shard `spec` encodes: `g ≡ K (mod N)`.
fn grid_share(spec: ShardSpec, mesh: &Mesh) -> Vec<usize> {
    (spec.index..grid_row_group_count(mesh))
        .step_by(spec.count)
        .collect()
}

fn grid_schema(raw: &RawStudy) -> Arc<Schema> {
    Arc::new(Table::Grid.schema(&dof_columns(raw.study.kinematics.convention)))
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
    let (raw, shards, mesh) = start_later_phase(raw_dir, &version, spec, out, &target, "labels")?;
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
    let share = grid_share(spec, &mesh);
    let grid = encode_grid_row_groups(&grid_schema(&raw), &mesh, &labelling, &share)
        .map_err(|e| DatasetsError::io(own.dir(), std::io::Error::other(e)))?;
    let staging = StagedDir::beside(&target)?;
    let dir = staging.path();
    let path = dir.join(LABEL_CHUNKS);
    let rows = Some((users.len() * labelling.union.len()) as u64);
    let file = layout
        .label_chunks_file(chunks)
        .map_err(|e| DatasetsError::io(&path, std::io::Error::other(e)))?;
    let labels = ListedFile::write(&path, LABEL_CHUNKS.to_string(), &file, rows)?;
    let grid_rows = Some(share.len() as u64);
    let grid = ListedFile::write(
        &dir.join(GRID_ROW_GROUPS),
        GRID_ROW_GROUPS.to_string(),
        &grid,
        grid_rows,
    )?;
    let fit = &shards[spec.index].manifest;
    let manifest = LabelsManifest {
        identity: PhaseIdentity::of(fit, LABELS_FORMAT),
        union: UnionIdentity::of(&labelling),
        users: users.clone(),
        labels,
        grid,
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

/// The N labels shards, in K order, each checked against its fit shard and against
/// `labelling` (the Θ_union the merge computes), and grid.parquet's row groups gathered
/// from them in order.
pub(super) fn read_label_shards(
    shards_dir: &Path,
    shards: &[Shard],
    labelling: &Labelling,
    raw: &RawStudy,
) -> Result<(Vec<Vec<EncodedChunk>>, Vec<GridRowGroup>), DatasetsError> {
    let union = UnionIdentity::of(labelling);
    let schema = grid_schema(raw);
    let read: Vec<LabelShard> = shards
        .par_iter()
        .map(|shard| read_label_shard(shards_dir, shard, &union, &labelling.mesh, &schema))
        .collect::<Result<_, _>>()?;
    let mut chunks = Vec::with_capacity(read.len());
    let mut shares = Vec::with_capacity(read.len());
    for shard in read {
        chunks.push(shard.chunks);
        shares.push(shard.grid.into_iter());
    }
    // Row group g is the (g / N)-th of shard g mod N.
    let n = shares.len().max(1);
    let grid = (0..grid_row_group_count(&labelling.mesh))
        .filter_map(|g| shares[g % n].next())
        .collect();
    Ok((chunks, grid))
}

fn read_label_shard(
    shards_dir: &Path,
    shard: &Shard,
    union: &UnionIdentity,
    mesh: &Mesh,
    schema: &Schema,
) -> Result<LabelShard, DatasetsError> {
    let m = &shard.manifest;
    let spec = ShardSpec {
        index: m.shard,
        count: m.shards,
    };
    let (dir, lm, rerun) = open_phase(
        shards_dir,
        m,
        ("labels", LABELS_MANIFEST, LABELS_FORMAT),
        |lm: &LabelsManifest| &lm.identity,
    )?;
    let problem = if &lm.union != union {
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
    let read = |entry: &ListedFile| -> Result<(PathBuf, Bytes), DatasetsError> {
        let file = dir.join(&entry.path);
        let bytes = entry.read(&file, LABELS_MANIFEST, &rerun)?;
        Ok((file, Bytes::from(bytes)))
    };
    let (file, bytes) = read(&lm.labels)?;
    let chunks = read_label_chunks(&bytes)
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
    let (file, bytes) = read(&lm.grid)?;
    let grid = read_grid_row_groups(&bytes, schema).map_err(|e| {
        refuse(
            &file,
            format!("not a labels shard's grid row groups ({e}): {rerun}"),
        )
    })?;
    let share = grid_share(spec, mesh);
    let rows = |g: usize| (mesh.len() - g * ROWS_PER_GROUP).min(ROWS_PER_GROUP) as i64;
    // Row group g holds the mesh points g·R … g·R + rows(g) − 1: grid_id's statistics say
    // which, every column its row count.
    let holds = |group: &GridRowGroup, g: usize| {
        let first = (g * ROWS_PER_GROUP) as i64;
        let ids = group.first().and_then(|c| match c.metadata().statistics() {
            Some(Statistics::Int32(v)) => Some((*v.min_opt()? as i64, *v.max_opt()? as i64)),
            _ => None,
        });
        ids == Some((first, first + rows(g) - 1))
            && group.iter().all(|c| c.metadata().num_values() == rows(g))
    };
    let whole =
        grid.len() == share.len() && grid.iter().zip(&share).all(|(group, &g)| holds(group, g));
    if !whole {
        return Err(refuse(
            &file,
            format!("does not hold grid.parquet's row groups {share:?} over this mesh: {rerun}"),
        ));
    }
    Ok(LabelShard { chunks, grid })
}
