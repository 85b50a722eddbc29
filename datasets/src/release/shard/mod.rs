//! Sharded releases (docs/scaling.md), in three phases of N tasks each. `release --shard
//! K/N` (phase `fit`) computes the per-user parts — take, QC, angles, fROM fit — of the
//! users whose position in the sorted user list is ≡ K (mod N) and writes them as
//! `SHARDS/shard-K-of-N/`: a part.json and encoded frames per user, and shard.json with
//! the users' Θ_bound. Once all N are whole, `release --shard K/N --phase mesh` reduces
//! Θ_bound from the N shard.json and evaluates shard K's models on the mesh
//! (`SHARDS/mesh-K-of-N/`, with the shard's share of Θ_union); once all N of those are,
//! `--phase labels` ORs them into Θ_union and encodes shard K's label chunks and its share
//! of grid.parquet (`SHARDS/labels-K-of-N/`). `merge` checks that the three phases are
//! whole and of one study, tool and format, splices the frames, label chunks and grid row
//! groups and seals a release byte-identical to the one-machine one.

mod labels;
pub(crate) mod listed;
mod merge;
mod mesh;
pub(crate) mod part;

use super::cache::Cache;
use super::content::{check_tables, study_digest, user_parts};
use super::progress::Progress;
use super::{refuse, Version, GRID_STEPS};
use crate::DatasetsError;
use ingest::RawStudy;
pub use labels::build_labels_shard;
use listed::ListedFile;
pub use merge::merge_shards;
pub use mesh::build_mesh_shard;
use schema::manifest::FORMAT_VERSION;
use schema::output::StagedDir;
use schema::raw::Session;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What shard.json's `format` says.
pub const SHARD_FORMAT: &str = "datagrace-shard-6";
pub const SHARD_MANIFEST: &str = "shard.json";
const PARTS_DIR: &str = "parts";

/// Shard K of N (`K/N` on the command line, K from 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShardSpec {
    pub index: usize,
    pub count: usize,
}

/// Text that is not a shard `K/N` with K < N.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{0}` is not K/N with 0 ≤ K < N (e.g. 0/4)")]
pub struct NotAShard(pub String);

/// Text that is none of the shard phases.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{0}` is not a shard phase: fit, mesh or labels")]
pub struct UnknownPhase(pub String);

impl std::str::FromStr for ShardSpec {
    type Err = NotAShard;

    fn from_str(s: &str) -> Result<ShardSpec, NotAShard> {
        let usage = || NotAShard(s.to_string());
        let (k, n) = s.split_once('/').ok_or_else(usage)?;
        let (index, count) = (
            k.parse().map_err(|_| usage())?,
            n.parse().map_err(|_| usage())?,
        );
        if index >= count {
            return Err(usage());
        }
        Ok(ShardSpec { index, count })
    }
}

/// Which of the three per-user phases a shard task computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ShardPhase {
    /// Take, QC, angles and fROM fit, and the users' Θ_bound.
    #[default]
    Fit,
    /// The fROM of each user on the Θ_bound mesh, once every fit shard is whole.
    Mesh,
    /// Each user's labels at Θ_union, encoded, once every mesh shard is whole.
    Labels,
}

impl std::str::FromStr for ShardPhase {
    type Err = UnknownPhase;

    fn from_str(s: &str) -> Result<ShardPhase, UnknownPhase> {
        match s {
            "fit" => Ok(ShardPhase::Fit),
            "mesh" => Ok(ShardPhase::Mesh),
            "labels" => Ok(ShardPhase::Labels),
            _ => Err(UnknownPhase(s.to_string())),
        }
    }
}

impl std::fmt::Display for ShardSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl ShardSpec {
    /// `shard-K-of-N`.
    pub fn dir_name(self) -> String {
        format!("shard-{}-of-{}", self.index, self.count)
    }

    fn from_dir_name(name: &str) -> Option<ShardSpec> {
        let (k, n) = name.strip_prefix("shard-")?.split_once("-of-")?;
        let spec = ShardSpec {
            index: k.parse().ok()?,
            count: n.parse().ok()?,
        };
        (spec.index < spec.count && spec.dir_name() == name).then_some(spec)
    }

    /// The usable sessions of this shard: those whose user's position in the sorted user
    /// list is ≡ K (mod N), in user order.
    pub fn sessions(self, raw: &RawStudy) -> Vec<&Session> {
        let mut sessions: Vec<&Session> = raw.usable_sessions().collect();
        sessions.sort_by_key(|s| s.user());
        sessions
            .into_iter()
            .skip(self.index)
            .step_by(self.count)
            .collect()
    }
}

/// shard.json: what a shard covers and what it was cut from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardManifest {
    pub format: String,
    pub dataset_id: String,
    /// The release version the shard was cut for.
    pub version: String,
    pub tool_version: String,
    pub format_version: u32,
    /// Where the shard read the raw study: what `merge` reads unless given `--raw`.
    pub raw_dir: String,
    /// SHA-256 over the raw study's files besides the takes (study.toml, participants,
    /// sessions, score sheets).
    pub study_digest: String,
    pub shard: usize,
    pub shards: usize,
    /// The users covered, in user order.
    pub users: Vec<String>,
    /// Each user's part key in a `--cache` (docs/scaling.md), in user order; empty
    /// without one.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub cache_keys: Vec<String>,
    /// Per-DOF min and max over the users' usable frames: the shard's share of Θ_bound
    /// (none when no user has a usable frame).
    pub bounds: Option<Bounds>,
    /// Every part file, with its BLAKE3, relative to the shard directory.
    pub parts: Vec<ListedFile>,
}

/// A box in joint space: per-DOF min and max, degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    pub min: [f64; 4],
    pub max: [f64; 4],
}

impl Bounds {
    /// The box around `points`, if there are any.
    pub(crate) fn around<'a>(points: impl IntoIterator<Item = &'a [f64; 4]>) -> Option<Bounds> {
        let all: Vec<[f64; 4]> = points.into_iter().copied().collect();
        from::labels::theta_bound(std::iter::once(all.as_slice()), GRID_STEPS).map(|m| Bounds {
            min: m.min,
            max: m.max,
        })
    }

    /// Θ_bound: the box around every one of `boxes` (of users or of shards), meshed with
    /// [`GRID_STEPS`] per DOF; refused when none has a usable frame.
    pub(crate) fn mesh(
        boxes: impl IntoIterator<Item = Option<Bounds>>,
        raw: &RawStudy,
    ) -> Result<from::grid::Mesh, DatasetsError> {
        let bounds = boxes
            .into_iter()
            .fold(None, Bounds::join)
            .ok_or_else(|| refuse(&raw.dir, "no usable frames"))?;
        Ok(from::grid::Mesh {
            min: bounds.min,
            max: bounds.max,
            steps: GRID_STEPS,
        })
    }

    /// The box around both.
    pub(crate) fn join(a: Option<Bounds>, b: Option<Bounds>) -> Option<Bounds> {
        match (a, b) {
            (Some(a), Some(b)) => Bounds::around(&[a.min, a.max, b.min, b.max]),
            (a, b) => a.or(b),
        }
    }
}

/// What a mesh or labels shard's manifest says it is and was computed from: its format
/// and its fit shard's identity. Flattened into mesh.json and labels.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhaseIdentity {
    pub format: String,
    pub dataset_id: String,
    pub version: String,
    pub tool_version: String,
    pub format_version: u32,
    pub study_digest: String,
    pub shard: usize,
    pub shards: usize,
}

impl PhaseIdentity {
    /// The identity of a `format` shard computed from fit shard `fit` by this binary.
    pub(super) fn of(fit: &ShardManifest, format: &str) -> PhaseIdentity {
        PhaseIdentity {
            format: format.to_string(),
            dataset_id: fit.dataset_id.clone(),
            version: fit.version.clone(),
            tool_version: env!("CARGO_PKG_VERSION").to_string(),
            format_version: FORMAT_VERSION,
            study_digest: fit.study_digest.clone(),
            shard: fit.shard,
            shards: fit.shards,
        }
    }
}

/// A later phase's shard beside fit shard `fit`: its directory (`<phase>-K-of-N`), its
/// manifest `file` (of format `format`, whose identity `identity` gives) and the command
/// that computes it again. Refused, naming that command, when the manifest is missing,
/// unreadable, of another format or not of `fit`.
pub(super) fn open_phase<M: serde::de::DeserializeOwned>(
    shards_dir: &Path,
    fit: &ShardManifest,
    (phase, file, format): (&str, &str, &str),
    identity: impl Fn(&M) -> &PhaseIdentity,
) -> Result<(PathBuf, M, String), DatasetsError> {
    let spec = ShardSpec {
        index: fit.shard,
        count: fit.shards,
    };
    let dir = shards_dir.join(format!("{phase}-{}-of-{}", spec.index, spec.count));
    let path = dir.join(file);
    let rerun = format!("run `datagrace release RAW --shard {spec} --phase {phase} --out SHARDS`");
    let text = std::fs::read_to_string(&path).map_err(|e| {
        refuse(
            &path,
            format!(
                "cannot be read ({e}): the {phase} phase of shard {spec} is not whole — {rerun}"
            ),
        )
    })?;
    let manifest: M = serde_json::from_str(&text)
        .map_err(|e| refuse(&path, format!("not a {phase} shard manifest: {e}")))?;
    let id = identity(&manifest);
    let problem = if id.format != format {
        Some(format!("format `{}`, not {format}", id.format))
    } else if (id.shard, id.shards) != (fit.shard, fit.shards) {
        Some(format!(
            "{file} says it is shard {}/{}: a shard renamed or copied",
            id.shard, id.shards
        ))
    } else if id.tool_version != fit.tool_version
        || id.format_version != fit.format_version
        || id.version != fit.version
        || id.study_digest != fit.study_digest
    {
        Some(format!(
            "computed for another fit phase (datagrace {}, format {}, version {}, study digest {}): {rerun}",
            id.tool_version, id.format_version, id.version, id.study_digest
        ))
    } else {
        None
    };
    match problem {
        Some(p) => Err(refuse(&dir, p)),
        None => Ok((dir, manifest, rerun)),
    }
}

#[derive(Debug, Clone)]
pub struct ShardSummary {
    pub dir: PathBuf,
    pub users: usize,
    /// Frames read (the fit phase reads the takes; the mesh phase reads none).
    pub frames: usize,
}

/// Computes shard `spec` of the release of `raw_dir` into `out/shard-K-of-N/`, one chunk of
/// users (as many as threads) in memory at a time. An existing shard is never overwritten.
pub fn build_shard(
    raw_dir: &Path,
    version: Version,
    spec: ShardSpec,
    out: &Path,
    cache: Option<&Path>,
    progress: &dyn Progress,
) -> Result<ShardSummary, DatasetsError> {
    let target = out.join(spec.dir_name());
    if target.exists() {
        return Err(refuse(
            &target,
            "this shard exists; a shard is never overwritten — remove it to compute it again",
        ));
    }
    let raw = RawStudy::open(raw_dir)?;
    check_tables(&raw)?;
    let sessions = spec.sessions(&raw);
    std::fs::create_dir_all(out).map_err(|e| DatasetsError::io(out, e))?;
    let cache = cache.map(Cache::open).transpose()?;
    let staging = StagedDir::beside(&target)?;
    let dir = staging.path();
    let (mut parts, mut frames, mut bounds, mut cache_keys) = (Vec::new(), 0, None, Vec::new());
    progress.start("computing user parts", sessions.len() as u64);
    for chunk in sessions.chunks(rayon::current_num_threads().max(1)) {
        for (part, key) in user_parts(&raw, chunk, cache.as_ref(), progress)? {
            cache_keys.extend(key);
            let user_dir = dir.join(PARTS_DIR).join(part.take.user.to_string());
            parts.extend(part::write_part(&user_dir, dir, &part)?);
            frames += part.take.frames as usize;
            bounds = Bounds::join(bounds, part.take.bounds);
        }
    }
    progress.finish();
    let manifest = ShardManifest {
        format: SHARD_FORMAT.to_string(),
        dataset_id: raw.study.study.dataset_id.clone(),
        version: version.to_string(),
        tool_version: env!("CARGO_PKG_VERSION").to_string(),
        format_version: FORMAT_VERSION,
        raw_dir: std::path::absolute(raw_dir)
            .unwrap_or_else(|_| raw_dir.to_path_buf())
            .to_string_lossy()
            .into_owned(),
        study_digest: study_digest(&raw)?,
        shard: spec.index,
        shards: spec.count,
        users: sessions.iter().map(|s| s.user().to_string()).collect(),
        cache_keys,
        bounds,
        parts,
    };
    let text = serde_json::to_string_pretty(&manifest)
        .map_err(|e| DatasetsError::io(dir, std::io::Error::other(e)))?
        + "\n";
    let path = dir.join(SHARD_MANIFEST);
    std::fs::write(&path, text).map_err(|e| DatasetsError::io(&path, e))?;
    staging.publish()?;
    Ok(ShardSummary {
        dir: target,
        users: sessions.len(),
        frames,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shard_spec_reads_as_k_of_n_and_names_its_directory() {
        let spec: ShardSpec = "2/7".parse().unwrap();
        assert_eq!(spec, ShardSpec { index: 2, count: 7 });
        assert_eq!(spec.dir_name(), "shard-2-of-7");
        assert_eq!(ShardSpec::from_dir_name("shard-2-of-7"), Some(spec));
        for bad in ["7/7", "2", "2/", "/7", "x/7", "0/0"] {
            assert!(bad.parse::<ShardSpec>().is_err(), "{bad}");
        }
        for bad in ["shard-7-of-7", "shard-02-of-7", "shard-2-of-7x", "shard-2"] {
            assert_eq!(ShardSpec::from_dir_name(bad), None, "{bad}");
        }
    }
}
