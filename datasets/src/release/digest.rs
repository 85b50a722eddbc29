//! SHA-256 of files and of table schemas.

use arrow_schema::Schema;
use sha2::{Digest, Sha256};

pub use ingest::digest::{file_sha256, hex};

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

pub fn text_sha256(text: &str) -> String {
    hex(&Sha256::digest(text.as_bytes()))
}
