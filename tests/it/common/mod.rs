//! Running the `datagrace` binary from tests.
#![allow(dead_code)] // each test file uses its own subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn datagrace(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_datagrace"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// A synthetic study in `tmp/raw`, written through the CLI.
pub fn synth_study(tmp: &tempfile::TempDir, participants: &str, seconds: &str) -> PathBuf {
    synth_study_with(
        tmp.path(),
        &["--participants", participants, "--seconds", seconds],
    )
}

/// A synthetic study in `dir/raw` with the given `synth` options.
pub fn synth_study_with(dir: &Path, options: &[&str]) -> PathBuf {
    let raw = dir.join("raw");
    let mut args = vec!["synth", raw.to_str().unwrap()];
    args.extend(options);
    let o = datagrace(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    raw
}

/// A file of the real-world corpus (`DATAGRACE_CORPUS`, else the repository's `tests/corpus`).
pub fn corpus(name: &str) -> PathBuf {
    let dir = std::env::var("DATAGRACE_CORPUS")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/tests/corpus").to_string());
    Path::new(&dir).join(name)
}

/// A corpus file's path as a command-line argument.
pub fn corpus_arg(name: &str) -> String {
    corpus(name).to_string_lossy().into_owned()
}

/// 2026-12-13T00:00:00Z, the date every test release carries.
pub const EPOCH: &str = "1797120000";

/// The fixed small study of the golden list: 3 participants, 3 s takes, seed 0.
pub fn fixed_study(tmp: &Path) -> PathBuf {
    synth_study_with(
        tmp,
        &["--participants", "3", "--seconds", "3", "--seed", "0"],
    )
}

/// tests/golden/release-1.0.0.sha256: the SHA256SUMS of the fixed study's release 1.0.0.
pub fn golden_sums_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/release-1.0.0.sha256")
}

pub fn golden_sums() -> String {
    std::fs::read_to_string(golden_sums_path()).unwrap_or_default()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// `datagrace release RAW --version 1.0.0 --out TMP/releases`.
pub fn release_1_0_0(raw: &Path, tmp: &Path) -> std::process::Output {
    let out = tmp.join("releases");
    datagrace(&[
        "release",
        raw.to_str().unwrap(),
        "--version",
        "1.0.0",
        "--out",
        out.to_str().unwrap(),
    ])
}
