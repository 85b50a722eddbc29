//! The mesh phase of a sharded release: `release RAW --shard K/N --phase mesh --out SHARDS`
//! reduces Θ_bound from the N fit shards' shard.json (a few numbers each), evaluates the
//! fROM of shard K's users on that mesh and writes `SHARDS/mesh-K-of-N/`: memberships.bin,
//! each user's zstd-packed mesh bits in user order, and mesh.json, which says what they
//! are, where each user's bytes lie and the file's SHA-256. The merge ORs them into
//! Θ_union and gathers every user's labels from them, so no model is evaluated twice.

use super::merge::{check_cut_from, check_made_alike, check_parts, find_shards, Shard};
use super::part::read_part_model;
use super::{Bounds, ShardSpec, ShardSummary, PARTS_DIR};
use crate::membership::Membership;
use crate::release::cache::Cache;
use crate::release::content::study_digest;
use crate::release::progress::Progress;
use crate::release::{refuse, Version};
use crate::DatasetsError;
use from::grid::Mesh;
use ingest::angle_series::dof_columns;
use ingest::RawStudy;
use rayon::prelude::*;
use schema::manifest::{FileEntry, FORMAT_VERSION};
use schema::output::StagedDir;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

pub const MESH_FORMAT: &str = "datagrace-mesh-1";
pub const MESH_MANIFEST: &str = "mesh.json";
pub const MEMBERSHIPS: &str = "memberships.bin";

/// mesh.json: the memberships of one shard's users and what they were computed from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeshManifest {
    pub format: String,
    pub dataset_id: String,
    pub version: String,
    pub tool_version: String,
    pub format_version: u32,
    pub study_digest: String,
    pub shard: usize,
    pub shards: usize,
    /// Θ_bound, reduced from every fit shard's bounds.
    pub bounds: Bounds,
    pub steps: usize,
    /// Each user's bytes in memberships.bin, in user order.
    pub users: Vec<MembershipEntry>,
    pub memberships: FileEntry,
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
fn release_mesh(shards: &[Shard], raw: &RawStudy) -> Result<Mesh, DatasetsError> {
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
    if target.exists() {
        return Err(refuse(
            &target,
            "this mesh shard exists; a shard is never overwritten — remove it to compute it again",
        ));
    }
    let shards = find_shards(out)?;
    if shards.len() != spec.count {
        return Err(refuse(
            out,
            format!(
                "holds the fit shards of {} tasks, not {}: run the fit phase with --shard K/{}",
                shards.len(),
                spec.count,
                spec.count
            ),
        ));
    }
    let raw = RawStudy::open(raw_dir)?;
    let digest = study_digest(&raw)?;
    for shard in &shards {
        check_made_alike(shard, &shards[0], &version)?;
        check_cut_from(shard, &raw, &digest)?;
    }
    let mesh = release_mesh(&shards, &raw)?;
    let own = &shards[spec.index];
    check_parts(own)?;
    let dofs = dof_columns(raw.study.kinematics.convention);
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
            let model = read_part_model(&own.dir.join(PARTS_DIR).join(user), &dofs)?;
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
    let (mut bytes, mut entries) = (Vec::new(), Vec::new());
    for (user, m) in users.iter().zip(&memberships) {
        entries.push(MembershipEntry {
            user: user.clone(),
            offset: bytes.len() as u64,
            bytes: m.packed().len() as u64,
        });
        bytes.extend_from_slice(m.packed());
    }
    let path = dir.join(MEMBERSHIPS);
    std::fs::write(&path, &bytes).map_err(|e| DatasetsError::io(&path, e))?;
    let manifest = MeshManifest {
        format: MESH_FORMAT.to_string(),
        dataset_id: own.manifest.dataset_id.clone(),
        version: version.to_string(),
        tool_version: env!("CARGO_PKG_VERSION").to_string(),
        format_version: FORMAT_VERSION,
        study_digest: digest,
        shard: spec.index,
        shards: spec.count,
        bounds: Bounds {
            min: mesh.min,
            max: mesh.max,
        },
        steps: mesh.steps,
        users: entries,
        memberships: FileEntry {
            path: MEMBERSHIPS.to_string(),
            sha256: schema::digest::bytes_sha256(&bytes),
            bytes: bytes.len() as u64,
            rows: None,
            schema_fingerprint: None,
        },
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

/// Every user's membership from the N mesh shards beside the fit shards, each checked
/// against its fit shard and against `mesh` (the Θ_bound the merge computes).
pub(super) fn read_memberships(
    shards_dir: &Path,
    shards: &[Shard],
    mesh: &Mesh,
) -> Result<BTreeMap<String, Membership>, DatasetsError> {
    let read: Vec<Vec<(String, Membership)>> = shards
        .par_iter()
        .map(|shard| read_mesh_shard(shards_dir, shard, mesh))
        .collect::<Result<_, _>>()?;
    Ok(read.into_iter().flatten().collect())
}

fn read_mesh_shard(
    shards_dir: &Path,
    shard: &Shard,
    mesh: &Mesh,
) -> Result<Vec<(String, Membership)>, DatasetsError> {
    let m = &shard.manifest;
    let spec = ShardSpec {
        index: m.shard,
        count: m.shards,
    };
    let dir = shards_dir.join(dir_name(spec));
    let path = dir.join(MESH_MANIFEST);
    let rerun = format!("run `datagrace release RAW --shard {spec} --phase mesh --out SHARDS`");
    let text = std::fs::read_to_string(&path).map_err(|e| {
        refuse(
            &path,
            format!("cannot be read ({e}): the mesh phase of shard {spec} is not whole — {rerun}"),
        )
    })?;
    let mm: MeshManifest = serde_json::from_str(&text)
        .map_err(|e| refuse(&path, format!("not a mesh shard manifest: {e}")))?;
    let wanted = Bounds {
        min: mesh.min,
        max: mesh.max,
    };
    let problem = if mm.format != MESH_FORMAT {
        Some(format!("format `{}`, not {MESH_FORMAT}", mm.format))
    } else if (mm.shard, mm.shards) != (m.shard, m.shards) {
        Some(format!(
            "mesh.json says it is shard {}/{}: a shard renamed or copied",
            mm.shard, mm.shards
        ))
    } else if mm.tool_version != m.tool_version
        || mm.format_version != m.format_version
        || mm.version != m.version
        || mm.study_digest != m.study_digest
    {
        Some(format!(
            "computed for another fit phase (datagrace {}, format {}, version {}, study digest {}): {rerun}",
            mm.tool_version, mm.format_version, mm.version, mm.study_digest
        ))
    } else if mm.bounds != wanted || mm.steps != mesh.steps {
        Some(format!(
            "computed on another Θ_bound ({:?}, {} steps) than the shards' ({wanted:?}): {rerun}",
            mm.bounds, mm.steps
        ))
    } else if mm.users.iter().map(|u| &u.user).ne(m.users.iter()) {
        Some(format!(
            "covers other users than shard {spec}'s fit phase: {rerun}"
        ))
    } else {
        None
    };
    if let Some(p) = problem {
        return Err(refuse(&dir, p));
    }
    let bin = dir.join(MEMBERSHIPS);
    let bytes = std::fs::read(&bin).map_err(|e| DatasetsError::io(&bin, e))?;
    let (sha256, size) = (schema::digest::bytes_sha256(&bytes), bytes.len() as u64);
    if sha256 != mm.memberships.sha256 || size != mm.memberships.bytes {
        return Err(refuse(
            &bin,
            format!(
                "is damaged: SHA-256 {sha256} ({size} bytes), mesh.json says {} ({} bytes): {rerun}",
                mm.memberships.sha256, mm.memberships.bytes
            ),
        ));
    }
    mm.users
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
            Ok((
                u.user.clone(),
                Membership::from_packed(bytes[range.0..range.1].to_vec()),
            ))
        })
        .collect()
}
