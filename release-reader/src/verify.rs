//! `datagrace verify`: a release is exactly what its manifest says — every listed file
//! present with its SHA-256 and size, no file that is not listed, tables with the listed
//! row counts and schema fingerprints, SHA256SUMS consistent with the manifest, and no
//! manifest path that escapes the release; then the splits are proven free of leakage
//! and croissant.json is checked against the manifest.

use crate::problem::{format_problem, seal_problem, Problem, ProblemKind};
use crate::signature::{check_signature, SignatureStatus, TrustedKeys};
use crate::{files, proofs, ReaderError};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use schema::digest::{open_file_sha256, schema_fingerprint};
use schema::manifest::{safe_path, FileEntry, Manifest};
use schema::manifest::{CHANGELOG, CROISSANT, DATASHEET, README};
use schema::manifest::{MANIFEST, SHA256SUMS, SIGNATURE};
use serde::Serialize;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex, MutexGuard, PoisonError};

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
    /// manifest.json.minisig: absent, not checked, verified by a trusted key, or refused.
    pub signature: SignatureStatus,
    pub problems: Vec<Problem>,
}

impl VerifyReport {
    /// Checks the release's signature against `keys` (`--trusted-key`): a problem unless
    /// one of them signed this manifest.json.
    pub fn check_signature(&mut self, dir: &Path, keys: &TrustedKeys) {
        let text = match files::read_text(dir, MANIFEST, files::MANIFEST_MAX_BYTES) {
            Ok(text) if Some(schema::digest::text_sha256(&text)) == self.manifest_sha256 => text,
            _ => {
                let m = "changed while it was verified: verify again";
                self.problems
                    .push(Problem::new(MANIFEST, ProblemKind::Manifest, m));
                return;
            }
        };
        let manifest: Option<Manifest> = serde_json::from_str(&text).ok();
        let (status, problem) = check_signature(dir, manifest.as_ref(), &text, keys);
        self.signature = status;
        self.problems.extend(problem);
    }

    pub fn passed(&self) -> bool {
        self.problems.is_empty()
    }

    /// Adds a problem for each way an intact release is not the one a job expects.
    pub fn expect(&mut self, expected: &Expected) {
        let mismatch = |what: &str, found: &Option<String>, want: &Option<String>| {
            let want = want.as_ref()?;
            (found.as_ref() != Some(want)).then(|| {
                let found = found.as_deref().unwrap_or("unknown");
                let message = format!(
                    "{what} is {found}, but {want} was expected: this is not the release the \
                     job pins"
                );
                Problem::new(MANIFEST, ProblemKind::Pin, message)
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
        if self.signature != SignatureStatus::Unsigned {
            writeln!(f, "signature: {}", self.signature)?;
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

pub fn verify_release(dir: &Path) -> Result<VerifyReport, ReaderError> {
    let text = files::read_text(dir, MANIFEST, files::MANIFEST_MAX_BYTES)?;
    let mut report = VerifyReport {
        release: dir.display().to_string(),
        version: None,
        manifest_sha256: Some(schema::digest::text_sha256(&text)),
        files: vec![MANIFEST.to_string()],
        files_checked: 0,
        bytes_checked: 0,
        signature: SignatureStatus::Unsigned,
        problems: vec![],
    };
    let manifest: Manifest = match serde_json::from_str(&text) {
        Ok(m) => m,
        Err(e) => {
            let message = format!("line {}: not a datagrace manifest: {e}", e.line());
            let problem = Problem::new(MANIFEST, ProblemKind::Manifest, message);
            report.problems.push(problem);
            return Ok(report);
        }
    };
    report.version = Some(manifest.version.clone());
    report.problems.extend(format_problem(&manifest));
    let mut listed = vec![MANIFEST.to_string(), SHA256SUMS.to_string()];
    let (signature, problem) =
        check_signature(dir, Some(&manifest), &text, &TrustedKeys::default());
    if signature != SignatureStatus::Unsigned {
        listed.push(SIGNATURE.to_string());
    }
    report.signature = signature;
    report.problems.extend(problem);
    let (checks, proofs) = check_all(dir, &manifest);
    for (entry, check) in manifest.files.iter().zip(checks) {
        if !safe_path(&entry.path) {
            let message = format!("path `{}` escapes the release directory", entry.path);
            let problem = Problem::new(MANIFEST, ProblemKind::Manifest, message);
            report.problems.push(problem);
            continue;
        }
        listed.push(entry.path.clone());
        if let Some(bytes) = check.bytes {
            report.files_checked += 1;
            report.bytes_checked += bytes;
        }
        report.problems.extend(check.problems);
    }
    report
        .problems
        .extend(seal_problem(files::seal_text(dir), &manifest, &text));
    let required = schema::Table::ALL
        .iter()
        .map(|t| t.file_name())
        .chain([DATASHEET, CROISSANT, CHANGELOG, README].map(String::from));
    for file in required {
        if !manifest.files.iter().any(|f| f.path == file) {
            let message = format!("does not list `{file}`, which every release has");
            let problem = Problem::new(MANIFEST, ProblemKind::Manifest, message);
            report.problems.push(problem);
        }
    }
    // Content proofs count only on files whose bytes are the manifest's.
    let intact = |file: &str, problems: &[Problem]| {
        listed.iter().any(|l| l == file) && !problems.iter().any(|p| p.file == file)
    };
    for (proof, found) in Proof::ALL.into_iter().zip(proofs) {
        if proof.inputs().iter().all(|f| intact(f, &report.problems)) {
            report.problems.extend(found.unwrap_or_default());
        }
    }
    for extra in unlisted(dir, &listed) {
        let problem = Problem::new(extra, ProblemKind::Unlisted, "not listed in the manifest");
        report.problems.push(problem);
    }
    report.files = listed;
    Ok(report)
}

/// A content proof over some of the release's files.
#[derive(Clone, Copy)]
enum Proof {
    /// The splits are free of leakage against the release's users and takes.
    Splits,
    /// croissant.json describes exactly the manifest's files.
    Croissant,
}

impl Proof {
    const ALL: [Proof; 2] = [Proof::Splits, Proof::Croissant];

    /// The files whose bytes must be the manifest's for the proof to mean anything.
    fn inputs(self) -> &'static [&'static str] {
        match self {
            Proof::Splits => &["takes.parquet", "splits.parquet", "sessions.parquet"],
            Proof::Croissant => &[CROISSANT],
        }
    }

    fn run(self, dir: &Path, manifest: &Manifest) -> Vec<Problem> {
        match self {
            Proof::Splits => proofs::split_problems(dir),
            Proof::Croissant => proofs::croissant_problems(dir, manifest, CROISSANT),
        }
    }
}

/// What checking one listed file found.
#[derive(Default)]
struct FileCheck {
    /// Its size, if it could be read.
    bytes: Option<u64>,
    problems: Vec<Problem>,
}

/// One unit of `check_all`'s work.
enum Job {
    File(usize),
    Proof(Proof),
}

/// Every listed file checked, in manifest order, and each proof's problems (`None` where
/// its inputs are not intact), on all cores. One file's SHA-256 is one sequential stream
/// and the largest file is most of a release, so files go largest first and the proofs
/// run while it is still hashing, each once the files it reads have been checked.
fn check_all(dir: &Path, manifest: &Manifest) -> (Vec<FileCheck>, Vec<Option<Vec<Problem>>>) {
    let files = &manifest.files;
    let mut by_size: Vec<usize> = (0..files.len()).collect();
    by_size.sort_by_key(|&k| std::cmp::Reverse(files[k].bytes));
    let jobs: Vec<Job> = by_size
        .into_iter()
        .map(Job::File)
        .chain(Proof::ALL.map(Job::Proof))
        .collect();
    let checks = Mutex::new((0..files.len()).map(|_| None).collect::<Vec<_>>());
    let checked = Condvar::new();
    let proofs = Mutex::new(vec![None; Proof::ALL.len()]);
    let next = AtomicUsize::new(0);
    let threads = std::thread::available_parallelism().map_or(1, usize::from);
    let work = || {
        while let Some(job) = jobs.get(next.fetch_add(1, Ordering::Relaxed)) {
            match *job {
                Job::File(k) => {
                    // A proof may be waiting on this file: its slot is filled even if the
                    // check panics, and the panic goes on after.
                    let (check, panic) =
                        match catch_unwind(AssertUnwindSafe(|| check_file(dir, &files[k]))) {
                            Ok(check) => (check, None),
                            Err(panic) => (FileCheck::default(), Some(panic)),
                        };
                    lock(&checks)[k] = Some(check);
                    checked.notify_all();
                    if let Some(panic) = panic {
                        resume_unwind(panic);
                    }
                }
                Job::Proof(proof) => {
                    let found = inputs_intact(proof, files, &checks, &checked)
                        .then(|| proof.run(dir, manifest));
                    lock(&proofs)[proof as usize] = found;
                }
            }
        }
    };
    std::thread::scope(|scope| {
        for _ in 0..threads.min(jobs.len()) {
            scope.spawn(work);
        }
    });
    let checks = checks.into_inner().unwrap_or_else(PoisonError::into_inner);
    let checks = checks.into_iter().map(Option::unwrap_or_default).collect();
    (
        checks,
        proofs.into_inner().unwrap_or_else(PoisonError::into_inner),
    )
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Waits until the proof's input files are checked; whether each is listed and intact.
/// Cannot wait forever: every file job was taken before any proof job, by a worker that
/// does not wait.
fn inputs_intact(
    proof: Proof,
    files: &[FileEntry],
    checks: &Mutex<Vec<Option<FileCheck>>>,
    checked: &Condvar,
) -> bool {
    let Some(inputs) = proof
        .inputs()
        .iter()
        .map(|name| files.iter().position(|f| f.path == *name))
        .collect::<Option<Vec<usize>>>()
    else {
        return false;
    };
    let mut held = lock(checks);
    loop {
        if inputs.iter().all(|&k| held[k].is_some()) {
            return inputs.iter().all(|&k| {
                held[k]
                    .as_ref()
                    .is_some_and(|c| c.bytes.is_some() && c.problems.is_empty())
            });
        }
        held = checked.wait(held).unwrap_or_else(PoisonError::into_inner);
    }
}

/// One listed file against its manifest entry: a regular file of the release, its size
/// and SHA-256, and for a table its footer's row count and schema. No more than the
/// manifest's byte count is read.
fn check_file(dir: &Path, entry: &FileEntry) -> FileCheck {
    let failed = |kind: ProblemKind, message: String| FileCheck {
        bytes: None,
        problems: vec![Problem::new(&entry.path, kind, message)],
    };
    let (file, bytes) = match files::open_in(dir, &entry.path) {
        Ok(opened) => opened,
        Err(e) if e.is_missing() => {
            return failed(
                ProblemKind::Missing,
                "listed in the manifest but missing".into(),
            )
        }
        Err(e) => return failed(ProblemKind::Unreadable, e.rule()),
    };
    if bytes != entry.bytes {
        // Not hashed: its SHA-256 cannot be the manifest's, and it may be any size.
        return FileCheck {
            bytes: Some(0),
            problems: vec![Problem::new(
                &entry.path,
                ProblemKind::Size,
                format!("{bytes} bytes, the manifest says {}", entry.bytes),
            )],
        };
    }
    let sha256 = match open_file_sha256(&file, bytes) {
        Ok(sha256) => sha256,
        Err(e) => return failed(ProblemKind::Unreadable, e.to_string()),
    };
    let mut problems = Vec::new();
    if sha256 != entry.sha256 {
        let message = format!(
            "SHA-256 {sha256} differs from the manifest's {}",
            entry.sha256
        );
        problems.push(Problem::new(&entry.path, ProblemKind::Checksum, message));
    } else if entry.rows.is_some() || entry.schema_fingerprint.is_some() {
        check_table(file, entry, &mut problems);
    }
    FileCheck {
        bytes: Some(bytes),
        problems,
    }
}

fn check_table(file: std::fs::File, entry: &FileEntry, problems: &mut Vec<Problem>) {
    let mut problem = |message: String| {
        problems.push(Problem::new(&entry.path, ProblemKind::Table, message));
    };
    let reader = match ParquetRecordBatchReaderBuilder::try_new(file) {
        Ok(r) => r,
        Err(e) => {
            problem(format!("not a readable Parquet table: {e}"));
            return;
        }
    };
    let found_rows = reader.metadata().file_metadata().num_rows() as u64;
    if let Some(rows) = entry.rows.filter(|&r| r != found_rows) {
        problem(format!("{found_rows} rows, the manifest says {rows}"));
    }
    let found = schema_fingerprint(reader.schema());
    if entry
        .schema_fingerprint
        .as_deref()
        .is_some_and(|f| f != found)
    {
        problem("its schema differs from the one the manifest fingerprints".into());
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
            // The entry itself, never what a symlink points to: a link to `/` is not walked.
            let is_dir = entry.file_type().is_ok_and(|t| t.is_dir());
            if is_dir {
                stack.push(path);
                continue;
            }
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
    out.sort();
    out
}
