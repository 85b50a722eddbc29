//! The mesh phase of a sharded release: `release RAW --shard K/N --phase mesh --out SHARDS`
//! reduces Θ_bound from the N fit shards' shard.json (a few numbers each), evaluates the
//! fROM of shard K's users on that mesh and writes `SHARDS/mesh-K-of-N/`: memberships.bin,
//! each user's zstd-packed mesh bits in user order; union.bin, their OR (the shard's share
//! of Θ_union); and mesh.json, which says what they are, where each user's bytes lie and
//! the files' SHA-256. The labels phase and the merge OR the N union.bin into Θ_union;
//! the labels phase gathers its users' labels from memberships.bin, so no model is
//! evaluated twice.

use super::listed::ListedFile;
use super::merge::{part_entries, start_later_phase, Shard};
use super::part::read_part_model;
use super::{open_phase, Bounds, PhaseIdentity, ShardSpec, ShardSummary, PARTS_DIR};
use crate::membership::{any, Membership};
use crate::release::cache::Cache;
use crate::release::progress::Progress;
use crate::release::{refuse, Version};
use crate::DatasetsError;
use from::grid::Mesh;
use from::labels::{or_into, Labelling};
use ingest::RawStudy;
use rayon::prelude::*;
use schema::output::StagedDir;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub const MESH_FORMAT: &str = "datagrace-mesh-3";
pub const MESH_MANIFEST: &str = "mesh.json";
pub const MEMBERSHIPS: &str = "memberships.bin";
pub const UNION: &str = "union.bin";

/// mesh.json: the memberships of one shard's users and what they were computed from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeshManifest {
    #[serde(flatten)]
    pub identity: PhaseIdentity,
    /// Θ_bound, reduced from every fit shard's bounds.
    pub bounds: Bounds,
    pub steps: usize,
    /// Each user's bytes in memberships.bin, in user order.
    pub users: Vec<MembershipEntry>,
    pub memberships: ListedFile,
    /// The OR of the users' memberships, packed as one.
    pub union: ListedFile,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MembershipEntry {
    pub user: String,
    pub offset: u64,
    pub bytes: u64,
}

/// `mesh-K-of-N`.
fn dir_name(spec: ShardSpec) -> String {
    format!("mesh-{}-of-{}", spec.index, spec.count)
}

/// Θ_bound meshed: the box around every fit shard's bounds.
pub(super) fn release_mesh(shards: &[Shard], raw: &RawStudy) -> Result<Mesh, DatasetsError> {
    Bounds::mesh(shards.iter().map(|s| s.manifest.bounds), raw)
}

/// Computes the mesh phase of shard `spec` into `out/mesh-K-of-N/`, once all N fit
/// shards in `out` are whole. An existing one is never overwritten.
pub fn build_mesh_shard(
    raw_dir: &Path,
    version: Version,
    spec: ShardSpec,
    out: &Path,
    cache: Option<&Path>,
    progress: &dyn Progress,
) -> Result<ShardSummary, DatasetsError> {
    let target = out.join(dir_name(spec));
    let (_, shards, mesh) = start_later_phase(raw_dir, &version, spec, out, &target, "mesh")?;
    let own = &shards[spec.index];
    let entries = part_entries(own)?;
    let users = &own.manifest.users;
    let cache = cache.map(Cache::open).transpose()?;
    // A cache's keys are those of the fit phase that wrote the parts.
    let keys = &own.manifest.cache_keys;
    let cache = cache.as_ref().filter(|_| keys.len() == users.len());
    progress.start("evaluating each fROM on the mesh", users.len() as u64);
    let memberships: Vec<Membership> = users
        .par_iter()
        .enumerate()
        .map(|(k, user)| {
            let dir = own.dir.join(PARTS_DIR).join(user);
            let model = read_part_model(&dir, user, Some(entries[k][0]))?;
            let compute = || Membership::of(&model, &mesh);
            let m = match cache {
                Some(cache) => cache.membership(&keys[k], &mesh, compute)?,
                None => compute(),
            };
            progress.advance(1);
            Ok(m)
        })
        .collect::<Result<_, DatasetsError>>()?;
    progress.finish();
    let staging = StagedDir::beside(&target)?;
    let dir = staging.path();
    let union = Membership::of_words(&any(&mesh, &memberships, &own.dir)?);
    let (mut bytes, mut entries) = (Vec::new(), Vec::new());
    for (user, m) in users.iter().zip(&memberships) {
        entries.push(MembershipEntry {
            user: user.clone(),
            offset: bytes.len() as u64,
            bytes: m.packed().len() as u64,
        });
        bytes.extend_from_slice(m.packed());
    }
    let memberships = write_file(dir, MEMBERSHIPS, &bytes)?;
    let union = write_file(dir, UNION, union.packed())?;
    let manifest = MeshManifest {
        identity: PhaseIdentity::of(&own.manifest, MESH_FORMAT),
        bounds: Bounds {
            min: mesh.min,
            max: mesh.max,
        },
        steps: mesh.steps,
        users: entries,
        memberships,
        union,
    };
    let text = serde_json::to_string_pretty(&manifest)
        .map_err(|e| DatasetsError::io(dir, std::io::Error::other(e)))?
        + "\n";
    let path = dir.join(MESH_MANIFEST);
    std::fs::write(&path, &text).map_err(|e| DatasetsError::io(&path, e))?;
    staging.publish()?;
    Ok(ShardSummary {
        dir: target,
        users: users.len(),
        frames: 0,
    })
}

fn write_file(dir: &Path, name: &str, bytes: &[u8]) -> Result<ListedFile, DatasetsError> {
    ListedFile::write(&dir.join(name), name.to_string(), bytes, None)
}

/// A mesh shard found beside its fit shard, its manifest read and checked.
pub(super) struct MeshShard {
    dir: PathBuf,
    manifest: MeshManifest,
    rerun: String,
}

/// Every fit shard's mesh shard, each checked against its fit shard and against `mesh`
/// (the Θ_bound computed from the fit shards).
pub(super) fn open_mesh_shards(
    shards_dir: &Path,
    shards: &[Shard],
    mesh: &Mesh,
) -> Result<Vec<MeshShard>, DatasetsError> {
    shards
        .iter()
        .map(|s| MeshShard::open(shards_dir, s, mesh))
        .collect()
}

/// Θ_union: the OR of every mesh shard's union.bin.
pub(super) fn union_of(mesh_shards: &[MeshShard], mesh: &Mesh) -> Result<Labelling, DatasetsError> {
    let unions: Vec<(Membership, &Path)> = mesh_shards
        .par_iter()
        .map(|m| {
            Ok((
                Membership::from_packed(m.read(&m.manifest.union)?),
                m.dir.as_path(),
            ))
        })
        .collect::<Result<_, DatasetsError>>()?;
    let words = mesh.len().div_ceil(64);
    let mut all = vec![0u64; words];
    for (union, dir) in &unions {
        or_into(&mut all, &union.bits(mesh, dir)?);
    }
    Ok(Labelling::from_any(mesh, &all))
}

impl MeshShard {
    fn open(shards_dir: &Path, shard: &Shard, mesh: &Mesh) -> Result<MeshShard, DatasetsError> {
        let m = &shard.manifest;
        let (dir, mm, rerun) = open_phase(
            shards_dir,
            m,
            ("mesh", MESH_MANIFEST, MESH_FORMAT),
            |mm: &MeshManifest| &mm.identity,
        )?;
        let wanted = Bounds {
            min: mesh.min,
            max: mesh.max,
        };
        let problem = if mm.bounds != wanted || mm.steps != mesh.steps {
            Some(format!(
                "computed on another Θ_bound ({:?}, {} steps) than the shards' ({wanted:?}): {rerun}",
                mm.bounds, mm.steps
            ))
        } else if mm.users.iter().map(|u| &u.user).ne(m.users.iter()) {
            Some(format!(
                "covers other users than shard {}/{}'s fit phase: {rerun}",
                m.shard, m.shards
            ))
        } else {
            None
        };
        match problem {
            Some(p) => Err(refuse(&dir, p)),
            None => Ok(MeshShard {
                dir,
                manifest: mm,
                rerun,
            }),
        }
    }

    pub(super) fn dir(&self) -> &Path {
        &self.dir
    }

    /// The bytes of one of the shard's files, checked against mesh.json.
    fn read(&self, entry: &ListedFile) -> Result<Vec<u8>, DatasetsError> {
        entry.read(&self.dir.join(&entry.path), MESH_MANIFEST, &self.rerun)
    }

    /// The shard's users' memberships, in user order.
    pub(super) fn memberships(&self) -> Result<Vec<Membership>, DatasetsError> {
        let bytes = self.read(&self.manifest.memberships)?;
        let path = self.dir.join(MESH_MANIFEST);
        self.manifest
            .users
            .iter()
            .map(|u| {
                let range = usize::try_from(u.offset)
                    .ok()
                    .zip(usize::try_from(u.offset + u.bytes).ok())
                    .filter(|(a, b)| a <= b && *b <= bytes.len())
                    .ok_or_else(|| {
                        refuse(
                            &path,
                            format!("{}'s bytes lie outside {MEMBERSHIPS}", u.user),
                        )
                    })?;
                Ok(Membership::from_packed(bytes[range.0..range.1].to_vec()))
            })
            .collect()
    }
}
