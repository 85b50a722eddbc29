//! `datagrace merge SHARDS --version X.Y.Z --out DIR`: the shards of one raw study checked
//! whole — all N present, each sealed, of the same study, tool, format and version, every
//! user exactly once — then the global steps and a release sealed as `release` seals one.

use super::labels::read_label_shards;
use super::listed::ListedFile;
use super::mesh::{open_mesh_shards, union_of};
use super::part::{listed_part, read_part};
use super::{ShardManifest, ShardSpec, PARTS_DIR, SHARD_FORMAT, SHARD_MANIFEST};
use crate::release::content::{
    assemble, check_study, refuse_shared_takes, release_mesh, study_digest,
};
use crate::release::progress::Progress;
use crate::release::{
    refuse, seal, GridSource, LabelSource, Plan, ReleaseOptions, ReleaseSummary, UserPart, Version,
};
use crate::DatasetsError;
use ingest::RawStudy;
use parquet_out::chunks::EncodedChunk;
use rayon::prelude::*;
use schema::manifest::FORMAT_VERSION;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A shard found in SHARDS, its manifest read.
pub(super) struct Shard {
    pub dir: PathBuf,
    pub manifest: ShardManifest,
}

pub fn merge_shards(
    shards_dir: &Path,
    raw_dir: Option<&Path>,
    options: &ReleaseOptions,
    progress: &dyn Progress,
) -> Result<ReleaseSummary, DatasetsError> {
    let shards = find_shards(shards_dir)?;
    for shard in &shards {
        check_made_alike(shard, &shards[0], &options.version)?;
    }
    let raw_dir = raw_dir.map_or_else(
        || PathBuf::from(&shards[0].manifest.raw_dir),
        Path::to_path_buf,
    );
    let plan = Plan::new(RawStudy::open(&raw_dir)?, options)?;
    progress.start("checking the study", 1);
    let scored = check_study(&plan.raw)?;
    progress.finish();
    let digest = study_digest(&plan.raw)?;
    for shard in &shards {
        check_cut_from(shard, &plan.raw, &digest)?;
    }
    let parts = read_parts(&shards, &plan.raw, progress)?;
    refuse_shared_takes(&plan.raw, &parts)?;
    let mesh = release_mesh(&plan.raw, &parts)?;
    progress.start("finding Θ_union", 1);
    let mesh_shards = open_mesh_shards(shards_dir, &shards, &mesh)?;
    let labelling = union_of(&mesh_shards, &mesh)?;
    progress.finish();
    progress.start("reading label chunks and grid row groups", 1);
    let (chunks, grid) = read_label_shards(shards_dir, &shards, &labelling, &plan.raw)?;
    let mut chunks: BTreeMap<&str, EncodedChunk> = chunks
        .into_iter()
        .zip(&shards)
        .flat_map(|(chunks, s)| s.manifest.users.iter().map(String::as_str).zip(chunks))
        .collect();
    progress.finish();
    let labels = parts
        .iter()
        .map(|p| {
            chunks
                .remove(p.take.user.to_string().as_str())
                .map(|chunk| LabelSource::Encoded(Box::new(chunk)))
        })
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| refuse(shards_dir, "a user's label chunk is missing"))?;
    let content = assemble(
        plan.raw,
        scored,
        parts,
        labelling,
        labels,
        GridSource::Encoded(grid),
    )?;
    seal(content, plan.sealing, options, progress)
}

/// The N fit shards in `out` a phase-2 or phase-3 task of `spec` needs: all N of
/// `spec`'s N, whole, alike, cut for `version` from `raw` as it is now.
pub(super) fn whole_fit_shards(
    out: &Path,
    spec: ShardSpec,
    raw: &RawStudy,
    version: &Version,
) -> Result<Vec<Shard>, DatasetsError> {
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
    let digest = study_digest(raw)?;
    for shard in &shards {
        check_made_alike(shard, &shards[0], version)?;
        check_cut_from(shard, raw, &digest)?;
    }
    Ok(shards)
}

/// What a mesh or labels task of `spec` starts from: the raw study, the N whole fit shards
/// in `out` and their Θ_bound meshed; refused first when its own `target` exists.
pub(super) fn start_later_phase(
    raw_dir: &Path,
    version: &Version,
    spec: ShardSpec,
    out: &Path,
    target: &Path,
    phase: &str,
) -> Result<(RawStudy, Vec<Shard>, from::grid::Mesh), DatasetsError> {
    if target.exists() {
        return Err(refuse(
            target,
            format!("this {phase} shard exists; a shard is never overwritten — remove it to compute it again"),
        ));
    }
    let raw = RawStudy::open(raw_dir)?;
    let shards = whole_fit_shards(out, spec, &raw, version)?;
    let mesh = super::mesh::release_mesh(&shards, &raw)?;
    Ok((raw, shards, mesh))
}

fn shard_error(shard: &Shard, message: impl Into<String>) -> DatasetsError {
    refuse(&shard.dir, message)
}

/// Every `shard-K-of-N` directory of SHARDS, in K order; all N of one N, none missing.
pub(super) fn find_shards(shards_dir: &Path) -> Result<Vec<Shard>, DatasetsError> {
    let entries = std::fs::read_dir(shards_dir).map_err(|e| DatasetsError::io(shards_dir, e))?;
    let mut found: BTreeMap<(usize, usize), PathBuf> = BTreeMap::new();
    for entry in entries {
        let entry = entry.map_err(|e| DatasetsError::io(shards_dir, e))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if !name.starts_with("shard-") {
            continue;
        }
        let spec = ShardSpec::from_dir_name(&name).ok_or_else(|| {
            refuse(
                &entry.path(),
                "not a shard directory name: shard-K-of-N with K < N",
            )
        })?;
        found.insert((spec.count, spec.index), entry.path());
    }
    let counts: Vec<usize> = found.keys().map(|(n, _)| *n).collect();
    let Some(&n) = counts.first() else {
        return Err(refuse(
            shards_dir,
            "holds no shard-K-of-N directory: run `datagrace release RAW --shard K/N --out SHARDS` first",
        ));
    };
    if let Some((&(other, k), path)) = found.iter().find(|((c, _), _)| *c != n) {
        return Err(refuse(
            path,
            format!(
                "shard {k} of {other} beside shards of {n}: one merge takes the shards of one N"
            ),
        ));
    }
    if let Some(k) = (0..n).find(|k| !found.contains_key(&(n, *k))) {
        return Err(refuse(
            &shards_dir.join(ShardSpec { index: k, count: n }.dir_name()),
            format!("shard {k} of {n} is missing: run `datagrace release RAW --shard {k}/{n} --out SHARDS`"),
        ));
    }
    found.into_values().map(|dir| open_shard(&dir)).collect()
}

fn open_shard(dir: &Path) -> Result<Shard, DatasetsError> {
    let path = dir.join(SHARD_MANIFEST);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        refuse(
            &path,
            format!("cannot be read ({e}): the shard is not sealed — compute it again"),
        )
    })?;
    let manifest: ShardManifest = serde_json::from_str(&text)
        .map_err(|e| refuse(&path, format!("not a shard manifest: {e}")))?;
    Ok(Shard {
        dir: dir.to_path_buf(),
        manifest,
    })
}

/// The shard says it is the shard its directory names, of this tool and format, cut for
/// this version, and of the same study as the first shard.
pub(super) fn check_made_alike(
    shard: &Shard,
    first: &Shard,
    version: &Version,
) -> Result<(), DatasetsError> {
    let m = &shard.manifest;
    let name = ShardSpec {
        index: m.shard,
        count: m.shards,
    }
    .dir_name();
    let problem = if m.format != SHARD_FORMAT {
        Some(format!("format `{}`, not {SHARD_FORMAT}", m.format))
    } else if shard
        .dir
        .file_name()
        .is_none_or(|n| n.to_string_lossy() != name)
    {
        Some(format!(
            "shard.json says it is {name}: a shard renamed or copied"
        ))
    } else if m.tool_version != env!("CARGO_PKG_VERSION") || m.format_version != FORMAT_VERSION {
        Some(format!(
            "cut by datagrace {} (format {}); this is {} (format {FORMAT_VERSION}): cut it again",
            m.tool_version,
            m.format_version,
            env!("CARGO_PKG_VERSION")
        ))
    } else if m.version != version.to_string() {
        Some(format!("cut for version {}, not {version}", m.version))
    } else if m.study_digest != first.manifest.study_digest
        || m.dataset_id != first.manifest.dataset_id
    {
        Some(format!(
            "of another raw study than {} (dataset {}, study digest {})",
            first.dir.display(),
            m.dataset_id,
            m.study_digest
        ))
    } else {
        None
    };
    problem.map_or(Ok(()), |p| Err(shard_error(shard, p)))
}

/// The shard is of this raw study and covers exactly the users its K of N assigns.
pub(super) fn check_cut_from(
    shard: &Shard,
    raw: &RawStudy,
    digest: &str,
) -> Result<(), DatasetsError> {
    let m = &shard.manifest;
    if m.study_digest != digest {
        return Err(shard_error(
            shard,
            format!(
                "cut from another raw study than {} (study digest {}, the study's is {digest})",
                raw.dir.display(),
                m.study_digest
            ),
        ));
    }
    let spec = ShardSpec {
        index: m.shard,
        count: m.shards,
    };
    let expected: Vec<String> = spec
        .sessions(raw)
        .iter()
        .map(|s| s.user().to_string())
        .collect();
    if m.users != expected {
        let missing: Vec<&String> = expected.iter().filter(|u| !m.users.contains(u)).collect();
        let extra: Vec<&String> = m.users.iter().filter(|u| !expected.contains(u)).collect();
        return Err(shard_error(
            shard,
            format!(
                "covers the wrong users for shard {spec}: missing {missing:?}, not its own {extra:?}"
            ),
        ));
    }
    Ok(())
}

/// Each of the shard's users' two part files as shard.json lists them, in user order;
/// refused when one is not listed. Their bytes are checked as they are read.
pub(super) fn part_entries(shard: &Shard) -> Result<Vec<[&ListedFile; 2]>, DatasetsError> {
    let m = &shard.manifest;
    let listed: BTreeMap<&str, &ListedFile> =
        m.parts.iter().map(|p| (p.path.as_str(), p)).collect();
    m.users
        .iter()
        .map(|user| {
            let path = |name: &str| format!("{PARTS_DIR}/{user}/{name}");
            listed_part(|name| listed.get(path(name).as_str()).copied()).map_err(|name| {
                shard_error(shard, format!("shard.json lists no part {}", path(name)))
            })
        })
        .collect()
}

/// Every user's part, in session order (the order of the one-machine release).
fn read_parts(
    shards: &[Shard],
    raw: &RawStudy,
    progress: &dyn Progress,
) -> Result<Vec<UserPart>, DatasetsError> {
    let mut home: BTreeMap<String, (&Shard, [&ListedFile; 2])> = BTreeMap::new();
    for shard in shards {
        for (user, files) in shard.manifest.users.iter().zip(part_entries(shard)?) {
            home.insert(user.clone(), (shard, files));
        }
    }
    let sessions: Vec<_> = raw.usable_sessions().collect();
    progress.start("reading user parts", sessions.len() as u64);
    let parts: Vec<UserPart> = sessions
        .par_iter()
        .map(|s| {
            let user = s.user();
            let (shard, files) = home[&user.to_string()];
            let dir = shard.dir.join(PARTS_DIR).join(user.to_string());
            let part = read_part(&dir, &user, Some(files))?;
            if part.take.take_file != s.take_file {
                return Err(shard_error(
                    shard,
                    format!(
                        "{user}'s part holds {}, sessions.csv names {}",
                        part.take.take_file, s.take_file
                    ),
                ));
            }
            progress.advance(1);
            Ok(part)
        })
        .collect::<Result<_, DatasetsError>>()?;
    progress.finish();
    Ok(parts)
}
