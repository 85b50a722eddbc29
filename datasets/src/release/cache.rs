//! `release … --cache DIR` (and the shards'): every user's part, mesh membership and label
//! chunk, and grid.parquet's row groups, kept
//! under a digest of everything it depends on, so a rebuild recomputes only what a change
//! touches (docs/scaling.md, "Rebuilding"). An entry is trusted only when its files have
//! the digest its entry.json (or `.blake3`) lists and it was written by this tool and
//! format; anything
//! else is computed again and the entry replaced. What comes out of the cache is exactly
//! what would have been computed (a part reads back into the same values; a membership is
//! its bytes), so a cached release is byte-identical to one from scratch.
//!
//! - `parts/<key>/`: the user's part.json and frames.parquet ([`super::shard`]'s parts) and entry.json.
//!   The key covers the tool and format version, the user, the take's path and BLAKE3,
//!   the participant's row and the study.toml sections a part is computed from: the arm,
//!   `[markers]`, `[kinematics]`, `[qc]` and `[release]` (not `[dataset]`, the conditions
//!   or the instruments, which only the documents and scores read).
//! - `mesh/<key>.bin` and `.blake3`: the membership and its digest, keyed by its part's
//!   key and the mesh;
//! - `labels/<key>.bin` and `.blake3`: the user's `label` chunk over Θ_union, keyed by its
//!   membership's key and Θ_union's identity;
//! - `grid/<key>.bin` and `.blake3`: a row group of grid.parquet, keyed by the tool and
//!   format, the mesh, the row group and Θ_union's identity.
//!
//! A rebuild reads every take and every membership, so those are hashed with BLAKE3, not
//! SHA-256: the take's SHA-256, which the takes table publishes, is kept in its part.
//! - `takes/<name>.json`: a take's BLAKE3 with the file's identity when it was hashed
//!   (device, inode, size, modification and change times, as git's index and DVC keep
//!   them). The digest is used again only while all five are unchanged; a file changed in
//!   any way has a new change time, which no program can set back. A take changed within
//!   [`SETTLED`] of its hashing is not kept (git's "racy" entries), so a change in the
//!   same clock tick is never missed.

use super::shard::listed::ListedFile;
use super::shard::part::{listed_part, read_part, write_part};
use crate::labels_table::UnionIdentity;
use crate::membership::Membership;
use crate::release::UserPart;
use crate::DatasetsError;
use from::grid::Mesh;
use ingest::RawStudy;
use schema::digest::{bytes_blake3, file_blake3, text_sha256};
use schema::manifest::FORMAT_VERSION;
use schema::UserId;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

const CACHE_FORMAT: &str = "datagrace-cache-5";
const ENTRY: &str = "entry.json";
const SUBDIRS: [&str; 5] = ["parts", "mesh", "labels", "grid", "takes"];
/// How long a take must have been left alone before its digest is kept by its identity.
const SETTLED: std::time::Duration = std::time::Duration::from_secs(2);

/// A cache directory, and what it was asked for.
pub struct Cache {
    dir: PathBuf,
    counts: [AtomicUsize; 3],
}

/// How a release used its cache.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CacheUse {
    /// Entries read instead of computed.
    pub reused: usize,
    /// Entries computed because the cache had none.
    pub computed: usize,
    /// Entries found damaged or foreign, computed again and replaced.
    pub replaced: usize,
}

/// entry.json of a part: what the entry is and its files' digests.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct PartEntry {
    format: String,
    tool_version: String,
    format_version: u32,
    key: String,
    user: String,
    files: Vec<ListedFile>,
}

enum Found<T> {
    Hit(T),
    Missing,
    Damaged,
}

impl Cache {
    pub fn open(dir: &Path) -> Result<Cache, DatasetsError> {
        for sub in SUBDIRS {
            let d = dir.join(sub);
            std::fs::create_dir_all(&d).map_err(|e| DatasetsError::io(&d, e))?;
        }
        Ok(Cache {
            dir: dir.to_path_buf(),
            counts: Default::default(),
        })
    }

    pub fn used(&self) -> CacheUse {
        let [reused, computed, replaced] = &self.counts;
        CacheUse {
            reused: reused.load(Ordering::Relaxed),
            computed: computed.load(Ordering::Relaxed),
            replaced: replaced.load(Ordering::Relaxed),
        }
    }

    fn count<T>(&self, found: &Found<T>) {
        let slot = match found {
            Found::Hit(_) => 0,
            Found::Missing => 1,
            Found::Damaged => 2,
        };
        self.counts[slot].fetch_add(1, Ordering::Relaxed);
    }

    /// The part of `user` from its take at `take_file` (BLAKE3 `take_blake3`): the cached
    /// one, or `compute()`'s, which is then kept.
    pub fn part(
        &self,
        raw: &RawStudy,
        user: &UserId,
        take_file: &str,
        take_blake3: &str,
        compute: impl FnOnce() -> Result<UserPart, DatasetsError>,
    ) -> Result<(UserPart, String), DatasetsError> {
        let key = part_key(raw, user, take_file, take_blake3);
        let dir = self.dir.join("parts").join(&key);
        let found = self.read_part(&dir, &key, user);
        self.count(&found);
        if let Found::Hit(part) = found {
            return Ok((part, key));
        }
        let part = compute()?;
        self.store_part(&dir, &key, &part)?;
        Ok((part, key))
    }

    /// The BLAKE3 of the take at `path`: the one kept for it while the file is, by its
    /// identity, the file that was hashed; else hashed now (and kept once it has settled).
    pub fn take_blake3(&self, path: &Path) -> std::io::Result<String> {
        let Some(stamp) = FileStamp::of(path)? else {
            return file_blake3(path);
        };
        let memo = self
            .dir
            .join("takes")
            .join(format!("{}.json", bytes_blake3(stamp.path.as_bytes())));
        let kept = std::fs::read(&memo)
            .ok()
            .and_then(|text| serde_json::from_slice::<TakeDigest>(&text).ok())
            .filter(|d| d.stamp == stamp && d.check == d.checksum());
        if let Some(kept) = kept {
            return Ok(kept.blake3);
        }
        let blake3 = file_blake3(path)?;
        if stamp.settled() && FileStamp::of(path)?.as_ref() == Some(&stamp) {
            let mut digest = TakeDigest {
                stamp,
                blake3: blake3.clone(),
                check: String::new(),
            };
            digest.check = digest.checksum();
            if let Ok(text) = serde_json::to_vec(&digest) {
                // A digest that cannot be kept is hashed again next time: not an error.
                let staging = self.staging("take");
                if std::fs::write(&staging, text).is_ok() {
                    let _ = std::fs::rename(&staging, &memo);
                }
                let _ = std::fs::remove_file(&staging);
            }
        }
        Ok(blake3)
    }

    fn read_part(&self, dir: &Path, key: &str, user: &UserId) -> Found<UserPart> {
        let Ok(text) = std::fs::read_to_string(dir.join(ENTRY)) else {
            return if dir.exists() {
                Found::Damaged
            } else {
                Found::Missing
            };
        };
        let entry = serde_json::from_str::<PartEntry>(&text).ok().filter(|e| {
            e.format == CACHE_FORMAT
                && e.tool_version == env!("CARGO_PKG_VERSION")
                && e.format_version == FORMAT_VERSION
                && e.key == key
                && e.user == user.to_string()
        });
        let listed = entry
            .as_ref()
            .and_then(|e| listed_part(|name| e.files.iter().find(|f| f.path == name)).ok());
        match listed.map(|files| read_part(dir, user, Some(files))) {
            Some(Ok(part)) => Found::Hit(part),
            _ => Found::Damaged,
        }
    }

    fn store_part(&self, dir: &Path, key: &str, part: &UserPart) -> Result<(), DatasetsError> {
        let staging = self.staging(key);
        let files = write_part(&staging, &staging, part)?;
        let entry = PartEntry {
            format: CACHE_FORMAT.to_string(),
            tool_version: env!("CARGO_PKG_VERSION").to_string(),
            format_version: FORMAT_VERSION,
            key: key.to_string(),
            user: part.take.user.to_string(),
            files,
        };
        let text = serde_json::to_string_pretty(&entry)
            .map_err(|e| DatasetsError::io(&staging, std::io::Error::other(e)))?;
        write(&staging.join(ENTRY), text.as_bytes())?;
        replace(&staging, dir)
    }

    /// The membership on `mesh` of the part keyed `part_key`: the cached one, or
    /// `compute()`'s, which is then kept.
    pub fn membership(
        &self,
        part_key: &str,
        mesh: &Mesh,
        compute: impl FnOnce() -> Membership,
    ) -> Result<Membership, DatasetsError> {
        let key = membership_key(part_key, mesh);
        let bytes = self.blob("mesh", &key, || Ok(compute().packed().to_vec()))?;
        Ok(Membership::from_packed(bytes))
    }

    /// The `label` chunk over Θ_union (`union`) of the membership on `mesh` of the part
    /// keyed `part_key`, as a file of [`LabelsLayout::label_chunks_file`]: the cached one,
    /// or `compute()`'s, which is then kept.
    pub fn label_chunk(
        &self,
        part_key: &str,
        mesh: &Mesh,
        union: &UnionIdentity,
        compute: impl FnOnce() -> Result<Vec<u8>, DatasetsError>,
    ) -> Result<Vec<u8>, DatasetsError> {
        let key = text_sha256(&format!(
            "{CACHE_FORMAT}\nlabels\n{}\n{}\n{}",
            membership_key(part_key, mesh),
            union.points,
            union.sha256
        ));
        self.blob("labels", &key, compute)
    }

    /// Row group `group` of grid.parquet over `mesh` and Θ_union (`union`), as a file of
    /// `grid_table::encode_grid_row_groups`: the cached one, or `compute()`'s, which is then kept.
    pub fn grid_row_group(
        &self,
        group: usize,
        mesh: &Mesh,
        union: &UnionIdentity,
        compute: impl FnOnce() -> Result<Vec<u8>, DatasetsError>,
    ) -> Result<Vec<u8>, DatasetsError> {
        let key = text_sha256(&format!(
            "{CACHE_FORMAT}\ngrid\n{}\n{FORMAT_VERSION}\n{}\n{group}\n{}\n{}",
            env!("CARGO_PKG_VERSION"),
            mesh_text(mesh),
            union.points,
            union.sha256
        ));
        self.blob("grid", &key, compute)
    }

    /// The bytes kept as `<kind>/<key>.bin`, trusted when `.blake3` beside them is their
    /// digest; else `compute()`'s, which are then kept.
    fn blob(
        &self,
        kind: &str,
        key: &str,
        compute: impl FnOnce() -> Result<Vec<u8>, DatasetsError>,
    ) -> Result<Vec<u8>, DatasetsError> {
        let (bin, digest) = (
            self.dir.join(kind).join(format!("{key}.bin")),
            self.dir.join(kind).join(format!("{key}.blake3")),
        );
        let found = match (std::fs::read(&bin), std::fs::read_to_string(&digest)) {
            (Ok(bytes), Ok(digest)) if digest.trim() == bytes_blake3(&bytes) => Found::Hit(bytes),
            (Err(_), Err(_)) => Found::Missing,
            _ => Found::Damaged,
        };
        self.count(&found);
        if let Found::Hit(bytes) = found {
            return Ok(bytes);
        }
        let bytes = compute()?;
        let staging = self.staging(key);
        std::fs::create_dir_all(&staging).map_err(|e| DatasetsError::io(&staging, e))?;
        let (staged_bin, staged_digest) = (staging.join("bin"), staging.join("blake3"));
        write(&staged_bin, &bytes)?;
        write(&staged_digest, bytes_blake3(&bytes).as_bytes())?;
        rename(&staged_bin, &bin)?;
        rename(&staged_digest, &digest)?;
        let _ = std::fs::remove_dir(&staging);
        Ok(bytes)
    }

    /// A fresh directory to build an entry in, beside the entries.
    fn staging(&self, key: &str) -> PathBuf {
        static NEXT: AtomicUsize = AtomicUsize::new(0);
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        self.dir
            .join(format!(".staging-{key}-{}-{n}", std::process::id()))
    }
}

/// A file's identity: its absolute path, device, inode, size, and modification and change
/// times in nanoseconds.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
struct FileStamp {
    path: String,
    device: u64,
    inode: u64,
    bytes: u64,
    modified_ns: i128,
    changed_ns: i128,
}

impl FileStamp {
    /// `None` where the platform has no inode and change time.
    #[cfg(unix)]
    fn of(path: &Path) -> std::io::Result<Option<FileStamp>> {
        use std::os::unix::fs::MetadataExt;
        let meta = std::fs::metadata(path)?;
        let ns = |s: i64, n: i64| i128::from(s) * 1_000_000_000 + i128::from(n);
        Ok(Some(FileStamp {
            path: std::path::absolute(path)?.to_string_lossy().into_owned(),
            device: meta.dev(),
            inode: meta.ino(),
            bytes: meta.size(),
            modified_ns: ns(meta.mtime(), meta.mtime_nsec()),
            changed_ns: ns(meta.ctime(), meta.ctime_nsec()),
        }))
    }

    #[cfg(not(unix))]
    fn of(_: &Path) -> std::io::Result<Option<FileStamp>> {
        Ok(None)
    }

    /// Last changed at least [`SETTLED`] ago, by this machine's clock.
    fn settled(&self) -> bool {
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as i128);
        now - self.changed_ns >= SETTLED.as_nanos() as i128
    }
}

/// `takes/<name>.json`: a take's BLAKE3 and the identity of the file it was computed from;
/// `check` is the BLAKE3 of both, so a damaged record is never used.
#[derive(Debug, Serialize, Deserialize)]
struct TakeDigest {
    stamp: FileStamp,
    blake3: String,
    check: String,
}

impl TakeDigest {
    fn checksum(&self) -> String {
        let text = format!("{CACHE_FORMAT}\n{:?}\n{}", self.stamp, self.blake3);
        bytes_blake3(text.as_bytes())
    }
}

/// The mesh's bounds (as bits) and steps.
fn mesh_text(mesh: &Mesh) -> String {
    format!(
        "{:?}\n{:?}\n{}",
        mesh.min.map(f64::to_bits),
        mesh.max.map(f64::to_bits),
        mesh.steps
    )
}

/// The key of a membership: its part's key and the mesh.
fn membership_key(part_key: &str, mesh: &Mesh) -> String {
    text_sha256(&format!("{CACHE_FORMAT}\n{part_key}\n{}", mesh_text(mesh)))
}

/// The digest of everything a user's part is computed from.
fn part_key(raw: &RawStudy, user: &UserId, take_file: &str, take_blake3: &str) -> String {
    let s = &raw.study;
    text_sha256(&format!(
        "{CACHE_FORMAT}\n{}\n{FORMAT_VERSION}\n{user}\n{take_file}\n{take_blake3}\n{:?}\n{:?}\n{:?}\n{:?}\n{:?}\n{:?}",
        env!("CARGO_PKG_VERSION"),
        raw.participant(&user.participant),
        s.study.arm,
        s.markers,
        s.kinematics,
        s.qc,
        s.release,
    ))
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), DatasetsError> {
    std::fs::write(path, bytes).map_err(|e| DatasetsError::io(path, e))
}

fn rename(from: &Path, to: &Path) -> Result<(), DatasetsError> {
    std::fs::rename(from, to).map_err(|e| DatasetsError::io(to, e))
}

/// `staging` renamed to `target`, a damaged entry there removed first.
fn replace(staging: &Path, target: &Path) -> Result<(), DatasetsError> {
    if target.exists() {
        std::fs::remove_dir_all(target).map_err(|e| DatasetsError::io(target, e))?;
    }
    rename(staging, target)
}
