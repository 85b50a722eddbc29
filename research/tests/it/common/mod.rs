//! The small releases the researcher tests read, and readers of what they export.

pub mod read;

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

/// One small release shared by the tests (3 participants, 11 users); never modified.
/// A static is never dropped, so a temporary directory would outlive every run: the
/// release lives in one directory per test binary under cargo's target tmp, emptied at
/// the start of each run.
pub fn shared_release() -> &'static (SharedDir, ReleaseSummary) {
    static RELEASE: OnceLock<(SharedDir, ReleaseSummary)> = OnceLock::new();
    RELEASE.get_or_init(|| {
        let binary = std::env::current_exe().unwrap();
        let name = binary.file_stem().unwrap().to_string_lossy().into_owned();
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}-shared"));
        if dir.exists() {
            std::fs::remove_dir_all(&dir).unwrap();
        }
        std::fs::create_dir_all(&dir).unwrap();
        let built = small_release(&dir, "1.0.0");
        (SharedDir(dir), built)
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
        cache: None,
    };
    build_release(&raw, &release, &Quiet).unwrap()
}

/// A copy of the release at `release` in `dir/copy` with one bit of `file` flipped at
/// `1/at` of its length: a release damaged in transit.
pub fn damaged_copy(release: &Path, dir: &Path, file: &str, at: usize) -> PathBuf {
    let copy = dir.join("copy");
    std::fs::create_dir(&copy).unwrap();
    for entry in std::fs::read_dir(release).unwrap() {
        let p = entry.unwrap().path();
        std::fs::copy(&p, copy.join(p.file_name().unwrap())).unwrap();
    }
    let path = copy.join(file);
    let mut bytes = std::fs::read(&path).unwrap();
    let k = bytes.len() / at;
    bytes[k] ^= 0x10;
    std::fs::write(&path, bytes).unwrap();
    copy
}
