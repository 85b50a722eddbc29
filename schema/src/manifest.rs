//! manifest.json and SHA256SUMS: what a release holds, byte for byte.

use serde::{Deserialize, Serialize};

pub const MANIFEST: &str = "manifest.json";
pub const SHA256SUMS: &str = "SHA256SUMS";
/// The release's minisign signature over manifest.json: the one file a release may hold
/// that its manifest does not list (docs/release.md).
pub const SIGNATURE: &str = "manifest.json.minisig";
pub const FORMAT_VERSION: u32 = 4;

/// The documents written beside the tables, in manifest order.
pub const DATASHEET: &str = "datasheet.md";
pub const CROISSANT: &str = "croissant.json";
pub const CHANGELOG: &str = "CHANGELOG.md";
/// The Hugging Face dataset card.
pub const README: &str = "README.md";

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub dataset_id: String,
    pub version: String,
    pub format_version: u32,
    pub tool_version: String,
    /// SHA-256 over the raw study files the release was built from (path and SHA-256 of
    /// each, sorted by path).
    pub source_digest: String,
    /// The study says its data was generated, not recorded (study.toml `dataset.synthetic`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub synthetic: bool,
    pub files: Vec<FileEntry>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FileEntry {
    /// Path relative to the release directory, `/`-separated.
    pub path: String,
    pub sha256: String,
    pub bytes: u64,
    /// Rows, for tables.
    pub rows: Option<u64>,
    /// [`crate::digest::schema_fingerprint`] of the table's schema.
    pub schema_fingerprint: Option<String>,
}

impl Manifest {
    /// `sha256sum -c` lines for every listed file and the manifest itself.
    pub fn sha256sums(&self, manifest_sha256: &str) -> String {
        let mut lines: Vec<String> = self
            .files
            .iter()
            .map(|f| format!("{}  {}\n", f.sha256, f.path))
            .collect();
        lines.push(format!("{manifest_sha256}  {MANIFEST}\n"));
        lines.sort_by(|a, b| a[66..].cmp(&b[66..]));
        lines.concat()
    }
}

/// A manifest path must stay inside the release: relative, no `..`, no backslashes.
pub fn safe_path(path: &str) -> bool {
    !path.is_empty()
        && !path.starts_with('/')
        && !path.contains('\\')
        && !path.contains(':')
        && path
            .split('/')
            .all(|part| !part.is_empty() && part != "." && part != "..")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_that_escape_the_release_are_unsafe() {
        for bad in [
            "../x.parquet",
            "/etc/passwd",
            "a/../../b",
            "a\\b",
            "",
            "./a",
            "C:x",
            "a//b",
        ] {
            assert!(!safe_path(bad), "{bad}");
        }
        assert!(safe_path("tables/frames.parquet") && safe_path("manifest.json"));
    }
}
