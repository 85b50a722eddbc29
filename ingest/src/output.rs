//! Writing outputs so that a failure leaves nothing behind: the file is written next to
//! its destination under a temporary name and renamed into place only when complete.

use crate::IngestError;
use std::io::{BufWriter, Write};
use std::path::Path;

/// Creates `path` with whatever `write` produces, or leaves no file at all.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<&mut std::fs::File>) -> std::io::Result<()>,
) -> Result<(), IngestError> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let io = |e| IngestError::io(path, e);
    let mut tmp = tempfile::Builder::new()
        .prefix(".datagrace-")
        .tempfile_in(dir)
        .map_err(io)?;
    {
        let mut w = BufWriter::with_capacity(1 << 20, tmp.as_file_mut());
        write(&mut w).map_err(io)?;
        w.flush().map_err(io)?;
    }
    make_readable(tmp.path()).map_err(io)?;
    tmp.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}

/// Temporary files and directories are created private (0600, 0700); an output is as
/// readable as any file (0644) or directory (0755) the user makes.
pub fn make_readable(path: &Path) -> std::io::Result<()> {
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
