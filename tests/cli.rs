//! The `datagrace` binary: exit codes and messages as a user sees them.

use std::path::Path;
use std::process::{Command, Output};

fn datagrace(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_datagrace"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn synth_writes_a_raw_study_and_reports_it() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("raw");
    let o = datagrace(&[
        "synth",
        out.to_str().unwrap(),
        "--participants",
        "2",
        "--seconds",
        "2",
        "--rate",
        "60",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("participants 2, sessions 8 (1 excluded), takes 7"),
        "{stdout}"
    );
    for file in [
        "study.toml",
        "participants.csv",
        "sessions.csv",
        "scores/live.csv",
        "truth/defects.csv",
    ] {
        assert!(out.join(file).is_file(), "{file}");
    }
    let takes = std::fs::read_dir(out.join("takes")).unwrap().count();
    assert_eq!(takes, 7);
}

#[test]
fn synth_into_a_directory_with_files_fails_with_exit_1_and_keeps_them() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("notes.txt"), "keep").unwrap();
    let o = datagrace(&["synth", tmp.path().to_str().unwrap(), "--seconds", "1"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("already exists and is not empty"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read_to_string(tmp.path().join("notes.txt")).unwrap(),
        "keep"
    );
}

#[test]
fn impossible_synth_settings_fail_with_exit_1_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("raw");
    let o = datagrace(&["synth", out.to_str().unwrap(), "--seconds=-3"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("--seconds -3 must be in (0, 3600]"),
        "{}",
        stderr(&o)
    );
    assert!(!Path::new(&out).exists());
    assert_eq!(
        std::fs::read_dir(tmp.path()).unwrap().count(),
        0,
        "no staging directory left"
    );
}

#[test]
fn usage_errors_exit_with_2() {
    assert_eq!(datagrace(&["synth"]).status.code(), Some(2));
    assert_eq!(
        datagrace(&["synth", "x", "--participants", "0"])
            .status
            .code(),
        Some(2)
    );
    assert_eq!(
        datagrace(&["synth", "x", "--rate", "fast"]).status.code(),
        Some(2)
    );
    assert_eq!(datagrace(&["frobnicate"]).status.code(), Some(2));
}
