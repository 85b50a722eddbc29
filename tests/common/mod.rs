//! Running the `datagrace` binary from tests.
#![allow(dead_code)] // each test file uses its own subset

use std::path::PathBuf;
use std::process::{Command, Output};

pub fn datagrace(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_datagrace"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// A synthetic study in `tmp/raw`, written through the CLI.
pub fn synth_study(tmp: &tempfile::TempDir, participants: &str, seconds: &str) -> PathBuf {
    let raw = tmp.path().join("raw");
    let o = datagrace(&[
        "synth",
        raw.to_str().unwrap(),
        "--participants",
        participants,
        "--seconds",
        seconds,
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    raw
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}
