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

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}
