//! SHA-256 as datagrace names things by it: files (manifests, SHA256SUMS, take digests),
//! texts, and table schemas.

use arrow_schema::Schema;
use sha2::{Digest, Sha256};
use std::fs::File;
use std::io::Read;
use std::path::Path;

pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Files up to this size are read through one buffer; larger ones are mapped.
const READ_UP_TO: u64 = 1 << 20;

/// SHA-256 and size of a file. One file's SHA-256 is one sequential stream, so a large
/// file is hashed straight from the page cache through a read-only map rather than
/// copied out with `read` first: the copy is on that stream's path (docs/performance.md,
/// "Verify").
pub fn file_sha256(path: &Path) -> std::io::Result<(String, u64)> {
    let file = File::open(path)?;
    let bytes = file.metadata()?.len();
    Ok((open_file_sha256(&file, bytes)?, bytes))
}

/// SHA-256 of the first `bytes` bytes of an open file (its size, as `metadata` gives it):
/// never more is read, whatever the file turns out to hold.
pub fn open_file_sha256(file: &File, bytes: u64) -> std::io::Result<String> {
    let mut hasher = Sha256::new();
    if bytes <= READ_UP_TO {
        let mut buf = Vec::new();
        file.take(bytes).read_to_end(&mut buf)?;
        hasher.update(&buf);
    } else {
        let len = usize::try_from(bytes).map_err(std::io::Error::other)?;
        // SAFETY: the map is only read, by this function, and dropped before it returns.
        // Another process truncating the file meanwhile would fault the read (SIGBUS); a
        // release or a take being hashed is not being written — the risk b3sum and
        // ripgrep take for the same gain.
        let map = unsafe { memmap2::MmapOptions::new().len(len).map(file)? };
        hasher.update(&map[..]);
    }
    Ok(hex(&hasher.finalize()))
}

pub fn text_sha256(text: &str) -> String {
    hex(&Sha256::digest(text.as_bytes()))
}

/// A schema's identity: every field's name, type, nullability, unit and description.
pub fn schema_fingerprint(schema: &Schema) -> String {
    let mut hasher = Sha256::new();
    for f in schema.fields() {
        let meta = f.metadata();
        let line = format!(
            "{}\t{}\t{}\t{}\t{}\n",
            f.name(),
            f.data_type(),
            f.is_nullable(),
            meta.get("unit").map_or("", String::as_str),
            meta.get("description").map_or("", String::as_str)
        );
        hasher.update(line.as_bytes());
    }
    hex(&hasher.finalize())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_hashes_the_same_read_or_mapped() {
        let dir = std::env::temp_dir().join(format!("datagrace-digest-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // Empty, and on both sides of where mapping starts.
        let mapped = READ_UP_TO as usize;
        for len in [0, 1, mapped, mapped + 1, 3 * mapped + 12_345] {
            let content: Vec<u8> = (0..len).map(|i| (i * 31 % 251) as u8).collect();
            let path = dir.join(format!("{len}.bin"));
            std::fs::write(&path, &content).unwrap();
            let (sha256, bytes) = file_sha256(&path).unwrap();
            assert_eq!(bytes, len as u64);
            assert_eq!(sha256, hex(&Sha256::digest(&content)), "{len} bytes");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_missing_file_is_an_error_not_a_digest() {
        assert!(file_sha256(Path::new("/nonexistent/datagrace/file")).is_err());
    }
}
