//! Small releases for the tests of the crates that read releases (release-views,
//! evaluator, reference-models, exports, report): one built per test binary and shared,
//! and damaged copies.

use datasets::release::progress::Quiet;
use datasets::release::{build_release, ReleaseOptions, ReleaseSummary};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use synth::{synthesize, SynthOptions};

/// The directory of the shared release and of what tests write beside it.
pub struct SharedDir(PathBuf);

impl SharedDir {
    pub fn path(&self) -> &Path {
        &self.0
    }
}

/// One small release shared by a test binary's tests (3 participants, 11 users); never
/// modified. A static is never dropped, so a temporary directory would outlive every run:
/// the release lives in `tmp` (the binary's `CARGO_TARGET_TMPDIR`), in a directory named
/// for the binary, emptied at the start of each run.
pub fn shared_release(tmp: &Path) -> &'static (SharedDir, ReleaseSummary) {
    static RELEASE: OnceLock<(SharedDir, ReleaseSummary)> = OnceLock::new();
    RELEASE.get_or_init(|| {
        let binary = std::env::current_exe().expect("a test binary knows its path");
        let name = binary
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let dir = tmp.join(format!("{name}-shared"));
        if dir.exists() {
            std::fs::remove_dir_all(&dir).expect("the last run's shared release is removable");
        }
        std::fs::create_dir_all(&dir).expect("the shared release's directory can be made");
        let built = small_release(&dir, "1.0.0");
        (SharedDir(dir), built)
    })
}

/// The small study (3 participants, 3-s takes, seed 11) synthesized in `dir/raw` (once)
/// and released as `version` into `dir/out`.
pub fn small_release(dir: &Path, version: &str) -> ReleaseSummary {
    let options = SynthOptions {
        participants: 3,
        seconds: 3.0,
        seed: 11,
        ..SynthOptions::default()
    };
    let raw = dir.join("raw");
    if !raw.exists() {
        synthesize(&options, &raw).expect("the small study synthesizes");
    }
    let release = ReleaseOptions {
        version: version.parse().expect("a test names a semantic version"),
        out: &dir.join("out"),
        previous: None,
        source_date_epoch: None,
        strict: false,
        cache: None,
        sign: None,
    };
    build_release(&raw, &release, &Quiet).expect("the small study releases")
}

/// A copy of the release at `release` in `dir/copy` with one bit of `file` flipped at
/// `1/at` of its length: a release damaged in transit.
pub fn damaged_copy(release: &Path, dir: &Path, file: &str, at: usize) -> PathBuf {
    let copy = dir.join("copy");
    std::fs::create_dir(&copy).expect("a fresh directory for the copy");
    for entry in std::fs::read_dir(release).expect("the release is readable") {
        let p = entry.expect("the release is readable").path();
        std::fs::copy(&p, copy.join(p.file_name().unwrap_or_default())).expect("copied");
    }
    let path = copy.join(file);
    let mut bytes = std::fs::read(&path).expect("the file to damage is there");
    let k = bytes.len() / at;
    bytes[k] ^= 0x10;
    std::fs::write(&path, bytes).expect("the damaged file is written");
    copy
}
