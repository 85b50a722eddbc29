//! `datagrace convert`: any take to a table (Parquet, CSV) or a TRC, round-tripping.

use crate::common;

use common::{corpus, datagrace, stderr, synth_study};
use std::path::Path;

fn convert(take: &Path, out: &Path) -> std::process::Output {
    datagrace(&[
        "convert",
        take.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
}

/// The marker columns of a converted CSV: header names after `frame,time_s` that end in
/// `_mm` and belong to no bone, and their cells row by row.
fn marker_cells(csv: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let keep: Vec<usize> = (2..header.len())
        .filter(|&i| header[i].ends_with("_mm") && !header[i].contains(':'))
        .collect();
    let rows = lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            keep.iter().map(|&i| cells[i].to_string()).collect()
        })
        .collect();
    (keep.iter().map(|&i| header[i].to_string()).collect(), rows)
}

#[test]
fn a_take_through_trc_keeps_every_marker_value_exactly() {
    let tmp = tempfile::tempdir().unwrap();
    let raw = synth_study(&tmp, "1", "2");
    let take = raw.join("takes/P01_C1.csv");
    let (direct, trc, back) = (
        tmp.path().join("direct.csv"),
        tmp.path().join("t.trc"),
        tmp.path().join("back.csv"),
    );
    for (from, to) in [(&take, &direct), (&take, &trc), (&trc, &back)] {
        let o = convert(from, to);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    let (names, rows) = marker_cells(&direct);
    assert_eq!(names.len(), 27 * 3, "{names:?}");
    assert_eq!(marker_cells(&back), (names, rows));
}

/// Every cell of the table a take converts to, as numbers (empty = missing), by column.
fn table(csv: &Path) -> Vec<(String, Vec<Option<f64>>)> {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let mut columns: Vec<(String, Vec<Option<f64>>)> =
        header.into_iter().map(|h| (h, Vec::new())).collect();
    for l in lines {
        for (cell, column) in l.split(',').zip(&mut columns) {
            column.1.push(cell.parse().ok());
        }
    }
    columns
}

/// The corpus Motive take to C3D and MCAP and back: C3D keeps every marker to its float
/// precision and every gap, MCAP keeps markers and bones; the frames and times stay.
#[test]
fn a_take_through_c3d_and_mcap_keeps_its_markers_and_bones() {
    let tmp = tempfile::tempdir().unwrap();
    let take = corpus("motive124_skeleton_full.csv");
    let direct = tmp.path().join("direct.csv");
    assert_eq!(convert(&take, &direct).status.code(), Some(0));
    let original = table(&direct);
    for (format, marker_error, keeps_bones) in [("c3d", 1e-3, false), ("mcap", 1e-9, true)] {
        let (via, back) = (
            tmp.path().join(format!("t.{format}")),
            tmp.path().join(format!("back-{format}.csv")),
        );
        let o = convert(&take, &via);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        assert_eq!(convert(&via, &back).status.code(), Some(0));
        let got: std::collections::BTreeMap<String, Vec<Option<f64>>> =
            table(&back).into_iter().collect();
        let mut compared = 0;
        for (name, want) in &original {
            let is_bone = name.contains(':');
            let Some(values) = got.get(name) else {
                assert!(is_bone && !keeps_bones, "{format}: lost {name}");
                continue;
            };
            // Motive writes times to six decimals; C3D gives them as frame / rate.
            let tolerance = match name.as_str() {
                "frame" => 0.0,
                "time_s" => 5e-7,
                _ => marker_error,
            };
            for (row, (a, b)) in want.iter().zip(values).enumerate() {
                match (a, b) {
                    (Some(a), Some(b)) => assert!(
                        (a - b).abs() <= tolerance,
                        "{format} {name} row {row}: {a} vs {b}"
                    ),
                    (None, None) => {}
                    _ => panic!("{format} {name} row {row}: {a:?} vs {b:?}"),
                }
            }
            compared += 1;
        }
        assert!(compared > 120, "{format}: {compared} columns compared");
    }
}

#[test]
fn the_trc_written_has_opensims_layout_and_the_corpus_trcs_settings_line() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("walk.trc");
    let o = convert(&corpus("c3d/pc_real.c3d"), &out);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let reference = std::fs::read_to_string(corpus("trc_rightarm_240hz_1.trc")).unwrap();
    assert_eq!(lines[0], "PathFileType\t4\t(X/Y/Z)\twalk.trc");
    assert_eq!(lines[1], reference.lines().nth(1).unwrap());
    assert_eq!(lines[2], "50\t50\t89\t36\tmm\t50\t1\t89");
    assert!(
        lines[3].starts_with("Frame#\tTime\tRFT1\t\t\tRFT2\t\t\t"),
        "{}",
        lines[3]
    );
    assert!(lines[4].starts_with("\t\tX1\tY1\tZ1\tX2\t"), "{}", lines[4]);
    assert_eq!(lines[5], "");
    assert!(lines[6].starts_with("1\t0\t"), "{}", lines[6]);
    assert_eq!(lines.len(), 6 + 89);
    let back = tmp.path().join("back.parquet");
    assert_eq!(convert(&out, &back).status.code(), Some(0));
}

#[test]
fn convert_never_overwrites_and_refuses_what_is_not_a_take() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("x.csv");
    std::fs::write(&out, "keep").unwrap();
    let o = convert(&corpus("c3d/pc_int.c3d"), &out);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("never overwrites"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "keep");
    let angles = corpus("solved-angles/ROM_Subject1_impairedR_Active.csv");
    let o = convert(&angles, &tmp.path().join("a.parquet"));
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(!tmp.path().join("a.parquet").exists());
    let o = convert(&corpus("c3d/pc_int.c3d"), &tmp.path().join("x.xlsx"));
    assert_eq!(o.status.code(), Some(2));
}
