//! A release is complete, reproducible and tamper-evident: verify passes on a fresh build,
//! and catches a flipped byte in any file, a deleted or an added file, a manifest path
//! that escapes, leaking splits and a croissant.json that disagrees with the manifest; a
//! published version is never overwritten; `--previous` checks the version bump.

use datasets::release::progress::Quiet;
use datasets::release::{
    build_release, Bump, ReleaseOptions, ReleaseSummary, ReleaseWarning, Version,
};
use datasets::DatasetsError;
use release_reader::problem::{Problem, ProblemKind};
use release_reader::verify::verify_release;
use schema::manifest::Manifest;
use std::path::{Path, PathBuf};
use synth::{synthesize, SynthOptions};

/// 2026-12-13T00:00:00Z.
const EPOCH: i64 = 1_797_120_000;

fn release(
    raw: &Path,
    version: &str,
    out: &Path,
    previous: Option<&Path>,
) -> Result<ReleaseSummary, DatasetsError> {
    let options = ReleaseOptions {
        version: version.parse().expect("a test names a semantic version"),
        out,
        previous,
        source_date_epoch: Some(EPOCH),
        strict: false,
        cache: None,
        sign: None,
    };
    build_release(raw, &options, &Quiet)
}

fn build(raw: &Path, version: &str, out: &Path) -> Result<ReleaseSummary, DatasetsError> {
    release(raw, version, out, None)
}

/// 3 participants × 4 conditions, one session excluded: 11 users.
fn tiny_study(dir: &Path) -> PathBuf {
    let options = SynthOptions {
        participants: 3,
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
    let a = build(&raw, "1.0.0", &tmp.path().join("a")).unwrap();
    let b = build(&raw, "1.0.0", &tmp.path().join("b")).unwrap();
    assert_eq!(a.users, 11);
    assert_eq!(a.mesh_points, 40usize.pow(4));
    assert!(a.union_points > 0 && a.union_points < a.mesh_points);
    let report = verify_release(&a.dir).unwrap();
    assert!(report.passed(), "{report}");
    assert_eq!(report.files_checked, 17);
    let (fa, fb) = (files(&a.dir), files(&b.dir));
    assert_eq!(
        fa.len(),
        19,
        "13 tables, datasheet, croissant, CHANGELOG, README (dataset card), manifest.json, SHA256SUMS"
    );
    for ((name, x), (_, y)) in fa.iter().zip(&fb) {
        assert!(x == y, "{name} differs between two builds");
    }
    // No staging directory is left beside the release.
    assert_eq!(std::fs::read_dir(tmp.path().join("a")).unwrap().count(), 1);
    // Labels grow as users × Θ_union, so each must cost a fraction of a byte
    // (delta-encoded grid ids, bit-packed labels): 0.13 in the DataGRACE-sized demo
    // (docs/release.md), 0.23 here, where Θ_union is sparser in the mesh and so the
    // gaps between grid ids wider; 2.8 before delta encoding.
    let (labels, bytes) = fa.iter().find(|(n, _)| n == "labels.parquet").unwrap();
    let per_label = bytes.len() as f64 / (a.users * a.union_points) as f64;
    assert!(
        per_label <= 0.25,
        "{labels}: {per_label:.3} bytes per label"
    );
}

#[test]
fn verify_catches_every_kind_of_damage() {
    let tmp = tempfile::tempdir().unwrap();
    let raw = tiny_study(tmp.path());
    let built = build(&raw, "0.1.0", &tmp.path().join("out")).unwrap();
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
    let missing = Problem::new(
        "labels.parquet",
        ProblemKind::Missing,
        "listed in the manifest but missing",
    );
    assert!(report.problems.contains(&missing), "{report}");

    let dir = copy("added");
    std::fs::write(dir.join("notes.txt"), "extra").unwrap();
    let report = verify_release(&dir).unwrap();
    let unlisted = Problem::new(
        "notes.txt",
        ProblemKind::Unlisted,
        "not listed in the manifest",
    );
    assert!(report.problems.contains(&unlisted), "{report}");

    let dir = copy("escaping");
    let manifest = std::fs::read_to_string(dir.join("manifest.json")).unwrap();
    std::fs::write(
        dir.join("manifest.json"),
        manifest.replace("\"grid.parquet\"", "\"../grid.parquet\""),
    )
    .unwrap();
    let report = verify_release(&dir).unwrap();
    let escaping = Problem::new(
        "manifest.json",
        ProblemKind::Manifest,
        "path `../grid.parquet` escapes the release directory",
    );
    assert!(report.problems.contains(&escaping), "{report}");
}

#[test]
fn a_published_version_is_never_overwritten() {
    let tmp = tempfile::tempdir().unwrap();
    let raw = tiny_study(tmp.path());
    let out = tmp.path().join("out");
    let first = build(&raw, "2.0.0", &out).unwrap();
    let before = files(&first.dir);
    let err = build(&raw, "2.0.0", &out).unwrap_err().to_string();
    assert!(err.contains("never overwritten"), "{err}");
    assert_eq!(files(&first.dir), before);
    let short = "2.0".parse::<Version>().unwrap_err().to_string();
    assert_eq!(short, "`2.0` is not a semantic version X.Y.Z");
}

/// Rewrites `file` in a release and re-seals the manifest and SHA256SUMS around it, as a
/// careless tool would: the hashes agree, so only the content proofs can object.
fn reseal(dir: &Path, file: &str, bytes: &[u8]) {
    use sha2::{Digest, Sha256};
    let hex = |b: &[u8]| -> String {
        Sha256::digest(b)
            .iter()
            .map(|x| format!("{x:02x}"))
            .collect()
    };
    std::fs::write(dir.join(file), bytes).unwrap();
    let text = std::fs::read_to_string(dir.join("manifest.json")).unwrap();
    let mut manifest: Manifest = serde_json::from_str(&text).unwrap();
    let entry = manifest.files.iter_mut().find(|f| f.path == file).unwrap();
    entry.sha256 = hex(bytes);
    entry.bytes = bytes.len() as u64;
    let text = serde_json::to_string_pretty(&manifest).unwrap() + "\n";
    std::fs::write(dir.join("manifest.json"), &text).unwrap();
    std::fs::write(
        dir.join("SHA256SUMS"),
        manifest.sha256sums(&hex(text.as_bytes())),
    )
    .unwrap();
}

#[test]
fn verify_proves_the_splits_free_of_leakage_and_croissant_consistent() {
    use arrow_array::{RecordBatch, UInt32Array};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    use parquet::arrow::ArrowWriter;
    use std::sync::Arc;

    let tmp = tempfile::tempdir().unwrap();
    let raw = tiny_study(tmp.path());
    let built = build(&raw, "1.0.0", &tmp.path().join("out")).unwrap();
    let dir = &built.dir;

    // The first leave-one-user-out fold's test user moved into the second fold: that fold
    // now tests two users, and the first fold is gone.
    let file = std::fs::File::open(dir.join("splits.parquet")).unwrap();
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .unwrap()
        .build()
        .unwrap();
    let batch = reader.map(Result::unwrap).next().unwrap();
    let folds = batch.column_by_name("fold").unwrap();
    let folds = folds.as_any().downcast_ref::<UInt32Array>().unwrap();
    let moved: UInt32Array = folds
        .iter()
        .enumerate()
        .map(|(k, f)| if k == 0 { Some(1) } else { f })
        .collect();
    let index = batch.schema().index_of("fold").unwrap();
    let mut columns = batch.columns().to_vec();
    columns[index] = Arc::new(moved);
    let leaked = RecordBatch::try_new(batch.schema(), columns).unwrap();
    let mut bytes = Vec::new();
    let mut writer = ArrowWriter::try_new(&mut bytes, leaked.schema(), None).unwrap();
    writer.write(&leaked).unwrap();
    writer.close().unwrap();
    reseal(dir, "splits.parquet", &bytes);
    let report = verify_release(dir).unwrap();
    assert!(
        report.problems.iter().any(|p| p.file == "splits.parquet"
            && p.kind == ProblemKind::Leakage
            && p.message == "leave-one-user-out fold 1: tests 2 users, expected one"),
        "{report}"
    );
    assert!(
        report
            .problems
            .iter()
            .any(|p| p.message == "leave-one-user-out: 10 folds, expected 11"),
        "{report}"
    );

    let croissant = std::fs::read_to_string(dir.join("croissant.json")).unwrap();
    let grid_sha = {
        let text = std::fs::read_to_string(dir.join("manifest.json")).unwrap();
        let manifest: Manifest = serde_json::from_str(&text).unwrap();
        manifest
            .files
            .iter()
            .find(|f| f.path == "grid.parquet")
            .unwrap()
            .sha256
            .clone()
    };
    let forged = croissant.replace(&grid_sha, &"0".repeat(64));
    reseal(dir, "croissant.json", forged.as_bytes());
    let report = verify_release(dir).unwrap();
    assert!(
        report.problems.contains(&Problem::new(
            "croissant.json",
            ProblemKind::Croissant,
            "sha256 of `grid.parquet` differs from the manifest's"
        )),
        "{report}"
    );
}

#[test]
fn the_documents_are_filled_from_the_study_and_its_numbers() {
    let tmp = tempfile::tempdir().unwrap();
    let raw = tiny_study(tmp.path());
    let built = build(&raw, "1.0.0", &tmp.path().join("out")).unwrap();
    let read = |f: &str| std::fs::read_to_string(built.dir.join(f)).unwrap();
    let sheet = read("datasheet.md");
    for section in [
        "## Motivation",
        "## Composition",
        "## Collection process",
        "## Preprocessing, cleaning and labelling",
        "## Uses",
        "## Distribution",
        "## Maintenance",
    ] {
        assert!(sheet.contains(section), "datasheet lacks {section}");
    }
    assert!(sheet.contains("Released 2026-12-13."));
    assert!(sheet.contains("- 3 participants × 4 conditions; 11 users"));
    assert!(sheet.contains("- leave-one-user-out: 11 folds"));
    let kappa = built.kappa.unwrap();
    assert!(
        sheet.contains(&format!("- all items: κ {kappa:.3}")),
        "{sheet}"
    );

    let croissant: serde_json::Value = serde_json::from_str(&read("croissant.json")).unwrap();
    assert_eq!(
        croissant["conformsTo"][0],
        "http://mlcommons.org/croissant/1.0"
    );
    assert_eq!(croissant["datePublished"], "2026-12-13");
    assert_eq!(croissant["recordSet"].as_array().unwrap().len(), 13);
    let overall = &croissant["datagrace:interRaterAgreement"][0];
    assert_eq!(overall["scope"], "overall");
    assert_eq!(overall["kappa"].as_f64(), Some(kappa));
    let frames = croissant["recordSet"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["@id"] == "frames")
        .unwrap();
    let elevation = frames["field"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["name"] == "elevation_deg")
        .unwrap();
    assert_eq!(elevation["unitText"], "deg");
    assert_eq!(elevation["dataType"], "sc:Float");
    assert_eq!(
        read("CHANGELOG.md"),
        "# Changelog\n\n## 1.0.0 — 2026-12-13\n\nFirst release.\n"
    );
}

#[test]
fn a_synthetic_study_says_so_first_and_states_what_a_datasheet_asks() {
    let tmp = tempfile::tempdir().unwrap();
    let raw = tiny_study(tmp.path());
    let built = build(&raw, "1.0.0", &tmp.path().join("out")).unwrap();
    assert_eq!(built.warnings, Vec::<ReleaseWarning>::new());
    let read = |f: &str| std::fs::read_to_string(built.dir.join(f)).unwrap();
    let sheet = read("datasheet.md");
    assert!(
        sheet
            .lines()
            .nth(2)
            .unwrap()
            .starts_with("**Synthetic data**: made by datagrace synth 0.1.0, seed 5, not recorded"),
        "{sheet}"
    );
    // synth answers every recommended question; only the optional funding and URL are open.
    let open: Vec<&str> = sheet.lines().filter(|l| l.contains("not stated")).collect();
    assert_eq!(
        open,
        [
            "- Funding: not stated (study.toml `dataset.funding`).",
            "- Published at: not stated (study.toml `dataset.url`)."
        ]
    );
    assert!(sheet.contains("- Licence: CC0-1.0."));
    assert!(sheet.contains("age bands as the data has them"));
    let croissant: serde_json::Value = serde_json::from_str(&read("croissant.json")).unwrap();
    assert!(croissant["description"]
        .as_str()
        .unwrap()
        .starts_with("Synthetic data"));
    assert_eq!(
        croissant["license"],
        "https://spdx.org/licenses/CC0-1.0.html"
    );
    assert_eq!(croissant["creator"][0]["name"], "datagrace synth 0.1.0");
    assert!(croissant["rai:dataBiases"]
        .as_str()
        .unwrap()
        .contains("generator"));
    assert!(read("README.md").contains("**Synthetic data**"));
    let manifest: serde_json::Value = serde_json::from_str(&read("manifest.json")).unwrap();
    assert_eq!(manifest["synthetic"], true);
}

#[test]
fn a_study_that_states_nothing_is_warned_about_and_refused_with_strict() {
    let tmp = tempfile::tempdir().unwrap();
    let raw = tiny_study(tmp.path());
    // The DataGRACE recipe's own statement: the paper gives no licence, ethics approval…
    std::fs::write(
        raw.join("study.toml"),
        ingest::recipes::DATAGRACE_STUDY_TOML,
    )
    .unwrap();
    let built = build(&raw, "1.0.0", &tmp.path().join("out")).unwrap();
    let missing: Vec<&str> = built
        .warnings
        .iter()
        .filter_map(|w| match w {
            ReleaseWarning::UnstatedField(key) => Some(*key),
            _ => None,
        })
        .collect();
    assert_eq!(
        missing,
        [
            "dataset.license",
            "dataset.collected",
            "dataset.ethics",
            "dataset.consent",
            "dataset.biases",
            "dataset.maintenance",
            "dataset.contact"
        ]
    );
    let sheet = std::fs::read_to_string(built.dir.join("datasheet.md")).unwrap();
    assert!(sheet.contains("- Ethics approval: not stated (study.toml `dataset.ethics`)."));
    assert!(sheet.contains("- Created by: Ziang Liu, Yuanchen Ju"));
    assert!(!sheet.contains("Synthetic"));
    let croissant = std::fs::read_to_string(built.dir.join("croissant.json")).unwrap();
    assert!(!croissant.contains("\"license\""));

    let strict = ReleaseOptions {
        version: "1.0.1".parse().unwrap(),
        out: &tmp.path().join("out"),
        previous: None,
        source_date_epoch: Some(EPOCH),
        strict: true,
        cache: None,
        sign: None,
    };
    let e = build_release(&raw, &strict, &Quiet)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("--strict: study.toml gives no `dataset.license`"),
        "{e}"
    );
    assert!(!tmp.path().join("out/datagrace-1.0.1").exists());
}

/// Marks a session excluded, or restores the original sessions.csv.
fn exclude_p01_c1(raw: &Path, original: &str, exclude: bool) {
    let text: String = original
        .lines()
        .map(|l| match l.strip_prefix("P01,C1,") {
            Some(rest) if exclude => {
                let fields: Vec<&str> = rest.split(',').collect();
                format!(
                    "P01,C1,{},{},excluded,withdrew consent for this take\n",
                    fields[0], fields[1]
                )
            }
            _ => format!("{l}\n"),
        })
        .collect();
    std::fs::write(raw.join("sessions.csv"), text).unwrap();
}

#[test]
fn previous_checks_the_version_bump_and_continues_the_changelog() {
    let tmp = tempfile::tempdir().unwrap();
    let raw = tiny_study(tmp.path());
    let out = tmp.path().join("out");
    let sessions = std::fs::read_to_string(raw.join("sessions.csv")).unwrap();
    exclude_p01_c1(&raw, &sessions, true);
    let first = build(&raw, "1.0.0", &out).unwrap();
    assert_eq!(first.users, 10);
    let same = release(&raw, "1.0.1", &out, Some(&first.dir)).unwrap_err();
    assert!(
        same.to_string().contains("nothing changed since 1.0.0"),
        "{same}"
    );

    // A user added is a minor bump; the wrong bump is refused and writes nothing.
    exclude_p01_c1(&raw, &sessions, false);
    let wrong = release(&raw, "1.0.1", &out, Some(&first.dir)).unwrap_err();
    assert!(
        wrong.to_string().contains("the version must be 1.1.0"),
        "{wrong}"
    );
    assert!(!out.join("datagrace-1.0.1").exists());
    let added = release(&raw, "1.1.0", &out, Some(&first.dir)).unwrap();
    assert_eq!(added.bump, Some(Bump::Minor));

    // A correction of the sources alone is a patch.
    let study = raw.join("study.toml");
    let text = std::fs::read_to_string(&study).unwrap();
    std::fs::write(&study, text + "\n# corrected: a comment only\n").unwrap();
    let patch = release(&raw, "1.1.1", &out, Some(&added.dir)).unwrap();
    assert_eq!(patch.bump, Some(Bump::Patch));
    assert!(verify_release(&patch.dir).unwrap().passed());
    let log = std::fs::read_to_string(patch.dir.join("CHANGELOG.md")).unwrap();
    let headings: Vec<&str> = log.lines().filter(|l| l.starts_with("## ")).collect();
    assert_eq!(
        headings,
        [
            "## 1.1.1 — 2026-12-13",
            "## 1.1.0 — 2026-12-13",
            "## 1.0.0 — 2026-12-13"
        ]
    );
    assert!(
        log.contains("Since 1.0.0 (minor: data added):\n- users added: P01-C1\n"),
        "{log}"
    );

    // Removing a user breaks readers of the old release: a major bump.
    exclude_p01_c1(&raw, &sessions, true);
    let minor = release(&raw, "1.2.0", &out, Some(&patch.dir)).unwrap_err();
    assert!(minor.to_string().contains("must be 2.0.0"), "{minor}");
    assert_eq!(
        release(&raw, "2.0.0", &out, Some(&patch.dir)).unwrap().bump,
        Some(Bump::Major)
    );
}
