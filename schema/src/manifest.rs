//! manifest.json and SHA256SUMS: what a release holds, byte for byte.

use serde::{Deserialize, Serialize};

pub const MANIFEST: &str = "manifest.json";
pub const SHA256SUMS: &str = "SHA256SUMS";
pub const FORMAT_VERSION: u32 = 1;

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

/// The manifest's format must be one this datagrace reads.
pub fn format_problem(manifest: &Manifest) -> Option<String> {
    (manifest.format_version != FORMAT_VERSION).then(|| {
        format!(
            "{MANIFEST}: key `format_version`: {} is not a release format this datagrace \
             reads (it reads {FORMAT_VERSION}); use the datagrace that wrote the release",
            manifest.format_version
        )
    })
}

/// The seal: SHA256SUMS must be exactly the lines the manifest and its own bytes give, so
/// an edit to either, or to a file's hash in one of them, is caught without hashing the
/// tables.
/// `found` is SHA256SUMS as read, `Err` saying why it could not be.
pub fn seal_problem(
    found: Result<String, String>,
    manifest: &Manifest,
    manifest_text: &str,
) -> Option<String> {
    let expected = manifest.sha256sums(&crate::digest::text_sha256(manifest_text));
    let found = match found {
        Ok(found) => found,
        Err(why) => return Some(format!("{SHA256SUMS}: {why}")),
    };
    if found == expected {
        return None;
    }
    let mut found_lines = found.lines();
    for (n, want) in expected.lines().enumerate() {
        match found_lines.next() {
            Some(line) if line == want => {}
            Some(line) => {
                return Some(format!(
                    "{SHA256SUMS}: line {}: `{line}` where the manifest gives `{want}`",
                    n + 1
                ))
            }
            None => {
                return Some(format!(
                    "{SHA256SUMS}: line {}: missing; the manifest gives `{want}`",
                    n + 1
                ))
            }
        }
    }
    let n = expected.lines().count() + 1;
    Some(format!(
        "{SHA256SUMS}: line {n}: not in the manifest (or the file does not end in one newline)"
    ))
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
