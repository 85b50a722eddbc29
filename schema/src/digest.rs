//! SHA-256 as datagrace names things by it: files (manifests, SHA256SUMS, take digests),
//! texts, and table schemas.

use arrow_schema::Schema;
use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::Path;

pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 and size of a file, read in 1 MiB chunks.
pub fn file_sha256(path: &Path) -> std::io::Result<(String, u64)> {
    let mut file = std::fs::File::open(path)?;
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    let mut bytes = 0u64;
    loop {
        let n = file.read(&mut buf)?;
        if n == 0 {
            break;
        }
        hasher.update(&buf[..n]);
        bytes += n as u64;
    }
    Ok((hex(&hasher.finalize()), bytes))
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
