//! Publishing outputs so that a failure — an error, a kill, a power cut — leaves nothing
//! behind: a file or a directory tree is built under a hidden name beside its destination,
//! flushed to disk (files, then directories), renamed into place, and the rename itself is
//! flushed by syncing the parent directory. Every writer of datagrace goes through here.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// An I/O failure on a named file or directory.
#[derive(Debug, thiserror::Error)]
#[error("{}: {source}", path.display())]
pub struct PathIo {
    pub path: PathBuf,
    pub source: std::io::Error,
}

impl PathIo {
    pub fn new(path: impl Into<PathBuf>, source: std::io::Error) -> PathIo {
        PathIo {
            path: path.into(),
            source,
        }
    }
}

/// A file being written beside `target`; [`StagedFile::publish`] moves it into place.
/// Dropped unpublished, it is removed.
pub struct StagedFile {
    tmp: tempfile::TempPath,
    target: PathBuf,
}

/// A directory tree being built beside `target`; [`StagedDir::publish`] moves it into
/// place. Dropped unpublished, it is removed with everything in it.
pub struct StagedDir {
    dir: tempfile::TempDir,
    target: PathBuf,
}

impl StagedFile {
    /// An empty hidden file in the directory of `target`, which must exist. It keeps the
    /// target's extension, for writers that choose a format by it.
    pub fn beside(target: &Path) -> Result<StagedFile, PathIo> {
        let parent = existing_parent(target)?;
        let suffix = target
            .extension()
            .map_or(String::new(), |e| format!(".{}", e.to_string_lossy()));
        let tmp = tempfile::Builder::new()
            .prefix(".datagrace-")
            .suffix(&suffix)
            .tempfile_in(parent)
            .map_err(|e| PathIo::new(parent, e))?
            .into_temp_path();
        Ok(StagedFile {
            tmp,
            target: target.to_path_buf(),
        })
    }

    /// Where to write the content.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Syncs the file, makes it readable, renames it to the target (replacing a file
    /// there) and syncs the directory.
    pub fn publish(self) -> Result<(), PathIo> {
        let io = |e| PathIo::new(&self.target, e);
        File::open(&self.tmp)
            .and_then(|f| f.sync_all())
            .map_err(io)?;
        make_readable(&self.tmp).map_err(io)?;
        let target = self.target.clone();
        self.tmp
            .persist(&target)
            .map_err(|e| PathIo::new(&target, e.error))?;
        sync_parent(&target)
    }
}

impl StagedDir {
    /// An empty hidden directory in the directory of `target`, which must exist.
    pub fn beside(target: &Path) -> Result<StagedDir, PathIo> {
        let parent = existing_parent(target)?;
        let name = target
            .file_name()
            .map_or("out".into(), |n| n.to_string_lossy());
        let dir = tempfile::Builder::new()
            .prefix(&format!(".{name}.partial-"))
            .tempdir_in(parent)
            .map_err(|e| PathIo::new(parent, e))?;
        Ok(StagedDir {
            dir,
            target: target.to_path_buf(),
        })
    }

    pub fn path(&self) -> &Path {
        self.dir.path()
    }

    /// Syncs every file and directory of the tree, makes them readable, renames the tree
    /// to the target (which must not exist, or be an empty directory) and syncs the parent.
    pub fn publish(self) -> Result<(), PathIo> {
        sync_tree(self.dir.path())?;
        let built = self.dir.keep();
        let target = self.target;
        std::fs::rename(&built, &target).map_err(|e| {
            // Nothing is left half-published: the staged tree goes, the target is untouched.
            let _ = std::fs::remove_dir_all(&built);
            PathIo::new(&target, e)
        })?;
        sync_parent(&target)
    }
}

impl StagedDir {
    /// As [`StagedDir::publish`], over an existing target: the old tree is moved aside
    /// first and removed once the new one is in place.
    pub fn publish_replacing(self) -> Result<(), PathIo> {
        let old = self.dir.path().with_extension("replaced");
        std::fs::rename(&self.target, &old).map_err(|e| PathIo::new(&self.target, e))?;
        let target = self.target.clone();
        match self.publish() {
            Ok(()) => std::fs::remove_dir_all(&old).map_err(|e| PathIo::new(&old, e)),
            Err(e) => {
                // Put the old tree back: a failed replacement changes nothing.
                let _ = std::fs::rename(&old, &target);
                Err(e)
            }
        }
    }
}

/// Creates `path` with whatever `write` produces, or leaves no file at all.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<&mut File>) -> std::io::Result<()>,
) -> Result<(), PathIo> {
    let staged = StagedFile::beside(path)?;
    let io = |e| PathIo::new(path, e);
    let mut file = File::create(staged.path()).map_err(io)?;
    let mut w = BufWriter::with_capacity(1 << 20, &mut file);
    write(&mut w).map_err(io)?;
    w.flush().map_err(io)?;
    drop(w);
    staged.publish()
}

/// The directory an output goes in; a missing one is the user's to create, so it is
/// named in the error rather than made.
pub fn existing_parent(target: &Path) -> Result<&Path, PathIo> {
    let parent = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if parent.is_dir() {
        Ok(parent)
    } else {
        Err(PathIo::new(
            parent,
            std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!(
                    "directory does not exist (it would hold {}); create it first",
                    target.display()
                ),
            ),
        ))
    }
}

fn sync_tree(dir: &Path) -> Result<(), PathIo> {
    let io = |p: &Path, e| PathIo::new(p, e);
    for entry in std::fs::read_dir(dir).map_err(|e| io(dir, e))? {
        let path = entry.map_err(|e| io(dir, e))?.path();
        if path.is_dir() {
            sync_tree(&path)?;
        } else {
            File::open(&path)
                .and_then(|f| f.sync_all())
                .map_err(|e| io(&path, e))?;
            make_readable(&path).map_err(|e| io(&path, e))?;
        }
    }
    make_readable(dir).map_err(|e| io(dir, e))?;
    sync_dir(dir).map_err(|e| io(dir, e))
}

fn sync_parent(target: &Path) -> Result<(), PathIo> {
    let parent = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    sync_dir(parent).map_err(|e| PathIo::new(parent, e))
}

/// Flushes a directory's entries (a rename into it) to disk. Only Unix can open a
/// directory for that; elsewhere the rename is as durable as the platform makes it.
fn sync_dir(dir: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    File::open(dir)?.sync_all()?;
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

/// Temporary files and directories are created private (0600, 0700); an output is as
/// readable as any file (0644) or directory (0755) the user makes.
fn make_readable(path: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = if path.is_dir() { 0o755 } else { 0o644 };
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode))?;
    }
    #[cfg(not(unix))]
    let _ = path;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_published_file_replaces_the_target_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.txt");
        std::fs::write(&target, "old").unwrap();
        write_atomically(&target, |w| w.write_all(b"new")).unwrap();
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "new");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_failed_write_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.txt");
        let failed = write_atomically(&target, |_| Err(std::io::Error::other("disk full")));
        assert!(failed.is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn a_missing_directory_is_named_not_a_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("absent").join("out.txt");
        let e = write_atomically(&target, |w| w.write_all(b"x")).unwrap_err();
        let message = e.to_string();
        assert!(
            message.contains("absent: directory does not exist"),
            "{message}"
        );
        assert!(!message.contains(".datagrace-"), "{message}");
    }

    #[test]
    fn a_staged_tree_appears_whole_or_not_at_all() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("release");
        let staged = StagedDir::beside(&target).unwrap();
        std::fs::create_dir(staged.path().join("sub")).unwrap();
        std::fs::write(staged.path().join("sub/a"), "a").unwrap();
        assert!(!target.exists());
        staged.publish().unwrap();
        assert_eq!(std::fs::read_to_string(target.join("sub/a")).unwrap(), "a");

        let abandoned = StagedDir::beside(&dir.path().join("other")).unwrap();
        std::fs::write(abandoned.path().join("b"), "b").unwrap();
        drop(abandoned);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
