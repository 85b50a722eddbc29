//! `datagrace merge SHARDS --version X.Y.Z --out DIR`: the shards of one raw study checked
//! whole — all N present, each sealed, of the same study, tool, format and version, every
//! user exactly once — then the global steps and a release sealed as `release` seals one.

use super::mesh::read_memberships;
use super::part::{read_part, FRAMES_SUMMARY, PART_TABLES};
use super::{ShardManifest, ShardSpec, PARTS_DIR, SHARD_FORMAT, SHARD_MANIFEST};
use crate::release::content::{
    assemble, check_study, refuse_shared_takes, release_mesh, study_digest,
};
use crate::release::progress::Progress;
use crate::release::{refuse, seal, Plan, ReleaseOptions, ReleaseSummary, UserPart, Version};
use crate::DatasetsError;
use ingest::angle_series::dof_columns;
use ingest::RawStudy;
use rayon::prelude::*;
use schema::digest::file_sha256;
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
    progress.start("checking shard parts", shards.len() as u64);
    shards.par_iter().try_for_each(|s| {
        check_parts(s)?;
        progress.advance(1);
        Ok::<_, DatasetsError>(())
    })?;
    progress.finish();
    let parts = read_parts(&shards, &plan.raw, progress)?;
    refuse_shared_takes(&plan.raw, &parts)?;
    let mesh = release_mesh(&plan.raw, &parts)?;
    progress.start("reading memberships", 1);
    let mut read = read_memberships(shards_dir, &shards, &mesh)?;
    progress.finish();
    let memberships = parts
        .iter()
        .map(|p| read.remove(&p.take.user.to_string()))
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| refuse(shards_dir, "a user's mesh membership is missing"))?;
    let content = assemble(plan.raw, scored, parts, mesh, memberships, progress)?;
    seal(content, plan.sealing, options, progress)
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

/// Every part each user needs is listed, and every listed part has its recorded bytes.
pub(super) fn check_parts(shard: &Shard) -> Result<(), DatasetsError> {
    let m = &shard.manifest;
    let listed: BTreeMap<&str, &schema::manifest::FileEntry> =
        m.parts.iter().map(|p| (p.path.as_str(), p)).collect();
    for user in &m.users {
        let files = PART_TABLES.map(|t| t.file_name());
        for file in files.iter().map(String::as_str).chain([FRAMES_SUMMARY]) {
            let path = format!("{PARTS_DIR}/{user}/{file}");
            if !listed.contains_key(path.as_str()) {
                return Err(shard_error(
                    shard,
                    format!("shard.json lists no part {path}"),
                ));
            }
        }
    }
    for entry in &m.parts {
        let path = shard.dir.join(&entry.path);
        let (sha256, bytes) = file_sha256(&path)
            .map_err(|e| shard_error(shard, format!("part {}: {e}", entry.path)))?;
        if sha256 != entry.sha256 || bytes != entry.bytes {
            return Err(shard_error(
                shard,
                format!(
                    "part {} is damaged: SHA-256 {sha256} ({bytes} bytes), shard.json says {} ({} bytes)",
                    entry.path, entry.sha256, entry.bytes
                ),
            ));
        }
    }
    Ok(())
}

/// Every user's part, in session order (the order of the one-machine release).
fn read_parts(
    shards: &[Shard],
    raw: &RawStudy,
    progress: &dyn Progress,
) -> Result<Vec<UserPart>, DatasetsError> {
    let convention = raw.study.kinematics.convention;
    let dofs = dof_columns(convention);
    let home: BTreeMap<String, &Shard> = shards
        .iter()
        .flat_map(|s| s.manifest.users.iter().map(move |u| (u.clone(), s)))
        .collect();
    let sessions: Vec<_> = raw.usable_sessions().collect();
    progress.start("reading user parts", sessions.len() as u64);
    let parts: Vec<UserPart> = sessions
        .par_iter()
        .map(|s| {
            let user = s.user();
            let shard = home[&user.to_string()];
            let dir = shard.dir.join(PARTS_DIR).join(user.to_string());
            let part = read_part(&dir, &user, &dofs)?;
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
