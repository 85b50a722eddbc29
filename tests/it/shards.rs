//! Sharded releases: `release --shard K/N` (the fit phase), `release --shard K/N --phase
//! mesh`, `release --shard K/N --phase labels`, then `merge` gives the one-machine release
//! byte for byte for any N, and a merge refuses shards of any phase that are missing,
//! damaged, duplicated, renamed, of another N, of another study or cut for another
//! version.

use crate::common;

use common::{datagrace, fixed_study, stderr, EPOCH};
use std::path::{Path, PathBuf};
use std::process::Output;

const PHASES: [&str; 3] = ["fit", "mesh", "labels"];

fn run(args: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_datagrace"))
        .args(args)
        .env("SOURCE_DATE_EPOCH", EPOCH)
        .output()
        .unwrap()
}

/// Shard K/N of `phase` (`fit`, `mesh` or `labels`).
fn cut_phase(raw: &Path, version: &str, spec: &str, phase: &str, shards: &Path) -> Output {
    run(&[
        "release",
        raw.to_str().unwrap(),
        "--version",
        version,
        "--shard",
        spec,
        "--phase",
        phase,
        "--out",
        shards.to_str().unwrap(),
    ])
}

/// All N shards of the fit phase, then all N of the mesh phase, then of the labels phase.
fn cut_shards(raw: &Path, version: &str, n: usize, shards: &Path) {
    for phase in PHASES {
        for k in 0..n {
            let spec = format!("{k}/{n}");
            let o = cut_phase(raw, version, &spec, phase, shards);
            assert_eq!(o.status.code(), Some(0), "{phase} {spec}: {}", stderr(&o));
        }
    }
}

fn merge(shards: &Path, version: &str, out: &Path) -> Output {
    run(&[
        "merge",
        shards.to_str().unwrap(),
        "--version",
        version,
        "--out",
        out.to_str().unwrap(),
    ])
}

/// Asserts the merge fails with exit 1, naming `what` in its message, and writes nothing.
fn refused(shards: &Path, out: &Path, what: &str) {
    let o = merge(shards, "1.0.0", out);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains(what), "`{what}` not in: {}", stderr(&o));
    assert!(
        !out.join("datagrace-1.0.0").exists(),
        "a refused merge wrote a release"
    );
}

struct ShardedStudy {
    _tmp: tempfile::TempDir,
    raw: PathBuf,
    shards: PathBuf,
    out: PathBuf,
}

/// The fixed study cut into 3 shards.
fn three_shards() -> ShardedStudy {
    let tmp = tempfile::tempdir().unwrap();
    let raw = fixed_study(tmp.path());
    let shards = tmp.path().join("shards");
    cut_shards(&raw, "1.0.0", 3, &shards);
    let out = tmp.path().join("releases");
    ShardedStudy {
        raw,
        shards,
        out,
        _tmp: tmp,
    }
}

#[test]
fn merged_shards_equal_the_golden_one_machine_release_for_any_shard_count() {
    let tmp = tempfile::tempdir().unwrap();
    let raw = fixed_study(tmp.path());
    // 11 users: 12 shards leaves one empty.
    for n in [1, 2, 3, 7, 12] {
        let shards = tmp.path().join(format!("shards-{n}"));
        cut_shards(&raw, "1.0.0", n, &shards);
        let out = tmp.path().join(format!("merged-{n}"));
        let o = merge(&shards, "1.0.0", &out);
        assert_eq!(o.status.code(), Some(0), "N = {n}: {}", stderr(&o));
        let sums = std::fs::read_to_string(out.join("datagrace-1.0.0/SHA256SUMS")).unwrap();
        assert_eq!(
            sums,
            common::golden_sums(),
            "N = {n}: the merged release differs"
        );
    }
}

#[test]
fn each_shard_holds_its_users_parts_and_is_never_overwritten() {
    let s = three_shards();
    let manifest: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(s.shards.join("shard-1-of-3/shard.json")).unwrap(),
    )
    .unwrap();
    // Users sorted: P01-C1 P01-C2 P01-C3 P01-C4 P02-C1 …; shard 1 of 3 takes positions 1, 4, 7, 10.
    let users: Vec<&str> = manifest["users"]
        .as_array()
        .unwrap()
        .iter()
        .map(|u| u.as_str().unwrap())
        .collect();
    assert_eq!(users.len(), 4);
    // Per user: part.json (take, QC findings, model, frame summary) and frames.parquet.
    assert_eq!(manifest["parts"].as_array().unwrap().len(), 2 * users.len());
    assert!(s
        .shards
        .join("shard-1-of-3/parts")
        .join(users[0])
        .join("frames.parquet")
        .exists());
    let before = std::fs::read(s.shards.join("shard-1-of-3/shard.json")).unwrap();
    let o = datagrace(&[
        "release",
        s.raw.to_str().unwrap(),
        "--version",
        "1.0.0",
        "--shard",
        "1/3",
        "--out",
        s.shards.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("never overwritten"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(s.shards.join("shard-1-of-3/shard.json")).unwrap(),
        before
    );
}

#[test]
fn a_shard_spec_outside_k_below_n_is_a_usage_error() {
    for bad in ["3/3", "1", "a/2", "0/0", "-1/2"] {
        let o = datagrace(&[
            "release",
            "raw",
            "--version",
            "1.0.0",
            "--shard",
            bad,
            "--out",
            "x",
        ]);
        assert_eq!(o.status.code(), Some(2), "{bad}: {}", stderr(&o));
    }
}

#[test]
fn a_missing_shard_is_refused_by_name() {
    let s = three_shards();
    std::fs::remove_dir_all(s.shards.join("shard-2-of-3")).unwrap();
    refused(&s.shards, &s.out, "shard 2 of 3 is missing");
}

#[test]
fn a_damaged_part_is_refused_naming_shard_and_part() {
    let s = three_shards();
    let manifest = std::fs::read_to_string(s.shards.join("shard-0-of-3/shard.json")).unwrap();
    let m: serde_json::Value = serde_json::from_str(&manifest).unwrap();
    let part = m["parts"][2]["path"].as_str().unwrap().to_string();
    let path = s.shards.join("shard-0-of-3").join(&part);
    let mut bytes = std::fs::read(&path).unwrap();
    let middle = bytes.len() / 2;
    bytes[middle] ^= 0x40;
    std::fs::write(&path, bytes).unwrap();
    refused(&s.shards, &s.out, &format!("{part}: is damaged"));
    refused(&s.shards, &s.out, "shard-0-of-3");
}

#[test]
fn an_unsealed_shard_is_refused() {
    let s = three_shards();
    std::fs::remove_file(s.shards.join("shard-1-of-3/shard.json")).unwrap();
    refused(&s.shards, &s.out, "the shard is not sealed");
}

#[test]
fn a_duplicated_shard_is_refused() {
    let s = three_shards();
    let (one, zero) = (s.shards.join("shard-1-of-3"), s.shards.join("shard-0-of-3"));
    std::fs::remove_dir_all(&one).unwrap();
    copy_dir(&zero, &one);
    refused(&s.shards, &s.out, "shard.json says it is shard-0-of-3");
}

#[test]
fn shards_of_two_counts_are_refused() {
    let s = three_shards();
    for k in 0..2 {
        let o = cut_phase(&s.raw, "1.0.0", &format!("{k}/2"), "fit", &s.shards);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    refused(&s.shards, &s.out, "beside shards of");
    // The mesh phase refuses them too, before it computes anything.
    let o = cut_phase(&s.raw, "1.0.0", "0/2", "mesh", &s.shards);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("beside shards of"), "{}", stderr(&o));
    assert!(!s.shards.join("mesh-0-of-2").exists());
}

#[test]
fn the_mesh_phase_waits_for_every_fit_shard() {
    let tmp = tempfile::tempdir().unwrap();
    let raw = fixed_study(tmp.path());
    let shards = tmp.path().join("shards");
    let o = cut_phase(&raw, "1.0.0", "0/2", "fit", &shards);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = cut_phase(&raw, "1.0.0", "0/2", "mesh", &shards);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("shard 1 of 2 is missing"),
        "{}",
        stderr(&o)
    );
    assert!(!shards.join("mesh-0-of-2").exists());
}

#[test]
fn a_missing_mesh_shard_is_refused_saying_what_to_run() {
    let s = three_shards();
    std::fs::remove_dir_all(s.shards.join("mesh-1-of-3")).unwrap();
    refused(&s.shards, &s.out, "--shard 1/3 --phase mesh");
}

fn flip_first_byte(path: &Path) {
    let mut bytes = std::fs::read(path).unwrap();
    bytes[0] ^= 0x01;
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn damaged_memberships_are_refused_by_the_labels_phase_naming_the_file() {
    let s = three_shards();
    std::fs::remove_dir_all(s.shards.join("labels-2-of-3")).unwrap();
    flip_first_byte(&s.shards.join("mesh-2-of-3/memberships.bin"));
    let o = cut_phase(&s.raw, "1.0.0", "2/3", "labels", &s.shards);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("memberships.bin: is damaged"),
        "{}",
        stderr(&o)
    );
    assert!(!s.shards.join("labels-2-of-3").exists());
}

#[test]
fn a_damaged_shard_union_is_refused_naming_the_file() {
    let s = three_shards();
    flip_first_byte(&s.shards.join("mesh-1-of-3/union.bin"));
    refused(&s.shards, &s.out, "union.bin: is damaged");
}

#[test]
fn the_labels_phase_waits_for_every_mesh_shard() {
    let tmp = tempfile::tempdir().unwrap();
    let raw = fixed_study(tmp.path());
    let shards = tmp.path().join("shards");
    for phase in ["fit", "mesh"] {
        for k in 0..2 {
            if (phase, k) == ("mesh", 1) {
                continue;
            }
            let o = cut_phase(&raw, "1.0.0", &format!("{k}/2"), phase, &shards);
            assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        }
    }
    let o = cut_phase(&raw, "1.0.0", "0/2", "labels", &shards);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--shard 1/2 --phase mesh"),
        "{}",
        stderr(&o)
    );
    assert!(!shards.join("labels-0-of-2").exists());
}

#[test]
fn a_missing_labels_shard_is_refused_saying_what_to_run() {
    let s = three_shards();
    std::fs::remove_dir_all(s.shards.join("labels-2-of-3")).unwrap();
    refused(&s.shards, &s.out, "--shard 2/3 --phase labels");
}

#[test]
fn damaged_label_chunks_or_grid_row_groups_are_refused_naming_the_file() {
    for file in ["labels.parquet", "grid.parquet"] {
        let s = three_shards();
        let path = s.shards.join("labels-1-of-3").join(file);
        let mut bytes = std::fs::read(&path).unwrap();
        let middle = bytes.len() / 2;
        bytes[middle] ^= 0x01;
        std::fs::write(&path, bytes).unwrap();
        refused(&s.shards, &s.out, &format!("{file}: is damaged"));
    }
}

/// The grid row groups a labels shard holds are its share, g ≡ K (mod N): a labels shard
/// of one N put in place of another's is refused even when its own checksums hold.
#[test]
fn grid_row_groups_of_another_share_are_refused() {
    let s = three_shards();
    let (one, two) = (
        s.shards.join("labels-1-of-3"),
        s.shards.join("labels-2-of-3"),
    );
    let manifest_path = one.join("labels.json");
    let mut manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&manifest_path).unwrap()).unwrap();
    let theirs: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(two.join("labels.json")).unwrap()).unwrap();
    std::fs::copy(two.join("grid.parquet"), one.join("grid.parquet")).unwrap();
    manifest["grid"] = theirs["grid"].clone();
    std::fs::write(&manifest_path, manifest.to_string()).unwrap();
    refused(
        &s.shards,
        &s.out,
        "does not hold grid.parquet's row groups [1, 4, 7]",
    );
}

/// A labels shard computed before a mesh shard was re-run (over another Θ_union) is
/// refused, not spliced.
#[test]
fn labels_over_another_theta_union_are_refused() {
    let s = three_shards();
    let path = s.shards.join("labels-0-of-3/labels.json");
    let mut manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    manifest["union"]["points"] = serde_json::json!(1);
    std::fs::write(&path, manifest.to_string()).unwrap();
    refused(&s.shards, &s.out, "computed over another Θ_union");
}

#[test]
fn a_mesh_shard_is_never_overwritten() {
    let s = three_shards();
    let before = std::fs::read(s.shards.join("mesh-0-of-3/mesh.json")).unwrap();
    let o = cut_phase(&s.raw, "1.0.0", "0/3", "mesh", &s.shards);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("never overwritten"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(s.shards.join("mesh-0-of-3/mesh.json")).unwrap(),
        before
    );
}

#[test]
fn a_shard_of_another_study_is_refused() {
    let s = three_shards();
    let other_tmp = tempfile::tempdir().unwrap();
    let other = common::synth_study_with(
        other_tmp.path(),
        &["--participants", "3", "--seconds", "3", "--seed", "1"],
    );
    let foreign = other_tmp.path().join("shards");
    cut_shards(&other, "1.0.0", 3, &foreign);
    std::fs::remove_dir_all(s.shards.join("shard-2-of-3")).unwrap();
    copy_dir(
        &foreign.join("shard-2-of-3"),
        &s.shards.join("shard-2-of-3"),
    );
    refused(&s.shards, &s.out, "of another raw study");
}

#[test]
fn shards_cut_for_another_version_are_refused() {
    let s = three_shards();
    let o = merge(&s.shards, "2.0.0", &s.out);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("cut for version 1.0.0, not 2.0.0"),
        "{}",
        stderr(&o)
    );
    assert!(!s.out.join("datagrace-2.0.0").exists());
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}

/// Shards with `--cache` reuse the parts and memberships a first cut kept, and merge into
/// the golden release.
#[test]
fn shards_cut_again_with_a_cache_reuse_it_and_merge_into_the_golden_release() {
    let tmp = tempfile::tempdir().unwrap();
    let raw = fixed_study(tmp.path());
    let cache = tmp.path().join("cache");
    let written = |cache: &Path| -> Vec<std::time::SystemTime> {
        let mut entries: Vec<_> = std::fs::read_dir(cache.join("parts"))
            .unwrap()
            .map(|e| e.unwrap().path().join("entry.json"))
            .collect();
        entries.sort();
        entries
            .iter()
            .map(|e| std::fs::metadata(e).unwrap().modified().unwrap())
            .collect()
    };
    let mut first = None;
    for round in ["first", "second"] {
        let shards = tmp.path().join(format!("shards-{round}"));
        for phase in PHASES {
            for k in 0..3 {
                let o = run(&[
                    "release",
                    raw.to_str().unwrap(),
                    "--version",
                    "1.0.0",
                    "--shard",
                    &format!("{k}/3"),
                    "--phase",
                    phase,
                    "--out",
                    shards.to_str().unwrap(),
                    "--cache",
                    cache.to_str().unwrap(),
                ]);
                assert_eq!(
                    o.status.code(),
                    Some(0),
                    "{round} {phase} {k}: {}",
                    stderr(&o)
                );
            }
        }
        let out = tmp.path().join(format!("merged-{round}"));
        let o = merge(&shards, "1.0.0", &out);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let sums = std::fs::read_to_string(out.join("datagrace-1.0.0/SHA256SUMS")).unwrap();
        assert_eq!(sums, common::golden_sums(), "{round}");
        match &first {
            None => first = Some(written(&cache)),
            Some(before) => assert_eq!(&written(&cache), before, "the second cut rewrote an entry"),
        }
    }
    // 11 parts and 11 memberships, each written once.
    let parts = std::fs::read_dir(cache.join("parts")).unwrap().count();
    let meshes = std::fs::read_dir(cache.join("mesh")).unwrap().count();
    assert_eq!((parts, meshes), (11, 22));
}
