//! SHA-256 as datagrace names things by it: files (manifests, SHA256SUMS, take digests),
//! texts, and table schemas. BLAKE3 for what only datagrace reads back — the keys and
//! integrity digests of a `--cache` — where the hash is on every rebuild's path and
//! 2–3× cheaper per byte than SHA-256 (docs/scaling.md, "Rebuilding").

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

/// A large file is mapped this much at a time: each window is unmapped once hashed, so the
/// hashed pages stop counting in the process's resident memory (a whole-file map made a
/// merge at 1000× DataGRACE resident for its 6.7 GB labels table). A multiple of every
/// page size.
const MAP_WINDOW: u64 = 64 << 20;

/// SHA-256 and size of a file. One file's SHA-256 is one sequential stream, so a large
/// file is hashed straight from the page cache through read-only maps rather than copied
/// out with `read` first: the copy is on that stream's path (docs/performance.md,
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
    feed_file(&mut |b| hasher.update(b), file, bytes)?;
    Ok(hex(&hasher.finalize()))
}

/// BLAKE3 (hex) of a file, read as [`file_sha256`] reads it.
pub fn file_blake3(path: &Path) -> std::io::Result<String> {
    let file = File::open(path)?;
    let bytes = file.metadata()?.len();
    let mut hasher = blake3::Hasher::new();
    feed_file(
        &mut |b| {
            hasher.update(b);
        },
        &file,
        bytes,
    )?;
    Ok(hasher.finalize().to_hex().to_string())
}

/// BLAKE3 (hex) of bytes.
pub fn bytes_blake3(bytes: &[u8]) -> String {
    blake3::hash(bytes).to_hex().to_string()
}

/// Feeds the first `bytes` bytes of `file` to `update`: read through one buffer when
/// small, mapped in windows when large.
fn feed_file(update: &mut dyn FnMut(&[u8]), file: &File, bytes: u64) -> std::io::Result<()> {
    if bytes <= READ_UP_TO {
        let mut buf = Vec::new();
        file.take(bytes).read_to_end(&mut buf)?;
        update(&buf);
        Ok(())
    } else {
        hash_mapped(update, file, bytes, MAP_WINDOW)
    }
}

/// Feeds `bytes` bytes of `file` to `update` through maps of `window` bytes at most.
fn hash_mapped(
    update: &mut dyn FnMut(&[u8]),
    file: &File,
    bytes: u64,
    window: u64,
) -> std::io::Result<()> {
    let mut offset = 0;
    while offset < bytes {
        let len = usize::try_from(window.min(bytes - offset)).map_err(std::io::Error::other)?;
        // SAFETY: the map is only read, here, and dropped before the next window. Another
        // process truncating the file meanwhile would fault the read (SIGBUS); a release or
        // a take being hashed is not being written — the risk b3sum and ripgrep take for the
        // same gain.
        let map = unsafe {
            memmap2::MmapOptions::new()
                .offset(offset)
                .len(len)
                .map(file)?
        };
        update(&map[..]);
        offset += len as u64;
    }
    Ok(())
}

pub fn text_sha256(text: &str) -> String {
    bytes_sha256(text.as_bytes())
}

pub fn bytes_sha256(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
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
            assert_eq!(file_blake3(&path).unwrap(), bytes_blake3(&content));
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_file_mapped_in_windows_hashes_as_a_whole() {
        let dir = std::env::temp_dir().join(format!("datagrace-windows-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let window = 1 << 16; // a multiple of 4, 16 and 64 KiB pages
        for len in [window - 1, window, window + 1, 5 * window + 12_345] {
            let content: Vec<u8> = (0..len).map(|i| (i * 17 % 253) as u8).collect();
            let path = dir.join(format!("{len}.bin"));
            std::fs::write(&path, &content).unwrap();
            let mut hasher = Sha256::new();
            let file = File::open(&path).unwrap();
            hash_mapped(&mut |b| hasher.update(b), &file, len, window).unwrap();
            assert_eq!(
                hex(&hasher.finalize()),
                hex(&Sha256::digest(&content)),
                "{len} bytes"
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn blake3_is_the_reference_implementations() {
        // The BLAKE3 team's test vectors (test_vectors.json): input byte i is i mod 251.
        let input = |len: usize| (0..len).map(|i| (i % 251) as u8).collect::<Vec<u8>>();
        assert_eq!(
            bytes_blake3(&input(0)),
            "af1349b9f5f9a1a6a0404dea36dcc9499bcb25c9adc112b7cc9a93cae41f3262"
        );
        assert_eq!(
            bytes_blake3(&input(1)),
            "2d3adedff11b61f14c886e35afa036736dcd87a74d27b5c1510225d0f592e213"
        );
    }

    #[test]
    fn a_missing_file_is_an_error_not_a_digest() {
        assert!(file_sha256(Path::new("/nonexistent/datagrace/file")).is_err());
    }
}
