//! `datagrace bids`: a release's recordings as BIDS motion, one recording per user with the
//! frames of frames.parquet row for row; never over another directory, never from a
//! damaged release. The BIDS validator's verdict is checked in CI
//! (scripts/interop/bids_check.py).

use crate::common::shared_release;
use arrow_array::cast::AsArray;
use arrow_array::types::Float64Type;
use arrow_array::{Array, RecordBatch};
use exports::bids::write_bids;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::path::Path;

fn frames(release: &Path) -> RecordBatch {
    let file = std::fs::File::open(release.join("frames.parquet")).unwrap();
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .unwrap()
        .build()
        .unwrap();
    let batches: Vec<RecordBatch> = reader.map(Result::unwrap).collect();
    arrow_select::concat::concat_batches(&batches[0].schema(), &batches).unwrap()
}

#[test]
fn every_user_becomes_one_recording_with_its_frames_row_for_row() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, built) = shared_release();
    let out = tmp.path().join("bids");
    let s = write_bids(&built.dir, &out).unwrap();
    assert_eq!((s.subjects, s.recordings), (3, built.users));
    assert_eq!(s.frames, built.frames as u64);

    let description: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("dataset_description.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(description["BIDSVersion"], "1.9.0");
    assert_eq!(description["GeneratedBy"][0]["Name"], "datagrace");
    assert!(description["Name"]
        .as_str()
        .unwrap()
        .ends_with("(synthetic)"));

    let all = frames(&built.dir);
    let users = all.column_by_name("user_id").unwrap().as_string::<i32>();
    let first = users.value(0);
    let rows: Vec<usize> = (0..all.num_rows())
        .filter(|&i| users.value(i) == first)
        .collect();
    let (participant, condition) = first.split_once('-').unwrap();
    let motion = out.join(format!("sub-{participant}/motion"));
    let stem = format!("sub-{participant}_task-rom_tracksys-optitrack_acq-{condition}");
    let tsv = std::fs::read_to_string(motion.join(format!("{stem}_motion.tsv"))).unwrap();
    let lines: Vec<&str> = tsv.lines().collect();
    assert_eq!(lines.len(), rows.len());
    let channels = std::fs::read_to_string(motion.join(format!("{stem}_channels.tsv"))).unwrap();
    assert!(channels.starts_with("name\tcomponent\ttype\ttracked_point\tunits"));
    assert!(
        channels.contains("\nelevation\tx\tJNTANG\tRightShoulder\tdeg\t"),
        "{channels}"
    );
    assert!(
        channels.contains("\nlatency\tn/a\tLATENCY\tn/a\ts\t"),
        "{channels}"
    );
    let elevation = all
        .column_by_name("elevation_deg")
        .unwrap()
        .as_primitive::<Float64Type>();
    let time = all
        .column_by_name("time_s")
        .unwrap()
        .as_primitive::<Float64Type>();
    for (line, &i) in lines.iter().zip(&rows) {
        let cells: Vec<&str> = line.split('\t').collect();
        assert_eq!(cells.len(), 9, "{line}");
        assert_eq!(cells[0].parse::<f64>().unwrap(), time.value(i));
        assert_eq!(
            cells[0],
            time.value(i).to_string(),
            "shortest round-trip text"
        );
        if elevation.is_null(i) {
            assert_eq!(cells[2], "n/a");
        } else {
            assert_eq!(cells[2].parse::<f64>().unwrap(), elevation.value(i));
        }
    }
    let scans =
        std::fs::read_to_string(out.join(format!("sub-{participant}/sub-{participant}_scans.tsv")))
            .unwrap();
    assert!(scans.contains(&format!("motion/{stem}_motion.tsv\t{first}\t{condition}\n")));
    let participants = std::fs::read_to_string(out.join("participants.tsv")).unwrap();
    assert!(
        participants.starts_with("participant_id\tsex\tage_band\theight_cm\thandedness\nsub-P01\t")
    );
}

#[test]
fn bids_never_writes_over_a_directory_that_holds_anything() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, built) = shared_release();
    let out = tmp.path().join("taken");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let e = write_bids(&built.dir, &out).unwrap_err().to_string();
    assert!(e.contains("not empty"), "{e}");
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 1);
    // An empty directory is taken.
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    write_bids(&built.dir, &empty).unwrap();
    assert!(empty.join("dataset_description.json").exists());
}

#[test]
fn bids_refuses_a_damaged_release_and_leaves_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, built) = shared_release();
    let copy = crate::common::damaged_copy(&built.dir, tmp.path(), "frames.parquet", 2);
    let out = tmp.path().join("bids");
    let e = write_bids(&copy, &out).unwrap_err().to_string();
    assert!(e.contains("fails verify"), "{e}");
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(tmp.path()).unwrap().count(),
        1,
        "no staging left"
    );
}
