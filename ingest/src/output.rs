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
    tmp.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}
