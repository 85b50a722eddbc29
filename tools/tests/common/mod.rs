//! The small releases the researcher tests read, and readers of what they export.

pub mod read;

use datasets::release::progress::Quiet;
use datasets::release::{build_release, ReleaseOptions, ReleaseSummary};
use std::path::Path;
use std::sync::OnceLock;
use synth::{synthesize, SynthOptions};

/// One small release shared by the tests (3 participants, 11 users); never modified.
pub fn shared_release() -> &'static (tempfile::TempDir, ReleaseSummary) {
    static RELEASE: OnceLock<(tempfile::TempDir, ReleaseSummary)> = OnceLock::new();
    RELEASE.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let built = small_release(tmp.path(), "1.0.0");
        (tmp, built)
    })
}

pub fn small_release(dir: &Path, version: &str) -> ReleaseSummary {
    let options = SynthOptions {
        participants: 3,
        seconds: 3.0,
        seed: 11,
        ..SynthOptions::default()
    };
    let raw = dir.join("raw");
    if !raw.exists() {
        synthesize(&options, &raw).unwrap();
    }
    let release = ReleaseOptions {
        version: version.parse().expect("a test names a semantic version"),
        out: &dir.join("out"),
        previous: None,
        source_date_epoch: None,
        strict: false,
    };
    build_release(&raw, &release, &Quiet).unwrap()
}
