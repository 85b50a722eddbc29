//! A release's files, opened the way a downloaded release must be: nothing but regular
//! files, reached through real directories inside the release, and never read past the
//! size the manifest gives. A symlink (to `/dev/zero`, or out of the release), a FIFO, a
//! device or a directory where a file belongs is refused by name before a byte is read
//! (docs/release.md, "Verify").

use crate::{refuse, ReaderError};
use schema::manifest::{safe_path, SHA256SUMS};
use std::fs::{File, Metadata, OpenOptions};
use std::io::Read;
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::Path;

/// manifest.json is a few kilobytes; one this large was not written by datagrace, and
/// reading it would cost what a CI job does not have to give.
pub const MANIFEST_MAX_BYTES: u64 = 8 << 20;

/// What a release's entry is, when it is not the regular file a release holds.
pub fn not_a_file(meta: &Metadata) -> Option<&'static str> {
    let kind = meta.file_type();
    if kind.is_file() {
        None
    } else if kind.is_symlink() {
        Some("a symbolic link")
    } else if kind.is_dir() {
        Some("a directory")
    } else if kind.is_fifo() {
        Some("a FIFO")
    } else if kind.is_socket() {
        Some("a socket")
    } else {
        Some("a device")
    }
}

fn not_regular(path: &Path, what: &str) -> ReaderError {
    refuse(
        path,
        format!(
            "is {what}, where a release holds only regular files: the release is not what \
             datagrace wrote; fetch it again"
        ),
    )
}

/// Opens a regular file without following a symlink or waiting on a FIFO; refuses
/// anything else by name.
pub fn open_regular(path: &Path) -> Result<(File, u64), ReaderError> {
    let file = OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
        .open(path)
        .map_err(|e| match e.raw_os_error() {
            Some(libc::ELOOP) => not_regular(path, "a symbolic link"),
            _ => ReaderError::io(path, e),
        })?;
    let meta = file.metadata().map_err(|e| ReaderError::io(path, e))?;
    if let Some(what) = not_a_file(&meta) {
        return Err(not_regular(path, what));
    }
    Ok((file, meta.len()))
}

/// Opens file `name` of the release at `dir`: a path that stays inside it, through
/// directories that are not symlinks, to a regular file.
pub fn open_in(dir: &Path, name: &str) -> Result<(File, u64), ReaderError> {
    if !safe_path(name) {
        return Err(refuse(
            dir,
            format!("`{name}` escapes the release directory"),
        ));
    }
    let mut path = dir.to_path_buf();
    let parts: Vec<&str> = name.split('/').collect();
    for part in &parts[..parts.len() - 1] {
        path.push(part);
        let meta = std::fs::symlink_metadata(&path).map_err(|e| ReaderError::io(&path, e))?;
        if !meta.file_type().is_dir() {
            return Err(refuse(
                &path,
                format!(
                    "is {}, where the release has a directory: the release is not what \
                     datagrace wrote; fetch it again",
                    not_a_file(&meta).unwrap_or("a file")
                ),
            ));
        }
    }
    open_regular(&dir.join(name))
}

/// The text of a release file of at most `max` bytes; a larger one is refused unread.
pub fn read_text(dir: &Path, name: &str, max: u64) -> Result<String, ReaderError> {
    let (file, bytes) = open_in(dir, name)?;
    let path = dir.join(name);
    if bytes > max {
        return Err(refuse(
            &path,
            format!("is {bytes} bytes, more than the {max} bytes {name} may have: not read"),
        ));
    }
    let mut text = String::new();
    file.take(max)
        .read_to_string(&mut text)
        .map_err(|e| ReaderError::io(&path, e))?;
    Ok(text)
}

/// SHA256SUMS, read as the seal check takes it.
pub fn seal_text(dir: &Path) -> Result<String, ReaderError> {
    read_text(dir, SHA256SUMS, MANIFEST_MAX_BYTES)
}
