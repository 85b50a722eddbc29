//! A release as its readers see it: the manifest, the CHANGELOG, and its tables read back
//! as Arrow batches.

use crate::problem::{format_problem, seal_problem};
use crate::scan::{batches, BatchStream, WholeTable};
use crate::verify::verify_release;
use crate::ReaderError;
use crate::{files, refuse};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use schema::digest::{open_file_sha256, text_sha256};
use schema::error::Location;
use schema::manifest::CHANGELOG;
use schema::manifest::{FileEntry, Manifest, MANIFEST};
use schema::tables::USER_ID;
use schema::Table;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

pub struct Release {
    pub dir: PathBuf,
    pub manifest: Manifest,
    /// CHANGELOG.md, empty when the release has none.
    pub changelog: String,
    pub identity: ReleaseIdentity,
}

/// What names one release exactly: files derived from it (exports, predictions) carry it
/// in their metadata, so a file made for another release is recognised as such.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReleaseIdentity {
    pub dataset_id: String,
    pub version: String,
    /// SHA-256 of manifest.json, which holds every file's SHA-256.
    pub manifest_sha256: String,
}

impl ReleaseIdentity {
    pub const DATASET_ID: &'static str = "datagrace.dataset_id";
    pub const VERSION: &'static str = "datagrace.release_version";
    pub const MANIFEST_SHA256: &'static str = "datagrace.manifest_sha256";

    /// The identity as file metadata: (key, value) pairs.
    pub fn metadata(&self) -> [(&'static str, String); 3] {
        [
            (Self::DATASET_ID, self.dataset_id.clone()),
            (Self::VERSION, self.version.clone()),
            (Self::MANIFEST_SHA256, self.manifest_sha256.clone()),
        ]
    }

    /// The identity a file's metadata carries, if it carries one (`get` looks a key up).
    pub fn from_metadata(get: impl Fn(&str) -> Option<String>) -> Option<ReleaseIdentity> {
        Some(ReleaseIdentity {
            dataset_id: get(Self::DATASET_ID)?,
            version: get(Self::VERSION)?,
            manifest_sha256: get(Self::MANIFEST_SHA256)?,
        })
    }
}

impl std::fmt::Display for ReleaseIdentity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} {} (manifest {})",
            self.dataset_id,
            self.version,
            &self.manifest_sha256[..self.manifest_sha256.len().min(12)]
        )
    }
}

impl Release {
    /// Opens a sealed release: its manifest parses, its format is one this datagrace
    /// reads, and SHA256SUMS agrees with the manifest. Tables are checked as they are read
    /// ([`Release::checked_path`]); `verify` checks everything.
    pub fn open(dir: &Path) -> Result<Release, ReaderError> {
        let path = dir.join(MANIFEST);
        let text = files::read_text(dir, MANIFEST, files::MANIFEST_MAX_BYTES)?;
        let manifest: Manifest = serde_json::from_str(&text).map_err(|e| {
            let line = Location::Line(e.line() as u64);
            ReaderError::invalid(&path, line, format!("not a datagrace manifest: {e}"))
        })?;
        if let Some(problem) = format_problem(&manifest)
            .or_else(|| seal_problem(files::seal_text(dir), &manifest, &text))
        {
            return Err(refuse(
                dir,
                format!("{problem}; the release is damaged or was edited; run `datagrace verify`"),
            ));
        }
        for entry in &manifest.files {
            match files::open_in(dir, &entry.path) {
                Ok(_) => {}
                Err(e) if e.is_missing() => {
                    return Err(refuse(
                        &dir.join(&entry.path),
                        "listed in the manifest but missing: the release is incomplete; run \
                         `datagrace verify` and fetch it again",
                    ))
                }
                Err(e) => return Err(e),
            }
        }
        let changelog_bytes = manifest
            .files
            .iter()
            .find(|f| f.path == CHANGELOG)
            .map_or(0, |f| f.bytes);
        let changelog = files::read_text(dir, CHANGELOG, changelog_bytes).unwrap_or_default();
        let identity = ReleaseIdentity {
            dataset_id: manifest.dataset_id.clone(),
            version: manifest.version.clone(),
            manifest_sha256: text_sha256(&text),
        };
        Ok(Release {
            dir: dir.to_path_buf(),
            manifest,
            changelog,
            identity,
        })
    }

    /// Opens a release that must pass `verify` first (one a new release builds on).
    pub fn open_verified(dir: &Path) -> Result<Release, ReaderError> {
        let report = verify_release(dir)?;
        if let Some(first) = report.problems.first() {
            return Err(refuse(
                dir,
                format!(
                    "the release fails verify ({}, first: {first})",
                    schema::counted(report.problems.len(), "problem")
                ),
            ));
        }
        Release::open(dir)
    }

    /// A table listed in the manifest, read whole.
    pub fn table(&self, table: Table) -> Result<WholeTable, ReaderError> {
        let file = table.file_name();
        if !self.manifest.files.iter().any(|f| f.path == file) {
            return Err(refuse(
                &self.dir,
                format!("the release has no table `{table}`"),
            ));
        }
        WholeTable::read(&self.dir.join(file))
    }

    /// The table's path and the batches of its `columns`, its bytes checked against the
    /// manifest; the path is for naming the table in errors.
    pub fn checked_batches(
        &self,
        table: Table,
        columns: &[&str],
    ) -> Result<(PathBuf, BatchStream), ReaderError> {
        let path = self.checked_path(table)?;
        let batches = batches(&path, columns)?;
        Ok((path, batches))
    }

    /// The path of a table whose bytes are the manifest's; refuses a damaged one.
    pub fn checked_path(&self, table: Table) -> Result<PathBuf, ReaderError> {
        let file = table.file_name();
        let path = self.dir.join(&file);
        let entry = self
            .manifest
            .files
            .iter()
            .find(|f| f.path == file)
            .ok_or_else(|| refuse(&self.dir, format!("the manifest lists no `{file}`")))?;
        let (file, bytes) = files::open_in(&self.dir, &file)?;
        let sha256 = if bytes == entry.bytes {
            open_file_sha256(&file, bytes).map_err(|e| ReaderError::io(&path, e))?
        } else {
            format!("of a {bytes}-byte file")
        };
        if sha256 != entry.sha256 {
            return Err(refuse(
                &path,
                format!(
                    "SHA-256 {sha256} differs from the manifest's {}: the release is \
                     damaged; run `datagrace verify` and fetch it again",
                    entry.sha256
                ),
            ));
        }
        if entry.rows.is_some() {
            // Only the footer is read: a re-sealed damaged table is refused by name here
            // rather than deep inside a query.
            ParquetRecordBatchReaderBuilder::try_new(file)
                .map_err(|e| refuse(&path, format!("not a readable Parquet table: {e}")))?;
        }
        Ok(path)
    }

    pub fn facts(&self) -> Result<Facts, ReaderError> {
        let users = self.table(Table::Takes)?.strings(USER_ID)?;
        Ok(Facts {
            version: self.manifest.version.clone(),
            format_version: self.manifest.format_version,
            source_digest: self.manifest.source_digest.clone(),
            tables: tables_of(&self.manifest.files),
            users: users.into_iter().collect(),
        })
    }
}

/// What a version bump is judged on: the tables and the users they hold.
#[derive(Debug, Clone)]
pub struct Facts {
    pub version: String,
    pub format_version: u32,
    pub source_digest: String,
    /// Table entries of the manifest.
    pub tables: Vec<FileEntry>,
    pub users: BTreeSet<String>,
}

impl Facts {
    /// The facts of a release still being built.
    pub fn staged(manifest: &Manifest, tables: &[FileEntry], users: Vec<schema::UserId>) -> Facts {
        Facts {
            version: manifest.version.clone(),
            format_version: manifest.format_version,
            source_digest: manifest.source_digest.clone(),
            tables: tables_of(tables),
            users: users.iter().map(ToString::to_string).collect(),
        }
    }
}

fn tables_of(files: &[FileEntry]) -> Vec<FileEntry> {
    files.iter().filter(|f| f.rows.is_some()).cloned().collect()
}
