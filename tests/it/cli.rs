//! The `datagrace` binary: exit codes and messages as a user sees them.

use crate::common;

use common::{corpus_arg, datagrace, stderr, stdout, synth_study};
use std::path::Path;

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
fn impossible_synth_settings_are_usage_errors_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("raw");
    let o = datagrace(&["synth", out.to_str().unwrap(), "--seconds=-3"]);
    assert_eq!(o.status.code(), Some(2));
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
        datagrace(&["synth", "x", "--participants", "100000"])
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

#[test]
fn inspect_reports_a_real_take_as_text_and_json() {
    let o = datagrace(&["inspect", &corpus_arg("trc_rightarm_240hz_1.trc")]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("rate          240 Hz") && stdout(&o).contains("frames        830"),
        "{}",
        stdout(&o)
    );
    let o = datagrace(&[
        "inspect",
        &corpus_arg("motive124_skeleton_full.csv"),
        "--json",
    ]);
    let json: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(json["frames"], 633);
    assert_eq!(json["skeletons"][0]["name"], "Skeleton 001");
    assert_eq!(json["declared_unit"], "Millimeters");
}

#[test]
fn angles_writes_a_csv_for_a_skeleton_take() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("angles.csv");
    let o = datagrace(&[
        "angles",
        &corpus_arg("motive124_skeleton_full.csv"),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "frame,time_s,plane_of_elevation_deg,elevation_deg,axial_rotation_deg,elbow_flexion_deg,missing,gimbal_lock,implausible,usable"
    );
    assert_eq!(lines.count(), 633);
    // The written table reads back as a solved-angle table.
    let o = datagrace(&["inspect", out.to_str().unwrap()]);
    assert!(
        stdout(&o).contains("solved-angle table (isb)"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn angles_of_a_take_without_a_skeleton_fail_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    for take in ["motive121_rigidbody.csv", "motive123_unlabeled_360hz.csv"] {
        let out = tmp.path().join("angles.csv");
        let o = datagrace(&["angles", &corpus_arg(take), "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1));
        assert!(stderr(&o).contains("no skeleton bones"), "{}", stderr(&o));
        assert!(!out.exists());
    }
    assert_eq!(
        std::fs::read_dir(tmp.path()).unwrap().count(),
        0,
        "no temporary file left"
    );
}

#[test]
fn validate_passes_a_synthetic_study_and_fails_a_damaged_one() {
    let tmp = tempfile::tempdir().unwrap();
    let raw = synth_study(&tmp, "2", "3");
    let raw_s = raw.to_str().unwrap();
    let o = datagrace(&["validate", raw_s]);
    assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
    assert!(stdout(&o).contains("passed: 0 errors"), "{}", stdout(&o));
    let o = datagrace(&["validate", raw_s, "--json"]);
    let json: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(json["takes"].as_array().unwrap().len(), 7);
    assert_eq!(json["errors"], 0);

    // Damage: a take goes missing and another gets text in a number.
    let sessions = std::fs::read_to_string(raw.join("sessions.csv")).unwrap();
    let takes: Vec<&str> = sessions
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(3).unwrap())
        .filter(|t| !t.is_empty())
        .collect();
    std::fs::remove_file(raw.join(takes[0])).unwrap();
    let second = raw.join(takes[1]);
    let text = std::fs::read_to_string(&second)
        .unwrap()
        .replacen("\r\n3,", "\r\n3,oops", 1);
    std::fs::write(&second, text).unwrap();
    let o = datagrace(&["validate", raw_s]);
    assert_eq!(o.status.code(), Some(1));
    let out = stdout(&o);
    assert!(
        out.contains(&format!(
            "column `take_file`: take `{}` does not exist",
            takes[0]
        )),
        "{out}"
    );
    assert!(
        out.contains("row 11, column `#2 Time`: `oops0.025000` is not a number"),
        "{out}"
    );

    // The HTML report is written for a failing study too: that is when it is needed.
    let report = tmp.path().join("raw.html");
    let report_s = report.to_str().unwrap();
    let o = datagrace(&["validate", raw_s, "--report", report_s]);
    assert_eq!(o.status.code(), Some(1));
    let html = std::fs::read_to_string(&report).unwrap();
    assert!(html.contains("fails validation") && html.contains("is not a number"));
    // An existing report is kept unless --force says otherwise.
    std::fs::write(&report, "kept").unwrap();
    let o = datagrace(&["validate", raw_s, "--report", report_s]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("exists; give another --out, or --force"));
    assert_eq!(std::fs::read_to_string(&report).unwrap(), "kept");
    let o = datagrace(&["validate", raw_s, "--report", report_s, "--force"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(std::fs::read_to_string(&report)
        .unwrap()
        .starts_with("<!DOCTYPE html>"));
}

#[test]
fn kappa_reports_agreement_per_instrument_and_participant() {
    let tmp = tempfile::tempdir().unwrap();
    let raw = synth_study(&tmp, "4", "2");
    let raw_s = raw.to_str().unwrap();
    let o = datagrace(&["kappa", raw_s]);
    assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
    let text = stdout(&o);
    for row in [
        "instrument   arat",
        "instrument   fma_ue",
        "participant  P01",
        "participant  P04",
    ] {
        assert!(text.contains(row), "{row}: {text}");
    }
    let o = datagrace(&["kappa", raw_s, "--json"]);
    let json: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let scopes: Vec<&str> = json["agreement"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["scope"].as_str().unwrap())
        .collect();
    assert_eq!(scopes.iter().filter(|s| **s == "instrument").count(), 2);
    assert_eq!(scopes.iter().filter(|s| **s == "participant").count(), 4);
    assert_eq!(scopes.iter().filter(|s| **s == "item").count(), 46);
    let overall = &json["agreement"][0];
    assert_eq!(overall["scope"], "overall");
    assert!(overall["kappa"].as_f64().unwrap() > 0.8);

    // A score off the scale in the video sheet: exit 1, and the place is named.
    let sheet = raw.join("scores/video.csv");
    let text = std::fs::read_to_string(&sheet).unwrap();
    let line = text.lines().position(|l| l.contains(",arat_01,")).unwrap();
    let broken: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == line {
                format!("{},7", l.rsplit_once(',').unwrap().0)
            } else {
                l.to_string()
            }
        })
        .collect();
    std::fs::write(&sheet, broken.join("\n") + "\n").unwrap();
    let o = datagrace(&["kappa", raw_s]);
    assert_eq!(o.status.code(), Some(1));
    let expected = format!(
        "video.csv: row {}, column `score`: `7` is not on the scale [0, 1, 2, 3] of item `arat_01`",
        line + 1
    );
    assert!(stdout(&o).contains(&expected), "{}", stdout(&o));
}

#[test]
fn from_fit_and_grid_write_a_model_and_a_parquet_grid() {
    let tmp = tempfile::tempdir().unwrap();
    let model = tmp.path().join("model.json");
    let angles = corpus_arg("solved-angles/ROM_Subject1_impairedR_Active.csv");
    let o = datagrace(&["from", "fit", &angles, "--out", model.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    assert_eq!(json["n_train"], 17841);
    assert_eq!(json["convention"], "keyvanian");
    assert_eq!(
        json["dual_coef"].as_array().unwrap().len(),
        json["support_vectors"].as_array().unwrap().len()
    );
    let sum: f64 = json["dual_coef"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .sum();
    assert!((sum - 0.01 * 17841.0).abs() < 1e-6, "Σα = νn: {sum}");

    let grid = tmp.path().join("grid.parquet");
    let m = model.to_str().unwrap();
    let o = datagrace(&[
        "from",
        "grid",
        m,
        "--min",
        "-40,20,-66,-40",
        "--max",
        "106,123,152,125",
        "--steps",
        "8",
        "--out",
        grid.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stdout(&o).contains("4096 mesh points"), "{}", stdout(&o));
    let bytes = std::fs::read(&grid).unwrap();
    assert_eq!(&bytes[..4], b"PAR1");

    // Bad requests: wrong corner, crossed corners, wrong extension, a broken model.
    assert_eq!(
        datagrace(&[
            "from",
            "grid",
            m,
            "--min",
            "1,2,3",
            "--max",
            "4,5,6,7",
            "--out",
            "x.parquet"
        ])
        .status
        .code(),
        Some(2)
    );
    let crossed = datagrace(&[
        "from",
        "grid",
        m,
        "--min",
        "9,9,9,9",
        "--max",
        "1,1,1,1",
        "--out",
        "x.parquet",
    ]);
    assert_eq!(crossed.status.code(), Some(2));
    assert!(
        stderr(&crossed).contains("--min 9 exceeds --max 1 in DOF 1"),
        "{}",
        stderr(&crossed)
    );
    let csv = datagrace(&[
        "from", "grid", m, "--min", "0,0,0,0", "--max", "1,1,1,1", "--out", "x.csv",
    ]);
    assert_eq!(csv.status.code(), Some(2));
    assert!(
        stderr(&csv).contains("must end in .parquet"),
        "{}",
        stderr(&csv)
    );
    std::fs::write(&model, "{\"format\": \"something else\"}").unwrap();
    let out = tmp.path().join("broken.parquet");
    let o = datagrace(&[
        "from",
        "grid",
        m,
        "--min",
        "0,0,0,0",
        "--max",
        "1,1,1,1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("not a datagrace fROM model"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}

#[test]
fn from_fit_of_a_take_without_a_skeleton_fails_cleanly() {
    let tmp = tempfile::tempdir().unwrap();
    let model = tmp.path().join("model.json");
    let o = datagrace(&[
        "from",
        "fit",
        &corpus_arg("motive121_rigidbody.csv"),
        "--out",
        model.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("no skeleton bones"), "{}", stderr(&o));
    assert!(!model.exists());
}

#[test]
fn angles_write_parquet_with_the_same_rows_and_byte_identical_reruns() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a.parquet"), tmp.path().join("b.parquet"));
    for out in [&a, &b] {
        let o = datagrace(&[
            "angles",
            &corpus_arg("motive124_skeleton_full.csv"),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    let bytes = std::fs::read(&a).unwrap();
    assert_eq!(&bytes[..4], b"PAR1");
    assert_eq!(bytes, std::fs::read(&b).unwrap(), "same input, same bytes");
    let o = datagrace(&[
        "angles",
        &corpus_arg("motive124_skeleton_full.csv"),
        "--out",
        "angles.json",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("must end in .csv or .parquet"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn release_then_verify_and_a_tampered_release_fails() {
    let tmp = tempfile::tempdir().unwrap();
    let raw = synth_study(&tmp, "3", "3");
    let raw_s = raw.to_str().unwrap();
    let out = tmp.path().join("releases");
    let o = datagrace(&[
        "release",
        raw_s,
        "--version",
        "1.2.3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let release = out.join("datagrace-1.2.3");
    let o = datagrace(&["verify", release.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
    assert!(stdout(&o).contains("0 problems"), "{}", stdout(&o));
    exports_refuse_bad_requests(&release, tmp.path());
    let again = datagrace(&[
        "release",
        raw_s,
        "--version",
        "1.2.3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(again.status.code(), Some(1));
    std::fs::write(release.join("stray.csv"), "x").unwrap();
    let o = datagrace(&["verify", release.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).ends_with(": 1 problem\n"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("error: error"), "{}", stderr(&o));
    let o = datagrace(&["verify", release.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(1));
    let json: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(
        json["problems"][0],
        serde_json::json!({
            "file": "stray.csv",
            "kind": "unlisted",
            "message": "not listed in the manifest"
        })
    );
}

/// Requests no release could satisfy are usage errors (exit 2) that say what is wrong;
/// an output in a directory that does not exist is named as such, not by a temporary path.
fn exports_refuse_bad_requests(release: &Path, tmp: &Path) {
    let export = |extra: &[&str], out: &Path| {
        let mut args = vec!["export", release.to_str().unwrap(), "--layout", "wide"];
        args.extend_from_slice(extra);
        args.extend(["--out", out.to_str().unwrap()]);
        datagrace(&args)
    };
    let out = tmp.join("fold.parquet");
    let benchmark = ["--scheme", "benchmark", "--fold", "0"];
    let o = export(&benchmark, &out);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("benchmark needs --seed (seeds 0–4)"),
        "{}",
        stderr(&o)
    );
    let o = export(&[&benchmark[..], &["--seed", "7"]].concat(), &out);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("benchmark has no seed 7 (seeds 0–4)"),
        "{}",
        stderr(&o)
    );
    let louo = ["--scheme", "leave-one-user-out", "--fold", "0"];
    let o = export(&[&louo[..], &["--seed", "1"]].concat(), &out);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = export(&["--scheme", "leave-one-out", "--fold", "0"], &out);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!out.exists());

    let missing_dir = tmp.join("no-such-dir").join("fold.parquet");
    let o = export(&louo, &missing_dir);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("no-such-dir: directory does not exist"),
        "{}",
        stderr(&o)
    );
    assert!(!stderr(&o).contains(".datagrace-"), "{}", stderr(&o));
}

#[test]
fn a_version_that_is_not_semantic_is_a_usage_error() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("releases");
    let o = datagrace(&[
        "release",
        "raw",
        "--version",
        "1.0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("`1.0` is not a semantic version X.Y.Z"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}

#[test]
fn angles_from_markers_add_the_joint_centres_and_name_what_is_missing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("a.csv");
    let params = [
        "--shoulder-offset-mm",
        "40",
        "--elbow-width-mm",
        "70",
        "--wrist-width-mm",
        "55",
    ];
    let run = |take: &str, extra: &[&str]| {
        let mut args = vec![
            "angles",
            take,
            "--from-markers",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend(extra);
        datagrace(&args)
    };
    let nexgen = corpus_arg("c3d/nexgen_upperbody_m_128hz.c3d");
    let o = run(&nexgen, &params);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let header = text.lines().next().unwrap();
    assert!(
        header.ends_with(
            "usable,gh_x_mm,gh_y_mm,gh_z_mm,ejc_x_mm,ejc_y_mm,ejc_z_mm,wjc_x_mm,wjc_y_mm,wjc_z_mm"
        ),
        "{header}"
    );
    assert_eq!(text.lines().count(), 1 + 721);
    // Without the subject's parameters, or in the keyvanian convention: usage errors.
    assert_eq!(run(&nexgen, &params[..2]).status.code(), Some(2));
    let mut keyvanian = params.to_vec();
    keyvanian.extend(["--convention", "keyvanian"]);
    assert_eq!(run(&nexgen, &keyvanian).status.code(), Some(2));
    // Motive's Baseline marker set has none of the Plug-in Gait landmarks.
    let o = run(&corpus_arg("motive124_skeleton_full.csv"), &params);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("the take has no CLAV, STRN"),
        "{}",
        stderr(&o)
    );
}
