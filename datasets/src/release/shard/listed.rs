//! The files of a shard or a cache entry, as their manifest lists them: path, size and
//! BLAKE3. These are the work's own intermediates, read back by the next phase and never
//! published, so they are checked with the faster hash (about 3× SHA-256 here); the files
//! of a release keep their SHA-256, which is what SHA256SUMS and every reader check.

use crate::release::refuse;
use crate::DatasetsError;
use schema::digest::bytes_blake3;
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ListedFile {
    /// Relative to the directory of the manifest that lists it, `/`-separated.
    pub path: String,
    pub bytes: u64,
    pub blake3: String,
    /// The rows it holds, for a table's share.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rows: Option<u64>,
}

impl ListedFile {
    /// Writes `bytes` at `path` and lists the file as `listed_as`.
    pub fn write(
        path: &Path,
        listed_as: String,
        bytes: &[u8],
        rows: Option<u64>,
    ) -> Result<ListedFile, DatasetsError> {
        std::fs::write(path, bytes).map_err(|e| DatasetsError::io(path, e))?;
        Ok(ListedFile {
            path: listed_as,
            bytes: bytes.len() as u64,
            blake3: bytes_blake3(bytes),
            rows,
        })
    }

    /// The bytes of this file, found at `path`, refused as damaged unless they are the
    /// ones listed; `listing` names the manifest, `remedy` says what to do about it.
    pub fn read(&self, path: &Path, listing: &str, remedy: &str) -> Result<Vec<u8>, DatasetsError> {
        let bytes = std::fs::read(path).map_err(|e| DatasetsError::io(path, e))?;
        let (blake3, size) = (bytes_blake3(&bytes), bytes.len() as u64);
        if blake3 != self.blake3 || size != self.bytes {
            return Err(refuse(
                path,
                format!(
                    "is damaged: BLAKE3 {blake3} ({size} bytes), {listing} says {} ({} bytes): {remedy}",
                    self.blake3, self.bytes
                ),
            ));
        }
        Ok(bytes)
    }
}
