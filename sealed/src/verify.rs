//! `datagrace verify`: a release is exactly what its manifest says — every listed file
//! present with its SHA-256 and size, no file that is not listed, tables with the listed
//! row counts and schema fingerprints, SHA256SUMS consistent with the manifest, and no
//! manifest path that escapes the release; then the splits are proven free of leakage
//! and croissant.json is checked against the manifest.

use crate::proofs;
use crate::SealedError;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use schema::digest::{file_sha256, schema_fingerprint};
use schema::manifest::{format_problem, safe_path, seal_problem, Manifest, MANIFEST, SHA256SUMS};
use schema::manifest::{CHANGELOG, CROISSANT, DATASHEET, README};
use serde::Serialize;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

#[derive(Debug, Clone, Serialize)]
pub struct VerifyReport {
    pub release: String,
    pub version: Option<String>,
    /// SHA-256 of manifest.json: names the release exactly (`--expect-manifest`).
    pub manifest_sha256: Option<String>,
    /// The files the manifest lists, and manifest.json and SHA256SUMS.
    pub files: Vec<String>,
    pub files_checked: usize,
    pub bytes_checked: u64,
    pub problems: Vec<String>,
}

impl VerifyReport {
    pub fn passed(&self) -> bool {
        self.problems.is_empty()
    }

    /// Adds a problem for each way an intact release is not the one a job expects.
    pub fn expect(&mut self, expected: &Expected) {
        let mismatch = |what: &str, found: &Option<String>, want: &Option<String>| {
            let want = want.as_ref()?;
            (found.as_ref() != Some(want)).then(|| {
                format!(
                    "{MANIFEST}: {what} is {}, but {want} was expected: this is not the \
                     release the job pins",
                    found.as_deref().unwrap_or("unknown")
                )
            })
        };
        let problems = [
            mismatch(
                "the version (--expect-version)",
                &self.version,
                &expected.version,
            ),
            mismatch(
                "the SHA-256 of manifest.json (--expect-manifest)",
                &self.manifest_sha256,
                &expected.manifest_sha256,
            ),
        ];
        self.problems.extend(problems.into_iter().flatten());
    }

    /// The release file a problem is about: every problem begins `FILE: `.
    pub fn file_of(problem: &str) -> &str {
        problem.split_once(": ").map_or(MANIFEST, |(file, _)| file)
    }
}

/// What a CI job pins a release to, beyond its being intact.
#[derive(Debug, Clone, Default)]
pub struct Expected {
    pub version: Option<String>,
    /// SHA-256 of manifest.json, as `release` and `info` print it.
    pub manifest_sha256: Option<String>,
}

impl std::fmt::Display for VerifyReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{} (version {})",
            self.release,
            self.version.as_deref().unwrap_or("?")
        )?;
        for p in &self.problems {
            writeln!(f, "error: {p}")?;
        }
        write!(
            f,
            "{}: {}, {} bytes checked, {}",
            if self.passed() { "verified" } else { "failed" },
            schema::counted(self.files_checked, "file"),
            self.bytes_checked,
            schema::counted(self.problems.len(), "problem")
        )
    }
}

pub fn verify_release(dir: &Path) -> Result<VerifyReport, SealedError> {
    let manifest_path = dir.join(MANIFEST);
    let text =
        std::fs::read_to_string(&manifest_path).map_err(|e| SealedError::io(&manifest_path, e))?;
    let mut report = VerifyReport {
        release: dir.display().to_string(),
        version: None,
        manifest_sha256: Some(schema::digest::text_sha256(&text)),
        files: vec![MANIFEST.to_string()],
        files_checked: 0,
        bytes_checked: 0,
        problems: vec![],
    };
    let manifest: Manifest = match serde_json::from_str(&text) {
        Ok(m) => m,
        Err(e) => {
            report.problems.push(format!(
                "{MANIFEST}: line {}: not a datagrace manifest: {e}",
                e.line()
            ));
            return Ok(report);
        }
    };
    report.version = Some(manifest.version.clone());
    report.problems.extend(format_problem(&manifest));
    let mut listed = vec![MANIFEST.to_string(), SHA256SUMS.to_string()];
    let digests = hash_all(dir, &manifest);
    for (entry, digest) in manifest.files.iter().zip(digests) {
        if !safe_path(&entry.path) {
            report.problems.push(format!(
                "{MANIFEST}: path `{}` escapes the release directory",
                entry.path
            ));
            continue;
        }
        listed.push(entry.path.clone());
        let path = dir.join(&entry.path);
        let Some(Ok((sha256, bytes))) = digest else {
            report.problems.push(format!(
                "{}: listed in the manifest but missing",
                entry.path
            ));
            continue;
        };
        report.files_checked += 1;
        report.bytes_checked += bytes;
        if bytes != entry.bytes {
            report.problems.push(format!(
                "{}: {bytes} bytes, the manifest says {}",
                entry.path, entry.bytes
            ));
        }
        if sha256 != entry.sha256 {
            report.problems.push(format!(
                "{}: SHA-256 {sha256} differs from the manifest's {}",
                entry.path, entry.sha256
            ));
            continue;
        }
        if entry.rows.is_some() || entry.schema_fingerprint.is_some() {
            check_table(
                &path,
                &entry.path,
                entry.rows,
                entry.schema_fingerprint.as_deref(),
                &mut report.problems,
            );
        }
    }
    report.problems.extend(seal_problem(dir, &manifest, &text));
    let required = schema::Table::ALL
        .iter()
        .map(|t| t.file_name())
        .chain([DATASHEET, CROISSANT, CHANGELOG, README].map(String::from));
    for file in required {
        if !manifest.files.iter().any(|f| f.path == file) {
            report.problems.push(format!(
                "{MANIFEST}: does not list `{file}`, which every release has"
            ));
        }
    }
    // Content proofs only run on files whose bytes are the manifest's.
    let intact = |file: &str, problems: &[String]| {
        listed.iter().any(|l| l == file) && !problems.iter().any(|p| p.starts_with(file))
    };
    if intact("takes.parquet", &report.problems) && intact("splits.parquet", &report.problems) {
        report.problems.extend(proofs::split_problems(dir));
    }
    if intact(CROISSANT, &report.problems) {
        report
            .problems
            .extend(proofs::croissant_problems(dir, &manifest, CROISSANT));
    }
    for extra in unlisted(dir, &listed) {
        report
            .problems
            .push(format!("{extra}: not listed in the manifest"));
    }
    report.files = listed;
    Ok(report)
}

/// SHA-256 and size of every file the manifest lists (`None` for a path that escapes),
/// hashed on all cores: one file's hash is sequential, but a release has several large
/// ones. Results come back in manifest order, whatever finishes first.
fn hash_all(dir: &Path, manifest: &Manifest) -> Vec<Option<std::io::Result<(String, u64)>>> {
    let files = &manifest.files;
    let next = AtomicUsize::new(0);
    let threads = std::thread::available_parallelism().map_or(1, usize::from);
    let found: Vec<(usize, std::io::Result<(String, u64)>)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads.min(files.len()))
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let k = next.fetch_add(1, Ordering::Relaxed);
                        let Some(entry) = files.get(k) else {
                            return mine;
                        };
                        if safe_path(&entry.path) {
                            mine.push((k, file_sha256(&dir.join(&entry.path))));
                        }
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    });
    let mut out: Vec<Option<_>> = (0..files.len()).map(|_| None).collect();
    for (k, digest) in found {
        out[k] = Some(digest);
    }
    out
}

fn check_table(
    path: &Path,
    name: &str,
    rows: Option<u64>,
    fingerprint: Option<&str>,
    problems: &mut Vec<String>,
) {
    let reader = std::fs::File::open(path)
        .map_err(|e| e.to_string())
        .and_then(|f| ParquetRecordBatchReaderBuilder::try_new(f).map_err(|e| e.to_string()));
    let reader = match reader {
        Ok(r) => r,
        Err(e) => {
            problems.push(format!("{name}: not a readable Parquet table: {e}"));
            return;
        }
    };
    let found_rows = reader.metadata().file_metadata().num_rows() as u64;
    if rows.is_some_and(|r| r != found_rows) {
        problems.push(format!(
            "{name}: {found_rows} rows, the manifest says {}",
            rows.unwrap_or(0)
        ));
    }
    let found = schema_fingerprint(reader.schema());
    if fingerprint.is_some_and(|f| f != found) {
        problems.push(format!(
            "{name}: its schema differs from the one the manifest fingerprints"
        ));
    }
}

/// Files under `dir` (relative, `/`-separated) that are not in `listed`.
fn unlisted(dir: &Path, listed: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let rel = path
                    .strip_prefix(dir)
                    .unwrap_or(&path)
                    .to_string_lossy()
                    .replace('\\', "/");
                if !listed.contains(&rel) {
                    out.push(rel);
                }
            }
        }
    }
    out.sort();
    out
}
