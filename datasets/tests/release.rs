//! A release is complete, reproducible and tamper-evident: verify passes on a fresh build,
//! and catches a flipped byte in any file, a deleted or an added file, and a manifest path
//! that escapes; a published version is never overwritten.

use datasets::release::build_release;
use datasets::release::verify::verify_release;
use datasets::synth::{synthesize, SynthOptions};
use std::path::{Path, PathBuf};

fn tiny_study(dir: &Path) -> PathBuf {
    let options = SynthOptions {
        participants: 2,
        seconds: 4.0,
        seed: 5,
        ..SynthOptions::default()
    };
    synthesize(&options, &dir.join("raw")).unwrap().out
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    out.sort();
    out
}

#[test]
fn a_fresh_release_verifies_and_two_builds_are_byte_identical() {
    let tmp = tempfile::tempdir().unwrap();
    let raw = tiny_study(tmp.path());
    let a = build_release(&raw, "1.0.0", &tmp.path().join("a")).unwrap();
    let b = build_release(&raw, "1.0.0", &tmp.path().join("b")).unwrap();
    assert_eq!(a.users, 7);
    assert_eq!(a.mesh_points, 40usize.pow(4));
    assert!(a.union_points > 0 && a.union_points < a.mesh_points);
    let report = verify_release(&a.dir).unwrap();
    assert!(report.passed(), "{report}");
    assert_eq!(report.files_checked, 12);
    let (fa, fb) = (files(&a.dir), files(&b.dir));
    assert_eq!(fa.len(), 14, "12 tables, manifest.json, SHA256SUMS");
    for ((name, x), (_, y)) in fa.iter().zip(&fb) {
        assert!(x == y, "{name} differs between two builds");
    }
    // No staging directory is left beside the release.
    assert_eq!(std::fs::read_dir(tmp.path().join("a")).unwrap().count(), 1);
}

#[test]
fn verify_catches_every_kind_of_damage() {
    let tmp = tempfile::tempdir().unwrap();
    let raw = tiny_study(tmp.path());
    let built = build_release(&raw, "0.1.0", &tmp.path().join("out")).unwrap();
    let copy = |name: &str| {
        let dir = tmp.path().join(name);
        std::fs::create_dir_all(&dir).unwrap();
        for (file, bytes) in files(&built.dir) {
            std::fs::write(dir.join(file), bytes).unwrap();
        }
        dir
    };
    for (file, _) in files(&built.dir) {
        let dir = copy("flipped");
        let path = dir.join(&file);
        let mut bytes = std::fs::read(&path).unwrap();
        let middle = bytes.len() / 2;
        bytes[middle] ^= 0x01;
        std::fs::write(&path, bytes).unwrap();
        let report = verify_release(&dir).unwrap();
        assert!(!report.passed(), "a flipped byte in {file} went unnoticed");
        std::fs::remove_dir_all(&dir).unwrap();
    }
    let dir = copy("deleted");
    std::fs::remove_file(dir.join("labels.parquet")).unwrap();
    let report = verify_release(&dir).unwrap();
    assert!(
        report
            .problems
            .iter()
            .any(|p| p.contains("labels.parquet: listed in the manifest but missing")),
        "{report}"
    );

    let dir = copy("added");
    std::fs::write(dir.join("notes.txt"), "extra").unwrap();
    let report = verify_release(&dir).unwrap();
    assert!(
        report
            .problems
            .iter()
            .any(|p| p.contains("notes.txt: not listed in the manifest")),
        "{report}"
    );

    let dir = copy("escaping");
    let manifest = std::fs::read_to_string(dir.join("manifest.json")).unwrap();
    std::fs::write(
        dir.join("manifest.json"),
        manifest.replace("\"grid.parquet\"", "\"../grid.parquet\""),
    )
    .unwrap();
    let report = verify_release(&dir).unwrap();
    assert!(
        report
            .problems
            .iter()
            .any(|p| p.contains("`../grid.parquet` escapes the release directory")),
        "{report}"
    );
}

#[test]
fn a_published_version_is_never_overwritten() {
    let tmp = tempfile::tempdir().unwrap();
    let raw = tiny_study(tmp.path());
    let out = tmp.path().join("out");
    let first = build_release(&raw, "2.0.0", &out).unwrap();
    let before = files(&first.dir);
    let err = build_release(&raw, "2.0.0", &out).unwrap_err().to_string();
    assert!(err.contains("never overwritten"), "{err}");
    assert_eq!(files(&first.dir), before);
    assert!(build_release(&raw, "2.0", &out)
        .unwrap_err()
        .to_string()
        .contains("not a semantic version"));
}
