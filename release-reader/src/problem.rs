//! What `verify` finds wrong with a release, as a type: the file it is about, what kind of
//! fault it is and what the user reads. Text, JSON, GitHub annotations and JUnit are all
//! made from it (docs/design.md §9). Also the two manifest rules every reader applies
//! before it trusts a release: its format, and its seal.

use schema::manifest::{Manifest, FORMAT_VERSION, MANIFEST, SHA256SUMS};
use serde::Serialize;

/// One way a release is not what its manifest says.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Problem {
    /// The release file it is about, relative to the release (`manifest.json` for the
    /// manifest's own faults and for a release that is not the one a job pins).
    pub file: String,
    pub kind: ProblemKind,
    /// What is wrong, for a person; without the file's name.
    pub message: String,
}

/// The kinds of fault, as `verify --json` names them (`snake_case`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ProblemKind {
    /// manifest.json is not a datagrace manifest, lists a path outside the release, or
    /// does not list a file every release has.
    Manifest,
    /// A release format this datagrace does not read.
    Format,
    /// SHA256SUMS is not what the manifest and its own bytes give.
    Seal,
    /// A listed file is not there.
    Missing,
    /// A listed file is not a regular file inside the release, or cannot be read.
    Unreadable,
    /// A listed file's size differs from the manifest's.
    Size,
    /// A listed file's SHA-256 differs from the manifest's.
    Checksum,
    /// A table's footer: not Parquet, or another row count or schema than the manifest's.
    Table,
    /// A file in the release that the manifest does not list.
    Unlisted,
    /// The splits leak between train and test, or cannot be read as splits.
    Leakage,
    /// croissant.json does not describe the manifest's files.
    Croissant,
    /// An intact release, but not the one the job pins (`--expect-version`,
    /// `--expect-manifest`).
    Pin,
    /// The signature is missing, not minisign's, by an untrusted key, or not over this
    /// manifest (`--trusted-key`).
    Signature,
}

impl Problem {
    pub fn new(file: impl Into<String>, kind: ProblemKind, message: impl Into<String>) -> Self {
        Problem {
            file: file.into(),
            kind,
            message: message.into(),
        }
    }
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.file, self.message)
    }
}

/// The release formats this datagrace reads: its own, and format 3, whose tables have the
/// same schemas and differ only in how frames.parquet's row groups are cut
/// (docs/release.md).
pub const READABLE_FORMATS: std::ops::RangeInclusive<u32> = 3..=FORMAT_VERSION;

/// The manifest's format must be one this datagrace reads.
pub fn format_problem(manifest: &Manifest) -> Option<Problem> {
    (!READABLE_FORMATS.contains(&manifest.format_version)).then(|| {
        Problem::new(
            MANIFEST,
            ProblemKind::Format,
            format!(
                "key `format_version`: {} is not a release format this datagrace reads (it \
                 reads {} to {FORMAT_VERSION}); use the datagrace that wrote the release",
                manifest.format_version,
                READABLE_FORMATS.start()
            ),
        )
    })
}

/// The seal: SHA256SUMS must be exactly the lines the manifest and its own bytes give, so
/// an edit to either, or to a file's hash in one of them, is caught without hashing the
/// tables. `found` is SHA256SUMS as read, or why it could not be.
pub fn seal_problem(
    found: Result<String, crate::ReaderError>,
    manifest: &Manifest,
    manifest_text: &str,
) -> Option<Problem> {
    let problem = |message: String| Some(Problem::new(SHA256SUMS, ProblemKind::Seal, message));
    let expected = manifest.sha256sums(&schema::digest::text_sha256(manifest_text));
    let found = match found {
        Ok(found) => found,
        Err(why) => return problem(why.rule()),
    };
    if found == expected {
        return None;
    }
    let mut found_lines = found.lines();
    for (n, want) in expected.lines().enumerate() {
        match found_lines.next() {
            Some(line) if line == want => {}
            Some(line) => {
                return problem(format!(
                    "line {}: `{line}` where the manifest gives `{want}`",
                    n + 1
                ))
            }
            None => {
                return problem(format!(
                    "line {}: missing; the manifest gives `{want}`",
                    n + 1
                ))
            }
        }
    }
    let n = expected.lines().count() + 1;
    problem(format!(
        "line {n}: not in the manifest (or the file does not end in one newline)"
    ))
}
