//! Bad input to the take readers: every case is a clear error naming the file, the place
//! and the rule broken — never a panic, never a silently wrong take.

use std::path::PathBuf;
use takes::{read_recording, Recording};

const GOOD: &str = "Format Version,1.24,Take Name,t,Take Notes,,Capture Frame Rate,120.000000,Export Frame Rate,120.000000,\
Capture Start Time,2024-04-17 01.15.47.407 PM,Capture Start Frame,1,Total Frames in Take,3,Total Exported Frames,3,\
Rotation Type,Quaternion,Length Units,Millimeters,Coordinate Space,Global\r\n\
\r\n\
,Type,Bone,Bone,Bone,Bone,Bone,Bone,Bone,Marker,Marker,Marker\r\n\
,Name,S:RUArm,S:RUArm,S:RUArm,S:RUArm,S:RUArm,S:RUArm,S:RUArm,S:RELB,S:RELB,S:RELB\r\n\
,ID,\"E1\",\"E1\",\"E1\",\"E1\",\"E1\",\"E1\",\"E1\",\"C9\",\"C9\",\"C9\"\r\n\
,,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,Position,Position,Position\r\n\
Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,X,Y,Z\r\n\
0,0.000000,0.000000,0.000000,0.000000,1.000000,-160.0,1400.0,10.0,-500.0,1400.0,0.0\r\n\
1,0.008333,0.000000,0.000000,0.000000,1.000000,-160.0,1400.0,10.0,,,\r\n\
2,0.016667,0.000000,0.000000,0.000000,1.000000,-160.0,1400.0,10.0,-500.0,1400.0,0.1\r\n";

const GOOD_TRC: &str = "PathFileType\t4\t(X/Y/Z)\tt.trc\n\
DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n\
240\t240\t2\t2\tmm\t240\t0\t2\n\
Frame#\tTime\tC7\tRELB\n\
\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\
\n\
0\t0\t1.0\t2.0\t3.0\t4.0\t5.0\t6.0\n\
1\t0.004167\t1.1\t2.1\t3.1\t\t\t\n";

fn write(name: &str, text: &[u8]) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

/// Reads `text` as `name`; returns the error message, failing the test if it reads.
fn refused(name: &str, text: &str) -> String {
    let (_dir, path) = write(name, text.as_bytes());
    match read_recording(&path) {
        Ok(r) => panic!("{name} should be refused, read as {r:?}"),
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.starts_with(&path.display().to_string()),
                "names the file: {msg}"
            );
            msg
        }
    }
}

#[test]
fn the_good_samples_read() {
    for (name, text) in [("good.csv", GOOD), ("good.trc", GOOD_TRC)] {
        let (_dir, path) = write(name, text.as_bytes());
        let Recording::Take(take) = read_recording(&path).unwrap() else {
            panic!()
        };
        assert!(take.frame_count() >= 2);
        assert!(
            take.markers[take.markers.len() - 1].position[1][0].is_nan(),
            "empty cells are missing values"
        );
    }
}

#[test]
fn motive_csv_defects_are_refused_with_their_place() {
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "truncated file",
            GOOD[..GOOD.len() - 30].to_string(),
            "row 10: the row has 8 cells but the header has 12",
        ),
        (
            "header only",
            GOOD[..GOOD.find("0,0.000000").unwrap()].to_string(),
            "no frame rows",
        ),
        (
            "no axis row",
            GOOD[..GOOD.find("Frame,Time").unwrap()].to_string(),
            "row 6: the file ends inside the header, before the `Frame,Time` axis row",
        ),
        (
            "wrong axis row",
            GOOD.replace(
                "Frame,Time (Seconds),X,Y,Z,W",
                "Frame,Time (Seconds),X,Y,Q,W",
            ),
            "not a quaternion X,Y,Z,W",
        ),
        (
            "text in a number",
            GOOD.replace("1,0.008333,0.000000", "1,0.008333,zero"),
            "row 9, column `#3 Bone S:RUArm Rotation X`: `zero` is not a number",
        ),
        (
            "NaN",
            GOOD.replace("-500.0,1400.0,0.1", "NaN,1400.0,0.1"),
            "row 10, column `#10 Marker S:RELB Position X`: `NaN` is not a finite number",
        ),
        (
            "infinity",
            GOOD.replace("-160.0,1400.0,10.0,-500.0", "-160.0,inf,10.0,-500.0"),
            "`inf` is not a finite number",
        ),
        (
            "400-digit number",
            GOOD.replace(
                "-500.0,1400.0,0.0",
                &format!("-500.0,{},0.0", "9".repeat(400)),
            ),
            "(400 characters)` is not a finite number",
        ),
        (
            "duplicated columns",
            GOOD.replace("S:RELB,S:RELB,S:RELB", "S:RUArm,S:RUArm,S:RUArm")
                .replace(",Marker,Marker,Marker", ",Bone,Bone,Bone"),
            "Bone `S:RUArm` Position appears twice",
        ),
        (
            "unknown unit",
            GOOD.replace("Length Units,Millimeters", "Length Units,Inches"),
            "Length Units `Inches` is not one of",
        ),
        (
            "Euler rotations",
            GOOD.replace("Rotation Type,Quaternion", "Rotation Type,XYZ"),
            "re-export from Motive with Rotation Type Quaternion",
        ),
        (
            "local space",
            GOOD.replace("Coordinate Space,Global", "Coordinate Space,Local"),
            "re-export in Global space",
        ),
        (
            "half a position",
            GOOD.replace("-500.0,1400.0,0.1", "-500.0,,0.1"),
            "2 of the 3 cells of this value are filled",
        ),
        (
            "a frame that is not a number",
            GOOD.replace("\r\n2,0.016667", "\r\nX,0.016667"),
            "`X` is not a frame number",
        ),
        (
            "cells beyond the header",
            GOOD.replace("1400.0,0.1\r\n", "1400.0,0.1,7\r\n"),
            "beyond the 12 columns of the header",
        ),
        (
            "unsupported version",
            GOOD.replace("Format Version,1.24", "Format Version,2.0"),
            "Format Version `2.0` is not supported",
        ),
        (
            "an unknown header row",
            GOOD.replace(",ID,", ",Extra,\r\n,ID,"),
            "row 5, column `#2`: expected the `ID` header row here, found `Extra`",
        ),
    ];
    for (what, text, expected) in cases {
        let msg = refused("take.csv", &text);
        assert!(msg.contains(expected), "{what}: {msg}");
    }
}

#[test]
fn empty_and_binary_files_are_refused() {
    assert!(refused("empty.csv", "").contains("the file is empty"));
    let (_dir, path) = write("bin.csv", b"Format Version,1.24,\xff\xfe\x00\r\n");
    let msg = read_recording(&path).unwrap_err().to_string();
    assert!(msg.contains("not UTF-8"), "{msg}");
}

#[test]
fn trc_defects_are_refused_with_their_place() {
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "truncated row",
            GOOD_TRC.replace("\t\t\t\n", "\n"),
            "line 8: the row has 5 cells, 8 expected",
        ),
        (
            "header only",
            GOOD_TRC[..GOOD_TRC.find("\n0\t").unwrap() + 1].to_string(),
            "the file ends before its data",
        ),
        (
            "wrong axis row",
            GOOD_TRC.replace("X2\tY2\tZ2", "X2\tY2\tW2"),
            "line 5: the axis row must read X1 Y1 Z1",
        ),
        (
            "text in a number",
            GOOD_TRC.replace("1.1\t2.1", "one\t2.1"),
            "row 8, column `C7 X`: `one` is not a number",
        ),
        (
            "NaN",
            GOOD_TRC.replace("4.0\t5.0", "nan\t5.0"),
            "`nan` is not a finite number",
        ),
        (
            "duplicated marker",
            GOOD_TRC.replace("C7\tRELB", "C7\tC7"),
            "marker `C7` appears twice",
        ),
        (
            "unknown units",
            GOOD_TRC.replace("\tmm\t", "\tinch\t"),
            "Units `inch` is not one of mm, cm, m",
        ),
        (
            "bad rate",
            GOOD_TRC.replace("240\t240\t2", "fast\t240\t2"),
            "DataRate must be a positive number",
        ),
        (
            "400-digit number",
            GOOD_TRC.replace("1.0\t2.0", &format!("{}\t2.0", "1".repeat(400))),
            "is not a finite number",
        ),
    ];
    for (what, text, expected) in cases {
        let msg = refused("take.trc", &text);
        assert!(msg.contains(expected), "{what}: {msg}");
    }
}

#[test]
fn millimetres_declared_as_meters_fail_unit_sanity() {
    let study = ingest::study::Study::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../ingest/recipes/datagrace/study.toml"
    )))
    .unwrap();
    let text = GOOD
        .replace("Length Units,Millimeters", "Length Units,Meters")
        .replace(",Bone,Bone,Bone,Bone,Bone,Bone,Bone,Marker", ",Bone,Bone,Bone,Bone,Bone,Bone,Bone,Bone,Bone,Bone,Bone,Bone,Bone,Bone,Marker")
        .replace(",S:RUArm,S:RUArm,S:RUArm,S:RUArm,S:RUArm,S:RUArm,S:RUArm,", ",S:RUArm,S:RUArm,S:RUArm,S:RUArm,S:RUArm,S:RUArm,S:RUArm,S:RFArm,S:RFArm,S:RFArm,S:RFArm,S:RFArm,S:RFArm,S:RFArm,")
        .replace(",\"E1\",\"E1\",\"E1\",\"E1\",\"E1\",\"E1\",\"E1\",", ",\"E1\",\"E1\",\"E1\",\"E1\",\"E1\",\"E1\",\"E1\",\"E1\",\"E1\",\"E1\",\"E1\",\"E1\",\"E1\",\"E1\",")
        .replace(",,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,", ",,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,")
        .replace("Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,", "Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,X,Y,Z,W,X,Y,Z,")
        .replace("1.000000,-160.0,1400.0,10.0,", "1.000000,-160.0,1400.0,10.0,0,0,0,1,-480.0,1400.0,10.0,");
    let (_dir, path) = write("meters.csv", text.as_bytes());
    let Recording::Take(take) = read_recording(&path).unwrap() else {
        panic!()
    };
    let qc = ingest::qc::check_take(&take, &study);
    let unit = qc
        .findings
        .iter()
        .find(|f| f.check == ingest::qc::QcCheck::UnitSanity)
        .expect("unit sanity finding");
    assert_eq!(unit.severity, schema::Severity::Error);
    assert!(
        unit.message.contains("measures 320.0000 Meters"),
        "{}",
        unit.message
    );
}

#[test]
fn a_motive_125_parent_row_is_read_and_kept_per_bone() {
    let text = GOOD
        .replace("Format Version,1.24", "Format Version,1.25")
        .replace(
            ",,Rotation,Rotation",
            ",Parent,S:RShoulder,S:RShoulder,S:RShoulder,S:RShoulder,S:RShoulder,S:RShoulder,S:RShoulder,,,\r\n,,Rotation,Rotation",
        );
    let (_dir, path) = write("take125.csv", text.as_bytes());
    let Recording::Take(take) = read_recording(&path).unwrap() else {
        panic!()
    };
    assert_eq!(take.bones[0].parent.as_deref(), Some("S:RShoulder"));
    assert_eq!(take.frame_count(), 3);
}

/// A take among ingest's test fixtures.
fn fixture_take(name: &str) -> takes::Take {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name);
    match read_recording(&path).unwrap() {
        Recording::Take(take) => *take,
        other => panic!("{name} read as {other:?}"),
    }
}

#[test]
fn qtm_exports_with_and_without_time_data_read_alike() {
    // The same four frames: one written by a newer QTM (FILE_VERSION, an EVENT, time data,
    // TRAJECTORY_TYPES, empty null data, CRLF), one by an older one (no time data, 0 as
    // null data, a trailing tab, LF).
    let timed = fixture_take("qtm_3d_timed.tsv");
    let untimed = fixture_take("qtm_3d_untimed.tsv");
    assert_eq!(timed.format, takes::TakeFormat::QtmTsv);
    for take in [&timed, &untimed] {
        assert_eq!((take.rate_hz, take.declared_frames), (100.0, Some(4)));
        assert_eq!(take.frames, [1, 2, 3, 4]);
        assert_eq!(take.times, [0.0, 0.01, 0.02, 0.03]);
        let labels: Vec<&str> = take.markers.iter().map(|m| m.label.as_str()).collect();
        assert_eq!(labels, ["RSHO", "RELB", "RWRA"]);
        assert_eq!(take.markers[0].position[1], [101.75, 1402.5, -30.25]);
        assert!(take.markers[1].position[0][0].is_nan());
        assert!(take.markers[0].position[2][0].is_nan());
        assert_eq!(take.markers[2].position[3], [301.5, 1101.25, 20.75]);
    }
    assert_eq!(
        timed.start_time.as_deref(),
        Some("2023-05-09, 14:02:11.250")
    );
}

#[test]
fn the_older_nexus_ascii_export_reads_as_todays_csv() {
    // The same three frames: TRAJECTORIES, names from the second column, `Field #`, no
    // units row; and today's Trajectories, Frame, Sub Frame, a units row, a Model Outputs
    // section after.
    let (ascii, current) = (
        fixture_take("tiny_vicon_ascii.csv"),
        fixture_take("tiny_vicon.csv"),
    );
    assert_eq!(ascii.format, takes::TakeFormat::ViconCsv);
    assert_eq!(
        (ascii.rate_hz, &ascii.frames, &ascii.times),
        (current.rate_hz, &current.frames, &current.times)
    );
    assert_eq!(ascii.declared_unit, takes::LengthUnit::Millimeters);
    assert_eq!(
        format!("{:?}", ascii.markers),
        format!("{:?}", current.markers)
    );
    assert!(ascii.markers[1].position[1][0].is_nan());
}
