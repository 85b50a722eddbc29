//! A user's part of a sharded release, in two files:
//! - part.json: the user's take as the takes and marker_qc tables publish it, its fROM
//!   model as from_models publishes it, and what the global steps need of its frames
//!   (their Θ_bound box and run hashes). Every f64 is stored as its IEEE-754 bits, so the
//!   part reads back into exactly the [`UserPart`] it was written from, NaN included;
//! - frames.parquet: the user's frames as frames.parquet splices them ([`UserFrames`],
//!   never decoded here).

use super::listed::ListedFile;
use super::Bounds;
use crate::frames_table::UserFrames;
use crate::release::{RecordedTake, UserPart};
use crate::DatasetsError;
use bytes::Bytes;
use from::svm::OneClassSvm;
use ingest::qc::{Finding, QcCheck};
use schema::{Severity, UserId};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The part's take, model and frame summary.
pub const PART_FILE: &str = "part.json";
/// The part's encoded frames.
pub const FRAMES_FILE: &str = "frames.parquet";
/// The files of every part.
pub const PART_FILES: [&str; 2] = [PART_FILE, FRAMES_FILE];

/// The entries of a part's two files, in [`PART_FILES`] order, found by `find` from their
/// names; the name of the first not listed when one is not.
pub fn listed_part<'a>(
    find: impl Fn(&str) -> Option<&'a ListedFile>,
) -> Result<[&'a ListedFile; 2], &'static str> {
    let [part, frames] = PART_FILES.map(|name| find(name).ok_or(name));
    Ok([part?, frames?])
}

/// part.json. `f64`s are their bits (`f64::to_bits`).
#[derive(Serialize, Deserialize)]
struct PartFile {
    user: String,
    take_file: String,
    sha256: String,
    format: String,
    rate_hz: u64,
    frames: u64,
    usable_frames: u64,
    bounds: Option<Bounds>,
    runs: Vec<u64>,
    findings: Vec<FindingRow>,
    model: ModelRow,
}

#[derive(Serialize, Deserialize)]
struct FindingRow {
    severity: String,
    check: String,
    marker: Option<String>,
    first_frame: Option<i64>,
    last_frame: Option<i64>,
    value: u64,
    threshold: u64,
    message: String,
}

#[derive(Serialize, Deserialize)]
struct ModelRow {
    gamma: u64,
    nu: u64,
    rho: u64,
    support: Vec<[u64; 4]>,
    coef: Vec<u64>,
}

impl PartFile {
    fn of(part: &UserPart) -> PartFile {
        let (t, m) = (&part.take, &part.model);
        PartFile {
            user: t.user.to_string(),
            take_file: t.take_file.clone(),
            sha256: t.sha256.clone(),
            format: t.format.clone(),
            rate_hz: t.rate_hz.to_bits(),
            frames: t.frames,
            usable_frames: t.usable_frames,
            bounds: t.bounds,
            runs: t.runs.clone(),
            findings: t.findings.iter().map(FindingRow::of).collect(),
            model: ModelRow {
                gamma: m.gamma.to_bits(),
                nu: m.nu.to_bits(),
                rho: m.rho.to_bits(),
                support: m.support.iter().map(|p| p.map(f64::to_bits)).collect(),
                coef: m.coef.iter().map(|c| c.to_bits()).collect(),
            },
        }
    }

    fn take(
        self,
        user: &UserId,
        path: &Path,
    ) -> Result<(RecordedTake, OneClassSvm), DatasetsError> {
        if self.user != user.to_string() {
            return Err(wrong(
                path,
                &format!("it is {}'s part, not {user}'s", self.user),
            ));
        }
        if self.bounds.is_none() != (self.usable_frames == 0) {
            return Err(wrong(path, "its bounds disagree with the usable frames"));
        }
        if !self.runs.is_sorted_by(|a, b| a < b) {
            return Err(wrong(path, "its run hashes are not ascending, each once"));
        }
        let findings = self
            .findings
            .into_iter()
            .map(|f| f.finding(path))
            .collect::<Result<_, _>>()?;
        let take = RecordedTake {
            user: user.clone(),
            take_file: self.take_file,
            sha256: self.sha256,
            format: self.format,
            rate_hz: f64::from_bits(self.rate_hz),
            findings,
            frames: self.frames,
            usable_frames: self.usable_frames,
            bounds: self.bounds,
            runs: self.runs,
        };
        Ok((take, self.model.model(path)?))
    }
}

impl FindingRow {
    fn of(f: &Finding) -> FindingRow {
        FindingRow {
            severity: f.severity.name().to_string(),
            check: f.check.to_string(),
            marker: f.marker.clone(),
            first_frame: f.first_frame,
            last_frame: f.last_frame,
            value: f.value.to_bits(),
            threshold: f.threshold.to_bits(),
            message: f.message.clone(),
        }
    }

    fn finding(self, path: &Path) -> Result<Finding, DatasetsError> {
        let severity = Severity::parse(&self.severity)
            .ok_or_else(|| wrong(path, &format!("severity `{}`", self.severity)))?;
        Ok(Finding {
            severity,
            check: QcCheck::parse(&self.check)
                .ok_or_else(|| wrong(path, &format!("QC check `{}`", self.check)))?,
            marker: self.marker,
            first_frame: self.first_frame,
            last_frame: self.last_frame,
            value: f64::from_bits(self.value),
            threshold: f64::from_bits(self.threshold),
            message: self.message,
        })
    }
}

impl ModelRow {
    /// The model as the release publishes it (see `OneClassSvm::default`).
    fn model(self, path: &Path) -> Result<OneClassSvm, DatasetsError> {
        if self.support.is_empty() || self.support.len() != self.coef.len() {
            return Err(wrong(
                path,
                "a model has at least one support vector and one coefficient per vector",
            ));
        }
        Ok(OneClassSvm {
            gamma: f64::from_bits(self.gamma),
            nu: f64::from_bits(self.nu),
            rho: f64::from_bits(self.rho),
            support: self.support.iter().map(|p| p.map(f64::from_bits)).collect(),
            coef: self.coef.iter().map(|&c| f64::from_bits(c)).collect(),
            ..OneClassSvm::default()
        })
    }
}

/// Writes `part` under `dir` (created): part.json and frames.parquet, listed with paths
/// relative to `base`.
pub fn write_part(
    dir: &Path,
    base: &Path,
    part: &UserPart,
) -> Result<Vec<ListedFile>, DatasetsError> {
    std::fs::create_dir_all(dir).map_err(|e| DatasetsError::io(dir, e))?;
    let path = dir.join(PART_FILE);
    let text =
        serde_json::to_vec(&PartFile::of(part)).map_err(|e| DatasetsError::io(&path, e.into()))?;
    let files = [
        (path, text.as_slice(), None),
        (
            dir.join(FRAMES_FILE),
            part.frames.file().as_ref(),
            Some(part.frames.rows() as u64),
        ),
    ];
    files
        .into_iter()
        .map(|(path, bytes, rows)| {
            let relative = path.strip_prefix(base).unwrap_or(&path);
            let listed_as = relative.to_string_lossy().replace('\\', "/");
            ListedFile::write(&path, listed_as, bytes, rows)
        })
        .collect()
}

/// A part's file, read whole and checked against `entry` when one is given.
fn read_checked(path: &Path, entry: Option<&ListedFile>) -> Result<Vec<u8>, DatasetsError> {
    match entry {
        Some(entry) => entry.read(path, "its manifest", "run its shard's fit phase again"),
        None => std::fs::read(path).map_err(|e| DatasetsError::io(path, e)),
    }
}

/// Reads back the part of `user` that [`write_part`] wrote under `dir`; `listed` gives
/// its files' entries (part.json's, then frames.parquet's) to check them against.
pub fn read_part(
    dir: &Path,
    user: &UserId,
    listed: Option<[&ListedFile; 2]>,
) -> Result<UserPart, DatasetsError> {
    let (part, path) = read_part_file(dir, &user.to_string(), listed.map(|l| l[0]))?;
    let (take, model) = part.take(user, &path)?;
    let path = dir.join(FRAMES_FILE);
    let file = read_checked(&path, listed.map(|l| l[1]))?;
    let frames = UserFrames::from_file(Bytes::from(file))
        .map_err(|e| wrong(&path, &format!("not a user's encoded frames ({e})")))?;
    if frames.rows() as u64 != take.frames {
        return Err(wrong(
            &path,
            "its frames disagree with the frame count of part.json",
        ));
    }
    Ok(UserPart {
        take,
        model,
        frames,
    })
}

/// The fROM model of `user`'s part that [`write_part`] wrote under `dir`.
pub fn read_part_model(
    dir: &Path,
    user: &str,
    listed: Option<&ListedFile>,
) -> Result<OneClassSvm, DatasetsError> {
    let (part, path) = read_part_file(dir, user, listed)?;
    part.model.model(&path)
}

fn read_part_file(
    dir: &Path,
    user: &str,
    listed: Option<&ListedFile>,
) -> Result<(PartFile, PathBuf), DatasetsError> {
    let path = dir.join(PART_FILE);
    let text = read_checked(&path, listed)?;
    let part: PartFile = serde_json::from_slice(&text)
        .map_err(|e| wrong(&path, &format!("not a part file ({e})")))?;
    if part.user != user {
        return Err(wrong(
            &path,
            &format!("it is {}'s part, not {user}'s", part.user),
        ));
    }
    Ok((part, path))
}

fn wrong(path: &Path, what: &str) -> DatasetsError {
    DatasetsError::refused(path, format!("not a user part datagrace wrote: {what}"))
}
