//! `datagrace demo`: the main job on the embedded default study — synth → validate →
//! kappa → release → verify — into a directory the demo owns and replaces on each run;
//! and the small shared releases the tests of the crates that read releases start from
//! ([`fixtures`]).

pub mod fixtures;

use datasets::release::progress::Progress;
use datasets::release::{self, ReleaseOptions, ReleaseSummary, Version};
use datasets::DatasetsError;
use release_reader::verify::{verify_release, VerifyReport};
use release_reader::ReaderError;
use schema::error::FileError;
use scores::report::{kappa_for, KappaReport};
use std::path::Path;
use synth::{synthesize, SynthError, SynthOptions, SynthSummary};
use validate::{validate_study, ValidationReport};

#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    /// A file could not be read or written, or the target cannot hold the demo.
    #[error(transparent)]
    File(#[from] FileError),
    #[error(transparent)]
    Synth(#[from] SynthError),
    #[error(transparent)]
    Datasets(#[from] DatasetsError),
    #[error(transparent)]
    Sealed(#[from] ReaderError),
    /// A demo step found problems; `report` says which.
    #[error("{step} failed:\n{report}")]
    Failed { step: &'static str, report: String },
}

/// Marks a directory as the demo's own, so a later demo may replace it.
pub const DEMO_MARKER: &str = ".datagrace-demo";

/// The version the demo releases.
pub const DEMO_VERSION: Version = Version {
    major: 1,
    minor: 0,
    patch: 0,
};

/// The demo release's publication date unless SOURCE_DATE_EPOCH gives one: the day this
/// version's demo was fixed (2026-12-15), so the same datagrace gives the same bytes.
pub const DEMO_DATE_EPOCH: i64 = 1_797_292_800;

/// A finished step of the demo, for the caller to report as it happens.
pub enum DemoStep<'a> {
    Synthesized(&'a SynthSummary),
    Validated(&'a ValidationReport),
    Scored(&'a KappaReport),
    Released(&'a ReleaseSummary),
    Verified(&'a VerifyReport),
}

/// Runs the demo into `out` (raw study in `out/raw`, release in `out/releases`). A step
/// that finds problems ends the demo with [`DemoError::Failed`] holding its report.
pub fn run_demo(
    out: &Path,
    progress: &dyn Progress,
    on_step: &mut dyn FnMut(DemoStep),
) -> Result<ReleaseSummary, DemoError> {
    claim_dir(out)?;
    let raw = out.join("raw");
    on_step(DemoStep::Synthesized(&synthesize(
        &SynthOptions::default(),
        &raw,
    )?));
    let validation = validate_study(&raw)?;
    on_step(DemoStep::Validated(&validation));
    if !validation.passed() {
        return Err(failed("validation of the default study", &validation));
    }
    let (_, kappa) = kappa_for(std::slice::from_ref(&raw), ingest::recipes::datagrace)?;
    on_step(DemoStep::Scored(&kappa));
    if !kappa.passed() {
        return Err(failed("the default study's score sheets", &kappa));
    }
    let options = ReleaseOptions {
        version: DEMO_VERSION,
        out: &out.join("releases"),
        previous: None,
        source_date_epoch: Some(release::source_date_epoch()?.unwrap_or(DEMO_DATE_EPOCH)),
        // The synthetic study states everything a datasheet asks.
        strict: true,
        cache: None,
        sign: None,
    };
    let summary = release::build_release(&raw, &options, progress)?;
    on_step(DemoStep::Released(&summary));
    let verified = verify_release(&summary.dir)?;
    on_step(DemoStep::Verified(&verified));
    if !verified.passed() {
        return Err(failed("verification of the demo release", &verified));
    }
    Ok(summary)
}

fn failed(step: &'static str, report: &impl std::fmt::Display) -> DemoError {
    DemoError::Failed {
        step,
        report: report.to_string(),
    }
}

/// Clears `out` if an earlier demo made it; refuses any other non-empty directory.
fn claim_dir(out: &Path) -> Result<(), DemoError> {
    let marker = out.join(DEMO_MARKER);
    let io = |e| FileError::io(out, e);
    if marker.exists() {
        std::fs::remove_dir_all(out).map_err(io)?;
    } else if out.read_dir().is_ok_and(|mut d| d.next().is_some()) {
        return Err(FileError::refused(
            out,
            "not empty and not made by `datagrace demo`; choose another --out",
        )
        .into());
    }
    std::fs::create_dir_all(out).map_err(io)?;
    std::fs::write(
        &marker,
        "made by `datagrace demo`; replaced by the next demo\n",
    )
    .map_err(|e| FileError::io(&marker, e).into())
}
